// Small file-system helpers: whole-file reads with a size cap, atomic writes
// (temporary name + rename, so a crash never leaves a half-written output), and
// line-oriented text reading.
#pragma once

#include <cstdint>
#include <functional>
#include <ostream>
#include <string>
#include <vector>

namespace wtmvs::bridge {

bool FileExists(const std::string& path);
bool DirExists(const std::string& path);

// Joins path components with '/', ignoring empty parts.
std::string JoinPaths(const std::string& a, const std::string& b);

// Creates `path` and its parents if missing. Throws InputError on failure.
void CreateDirs(const std::string& path);

// Reads a whole file. Throws InputError if it cannot be opened or is larger
// than max_bytes.
std::vector<uint8_t> ReadFileBytes(const std::string& path,
                                   uint64_t max_bytes = uint64_t{1} << 36);

// 64-bit FNV-1a of a whole file's bytes (an identity for caches, not a
// cryptographic hash). Throws InputError like ReadFileBytes.
uint64_t HashFileContents(const std::string& path);

// Reads a text file as lines with '\r' and '\n' removed. Throws InputError.
std::vector<std::string> ReadTextLines(const std::string& path);

// Writes a file through `write` into "<path>.tmp-<pid>" in the same folder,
// flushes it and renames it to `path`. The parent folder is created. On any
// failure the temporary is removed and InputError is thrown; an existing
// `path` is left untouched.
void WriteFileAtomically(const std::string& path,
                         const std::function<void(std::ostream&)>& write,
                         bool binary = true);

// Removes leading and trailing whitespace.
std::string Trim(const std::string& s);

// Splits on `delim` (no trimming, keeps empty fields).
std::vector<std::string> Split(const std::string& s, char delim);

// Splits on runs of spaces and tabs (no empty fields).
std::vector<std::string> SplitWhitespace(const std::string& s);

// The whole of `token` as a finite double; otherwise throws InputError
// naming `path`, the 1-based line and the token ("line 3: invalid WHAT 'x'").
double ParseFiniteDouble(const std::string& token, const std::string& path, size_t line_no, const char* what);

// The whole of `token` as a base-10 integer in [min_value, max_value];
// otherwise throws InputError like ParseFiniteDouble.
int64_t ParseBoundedInt(const std::string& token, const std::string& path, size_t line_no, const char* what,
                        int64_t min_value, int64_t max_value);

}  // namespace wtmvs::bridge
