// `graindrop run`: one scene from start to end, with its outputs.
#pragma once

#include <string>
#include <vector>

namespace gd {

struct RunOptions {
  std::string scene;
  std::string outDir;             // empty: the scene's [output] directory, else renders/<scene name>
  std::vector<std::string> sets;  // section.key=value overrides
  int threads = 0;                // 0: all hardware threads
  bool quiet = false;
};

// Returns the process exit code: 0 done, 2 bad input (nothing written), 130 interrupted (outputs kept),
// 1 other failure.
int runCommand(const RunOptions& options);

}  // namespace gd
