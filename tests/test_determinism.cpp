// Determinism: the same scene gives bit-identical results on 1 and 2 threads (a fixed accumulation order,
// contact/contact_table.hpp), in the engine and through the command line.
#include <catch2/catch.hpp>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <fstream>
#include <limits>
#include <random>
#include <sstream>

#include "io/output.hpp"
#include "scene/scene.hpp"
#include "support.hpp"

using namespace gd;
using namespace gd::test;

namespace {

const char* kSettle = R"(
[simulation]
duration = 12e-3
dt_over_tc = 0.02
integrator = "verlet"
seed = 3
[material]
density = 2500.0
diameter = 200e-6
kn = 500.0
kt = 500.0
restitution = 0.61
friction = 0.5
cohesion_force = 100e-9
cohesion_range = 100e-9
[wall_material]
cohesion_force = 20e-9
[[fill]]
type = "random"
min = [0.0, 0.0, 0.0]
max = [2.1e-3, 2.1e-3, 3.5e-3]
count = 1000
velocity = [0.0, 0.0, -0.3]
[[walls]]
type = "plane"
point = [0.0, 0.0, 0.0]
normal = [0.0, 0.0, 1.0]
[[walls]]
type = "cylinder"
base = [1.05e-3, 1.05e-3, -1e-3]
radius = 1.6e-3
[output]
every = 2e-3
trajectory = true
)";

}  // namespace

TEST_CASE("a 1,000-grain settling run is bit-identical on 1 and 2 threads", "[determinism]") {
  const SceneDesc scene = parseScene(kSettle, "settle.toml");
  REQUIRE(scene.grains.size() == 1000);
  // A small system would run its force pass and its integration on one thread: make both worlds share the
  // work (the integration in each thread's own blocks, World::splitBlocks).
  WorldSettings s1 = worldSettings(scene, 1), s2 = worldSettings(scene, 2);
  s1.parallelContacts = s2.parallelContacts = 0;
  s1.parallelGrains = s2.parallelGrains = 0;
  auto one = buildWorld(scene, s1), two = buildWorld(scene, s2);
  const std::uint64_t steps = scene.steps();
  for (std::uint64_t k = 0; k < steps; ++k) {
    one->step();
    two->step();
  }
  REQUIRE(one->pairContacts().internal.size() > 1);  // several blocks: the two threads really share work
  const Grains &a = one->grains(), &b = two->grains();
  bool identical = a.size() == b.size();
  for (std::size_t i = 0; i < a.size() && identical; ++i)
    identical = a.id[i] == b.id[i] && a.position[i] == b.position[i] && a.velocity[i] == b.velocity[i] &&
                a.angularVelocity[i] == b.angularVelocity[i];
  CHECK(identical);
  CHECK(one->tally().activeContacts > 500);  // a bed is forming: grains are in contact
  // The walls' impulses too (the plane carries the bed).
  REQUIRE(one->wallCount() == 2);
  CHECK(one->wallImpulse(0).z < 0.0);
  for (std::uint32_t w = 0; w < 2; ++w) {
    CHECK(one->wallImpulse(w) == two->wallImpulse(w));
    CHECK(one->wallForce(w) == two->wallForce(w));
  }
}

TEST_CASE("reading the grains between steps does not change the run", "[determinism]") {
  // Each step defers its closing half kick to the next step's fused pass (World::closeKick); a reader
  // completes it at once instead. Both must give the same bits, with contact events (impulses applied with
  // the closing kick) and cohesion switching on as the grains land.
  const SceneDesc scene = parseScene(kSettle, "settle.toml");
  auto deferred = buildWorld(scene, 1), eager = buildWorld(scene, 1);
  std::uint64_t events = 0;
  for (int k = 0; k < 3000; ++k) {
    deferred->step();
    eager->step();
    events += eager->grains().size() > 0 ? 1 : 0;  // completes eager's kick now
  }
  REQUIRE(events == 3000);
  REQUIRE(eager->tally().eventContacts > 100);  // contacts did start and end
  const Grains &a = deferred->grains(), &b = eager->grains();
  bool identical = a.size() == b.size();
  for (std::size_t i = 0; i < a.size() && identical; ++i)
    identical = a.position[i] == b.position[i] && a.velocity[i] == b.velocity[i] &&
                a.angularVelocity[i] == b.angularVelocity[i];
  CHECK(identical);
}

TEST_CASE("the command line writes identical trajectories for --threads 1 and 2", "[determinism][cli]") {
  const std::string dir = "determinism_cli";
  std::ofstream(dir + ".toml") << kSettle;
  for (int t : {1, 2}) {
    REQUIRE(gd::test::graindrop("run " + dir + ".toml --quiet --threads " + std::to_string(t) +
                                " --set simulation.duration=4e-3 --set output.wall_forces=true --out " + dir +
                                "_" + std::to_string(t)) == 0);
  }
  const std::string a = slurpFile(dir + "_1/trajectory.csv"), b = slurpFile(dir + "_2/trajectory.csv");
  CHECK(a.size() > 100000);
  CHECK(a == b);
  // Each frame's rows in id order, though the engine has re-ordered its grains (spatial sorts) since the
  // first: every id once per frame, rising.
  CHECK(jsonNumber(slurpFile(dir + "_1/summary.json"), "spatial_sorts") >= 1.0);
  std::size_t frames = 0, outOfOrder = 0, rows = 0;
  std::string step;
  long lastId = -1;
  for (const CsvRow& row : csvRows(dir + "_1/trajectory.csv")) {
    if (row.at(0) == "step") continue;
    if (row[0] != step) step = row[0], lastId = -1, ++frames;
    const long id = std::stol(row.at(2));
    outOfOrder += id == lastId + 1 ? 0 : 1;
    lastId = id, ++rows;
  }
  CHECK(frames == 3);
  CHECK(rows == 3 * 1000);
  CHECK(outOfOrder == 0);
  // The walls' forces too (written in the same full precision; the library test above has the threads
  // share the force pass).
  const std::string wa = slurpFile(dir + "_1/walls.csv"), wb = slurpFile(dir + "_2/walls.csv");
  CHECK(wa.find("walls[1]") != std::string::npos);
  CHECK(wa == wb);
}

TEST_CASE("trajectory.csv holds every grain's state to the bit, in printf's %.17g, for any thread count",
          "[determinism][output]") {
  // More grains than one formatting chunk holds (several chunks per thread), with awkward values among
  // ordinary ones: zero of both signs, the smallest normal and subnormal, the largest double, the longest
  // text, ties.
  const std::size_t n = 5000;
  Grains g;
  g.resize(n);
  std::mt19937_64 random(7);
  std::normal_distribution<double> deviate(0.0, 0.1);
  const double awkward[] = {0.0,
                            -0.0,
                            std::numeric_limits<double>::min(),
                            std::numeric_limits<double>::denorm_min(),
                            std::numeric_limits<double>::max(),
                            -std::numeric_limits<double>::min(),  // the longest text, 24 characters
                            -std::numeric_limits<double>::max(),
                            1.0 / 3.0,
                            -0.1,
                            1e22,
                            0.5,
                            123456789012345678.0};
  std::size_t k = 0;
  for (std::size_t i = 0; i < n; ++i) {
    g.id[i] = GrainId(1000003) * i;
    for (Vec3* v : {&g.position[i], &g.velocity[i], &g.angularVelocity[i]})
      for (double* c : {&v->x, &v->y, &v->z})
        *c = i < 40 ? awkward[k++ % std::size(awkward)]
                    : deviate(random) * std::pow(10.0, double(i % 7) - 3.0);
  }
  const std::uint64_t step = 123456789;
  const double time = 0.1 + 0.2;  // 0.30000000000000004
  for (int threads : {1, 2}) {
    const std::string path = "trajectory_bits_" + std::to_string(threads) + ".csv";
    {
      TrajectoryCsv csv(path, threads);
      csv.write(step, time, g);
      csv.write(step + 1, time, g);
      csv.commit();
    }
    std::istringstream in(slurpFile(path));
    std::string line;
    REQUIRE(std::getline(in, line));
    CHECK(line == "step,t,id,x,y,z,vx,vy,vz,wx,wy,wz");
    std::size_t rows = 0, exact = 0, printfText = 0;
    while (std::getline(in, line)) {
      const std::size_t i = rows % n;
      const Vec3* v[] = {&g.position[i], &g.velocity[i], &g.angularVelocity[i]};
      char expected[512];
      int m = std::snprintf(expected, sizeof expected, "%llu,%.17g,%llu",
                            (unsigned long long)(step + rows / n), time, (unsigned long long)g.id[i]);
      bool same = true;
      std::istringstream fields(line);
      std::string field;
      std::getline(fields, field, ',');
      same = same && std::stoull(field) == step + rows / n;
      std::getline(fields, field, ',');
      same = same && std::strtod(field.c_str(), nullptr) == time;
      std::getline(fields, field, ',');
      same = same && std::stoull(field) == g.id[i];
      for (int a = 0; a < 9; ++a) {
        const double c = (&v[a / 3]->x)[a % 3];
        m += std::snprintf(expected + m, sizeof expected - std::size_t(m), ",%.17g", c);
        same = same && std::getline(fields, field, ',');
        const double read = std::strtod(field.c_str(), nullptr);
        same = same && read == c && std::signbit(read) == std::signbit(c);
      }
      exact += same ? 1 : 0;
      printfText += line == expected ? 1 : 0;
      ++rows;
    }
    CHECK(rows == 2 * n);
    CHECK(exact == rows);
    CHECK(printfText == rows);
  }
  CHECK(slurpFile("trajectory_bits_1.csv") == slurpFile("trajectory_bits_2.csv"));
}
