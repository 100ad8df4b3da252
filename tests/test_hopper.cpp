// The hopper machinery of issue "The hopper stream": rain-in, replenishment, plug, sink, ids, and
// checkpoint/restart, on a tiny hopper (400 grains of 200 um, D_0 = 1.4 mm).

#include <fcntl.h>
#include <signal.h>
#include <spawn.h>
#include <sys/wait.h>

#include <algorithm>
#include <catch2/catch.hpp>
#include <chrono>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <map>
#include <set>
#include <sstream>
#include <thread>

#include "scene/hopper.hpp"
#include "scene/scene.hpp"
#include "support.hpp"

using namespace gd;

namespace {

const char* kTiny = R"([simulation]
duration = 0.03
dt_over_tc = 0.02
seed = 5
[material]
density = 2500.0
diameter = 200e-6
kn = 500.0
kt = 500.0
restitution = 0.61
friction = 0.5
cohesion_force = 0.0
cohesion_range = 100e-9
[hopper]
diameter = 2.4e-3
aperture = 1.4e-3
grains = 400
rain_speed = 0.5
open_at = 0.012
sink_depth = 1.5e-3
measure_every = 1e-3
[output]
every = 0.03
trajectory = true
)";

struct Tiny {
  SceneDesc scene;
  std::unique_ptr<World> world;
  std::unique_ptr<HopperController> hopper;
  explicit Tiny(const std::string& text = kTiny) : scene(parseScene(text, "tiny.toml")) {
    world = buildWorld(scene, 1);
    hopper = std::make_unique<HopperController>(scene.hopper, scene.diameter, scene.seed);
    hopper->addWalls(*world);
  }
};

}  // namespace

TEST_CASE(
    "rain-in never overlaps, ids stay unique, N_hop is held and the sink removes exactly what passed it",
    "[hopper]") {
  Tiny t;
  World& w = *t.world;
  const double d = t.scene.diameter, depth = t.scene.hopper.sinkDepth;
  std::set<GrainId> seen;
  GrainId highest = 0;
  bool overlapAtInsertion = false, idsReused = false, leftBelowSink = false, crossingsOff = false;
  std::uint64_t minHeld = UINT64_MAX, maxHeld = 0, passedSink = 0;
  for (std::uint64_t k = 0; k < t.scene.steps(); ++k) {
    const std::size_t before = w.grains().size();
    std::vector<GrainId> belowSink;
    for (std::size_t i = 0; i < before; ++i)
      if (w.grains().position[i].z < -depth) belowSink.push_back(w.grains().id[i]);
    const std::uint64_t removedBefore = t.hopper->removed();
    const bool acts = t.hopper->acts(w);
    t.hopper->beforeStep(w);
    const Grains& g = w.grains();
    // What the sink did: exactly the grains past its depth are gone.
    if (t.hopper->removed() != removedBefore) {
      passedSink += belowSink.size();
      CHECK(t.hopper->removed() - removedBefore == belowSink.size());
      for (GrainId id : belowSink)
        CHECK(w.indexOf(id) == UINT32_MAX);
    }
    if (acts) {  // the sink sweeps in batches: fewer than a batch may wait past its depth
      // Every grain below the aperture plane, or taken by the sink, came down through the aperture: counted
      // by position here, against the crossings the controller has just counted grain by grain.
      const std::uint64_t left = g.size() - t.hopper->grainsInHopper(w) + t.hopper->removed();
      if (t.hopper->crossings() != left && !crossingsOff) {
        crossingsOff = true;
        UNSCOPED_INFO("at t = " << w.time() << " s: " << t.hopper->crossings() << " crossings, " << left
                                << " grains below the aperture or sunk");
      }
      std::uint64_t past = 0;
      for (std::size_t i = 0; i < g.size(); ++i)
        past += g.position[i].z < -depth ? 1 : 0;
      leftBelowSink |= past >= t.scene.hopper.batch;
    }
    // New grains: ids never seen before and above all earlier ones, no overlap with any grain.
    for (std::size_t i = 0; i < g.size(); ++i) {
      if (seen.count(g.id[i])) continue;
      idsReused |= !seen.empty() && g.id[i] <= highest;
      for (std::size_t j = 0; j < g.size(); ++j)
        if (j != i) overlapAtInsertion |= norm(g.position[i] - g.position[j]) < d * (1.0 - 1e-12);
      seen.insert(g.id[i]);
      highest = std::max(highest, g.id[i]);
    }
    w.step();
    t.hopper->afterStep(w);
    if (t.hopper->phase() == HopperController::Phase::Open && w.time() > 0.016) {
      const std::uint64_t held = t.hopper->grainsInHopper(w);
      minHeld = std::min(minHeld, held);
      maxHeld = std::max(maxHeld, held);
    }
  }
  std::set<GrainId> now(w.grains().id.begin(), w.grains().id.end());
  INFO("inserted " << t.hopper->inserted() << ", removed " << t.hopper->removed() << ", crossings "
                   << t.hopper->crossings() << ", hopper held between " << minHeld << " and " << maxHeld);
  CHECK_FALSE(overlapAtInsertion);
  CHECK_FALSE(idsReused);
  CHECK(now.size() == w.grains().size());  // unique ids
  CHECK(t.hopper->inserted() == seen.size());
  CHECK_FALSE(leftBelowSink);
  CHECK(t.hopper->removed() > 20);  // the stream reached the sink
  CHECK(passedSink == t.hopper->removed());
  CHECK(t.hopper->crossings() > 100);
  CHECK(minHeld >= 400 - 12);  // replenished within a few grains
  CHECK(maxHeld <= 400);
  CHECK(w.grains().size() == t.hopper->inserted() - t.hopper->removed());
  CHECK_FALSE(crossingsOff);
}

TEST_CASE(
    "open_at = \"settled\" opens the plug at the first action the hopper's rms speed is below its bound",
    "[hopper]") {
  std::string text = kTiny;
  text.replace(text.find("open_at = 0.012"), 15, "open_at = \"settled\"\nsettled_speed = 0.02");
  Tiny t(text);
  World& w = *t.world;
  const double bound = t.scene.hopper.settledSpeed;
  double openedAtSpeed = -1.0, slowestBefore = INFINITY;
  bool filledWhenOpened = false;
  while (w.time() < 0.03 && t.hopper->phase() != HopperController::Phase::Open) {
    // The rms speed of the grains above the aperture plane, computed here as the controller is about to.
    double sum = 0.0;
    std::size_t n = 0;
    for (std::size_t i = 0; i < w.grains().size(); ++i)
      if (w.grains().position[i].z > 0.0) sum += norm2(w.grains().velocity[i]), ++n;
    const double rms = n ? std::sqrt(sum / double(n)) : INFINITY;
    const bool acts = t.hopper->acts(w);
    const bool settling = t.hopper->phase() == HopperController::Phase::Settling;
    t.hopper->beforeStep(w);
    if (t.hopper->phase() == HopperController::Phase::Open) {
      openedAtSpeed = rms;
      filledWhenOpened = t.hopper->inserted() == t.scene.hopper.grains;
      CHECK(acts);
      CHECK(t.hopper->openedAt() == w.time());
    } else if (acts && settling) {
      slowestBefore = std::min(slowestBefore, rms);
    }
    w.step();
    t.hopper->afterStep(w);
  }
  INFO("opened at t = " << t.hopper->openedAt() << " s with rms speed " << openedAtSpeed
                        << " m/s; slowest at an earlier settling action " << slowestBefore << " m/s");
  REQUIRE(t.hopper->phase() == HopperController::Phase::Open);
  CHECK(filledWhenOpened);
  CHECK(openedAtSpeed < bound);
  CHECK(slowestBefore >= bound);
}

TEST_CASE("rain-in and random fills are reproducible from the seed, and another seed gives another fill",
          "[hopper][scene]") {
  // The tiny hopper's first 2,000 steps of rain (grains by id), and a random fill of 300 grains.
  auto rained = [](const std::string& seed) {
    std::string text = kTiny;
    text.replace(text.find("seed = 5"), 8, "seed = " + seed);
    Tiny t(text);
    for (int k = 0; k < 2000; ++k) {
      t.hopper->beforeStep(*t.world);
      t.world->step();
      t.hopper->afterStep(*t.world);
    }
    const Grains& g = t.world->grains();
    std::map<GrainId, Vec3> byId;
    for (std::size_t i = 0; i < g.size(); ++i)
      byId[g.id[i]] = g.position[i];
    return byId;
  };
  const auto first = rained("5");
  INFO(first.size() << " grains rained in");
  CHECK(first.size() > 50);
  CHECK(rained("5") == first);
  CHECK(rained("6") != first);
  auto filled = [](const std::string& seed) {
    const std::string text = "[simulation]\nduration = 1e-5\ndt = 2e-7\nseed = " + seed +
                             "\n[material]\ndiameter = 200e-6\n[[fill]]\ntype = \"random\"\n"
                             "min = [0.0, 0.0, 0.0]\nmax = [3e-3, 3e-3, 3e-3]\ncount = 300\n";
    std::vector<Vec3> at;
    for (const GrainDesc& d : parseScene(text, "fill.toml").grains)
      at.push_back(d.position);
    return at;
  };
  CHECK(filled("1").size() == 300);
  CHECK(filled("1") == filled("1"));
  CHECK(filled("2") != filled("1"));
}

TEST_CASE("the shipped stream scenes hold the paper's constants and the issue's hoppers", "[hopper][scene]") {
  // The paper's Appendix: k_n = k_t = 500 N/m, mu = 0.5, l_c = 100 nm, glass (2500 kg/m^3); the issue's
  // sizes: stream_fig1 d = 100 um, D_0 = 2 mm, D_H = 5 mm, N_hop = 7e4; stream_200um d = 200 um, D_0 = 3 mm,
  // D_H = 7.5 mm, N_hop = 3e4; stream_small D_0/d of 8 to 10 and a few thousand grains; quickstart a hopper
  // stream with views.
  struct Hopper {
    const char* scene;
    double d, aperture, diameter;
    std::uint64_t grains;
  };
  const std::string dir = std::string(GRAINDROP_SOURCE_DIR) + "/scenes/";
  for (const Hopper& h :
       {Hopper{"stream_fig1", 100e-6, 2e-3, 5e-3, 70000}, Hopper{"stream_200um", 200e-6, 3e-3, 7.5e-3, 30000},
        Hopper{"stream_small", 200e-6, 0.0, 0.0, 0}, Hopper{"quickstart", 200e-6, 0.0, 0.0, 0}}) {
    INFO(h.scene);
    const SceneDesc s = loadScene(dir + h.scene + ".toml");
    const InteractionParameters& p = s.grainContacts;
    CHECK(s.density == 2500.0);
    CHECK(s.diameter == h.d);
    CHECK(p.normalStiffness == 500.0);
    CHECK(p.tangentialStiffness == 500.0);
    CHECK(p.friction == 0.5);
    CHECK(p.cohesionRange == Approx(100e-9).epsilon(1e-12));
    CHECK(p.cohesionForce > 0.0);
    REQUIRE(s.hopper.enabled);
    if (h.grains) {
      CHECK(s.hopper.aperture == h.aperture);
      CHECK(s.hopper.diameter == h.diameter);
      CHECK(s.hopper.grains == h.grains);
    } else {
      CHECK(s.hopper.aperture / s.diameter >= 8.0);
      CHECK(s.hopper.aperture / s.diameter <= 10.0);
      CHECK(s.hopper.grains >= 1000);
      CHECK(s.hopper.grains <= 10000);
    }
  }
  CHECK(loadScene(dir + "quickstart.toml").renders.size() >= 1);
}

TEST_CASE("a cohesive hopper run is bit-identical on 1 and 2 threads: rain, opening, replenishment and sink",
          "[hopper][determinism]") {
  // The tiny hopper with F_coh = 100 nN, its 30 ms from the first grain to a stream in the sink. Small, so
  // the thresholds below which a pass runs on one thread are set to 0: both threads share every pass.
  std::string text = kTiny;
  text.replace(text.find("cohesion_force = 0.0"), 20, "cohesion_force = 100e-9");
  const SceneDesc scene = parseScene(text, "tiny.toml");
  struct Run {
    std::unique_ptr<World> world;
    std::unique_ptr<HopperController> hopper;
  };
  auto start = [&](int threads) {
    WorldSettings s = worldSettings(scene, threads);
    s.parallelContacts = 0;
    s.parallelGrains = 0;
    Run r{buildWorld(scene, s), std::make_unique<HopperController>(scene.hopper, scene.diameter, scene.seed)};
    r.hopper->addWalls(*r.world);
    return r;
  };
  Run one = start(1), two = start(2);
  for (std::uint64_t k = 0; k < scene.steps(); ++k)
    for (Run* r : {&one, &two}) {
      r->hopper->beforeStep(*r->world);
      r->world->step();
      r->hopper->afterStep(*r->world);
    }
  const Grains &a = one.world->grains(), &b = two.world->grains();
  INFO(a.size() << " grains, " << one.hopper->crossings() << " crossings, " << one.hopper->removed()
                << " sunk");
  CHECK(one.hopper->removed() > 5);  // the stream reached the sink
  CHECK(one.hopper->crossings() == two.hopper->crossings());
  CHECK(one.hopper->inserted() == two.hopper->inserted());
  REQUIRE(a.size() == b.size());
  bool identical = true;
  for (std::size_t i = 0; i < a.size() && identical; ++i)
    identical = a.id[i] == b.id[i] && a.position[i] == b.position[i] && a.velocity[i] == b.velocity[i] &&
                a.angularVelocity[i] == b.angularVelocity[i];
  CHECK(identical);
}

TEST_CASE("a plugged, settled bed loses no grain", "[hopper]") {
  std::string text = kTiny;
  text.replace(text.find("open_at = 0.012"), 15, "open_at = 1.0");
  Tiny t(text);
  World& w = *t.world;
  for (std::uint64_t k = 0; k < std::uint64_t(0.02 / w.dt()); ++k) {
    t.hopper->beforeStep(w);
    w.step();
    t.hopper->afterStep(w);
  }
  double lowest = 1.0, speed2 = 0.0;
  for (std::size_t i = 0; i < w.grains().size(); ++i) {
    lowest = std::min(lowest, w.grains().position[i].z);
    speed2 += norm2(w.grains().velocity[i]);
  }
  INFO("lowest centre " << lowest << " m, rms speed " << std::sqrt(speed2 / double(w.grains().size()))
                        << " m/s");
  CHECK(w.grains().size() == 400);
  CHECK(t.hopper->grainsInHopper(w) == 400);
  CHECK(t.hopper->crossings() == 0);
  CHECK(lowest > 0.0);
}

namespace {

int run(const std::string& args) {
  return test::graindrop("run " + args + " --quiet");
}

std::string lastFrame(const std::string& csv) {
  std::string step, frame;
  for (const test::CsvRow& row : test::csvRows(csv)) {
    if (row.at(0) != step) {
      step = row[0];
      frame.clear();
    }
    frame += test::joinCells(row, 2) + "\n";  // without step and time
  }
  return frame;
}

}  // namespace

TEST_CASE("a run resumed from its checkpoint continues bit for bit", "[hopper][checkpoint][cli]") {
  // skin_time 1 ms: grains faster than skin/skin_time = 4 cm/s have skins of their own, which must resume.
  std::ofstream("ckpt.toml") << std::string(kTiny).replace(std::string(kTiny).find("seed = 5"), 8,
                                                           "seed = 5\nskin_time = 1e-3");
  // Straight through 30 ms, against 16 ms + checkpoint, then 14 ms from it (the stream is flowing then).
  REQUIRE(run("ckpt.toml --out ckpt_full") == 0);
  REQUIRE(
      run("ckpt.toml --out ckpt_half --set simulation.duration=0.016 --set output.checkpoint_every=0.016") ==
      0);
  REQUIRE(run("ckpt.toml --out ckpt_resumed --set simulation.duration=0.014 "
              "--set simulation.start_from='\"ckpt_half/checkpoint.bin\"'") == 0);
  const std::string a = lastFrame("ckpt_full/trajectory.csv"), b = lastFrame("ckpt_resumed/trajectory.csv");
  CHECK(a.size() > 10000);
  CHECK(a == b);
  const std::string ja = gd::test::slurpFile("ckpt_full/summary.json"),
                    jh = gd::test::slurpFile("ckpt_half/summary.json"),
                    jb = gd::test::slurpFile("ckpt_resumed/summary.json");
  const auto number = [](const std::string& j, const std::string& k) {  // the text of key k's value
    return j.substr(j.find(':', j.find('"' + k + '"')) + 2, 24);
  };
  const auto crossings = [](const std::string& j) { return j.substr(j.find("\"aperture_crossings\""), 40); };
  CHECK(crossings(ja) == crossings(jb));
  // The pair finder resumes too (skin references and each grain's skin): the broadphase is consulted at the
  // same steps, so the two halves' pair updates add up to the straight run's.
  const auto updates = [&](const std::string& j) { return std::stol(number(j, "pair_updates")); };
  INFO("pair updates: straight " << updates(ja) << ", halves " << updates(jh) << " + " << updates(jb));
  CHECK(updates(ja) == updates(jh) + updates(jb));
  // The fill and settle's wall time: within the straight run, which opened the plug; none in the resumed
  // one, which started open.
  INFO("opened at wall " << number(ja, "opened_at_wall_s") << " of " << number(ja, "wall_time_s"));
  CHECK(std::stod(number(ja, "opened_at_wall_s")) > 0.0);
  CHECK(std::stod(number(ja, "opened_at_wall_s")) < std::stod(number(ja, "wall_time_s")));
  CHECK(number(jb, "opened_at_wall_s").rfind("null", 0) == 0);
  // open_at = 12 ms, at the controller's first action from then on; no transient.
  CHECK(std::stod(number(ja, "opened_at_s")) >= 0.012);
  CHECK(std::stod(number(ja, "opened_at_s")) < 0.013);
  CHECK(number(ja, "averaged_after_s") == number(ja, "opened_at_s"));
  // A run that ends before open_at (12 ms) has no opening time, nor any that follow from it.
  REQUIRE(run("ckpt.toml --out ckpt_plugged --set simulation.duration=0.005") == 0);
  const std::string jp = gd::test::slurpFile("ckpt_plugged/summary.json");
  for (const char* key : {"opened_at_s", "opened_at_wall_s", "averaged_after_s", "mass_flow_rate_kg_per_s"}) {
    INFO(key << ": " << number(jp, key));
    CHECK(number(jp, key).rfind("null", 0) == 0);
  }
  // stream.csv, the discharge's time series: a row every measure_every (1 ms), each interval's flow rate its
  // new crossings times m over its length, N_hop held within a few grains once open; the resumed run's file
  // is the straight run's (the checkpoint holds the series).
  const std::vector<test::CsvRow> series = test::csvRows("ckpt_full/stream.csv");
  REQUIRE(series.size() >= 30);
  CHECK(test::joinCells(series[0]) ==
        "t_s,grains_hopper,grains_stream,crossed,flow_rate_kg_per_s,vz0_m_per_s");
  const double mass = 2500.0 * M_PI / 6.0 * 200e-6 * 200e-6 * 200e-6;
  double flowing = 0.0;  // crossings counted from the rows' rates
  for (std::size_t r = 2; r < series.size(); ++r) {
    INFO("row " << r << ": " << test::joinCells(series[r]));
    const double t = std::stod(series[r][0]), interval = t - std::stod(series[r - 1][0]);
    CHECK(interval == Approx(1e-3).margin(2e-7));
    const double crossed = std::stod(series[r][3]) - std::stod(series[r - 1][3]);
    CHECK(std::stod(series[r][4]) * interval / mass == Approx(crossed).margin(1e-9));
    flowing += crossed;
    if (t > 0.016) CHECK(std::stol(series[r][1]) >= 400 - 12);
    if (t > 0.016) CHECK(std::stol(series[r][1]) <= 400);
  }
  CHECK(flowing > 100);
  CHECK(test::slurpFile("ckpt_resumed/stream.csv") == test::slurpFile("ckpt_full/stream.csv"));
}

namespace {

// A cohesive, frictional column of 4 x 4 x 3 grains pressed onto a plane and sliding on it, for 3 ms with
// outputs every 1e-4 s (500 steps of 2e-7 s).
const char* kColumn = R"([simulation]
duration = 3e-3
dt = 2e-7
seed = 2
[material]
diameter = 200e-6
friction = 0.5
cohesion_force = 100e-9
[[fill]]
type = "lattice"
min = [0.0, 0.0, 0.0]
max = [0.8e-3, 0.8e-3, 0.6e-3]
velocity = [0.01, 0.0, 0.0]
[[walls]]
type = "plane"
point = [0.0, 0.0, 0.0]
normal = [0.0, 0.0, 1.0]
[output]
every = 1e-4
trajectory = true
wall_forces = true
)";

// A CSV's rows grouped by their first column (the step), each group's text whole.
std::map<std::string, std::string> rowsByStep(const std::string& csv) {
  const std::vector<test::CsvRow> lines = test::csvRows(csv);
  std::map<std::string, std::string> rows;
  for (std::size_t r = 1; r < lines.size(); ++r)  // after the header
    rows[lines[r].at(0)] += test::joinCells(lines[r]) + "\n";
  return rows;
}

}  // namespace

TEST_CASE("a resumed run writes its rows at the steps of a run straight through", "[checkpoint][cli]") {
  // kColumn, in two parts: the first ends at 1.53e-3 s, step 7650, no multiple of 500 (as a run stopped by
  // Ctrl-C may); the rest resumes from its checkpoint to step 15000.
  std::ofstream("grid.toml") << kColumn;
  REQUIRE(run("grid.toml --out grid_full") == 0);
  REQUIRE(
      run("grid.toml --out grid_first --set simulation.duration=1.53e-3 --set output.checkpoint_every=1") ==
      0);
  REQUIRE(run("grid.toml --out grid_rest --set simulation.duration=1.47e-3 "
              "--set simulation.start_from='\"grid_first/checkpoint.bin\"'") == 0);
  for (const std::string file : {"trajectory.csv", "walls.csv"}) {
    INFO(file);
    const auto full = rowsByStep("grid_full/" + file), rest = rowsByStep("grid_rest/" + file);
    // Straight through: rows at steps 0 (trajectory.csv only), 500, ..., 15000.
    REQUIRE(full.size() == (file == "walls.csv" ? 30u : 31u));
    // Resumed: its first row (step 7650, trajectory.csv only) is its own; every other one is at a step of
    // the straight run's, with the same text (walls.csv: but for its first interval, which starts at 7650,
    // the same to the bit: the checkpoint holds the walls' impulse sums).
    std::size_t same = 0;
    for (const auto& [step, text] : rest) {
      if (step == "7650") continue;
      INFO("step " << step);
      REQUIRE(full.count(step) == 1);
      if (file == "walls.csv" && step == "8000") continue;
      CHECK(full.at(step) == text);
      ++same;
    }
    CHECK(same == (file == "walls.csv" ? 14u : 15u));
  }
  // The rows carry forces (rows of zeros would be the same whatever the resume did).
  for (const auto& [step, text] : rowsByStep("grid_full/walls.csv")) {
    INFO("step " << step << ": " << text);
    CHECK(text.find(",0\n") == std::string::npos);
  }
}

TEST_CASE("Ctrl-C stops after the current step and keeps the rows of a run straight to it, and a checkpoint",
          "[checkpoint][cli]") {
  // kColumn sliding for 10 s (never reached), with outputs every 50 steps. Interrupted once
  // its trajectory has rows on disk: exit code 128 + SIGINT, summary.json says so, trajectory.csv is whole
  // and the same text as a run straight to the step it stopped at, and its checkpoint resumes there.
  std::ofstream("ctrlc.toml") << kColumn;
  std::filesystem::remove_all("ctrlc_run");
  const std::string binary = GRAINDROP_BINARY;
  const std::string every = "--set output.every=1e-5";  // and 10 s for the interrupted run
  std::vector<std::string> args = {binary,       "run",
                                   "ctrlc.toml", "--quiet",
                                   "--out",      "ctrlc_run",
                                   "--set",      "simulation.duration=10.0",
                                   "--set",      "output.every=1e-5"};
  std::vector<char*> argv;
  for (auto& a : args)
    argv.push_back(a.data());
  argv.push_back(nullptr);
  posix_spawn_file_actions_t files;
  posix_spawn_file_actions_init(&files);
  posix_spawn_file_actions_addopen(&files, 2, "ctrlc.err", O_WRONLY | O_CREAT | O_TRUNC, 0644);
  pid_t pid = 0;
  REQUIRE(posix_spawn(&pid, binary.c_str(), &files, nullptr, argv.data(), environ) == 0);
  posix_spawn_file_actions_destroy(&files);
  // Its rows reach the disk in blocks: wait for the first (at most a minute).
  const std::string partial = "ctrlc_run/trajectory.csv.tmp";
  for (int k = 0; k < 1200; ++k) {
    std::error_code ec;
    if (std::filesystem::file_size(partial, ec) > 0 && !ec) break;
    std::this_thread::sleep_for(std::chrono::milliseconds(50));
  }
  std::error_code ec;
  const bool writing = std::filesystem::file_size(partial, ec) > 0 && !ec;
  if (!writing) kill(pid, SIGKILL);  // no run left behind by a failed test
  REQUIRE(kill(pid, writing ? SIGINT : 0) == 0);
  int status = 0;
  REQUIRE(waitpid(pid, &status, 0) == pid);
  INFO(test::slurpFile("ctrlc.err"));
  REQUIRE(writing);
  REQUIRE(WIFEXITED(status));
  CHECK(WEXITSTATUS(status) == 128 + SIGINT);
  CHECK_FALSE(std::filesystem::exists(partial));
  const std::string summary = test::slurpFile("ctrlc_run/summary.json");
  CHECK(summary.find("\"interrupted\": true") != std::string::npos);
  const auto rows = rowsByStep("ctrlc_run/trajectory.csv");
  REQUIRE(rows.size() >= 2);
  long stopped = 0;  // the last step with rows (the keys are text: not in numeric order)
  for (const auto& [step, text] : rows)
    stopped = std::max(stopped, std::stol(step));
  const std::string last = rows.at(std::to_string(stopped));
  INFO("stopped at step " << stopped);
  CHECK(summary.find("\"steps\": " + std::to_string(stopped) + ",") != std::string::npos);
  // The same rows, each of the 48 grains at each output, as a run straight to that step.
  std::ostringstream duration;
  duration.precision(17);
  duration << double(stopped) * 2e-7;
  REQUIRE(run("ctrlc.toml --out ctrlc_straight " + every + " --set simulation.duration=" + duration.str()) ==
          0);
  const auto straight = rowsByStep("ctrlc_straight/trajectory.csv");
  CHECK(straight.size() == rows.size());
  CHECK(straight == rows);
  CHECK(std::count(last.begin(), last.end(), '\n') == 48);
  // The checkpoint written on the interrupt resumes at that step.
  REQUIRE(run("ctrlc.toml --out ctrlc_resumed " + every +
              " --set simulation.duration=1e-5 "
              "--set simulation.start_from='\"ctrlc_run/checkpoint.bin\"'") == 0);
  const auto resumed = rowsByStep("ctrlc_resumed/trajectory.csv");
  REQUIRE(resumed.count(std::to_string(stopped)) == 1);
  CHECK(resumed.at(std::to_string(stopped)) == last);
}

TEST_CASE("the force pass's time is shared between hopper and stream by each block's grains", "[hopper]") {
  // Three blocks of four grains: all above the aperture plane, half below, all below.
  Grains g;
  g.resize(12);
  const double z[12] = {1e-3, 2e-3, 3e-3, 4e-3, 1e-3, -1e-3, 2e-3, -2e-3, -1e-3, -2e-3, -3e-3, 0.0};
  for (std::size_t i = 0; i < 12; ++i)
    g.position[i] = {0.0, 0.0, z[i]};
  BlockLayout blocks;
  blocks.grains = 12, blocks.blockSize = 4, blocks.blocks = 3;
  const CostShare c = shareCost({1.0, 2.0, 3.0}, blocks, g);
  CHECK(c.hopperGrains == 6);
  CHECK(c.streamGrains == 6);  // z = 0 is on the aperture plane: the stream's
  CHECK(c.hopperSeconds == Approx(1.0 + 1.0));
  CHECK(c.streamSeconds == Approx(1.0 + 3.0));
  // Times of another layout are not shared at all.
  const CostShare none = shareCost({1.0, 2.0}, blocks, g);
  CHECK(none.hopperGrains + none.streamGrains == 0);
}

TEST_CASE("the stream's share of the force pass is binned by depth below the aperture plane", "[hopper]") {
  // Two blocks of four grains: the first all in the stream at 1, 7, 15 and 30 mm (1 s: 0.25 s each), the
  // second two in the hopper and two at 60 and 100 mm (2 s: 0.5 s each).
  Grains g;
  g.resize(8);
  const double z[8] = {-1e-3, -7e-3, -15e-3, -30e-3, 1e-3, 2e-3, -60e-3, -100e-3};
  for (std::size_t i = 0; i < 8; ++i)
    g.position[i] = {0.0, 0.0, z[i]};
  BlockLayout blocks;
  blocks.grains = 8, blocks.blockSize = 4, blocks.blocks = 2;
  const CostShare c = shareCost({1.0, 2.0}, blocks, g);
  const double seconds[kStreamDepthBins] = {0.25, 0.25, 0.25, 0.25, 0.5, 0.5};
  double total = 0.0;
  for (std::size_t k = 0; k < kStreamDepthBins; ++k) {
    INFO("depth bin " << k << ": from " << kStreamDepths[k] << " m");
    CHECK(c.streamGrainsAt[k] == 1);
    CHECK(c.streamSecondsAt[k] == Approx(seconds[k]));
    total += c.streamSecondsAt[k];
  }
  CHECK(c.streamGrains == 6);
  CHECK(total == Approx(c.streamSeconds));  // the bins split the stream's share, no more, no less
  CHECK(c.streamSeconds == Approx(1.0 + 1.0));
}
