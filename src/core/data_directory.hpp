// Where the program's data files (shaders, plotting scripts) live: the directory named by an environment
// variable, then next to the binary (<exe dir>/<name>), then installed (<exe dir>/../share/graindrop/<name>),
// then the source tree. Returns the first that holds every file of `required`, or "" if none does.
// Header-only: the renderer uses it without linking the engine.
#pragma once

#include <cstdlib>
#include <filesystem>
#include <string>
#include <vector>

namespace gd {

inline std::string findDataDirectory(const char* environmentVariable, const std::string& name,
                                     const char* sourceTree, const std::vector<std::string>& required) {
  std::vector<std::filesystem::path> candidates;
  if (const char* env = std::getenv(environmentVariable)) candidates.emplace_back(env);
  std::error_code ec;
  const auto exe = std::filesystem::read_symlink("/proc/self/exe", ec);
  if (!ec) {
    candidates.push_back(exe.parent_path() / name);
    candidates.push_back(exe.parent_path() / ".." / "share" / "graindrop" / name);
  }
  if (sourceTree) candidates.emplace_back(sourceTree);
  for (const auto& c : candidates) {
    bool all = true;
    for (const auto& file : required)
      all = all && std::filesystem::exists(c / file);
    if (all) return c.string();
  }
  return {};
}

}  // namespace gd
