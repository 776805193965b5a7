// Shared plumbing of the commands: error reporting and enum options.
#pragma once

#include <functional>
#include <string>

namespace wtmvs::plugin {

// Runs `body`, printing "ERROR: ..." for exceptions. Returns 0 on success, 1 on
// input errors, 2 on invalid options.
int RunGuarded(const std::function<void()>& body);

}  // namespace wtmvs::plugin
