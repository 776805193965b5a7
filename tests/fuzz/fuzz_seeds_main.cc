// Writes a target's FuzzSeeds() into a folder (seed_0, seed_1, ...) so that
// a libFuzzer run starts from valid inputs: wtmvs_NAME_fuzz_seeds DIR.
#include <fstream>
#include <iostream>
#include <string>

#include "tests/fuzz/fuzz_target.h"

int main(int argc, char** argv) {
  if (argc != 2) {
    std::cerr << "usage: " << argv[0] << " CORPUS_DIR" << std::endl;
    return 2;
  }
  const auto seeds = wtmvs::fuzz::FuzzSeeds();
  for (size_t i = 0; i < seeds.size(); ++i) {
    const std::string path = std::string(argv[1]) + "/seed_" + std::to_string(i);
    std::ofstream out(path, std::ios::binary);
    out.write(reinterpret_cast<const char*>(seeds[i].data()), static_cast<std::streamsize>(seeds[i].size()));
    if (!out) {
      std::cerr << "cannot write " << path << std::endl;
      return 1;
    }
  }
  return 0;
}
