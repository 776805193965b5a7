#include "colmap_bridge/errors.h"

namespace wtmvs::bridge {

InputError::InputError(const std::string& path, const std::string& problem)
    : std::runtime_error(path + ": " + problem), path_(path), problem_(problem) {}

void ThrowInputError(const std::string& path, const std::string& problem) {
  throw InputError(path, problem);
}

void CheckOption(bool ok, const std::string& message) {
  if (!ok) throw std::invalid_argument(message);
}

}  // namespace wtmvs::bridge
