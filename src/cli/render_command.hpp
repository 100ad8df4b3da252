// `graindrop render` (frames of a scene's views from a checkpoint or a trajectory) and `graindrop movie`.
#pragma once

#include <string>
#include <vector>

namespace gd {

struct RenderOptions {
  std::string scene;               // its [[render]] views and material
  std::string from;                // checkpoint.bin or trajectory.csv
  std::string outDir;              // default: renders/<scene name>
  std::vector<std::string> views;  // only these views (default: all)
  double opened = -1.0;  // s: when the aperture opened, for co-moving views (default: the checkpoint's)
};
int renderCommand(const RenderOptions& options);

struct MovieOptions {
  std::string directory;  // holding frame_000000.png ...
  std::string output;     // default: <directory>.mp4
  double fps = 25.0;
};
int movieCommand(const MovieOptions& options);

}  // namespace gd
