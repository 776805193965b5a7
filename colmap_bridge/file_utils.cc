#include "colmap_bridge/file_utils.h"

#include <unistd.h>

#include <cerrno>
#include <cmath>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <fstream>

#include "colmap_bridge/errors.h"

namespace wtmvs::bridge {

namespace fs = std::filesystem;

bool FileExists(const std::string& path) {
  std::error_code ec;
  return fs::is_regular_file(path, ec);
}

bool DirExists(const std::string& path) {
  std::error_code ec;
  return fs::is_directory(path, ec);
}

std::string JoinPaths(const std::string& a, const std::string& b) {
  if (a.empty()) return b;
  if (b.empty()) return a;
  if (a.back() == '/') return a + b;
  return a + "/" + b;
}

void CreateDirs(const std::string& path) {
  if (path.empty()) return;
  std::error_code ec;
  fs::create_directories(path, ec);
  if (ec && !DirExists(path)) {
    ThrowInputError(path, "cannot create folder: " + ec.message());
  }
}

std::vector<uint8_t> ReadFileBytes(const std::string& path, uint64_t max_bytes) {
  std::ifstream file(path, std::ios::binary | std::ios::ate);
  if (!file.is_open()) {
    ThrowInputError(path, FileExists(path) ? "cannot be opened for reading"
                                           : "file does not exist");
  }
  const std::streamoff size = file.tellg();
  if (size < 0) ThrowInputError(path, "cannot determine the file size");
  if (static_cast<uint64_t>(size) > max_bytes) {
    ThrowInputError(path, Str("file is ", size, " bytes, more than the limit of ", max_bytes));
  }
  std::vector<uint8_t> bytes(static_cast<size_t>(size));
  file.seekg(0);
  if (size > 0 && !file.read(reinterpret_cast<char*>(bytes.data()), size)) {
    ThrowInputError(path, "read error");
  }
  return bytes;
}

uint64_t HashFileContents(const std::string& path) {
  uint64_t hash = 0xcbf29ce484222325ull;
  for (const uint8_t byte : ReadFileBytes(path)) {
    hash = (hash ^ byte) * 0x100000001b3ull;
  }
  return hash;
}

std::vector<std::string> ReadTextLines(const std::string& path) {
  std::ifstream file(path);
  if (!file.is_open()) {
    ThrowInputError(path, FileExists(path) ? "cannot be opened for reading"
                                           : "file does not exist");
  }
  std::vector<std::string> lines;
  std::string line;
  while (std::getline(file, line)) {
    while (!line.empty() && (line.back() == '\r' || line.back() == '\n')) line.pop_back();
    lines.push_back(line);
  }
  if (file.bad()) ThrowInputError(path, "read error");
  return lines;
}

void WriteFileAtomically(const std::string& path,
                         const std::function<void(std::ostream&)>& write, bool binary) {
  const fs::path target(path);
  if (target.has_parent_path()) CreateDirs(target.parent_path().string());
  const std::string tmp = path + ".tmp-" + std::to_string(::getpid());
  try {
    {
      std::ofstream file(tmp, binary ? std::ios::binary | std::ios::trunc : std::ios::trunc);
      if (!file.is_open()) {
        ThrowInputError(path, Str("cannot open temporary file ", tmp, " for writing: ",
                                  std::strerror(errno)));
      }
      write(file);
      file.flush();
      if (!file.good()) ThrowInputError(path, "write error (disk full?)");
    }
    std::error_code ec;
    fs::rename(tmp, target, ec);
    if (ec) ThrowInputError(path, "cannot rename temporary file into place: " + ec.message());
  } catch (...) {
    std::error_code ignored;
    fs::remove(tmp, ignored);
    throw;
  }
}

std::string Trim(const std::string& s) {
  const char* ws = " \t\r\n\f\v";
  const size_t begin = s.find_first_not_of(ws);
  if (begin == std::string::npos) return "";
  const size_t end = s.find_last_not_of(ws);
  return s.substr(begin, end - begin + 1);
}

std::vector<std::string> Split(const std::string& s, char delim) {
  std::vector<std::string> parts;
  size_t start = 0;
  while (true) {
    const size_t pos = s.find(delim, start);
    parts.push_back(s.substr(start, pos == std::string::npos ? std::string::npos : pos - start));
    if (pos == std::string::npos) break;
    start = pos + 1;
  }
  return parts;
}

std::vector<std::string> SplitWhitespace(const std::string& s) {
  std::vector<std::string> parts;
  size_t i = 0;
  while (i < s.size()) {
    while (i < s.size() && (s[i] == ' ' || s[i] == '\t')) ++i;
    if (i >= s.size()) break;
    size_t j = i;
    while (j < s.size() && s[j] != ' ' && s[j] != '\t') ++j;
    parts.push_back(s.substr(i, j - i));
    i = j;
  }
  return parts;
}

double ParseFiniteDouble(const std::string& token, const std::string& path, size_t line_no, const char* what) {
  errno = 0;
  char* end = nullptr;
  const double value = std::strtod(token.c_str(), &end);
  if (token.empty() || end != token.c_str() + token.size() || errno == ERANGE || !std::isfinite(value)) {
    ThrowInputError(path, Str("line ", line_no, ": invalid ", what, " '", token, "'"));
  }
  return value;
}

int64_t ParseBoundedInt(const std::string& token, const std::string& path, size_t line_no, const char* what,
                        int64_t min_value, int64_t max_value) {
  errno = 0;
  char* end = nullptr;
  const long long value = std::strtoll(token.c_str(), &end, 10);
  if (token.empty() || end != token.c_str() + token.size() || errno == ERANGE || value < min_value ||
      value > max_value) {
    ThrowInputError(path, Str("line ", line_no, ": invalid ", what, " '", token, "' (an integer in [", min_value,
                              ", ", max_value, "])"));
  }
  return value;
}

}  // namespace wtmvs::bridge
