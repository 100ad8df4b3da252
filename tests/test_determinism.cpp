// Determinism: the same scene gives bit-identical results on 1 and 2 threads (a fixed accumulation order,
// contact/contact_table.hpp), in the engine and through the command line.
#include <catch2/catch.hpp>
#include <cstdlib>
#include <fstream>
#include <sstream>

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

std::string slurp(const std::string& path) {
  std::ifstream in(path);
  std::stringstream s;
  s << in.rdbuf();
  return s.str();
}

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
    const std::string cmd = std::string(GRAINDROP_BINARY) + " run " + dir + ".toml --quiet --threads " +
                            std::to_string(t) + " --set simulation.duration=4e-3 --out " + dir + "_" +
                            std::to_string(t);
    REQUIRE(std::system(cmd.c_str()) == 0);
  }
  const std::string a = slurp(dir + "_1/trajectory.csv"), b = slurp(dir + "_2/trajectory.csv");
  CHECK(a.size() > 100000);
  CHECK(a == b);
}
