// `graindrop analyze RUN_DIR...`: the paper's observables from a run's snapshots (analysis/stream.hpp), as
// CSV with headers and units, PNG plots, and per-run numbers in analysis.json and summary.json.
#pragma once

#include <string>
#include <vector>

namespace gd {

struct AnalyzeOptions {
  std::vector<std::string> runs;
  double transient = 0.02;       // s after the opening left out
  double saturationDepth = 0.2;  // m
  double dropletDepth = 0.2;     // m
  std::size_t dropletMinimum = 30;
  std::size_t dropletSkip = 0;
  bool plots = true;
};

int analyzeCommand(const AnalyzeOptions& options);

}  // namespace gd
