#include "cli/render_command.hpp"

#include <algorithm>
#include <cmath>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <limits>
#include <sstream>

#include "io/checkpoint.hpp"
#include "io/output.hpp"
#include "render/views.hpp"
#include "scene/scene.hpp"

namespace gd {

namespace {

// The frames of a trajectory.csv (step,t,id,x,y,z,vx,vy,vz,...), all grains of the scene's diameter.
std::vector<Snapshot> readTrajectory(const std::string& path, double radius) {
  std::ifstream in(path);
  if (!in) throw std::runtime_error(path + ": cannot open");
  std::string line;
  std::getline(in, line);
  if (line.rfind("step,t,id,x,y,z,vx,vy,vz", 0) != 0)
    throw std::runtime_error(path + ": not a graindrop trajectory");
  std::vector<Snapshot> frames;
  long lastStep = -1;
  for (long row = 2; std::getline(in, line); ++row) {
    // Each row's first nine fields as numbers, or an error naming the file and the line (a cut-off file's
    // last row, say).
    const std::vector<std::string> cells = csvCells(line);
    double v[9];
    for (std::size_t k = 0; k < 9; ++k) {
      const std::string field = k < cells.size() ? cells[k] : std::string();
      char* stop = nullptr;
      v[k] = std::strtod(field.c_str(), &stop);
      if (field.empty() || *stop != '\0' || !std::isfinite(v[k]))
        throw std::runtime_error(path + ":" + std::to_string(row) + ": expected a finite number in column " +
                                 std::to_string(k + 1) + ", got '" + field + "'");
    }
    const long step = long(v[0]);
    if (step != lastStep) {
      frames.emplace_back();
      frames.back().time = v[1];
      lastStep = step;
    }
    Snapshot& snap = frames.back();
    snap.id.push_back(std::uint64_t(v[2]));
    snap.position.push_back({v[3], v[4], v[5]});
    snap.velocity.push_back({v[6], v[7], v[8]});
    snap.radius.push_back(radius);
  }
  return frames;
}

// The default view's window: the grains' box seen along +y (x across, z up), with a tenth and two diameters
// to spare, square.
void fitWindow(const Snapshot& s, Camera& camera) {
  if (s.position.empty()) return;
  Vec3 lo = s.position[0], hi = lo;
  double largest = 0.0;
  for (std::size_t i = 0; i < s.position.size(); ++i)
    lo = min(lo, s.position[i]), hi = max(hi, s.position[i]), largest = std::max(largest, s.radius[i]);
  camera.target = (lo + hi) * 0.5;
  const double side = 1.1 * std::max(hi.x - lo.x, hi.z - lo.z) + 4.0 * largest;
  camera.width = camera.height = side;
}

}  // namespace

int renderCommand(const RenderOptions& o) {
  SceneDesc scene;
  try {
    scene = loadScene(o.scene);
  } catch (const SceneError& e) {
    std::cerr << "graindrop: error: " << e.what() << "\n";
    return 2;
  }
  // A scene without views gets one: `view`, from the side (along +y), coloured by contact number, its window
  // fitted to the first frame's grains, every frame drawn.
  const bool defaultView = scene.renders.empty();
  if (defaultView) {
    scene.renders.emplace_back();
    std::cerr << "graindrop: " << o.scene
              << " has no [[render]] view: drawing the default one, 'view' (from the side, contact number)\n";
  }
  // The views asked for, checked before the frames are read (a long trajectory, say).
  for (const std::string& name : o.views)
    if (std::none_of(scene.renders.begin(), scene.renders.end(),
                     [&](const RenderDesc& d) { return d.name == name; })) {
      std::string names;
      for (const RenderDesc& d : scene.renders)
        names += (names.empty() ? "" : ", ") + d.name;
      std::cerr << "graindrop: error: --view " << name << ": " << o.scene << " has no [[render]] view named '"
                << name << "' (its views: " << names << ")\n";
      return 2;
    }
  try {
    const std::string outDir =
        o.outDir.empty() ? (std::filesystem::path("renders") / scene.name).string() : o.outDir;
    std::vector<Snapshot> frames;
    double opened = o.opened >= 0.0 ? o.opened : std::numeric_limits<double>::quiet_NaN();
    if (std::filesystem::path(o.from).extension() == ".csv") {
      frames = readTrajectory(o.from, 0.5 * scene.diameter);
    } else {
      auto world = buildWorld(scene, worldSettings(scene, 1), false);
      std::unique_ptr<HopperController> hopper;
      if (scene.hopper.enabled) {
        hopper = std::make_unique<HopperController>(scene.hopper, scene.diameter, scene.seed);
        hopper->addWalls(*world);
      }
      readCheckpoint(o.from, *world, hopper.get());
      frames.push_back(Snapshot::of(world->grains(), world->time()));
      if (hopper && hopper->openedAt() >= 0.0 && o.opened < 0.0) opened = hopper->openedAt();
    }
    if (frames.empty()) throw std::runtime_error(o.from + ": no frames");
    if (defaultView) fitWindow(frames.front(), scene.renders.front().camera);
    for (const RenderDesc& d : scene.renders) {
      if (!o.views.empty() && std::find(o.views.begin(), o.views.end(), d.name) == o.views.end()) continue;
      RenderView view(d, outDir + "/" + d.name, scene.grainContacts.cohesionRange, norm(scene.gravity));
      for (std::size_t k = 0; k < frames.size(); ++k)
        if (defaultView || frames.size() == 1 || view.due(frames[k].time, opened, k + 1 == frames.size()))
          view.render(frames[k], opened);
      view.finish();
      std::cerr << "graindrop: " << view.frames() << (view.frames() == 1 ? " frame" : " frames")
                << " of view '" << d.name << "' in " << outDir << "/" << d.name << "/\n";
    }
  } catch (const std::exception& e) {
    std::cerr << "graindrop: error: " << e.what() << "\n";
    return 1;
  }
  return 0;
}

int movieCommand(const MovieOptions& o) {
  try {
    std::string dir = o.directory;
    while (dir.size() > 1 && dir.back() == '/')
      dir.pop_back();
    const std::string output = o.output.empty() ? dir + ".mp4" : o.output;
    encodeMovie(dir, output, o.fps);
    std::cerr << "graindrop: " << output << "\n";
  } catch (const std::exception& e) {
    std::cerr << "graindrop: error: " << e.what() << "\n";
    return 1;
  }
  return 0;
}

}  // namespace gd
