#include "plugin/command_util.h"

#include <iostream>
#include <stdexcept>

#include "colmap_bridge/errors.h"

namespace wtmvs::plugin {

int RunGuarded(const std::function<void()>& body) {
  try {
    body();
    return 0;
  } catch (const std::invalid_argument& e) {
    std::cerr << "ERROR: " << e.what() << std::endl;
    return 2;
  } catch (const bridge::InputError& e) {
    std::cerr << "ERROR: " << e.what() << std::endl;
    return 1;
  } catch (const std::exception& e) {
    std::cerr << "ERROR: " << e.what() << std::endl;
    return 1;
  }
}

}  // namespace wtmvs::plugin
