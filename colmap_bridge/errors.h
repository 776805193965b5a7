// Errors raised for bad input. Every message names the file and what is wrong
// with it, so a user can fix the workspace without reading our code.
#pragma once

#include <sstream>
#include <stdexcept>
#include <string>

namespace wtmvs::bridge {

// Malformed, missing or inconsistent input. what() is "<path>: <problem>".
class InputError : public std::runtime_error {
 public:
  InputError(const std::string& path, const std::string& problem);

  // The offending file or folder.
  const std::string& path() const { return path_; }
  // The problem without the path prefix.
  const std::string& problem() const { return problem_; }

 private:
  std::string path_;
  std::string problem_;
};

// Throws InputError(path, problem).
[[noreturn]] void ThrowInputError(const std::string& path, const std::string& problem);

// Option validation for the Check() of every options struct: throws
// std::invalid_argument(message) when `ok` is false.
void CheckOption(bool ok, const std::string& message);

// Builds a message from streamable parts: ThrowInputError(p, Str("bad count ", n)).
template <typename... Args>
std::string Str(const Args&... args) {
  std::ostringstream stream;
  (stream << ... << args);
  return stream.str();
}

}  // namespace wtmvs::bridge
