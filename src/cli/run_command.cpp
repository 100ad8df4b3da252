#include "cli/run_command.hpp"

#include <unistd.h>

#include <algorithm>
#include <atomic>
#include <chrono>
#include <cmath>
#include <csignal>
#include <cstdio>
#include <filesystem>
#include <iostream>
#include <limits>
#include <map>
#include <memory>
#include <thread>

#include <fstream>
#include <sstream>

#include "core/binary_io.hpp"
#include "io/checkpoint.hpp"
#include "io/h5md.hpp"
#include "io/output.hpp"
#include "render/views.hpp"
#include "scene/scene.hpp"

namespace gd {

namespace {

std::atomic<bool> gStop{false};
extern "C" void onSignal(int) {
  gStop.store(true);
}

// Progress on stderr: a bar on a terminal, a plain line every few seconds otherwise.
class Progress {
 public:
  Progress(bool quiet, std::uint64_t total)
      : quiet_(quiet), tty_(isatty(STDERR_FILENO)), total_(total), start_(clock::now()), last_(start_) {}
  // `step`: this invocation's steps so far; `time`: the simulated time, s (a resumed run's from its start).
  void update(std::uint64_t step, double time, bool final = false) {
    if (quiet_) return;
    const auto now = clock::now();
    const double sinceLast = seconds(now - last_);
    if (!final && sinceLast < (tty_ ? 0.2 : 5.0)) return;
    last_ = now;
    const double elapsed = seconds(now - start_);
    const double rate = elapsed > 0 ? double(step) / elapsed : 0.0;
    const double eta = rate > 0 ? double(total_ - step) / rate : 0.0;
    const double fraction = total_ ? double(step) / double(total_) : 1.0;
    if (tty_) {
      const int width = 30, filled = int(fraction * width);
      std::fprintf(stderr, "\r[%s%s] %3.0f%%  t = %.4g s  %.0f steps/s  ETA %.0f s ",
                   std::string(filled, '=').c_str(), std::string(width - filled, ' ').c_str(), 100 * fraction,
                   time, rate, eta);
      if (final) std::fputc('\n', stderr);
    } else {
      std::fprintf(stderr, "graindrop: step %llu/%llu (%.0f%%), t = %.4g s, %.0f steps/s, ETA %.0f s\n",
                   (unsigned long long)step, (unsigned long long)total_, 100 * fraction, time, rate, eta);
    }
    std::fflush(stderr);
  }

 private:
  using clock = std::chrono::steady_clock;
  static double seconds(clock::duration d) { return std::chrono::duration<double>(d).count(); }
  bool quiet_, tty_;
  std::uint64_t total_;
  clock::time_point start_, last_;
};

double kineticEnergy(const Grains& g) {
  double e = 0.0;
  for (std::size_t i = 0; i < g.size(); ++i)
    e += 0.5 * g.mass[i] * norm2(g.velocity[i]) + 0.5 / g.inverseInertia[i] * norm2(g.angularVelocity[i]);
  return e;
}

// What this invocation did: a resumed run counts its steps and pair updates from its checkpoint on.
struct RunStart {
  std::uint64_t step = 0, pairUpdates = 0, spatialSorts = 0, relayouts = 0;
};

// The names of the world's walls: the scene's [[walls]] in their order, then a hopper's two.
std::string wallName(const SceneDesc& scene, std::size_t w) {
  if (w < scene.walls.size()) return "walls[" + std::to_string(w) + "]";
  const std::size_t h = w - scene.walls.size();
  if (scene.hopper.enabled && h < 2) return h == 0 ? "hopper.wall" : "hopper.base";
  return "wall " + std::to_string(w);
}

// The grains' mean force on each wall over spans of the run (World::wallImpulse's difference over the
// span's length), N: walls.csv's rows, one per wall at each output after the first, and the whole run's.
class WallForces {
 public:
  WallForces(const World& world, bool rows) : rows_(rows) {
    start_ = last_ = impulses(world);
    startTime_ = lastTime_ = world.time();
    if (rows_) text_ << "step,t,wall,fx,fy,fz\n";
  }
  // The rows of the span since the last call (none for an empty span).
  void sample(const World& world, const SceneDesc& scene) {
    const std::vector<Vec3> now = impulses(world);
    const double t = world.time();
    if (rows_ && t > lastTime_)
      for (std::size_t w = 0; w < now.size(); ++w) {
        const Vec3 f = (now[w] - (w < last_.size() ? last_[w] : Vec3{})) * (1.0 / (t - lastTime_));
        text_ << world.stepCount() << ',' << fullPrecision(t) << ',' << wallName(scene, w) << ','
              << fullPrecision(f.x) << ',' << fullPrecision(f.y) << ',' << fullPrecision(f.z) << '\n';
      }
    last_ = now, lastTime_ = t;
  }
  // The mean force on wall w since the run's start, N (zero over an empty run).
  Vec3 runMean(const World& world, std::size_t w) const {
    const double span = world.time() - startTime_;
    const Vec3 j = world.wallImpulse(std::uint32_t(w)) - (w < start_.size() ? start_[w] : Vec3{});
    return span > 0.0 ? j * (1.0 / span) : Vec3{};
  }
  void write(const std::string& path) const {
    if (rows_) writeFileAtomically(path, text_.str());
  }

 private:
  static std::vector<Vec3> impulses(const World& world) {
    std::vector<Vec3> j(world.wallCount());
    for (std::size_t w = 0; w < j.size(); ++w)
      j[w] = world.wallImpulse(std::uint32_t(w));
    return j;
  }
  bool rows_;
  std::vector<Vec3> start_, last_;
  double startTime_ = 0.0, lastTime_ = 0.0;
  std::ostringstream text_;
};

// openedWall: s of wall time from the run's start to the plug's removal (NaN: not removed in this run).
// warnings: (key, message) of the run's warnings, as printed.
std::string summaryJson(const SceneDesc& scene, World& world, const HopperController* hopper, double wallTime,
                        double stepTime, double openedWall, bool interrupted, int threads,
                        const RunStart& from, const WallForces& wallForces,
                        const std::vector<std::pair<std::string, std::string>>& warnings) {
  const Grains& g = world.grains();
  const StageProfile& p = world.profile();
  double meanHeight = 0.0;
  for (const Vec3& x : g.position)
    meanHeight += x.z;
  meanHeight = g.size() ? meanHeight / double(g.size()) : 0.0;
  Json j;
  j.begin();
  const std::uint64_t steps = world.stepCount() - from.step;
  j.field("scene", scene.path).field("steps", steps).field("step_index", world.stepCount());
  j.field("simulated_time", world.time());
  j.field("wall_time_s", wallTime).field("grains", std::uint64_t(g.size()));
  j.field("particle_steps_per_s", stepTime > 0 ? double(g.size()) * double(steps) / stepTime : 0.0);
  j.field("max_overlap_over_diameter", world.tally().maxOverlapRatio);
  j.field("max_overlap_over_diameter_this_invocation", world.maxOverlapRatioHere());
  j.field("dt", world.dt()).field("dt_over_tc", world.dt() / world.contactTime());
  j.field("contact_time_s", world.contactTime());
  j.field("integrator", integratorName(world.settings().integrator)).field("threads", threads);
  j.field("interrupted", interrupted);
  if (!scene.sweepPoint.empty()) {
    j.key("sweep").begin();  // this run's [[sweep]] values (a string's text, else the TOML value's)
    for (const auto& [key, value] : scene.sweepPoint)
      j.field(key, value);
    j.end();
  }
  j.key("model").begin();
  j.field("friction", world.modelsFriction()).field("cohesion", world.modelsCohesion());
  j.field("wall_cohesion", world.modelsWallCohesion());
  j.field("skin_m", world.skin()).field("skin_max_m", world.settings().skinMax);
  j.field("skin_time_s", world.settings().skinTime).field("flight_time_s", world.settings().flightTime);
  j.field("neighbour_cutoff_beyond_contact_m", world.neighbourReach());
  j.end();
  j.key("profile").begin();
  j.field("pairs_s", p.pairs).field("forces_s", p.forces).field("integration_s", p.integration);
  j.field("output_s", p.output).field("setup_s", p.setup);
  j.field("pair_updates", p.pairUpdates - from.pairUpdates);
  j.field("spatial_sorts", p.spatialSorts - from.spatialSorts);
  j.field("relayouts", p.relayouts - from.relayouts);
  j.field("aabb_updates", world.pairFinderStats().aabbUpdates);
  j.field("broadphase_hits", world.pairFinderStats().broadphaseHits);
  j.end();
  j.key("final").begin();
  j.field("kinetic_energy_J", kineticEnergy(g)).field("mean_height_m", meanHeight);
  j.field("active_contacts", world.tally().activeContacts);
  j.field("candidate_pairs", std::uint64_t(world.pairContacts().size()));
  j.field("candidate_wall_contacts", std::uint64_t(world.wallContacts().size()));
  j.field("grains_in_flight", std::uint64_t(world.grainsInFlight()));
  j.field("wall_crossings", world.tally().wallCrossings);
  j.field("event_contact_steps", world.tally().eventContacts);
  j.end();
  // Each wall's mean force over this invocation and its force at the last step, N.
  j.key("walls").begin();
  auto vector = [&j](const std::string& k, const Vec3& v) {
    j.key(k).begin().field("x", v.x).field("y", v.y).field("z", v.z).end();
  };
  for (std::size_t w = 0; w < world.wallCount(); ++w) {
    j.key(wallName(scene, w)).begin();
    vector("mean_force_N", wallForces.runMean(world, w));
    vector("force_at_end_N", world.wallForce(std::uint32_t(w)));
    j.end();
  }
  j.end();
  if (hopper) {
    j.key("hopper").begin();
    // Null, as the times that follow from it, while the plug has not been removed.
    const double opened = hopper->openedAt() >= 0.0 ? hopper->openedAt() : std::nan("");
    j.field("phase", hopper->phaseName()).field("opened_at_s", opened);
    j.field("opened_at_wall_s", openedWall);  // the fill and settle's cost, when this run did them
    j.field("grains_in_hopper", hopper->grainsInHopper(world));
    j.field("grains_in_stream", std::uint64_t(g.size()) - hopper->grainsInHopper(world));
    j.field("inserted", hopper->inserted()).field("removed_by_sink", hopper->removed());
    j.field("aperture_crossings", hopper->crossings());
    j.field("mass_flow_rate_kg_per_s", hopper->meanFlowRate());
    j.field("grain_flow_rate_per_s", hopper->meanFlowRate() / (g.size() ? g.mass[0] : 1.0));
    j.field("aperture_velocity_vz0_m_per_s", hopper->meanApertureVelocity());
    j.field("aperture_slab_velocity_m_per_s", hopper->meanSlabVelocity());
    j.field("averaged_after_s", opened + scene.hopper.transient);
    // Within this run: force-pass time (one thread's) per grain-step, ns.
    j.key("force_cost_ns_per_grain_step").begin();
    j.field("hopper", 1e9 * hopper->hopperForceCost()).field("stream", 1e9 * hopper->streamForceCost());
    j.field("stream_over_hopper", hopper->streamForceCost() / hopper->hopperForceCost());
    j.field("sampled_steps", hopper->costSamples());
    // The stream's by depth below the aperture plane (each grain its block's mean; blocks are z slabs).
    j.key("stream_by_depth").begin();
    for (std::size_t k = 0; k < kStreamDepthBins; ++k) {
      const double top = kStreamDepths[k], bottom = kStreamDepths[k + 1];
      const std::string mm = std::to_string(int(std::lround(1e3 * top)));
      j.key(std::isfinite(bottom) ? mm + "_to_" + std::to_string(int(std::lround(1e3 * bottom))) + "_mm"
                                  : "beyond_" + mm + "_mm")
          .begin();
      j.field("ns", 1e9 * hopper->streamForceCostAt(k));
      j.field("grain_steps", hopper->streamGrainStepsAt(k));
      j.end();
    }
    j.end();
    j.end();
    j.end();
  }
  j.key("warnings").begin();  // empty when none
  for (const auto& [key, message] : warnings)
    j.field(key, message);
  j.end();
  j.field("machine", machineDescription());
  j.end();
  return j.str();
}

void writeStreamCsv(const std::string& path, const HopperController& h) {
  std::ostringstream s;
  s.precision(17);
  s << "t_s,grains_hopper,grains_stream,crossed,flow_rate_kg_per_s,vz0_m_per_s\n";
  for (const auto& x : h.samples())
    s << x.time << ',' << x.hopper << ',' << x.stream << ',' << x.crossed << ',' << x.flowRate << ',' << x.vz0
      << '\n';
  writeFileAtomically(path, s.str());
}

using Clock = std::chrono::steady_clock;

// Bad input: its message (a SceneError names the file, the line and the key; anything else gets the scene's
// name) and exit code 2.
int refuseInput(const std::exception& e, const std::string& scenePath) {
  const bool named = dynamic_cast<const SceneError*>(&e) != nullptr;
  std::cerr << "graindrop: error: " << (named ? std::string() : scenePath + ": ") << e.what() << "\n";
  return 2;
}

std::string outputDirectory(const RunOptions& options, const SceneDesc& scene) {
  if (!options.outDir.empty()) return options.outDir;
  if (!scene.output.directory.empty()) return scene.output.directory;
  return (std::filesystem::path("renders") / scene.name).string();
}

// Creates dir (and its parents); false, with the error on stderr, if it cannot.
bool createOutputDirectory(const std::string& dir) {
  try {
    std::filesystem::create_directories(dir);
    return true;
  } catch (const std::exception& e) {
    std::cerr << "graindrop: error: cannot create output directory " << dir << ": " << e.what() << "\n";
    return false;
  }
}

// A run's headline results, for a sweep's index (as in its summary.json).
struct RunRecord {
  bool done = false;
  std::uint64_t steps = 0;
  double wallTime = 0.0, maxOverlap = 0.0, flowRate = 0.0, vz0 = 0.0;
};

// The largest overlap, over the diameter, past which a run warns (the paper's streams reach 0.014).
constexpr double kOverlapWarning = 0.05;

// What `graindrop run` refuses of a scene that `graindrop render` reads: a co-moving view starts at its
// `start` or when the hopper opens (render takes --opened), so in a run without a hopper one without `start`
// would draw nothing. Throws SceneError.
void checkRunnable(const SceneDesc& scene) {
  for (std::size_t k = 0; k < scene.renders.size(); ++k) {
    const RenderDesc& v = scene.renders[k];
    if (v.comoving && std::isnan(v.comovingStart) && !scene.hopper.enabled)
      throw SceneError(scene.path, v.line, "render[" + std::to_string(k) + "].follow",
                       "a comoving view in a scene without a hopper needs `start` (s): it otherwise starts "
                       "when the hopper opens, and would draw nothing");
  }
}

// One run of a loaded scene into outDir; `start` is when its wall time began. The exit code as runCommand's;
// `record`, if given, gets the run's results once its summary is written.
int runScene(const RunOptions& options, const SceneDesc& scene, const std::string& outDir,
             Clock::time_point start, RunRecord* record = nullptr) {
  using clock = Clock;
  std::unique_ptr<World> world;
  std::unique_ptr<HopperController> hopper;
  const int threads =
      options.threads > 0 ? options.threads : int(std::max(1u, std::thread::hardware_concurrency()));
  try {
    checkRunnable(scene);
    const bool resume = !scene.startFrom.empty();
    world = buildWorld(scene, worldSettings(scene, threads), !resume);
    if (scene.hopper.enabled) {
      hopper = std::make_unique<HopperController>(scene.hopper, scene.diameter, scene.seed);
      hopper->addWalls(*world);
    }
    // A truncated checkpoint, or one of another scene: an error of the start_from value.
    if (resume) {
      try {
        readCheckpoint(scene.startFrom, *world, hopper.get());
      } catch (const std::runtime_error& e) {
        const ValueOrigin& o = scene.startFromOrigin;
        throw SceneError(o.source, o.line, o.key, e.what() + o.note);
      }
      if (scene.addGrains) addSceneGrains(scene, *world);  // checked against the checkpoint's when it loaded
    }
  } catch (const std::exception& e) {
    return refuseInput(e, options.scene);
  }

  if (!createOutputDirectory(outDir)) return 1;
  // The scene's own warnings, also with --quiet, before the run; summary.json keeps them with the run's.
  for (const auto& w : scene.warnings)
    std::cerr << "graindrop: warning: " << w.second << "\n";

  // Ctrl-C stops after the current step (a sweep's handler, if any, comes back at the end).
  const auto previousInt = std::signal(SIGINT, onSignal), previousTerm = std::signal(SIGTERM, onSignal);
  bool interrupted = false;
  try {
    const std::uint64_t first = world->stepCount(), total = first + scene.steps();
    const std::uint64_t crossingsBefore = world->tally().wallCrossings;
    const RunStart from{first, world->profile().pairUpdates, world->profile().spatialSorts,
                        world->profile().relayouts};
    auto stepsOf = [&](double seconds) {
      return seconds > 0 ? std::max<std::uint64_t>(1, std::uint64_t(std::llround(seconds / scene.dt)))
                         : total + 1;
    };
    const std::uint64_t every = stepsOf(scene.output.every),
                        checkpointEvery = stepsOf(scene.output.checkpointEvery);
    const bool checkpoints = scene.output.checkpointEvery > 0;
    const std::string checkpointPath = outDir + "/checkpoint.bin";
    auto checkpoint = [&] {
      StageTimer t(world->profile().output);
      writeCheckpoint(checkpointPath, *world, hopper.get());
    };
    std::unique_ptr<TrajectoryCsv> trajectory;
    if (scene.output.trajectory)
      trajectory = std::make_unique<TrajectoryCsv>(outDir + "/trajectory.csv", threads);
    std::unique_ptr<H5mdWriter> snapshots;
    const std::uint64_t snapshotEvery = stepsOf(scene.output.snapshotEvery);
    if (scene.output.snapshots) {
      const InteractionParameters& p = scene.grainContacts;
      snapshots = std::make_unique<H5mdWriter>(
          outDir + "/snapshots.h5",
          std::map<std::string, double>{
              {"diameter", scene.diameter},
              {"density", scene.density},
              {"kn", p.normalStiffness},
              {"kt", p.tangentialStiffness},
              {"restitution", p.restitution},
              {"friction", p.friction},
              {"cohesion_force", p.cohesionForce},
              {"cohesion_range", p.cohesionRange},
              {"gravity_x", scene.gravity.x},
              {"gravity_y", scene.gravity.y},
              {"gravity_z", scene.gravity.z},
              {"dt", scene.dt},
              {"hopper_diameter", scene.hopper.enabled ? scene.hopper.diameter : 0.0},
              {"hopper_aperture", scene.hopper.enabled ? scene.hopper.aperture : 0.0}});
    }
    auto snapshot = [&] {
      StageTimer t(world->profile().output);
      if (snapshots) snapshots->append(world->stepCount(), world->time(), world->grains());
    };
    WallForces wallForces(*world, scene.output.wallForces);
    auto output = [&] {
      StageTimer t(world->profile().output);
      if (trajectory) trajectory->write(world->stepCount(), world->time(), world->grains());
      wallForces.sample(*world, scene);
    };
    // Views: frames in <out>/<view>/, drawn when due.
    std::vector<std::unique_ptr<RenderView>> views;
    const double g = norm(scene.gravity);
    for (const RenderDesc& v : scene.renders)
      views.push_back(
          std::make_unique<RenderView>(v, outDir + "/" + v.name, scene.grainContacts.cohesionRange, g));
    auto opened = [&] {
      return hopper && hopper->openedAt() >= 0.0 ? hopper->openedAt()
                                                 : std::numeric_limits<double>::quiet_NaN();
    };
    auto draw = [&](bool last) {
      bool any = false;
      for (auto& v : views)
        any |= v->due(world->time(), opened(), last);
      if (!any) return;
      StageTimer t(world->profile().output);
      const Snapshot snap = Snapshot::of(world->grains(), world->time());
      for (auto& v : views)
        if (v->due(snap.time, opened(), last)) v->render(snap, opened());
    };
    Progress progress(options.quiet, total - first);
    output();
    snapshot();
    draw(false);
    const auto stepStart = clock::now();
    // The steps' time leaves out the outputs and the world's one-off set-up (at its first step), as LAMMPS's
    // loop time leaves out its setup: particle_steps_per_s is the rate of stepping.
    const double outputBefore = world->profile().output, setupBefore = world->profile().setup;
    double stepTime = 0.0;
    bool plugged = hopper && hopper->openedAt() < 0.0;
    // The wall time to the plug's removal, if it happens in this run (NaN otherwise).
    double openedWall = std::numeric_limits<double>::quiet_NaN();
    while (world->stepCount() < total) {
      if (hopper) hopper->beforeStep(*world);
      if (plugged && hopper->openedAt() >= 0.0) {
        openedWall = std::chrono::duration<double>(clock::now() - start).count();
        plugged = false;
      }
      world->step();
      if (hopper) hopper->afterStep(*world);
      // Outputs fall on multiples of their periods counted from step 0 (World::clockSteps), not from this
      // invocation's first step: a run resumed from any checkpoint (one written on Ctrl-C too) writes its
      // rows at the steps a run straight through would.
      const std::uint64_t s = world->stepCount(), done = s - first, c = world->clockSteps();
      if (c % every == 0 || s == total) output();
      if (c % snapshotEvery == 0) snapshot();
      draw(s == total);
      if (checkpoints && c % checkpointEvery == 0 && s != total) checkpoint();
      progress.update(done, world->time());
      if (gStop.load()) {
        interrupted = true;
        if (c % every != 0 && s != total) output();
        if (s != total) draw(true);
        break;
      }
    }
    stepTime = std::chrono::duration<double>(clock::now() - stepStart).count() -
               (world->profile().output - outputBefore) - (world->profile().setup - setupBefore);
    progress.update(world->stepCount() - first, world->time(), true);
    if (trajectory) trajectory->commit();
    wallForces.write(outDir + "/walls.csv");
    if (snapshots) snapshots->close();
    if (checkpoints || interrupted) checkpoint();
    for (auto& v : views) {
      StageTimer t(world->profile().output);
      v->finish();
    }
    if (hopper) writeStreamCsv(outDir + "/stream.csv", *hopper);
    const double wallTime = std::chrono::duration<double>(clock::now() - start).count();
    // Warnings, also with --quiet, and in summary.json: the run's contacts far from the small overlaps the
    // spring-dashpot models.
    std::vector<std::pair<std::string, std::string>> warnings = scene.warnings;
    const std::size_t sceneWarnings = warnings.size();
    const double overlap = world->maxOverlapRatioHere();
    if (overlap > kOverlapWarning) {
      std::ostringstream m;
      m << "the largest overlap was " << overlap
        << " of a diameter (max_overlap_over_diameter_this_invocation); beyond " << kOverlapWarning
        << " the linear contact is far from the small overlaps it models: stiffer k_n or slower grains";
      warnings.emplace_back("large_overlap", m.str());
    }
    if (const std::uint64_t crossings = world->tally().wallCrossings - crossingsBefore)
      warnings.emplace_back(
          "past_walls",
          std::to_string(crossings) +
              " contact-steps had a grain's centre past a wall's surface (final.wall_crossings): "
              "a grain pressed that far may pass through; stiffer walls or slower grains");
    for (std::size_t k = sceneWarnings; k < warnings.size(); ++k)
      std::cerr << "graindrop: warning: " << warnings[k].second << "\n";
    writeFileAtomically(outDir + "/summary.json",
                        summaryJson(scene, *world, hopper.get(), wallTime, stepTime, openedWall, interrupted,
                                    threads, from, wallForces, warnings));
    if (record) {
      record->done = true;
      record->steps = world->stepCount() - from.step;
      record->wallTime = wallTime, record->maxOverlap = world->maxOverlapRatioHere();
      if (hopper) record->flowRate = hopper->meanFlowRate(), record->vz0 = hopper->meanApertureVelocity();
    }
  } catch (const std::exception& e) {
    std::cerr << "graindrop: error: " << e.what() << "\n";
    return 1;
  }
  std::signal(SIGINT, previousInt);
  std::signal(SIGTERM, previousTerm);
  if (!options.quiet)
    std::cerr << "graindrop: " << (interrupted ? "interrupted; " : "") << "results in " << outDir << "/\n";
  return interrupted ? 130 : 0;
}

// The --set overrides, then a sweep run's own.
std::vector<Override> overridesOf(const std::vector<Override>& sets, const SweepPoint& point) {
  std::vector<Override> all = sets;
  all.insert(all.end(), point.overrides.begin(), point.overrides.end());
  return all;
}

// A scene with [[sweep]]: every combination, each checked before any runs, each run into its own directory
// below the sweep's, with sweep.csv indexing them (rewritten after each run). Stops at the first run that
// does not finish (failed or interrupted) and returns its code.
// `text`: the scene file's, as read once by runCommand: every combination is checked from it before the first
// run and parsed from it again for its run, so that what runs is what was checked, with one combination in
// memory at a time.
int runSweep(const RunOptions& options, const std::vector<Override>& sets, const SceneDesc& base,
             const std::string& text) {
  std::vector<SweepPoint> points;
  auto sceneOf = [&](const SweepPoint& p) {
    SceneDesc scene = parseScene(text, options.scene, overridesOf(sets, p));
    scene.sweepPoint = p.values;
    return scene;
  };
  try {
    for (const Override& o : sets)
      for (const SweepDesc& d : base.sweeps)
        if (std::find(d.keys.begin(), d.keys.end(), o.path) != d.keys.end())
          throw SceneError("--set " + o.text(), 0, o.path,
                           "this key is swept by [[sweep]] (" +
                               (d.source.empty() ? base.path + ":" + std::to_string(d.line) : d.source) +
                               ")");
    points = sweepPoints(base);
    for (const SweepPoint& p : points)
      checkRunnable(sceneOf(p));
  } catch (const SceneError& e) {
    return refuseInput(e, options.scene);
  }
  const std::string outDir = outputDirectory(options, base);
  if (!createOutputDirectory(outDir)) return 1;
  std::vector<std::string> status(points.size(), "not run");
  std::vector<RunRecord> records(points.size());
  auto writeIndex = [&] {
    std::string csv = "directory";
    for (const SweepDesc& d : base.sweeps)
      for (const std::string& key : d.keys)
        csv += "," + csvField(key);
    csv += ",status,steps,wall_time_s,max_overlap_over_diameter_this_invocation";
    if (base.hopper.enabled) csv += ",mass_flow_rate_kg_per_s,aperture_velocity_vz0_m_per_s";
    csv += "\n";
    for (std::size_t k = 0; k < points.size(); ++k) {
      csv += csvField(points[k].label);
      for (const auto& v : points[k].values)
        csv += "," + csvField(v.second);
      csv += "," + status[k];
      const RunRecord& r = records[k];
      if (r.done) {
        csv += "," + std::to_string(r.steps) + "," + fullPrecision(r.wallTime) + "," +
               fullPrecision(r.maxOverlap);
        if (base.hopper.enabled) csv += "," + fullPrecision(r.flowRate) + "," + fullPrecision(r.vz0);
      } else {
        csv += base.hopper.enabled ? ",,,,," : ",,,";
      }
      csv += "\n";
    }
    writeFileAtomically(outDir + "/sweep.csv", csv);
  };
  // A Ctrl-C between two runs ends the sweep before the next (during a run, runScene's handler stops it).
  const auto previousInt = std::signal(SIGINT, onSignal), previousTerm = std::signal(SIGTERM, onSignal);
  int code = 0;
  try {
    writeIndex();
    for (std::size_t k = 0; k < points.size() && code == 0; ++k) {
      if (gStop.load()) {
        code = 130;
        break;
      }
      if (!options.quiet)
        std::cerr << "graindrop: sweep run " << k + 1 << " of " << points.size() << ": " << points[k].label
                  << "\n";
      const auto start = Clock::now();
      code = runScene(options, sceneOf(points[k]), outDir + "/" + points[k].label, start, &records[k]);
      status[k] = code == 0 ? "done" : code == 130 ? "interrupted" : "failed";
      writeIndex();
    }
  } catch (const std::exception& e) {
    std::cerr << "graindrop: error: " << e.what() << "\n";
    code = 1;
  }
  std::signal(SIGINT, previousInt);
  std::signal(SIGTERM, previousTerm);
  if (!options.quiet && code == 0)
    std::cerr << "graindrop: sweep done; index in " << outDir << "/sweep.csv\n";
  return code;
}

}  // namespace

int runCommand(const RunOptions& options) {
  const auto start = Clock::now();
  gStop.store(false);
  std::vector<Override> overrides;
  SceneDesc scene;
  std::string text;
  try {
    for (const auto& s : options.sets)
      overrides.push_back(parseOverride(s));
    text = sceneText(options.scene);
    scene = parseScene(text, options.scene, overrides);
  } catch (const std::exception& e) {
    return refuseInput(e, options.scene);
  }
  if (!scene.sweeps.empty()) return runSweep(options, overrides, scene, text);
  return runScene(options, scene, outputDirectory(options, scene), start);
}

}  // namespace gd
