// colmap-wtmvs: a command table in the style of COLMAP's exe/colmap.cc.
#include <cstring>
#include <iostream>
#include <string>

#include <glog/logging.h>

#include "plugin/commands.h"

int main(int argc, char** argv) {
  google::InitGoogleLogging(argv[0]);
  FLAGS_logtostderr = true;
  if (argc < 2) {
    wtmvs::plugin::RunHelp(0, nullptr);
    return 2;
  }
  const std::string name = argv[1];
  if (name == "-h" || name == "--help") return wtmvs::plugin::RunHelp(0, nullptr);
  for (const auto& command : wtmvs::plugin::Commands()) {
    if (name == command.name) return command.run(argc - 1, argv + 1);
  }
  std::cerr << "ERROR: unknown command '" << name << "' (see `colmap-wtmvs help`)\n";
  return 2;
}
