// Scene files (TOML): the description of a run, validated before anything is written. Every error names
// the file, the line and the key (SceneError); the CLI exits with code 2 on one.
#pragma once

#include <cstdint>
#include <limits>
#include <memory>
#include <stdexcept>
#include <string>
#include <utility>
#include <vector>

#include "collision/wall_geometry.hpp"
#include "contact/laws.hpp"
#include "core/vec3.hpp"
#include "render/views.hpp"
#include "scene/hopper.hpp"
#include "solver/integrator.hpp"
#include "solver/world.hpp"

namespace gd {

class SceneError : public std::runtime_error {
 public:
  SceneError(const std::string& source, long line, const std::string& key, const std::string& message);
  const std::string& source() const { return source_; }
  long line() const { return line_; }
  const std::string& key() const { return key_; }

 private:
  std::string source_, key_;
  long line_;
};

struct GrainDesc {
  Vec3 position, velocity, angularVelocity;
  double diameter = 0.0;  // m; 0: the material's
};

struct FillDesc {
  enum class Kind { Lattice, Random } kind = Kind::Lattice;
  Vec3 min, max;              // region, m
  double spacing = 0.0;       // lattice spacing, m (0: one diameter)
  std::size_t count = 0;      // random fill: grains to place
  double diameter = 0.0;      // m; 0: the material's
  double spread = 0.0;        // diameters uniform in [d (1 - spread), d (1 + spread)]; 0: all d
  Vec3 velocity;              // m/s
  double jitter = 0.0;        // lattice: random displacement amplitude, m
  bool allowOverlap = false;  // lattice spacing below the diameter (a pre-compressed packing)
  bool clearOfWalls = false;  // leave out the sites (lattice) or positions (random) that touch a wall
  long line = 0;
  double largestDiameter() const { return diameter * (1.0 + spread); }  // m
};

struct WallDesc {
  WallGeometry geometry;
  WallMotion motion;
  std::string meshFile;  // mesh walls
  long line = 0;
};

struct OutputDesc {
  double every = 0.0;            // s between outputs; 0: only at the end
  bool trajectory = false;       // trajectory.csv
  bool wallForces = false;       // walls.csv: each wall's mean force over each output interval
  std::string directory;         // empty: renders/<scene name>
  double checkpointEvery = 0.0;  // s between checkpoints (also written at the end and on Ctrl-C); 0: none
  bool snapshots = false;        // snapshots.h5 (H5MD): positions, velocities, ids, radii
  double snapshotEvery = 2e-4;   // s: the paper samples every 0.2 ms
};

// One [[sweep]] entry: its keys as --set names them (section.key, section.N.key; one with `key`, several
// that move together with `keys`) and the values they take, one value per key in each step, as TOML value
// text.
struct SweepDesc {
  std::vector<std::string> keys;
  std::vector<std::vector<std::string>> values;
  std::vector<std::vector<std::string>> shown;  // as reported: a string's text, else the value's TOML text
  long line = 0;                                // of `values`
  std::string source;  // where `values` came from, if not the scene file (a --set), else empty
};

// Where a scene value was given, for an error found after the scene was read: the scene file and line,
// the --set text (line 0), or the [[sweep]]'s file and line, and the key; `note` ends the message (which
// [[sweep]] value it was, or nothing).
struct ValueOrigin {
  std::string source;
  long line = 0;
  std::string key;
  std::string note;
};

struct SceneDesc {
  std::string path, name;
  double duration = 0.0;      // s
  double dt = 0.0;            // s, resolved (from dt or dt_over_tc)
  double dtOverTc = 0.0;      // as resolved
  double maxDtOverTc = 0.1;   // the refusal limit (raised only for time-step studies)
  Vec3 gravity{0, 0, -9.81};  // m/s^2
  Integrator integrator = Integrator::Verlet;
  std::uint64_t seed = 1;
  double skin = 0.0;         // m; 0: engine default (0.2 d)
  double skinMax = -1.0;     // m; < 0: engine default (5 skin); <= skin: no speed-dependent skin
  double skinTime = -1.0;    // s; < 0: engine default (10 t_c)
  double flightTime = -1.0;  // s; < 0: engine default (100 t_c); 0: no free-fall paths
  double density = 2500.0;   // kg/m^3
  double diameter = 0.0;     // m
  InteractionParameters grainContacts, wallContacts;
  std::vector<GrainDesc> grains;  // explicit and filled, in order
  std::vector<FillDesc> fills;
  std::vector<WallDesc> walls;
  HopperDesc hopper;
  std::vector<RenderDesc> renders;  // [[render]] views
  std::string startFrom;            // checkpoint to resume from (its grains replace the scene's)
  bool addGrains = false;           // with startFrom: the scene's grains join the checkpoint's instead
  ValueOrigin startFromOrigin;      // where start_from was given, for errors found reading the checkpoint
  OutputDesc output;
  std::vector<SweepDesc> sweeps;  // [[sweep]]: the scene is run once per combination of their values
  // This run's swept keys and values, if it is one of a sweep's (SweepPoint::values).
  std::vector<std::pair<std::string, std::string>> sweepPoint;
  // What the scene runs with but should not: (key, message), printed when a run starts and kept in
  // summary.json's warnings (a step above the tangential contact's bound).
  std::vector<std::pair<std::string, std::string>> warnings;
  std::uint64_t steps() const;  // integer number of steps the run adds
};

struct Override {
  std::string path;    // section.key or section.N.key
  std::string value;   // TOML value text
  std::string source;  // where it comes from, for errors: empty for --set; for a [[sweep]] value, the scene
                       // file, or the --set that gave the entry's values
  long line = 0;       // its line there (0: none)
  std::string text() const { return path + "=" + value; }  // as --set takes it
};
// Parses "section.key=value" (from --set); throws SceneError naming --set.
Override parseOverride(const std::string& text);

// One run of a sweep: its overrides (one per [[sweep]] entry) and its directory name below the sweep's
// output directory, "key=value" pairs joined by commas (characters other than letters, digits and ._+-
// become _).
struct SweepPoint {
  std::vector<Override> overrides;
  std::vector<std::pair<std::string, std::string>> values;  // each swept key and its value, as shown
  std::string label;
};
// Every combination of the scene's [[sweep]] values, the first entry's varying slowest (none without
// [[sweep]]). The scene refuses values of one entry that share a directory name, so the labels differ.
std::vector<SweepPoint> sweepPoints(const SceneDesc& scene);

// Loads, overrides and validates a scene; fills are expanded into grains. Throws SceneError.
SceneDesc loadScene(const std::string& path, const std::vector<Override>& overrides = {});
// The text of a scene file, for parseScene (loadScene reads it so). Throws SceneError.
std::string sceneText(const std::string& path);
SceneDesc parseScene(const std::string& text, const std::string& sourceName,
                     const std::vector<Override>& overrides = {});

// The engine's settings and world for a scene.
WorldSettings worldSettings(const SceneDesc& scene, int threads);
std::unique_ptr<World> buildWorld(const SceneDesc& scene, int threads);
// The scene's walls, and its grains unless `withGrains` is false (a run resumed from a checkpoint).
std::unique_ptr<World> buildWorld(const SceneDesc& scene, const WorldSettings& settings,
                                  bool withGrains = true);
// Adds the scene's grains (explicit and filled) to a world: buildWorld's, or a resumed one's (add_grains).
void addSceneGrains(const SceneDesc& scene, World& world);

}  // namespace gd
