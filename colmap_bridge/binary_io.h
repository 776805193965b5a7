// Bounds-checked little-endian reading from an in-memory file, and the
// matching writer. Every read failure names the file and the byte offset.
#pragma once

#include <cstdint>
#include <cstring>
#include <ostream>
#include <string>
#include <type_traits>
#include <vector>

#include "colmap_bridge/errors.h"

#if !defined(__BYTE_ORDER__) || __BYTE_ORDER__ != __ORDER_LITTLE_ENDIAN__
#error "colmap-wtmvs reads and writes COLMAP's little-endian files natively"
#endif

namespace wtmvs::bridge {

class BinaryReader {
 public:
  BinaryReader(const std::vector<uint8_t>& bytes, std::string path)
      : bytes_(bytes), path_(std::move(path)) {}

  template <typename T>
  T Read(const char* what) {
    static_assert(std::is_arithmetic_v<T>);
    Require(sizeof(T), what);
    T value;
    std::memcpy(&value, bytes_.data() + offset_, sizeof(T));
    offset_ += sizeof(T);
    return value;
  }

  // Reads a '\0'-terminated string of at most max_len characters.
  std::string ReadCString(const char* what, size_t max_len = 4096) {
    const size_t start = offset_;
    while (offset_ < bytes_.size() && bytes_[offset_] != 0) {
      if (offset_ - start >= max_len) Fail(Str(what, " longer than ", max_len, " bytes"));
      ++offset_;
    }
    if (offset_ >= bytes_.size()) Fail(Str("file ends inside ", what, " (no terminating NUL)"));
    std::string s(reinterpret_cast<const char*>(bytes_.data() + start), offset_ - start);
    ++offset_;
    return s;
  }

  // Checks that `count` records of at least `min_record_bytes` each can still
  // follow, so that a garbage count fails clearly instead of allocating.
  void RequireRecords(uint64_t count, uint64_t min_record_bytes, const char* what) {
    if (min_record_bytes > 0 && count > Remaining() / min_record_bytes) {
      Fail(Str(what, " count ", count, " needs at least ", count * min_record_bytes,
               " more bytes but only ", Remaining(), " remain (truncated or not a COLMAP file)"));
    }
  }

  uint64_t Remaining() const { return bytes_.size() - offset_; }
  uint64_t offset() const { return offset_; }
  const std::string& path() const { return path_; }

  [[noreturn]] void Fail(const std::string& problem) const {
    ThrowInputError(path_, Str(problem, " (at byte ", offset_, ")"));
  }

 private:
  void Require(size_t n, const char* what) {
    if (Remaining() < n) Fail(Str("file ends while reading ", what));
  }

  const std::vector<uint8_t>& bytes_;
  std::string path_;
  uint64_t offset_ = 0;
};

template <typename T>
void WriteBinary(std::ostream& out, T value) {
  static_assert(std::is_arithmetic_v<T>);
  out.write(reinterpret_cast<const char*>(&value), sizeof(T));
}

}  // namespace wtmvs::bridge
