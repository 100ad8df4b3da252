// The grains' forces on walls (output.wall_forces, walls.csv; World::wallImpulse), through the real command
// line: a bouncing grain's impulse on a plane against the analytic restitution and against its own momentum
// change, and a settled column's weight on its base.
#include <catch2/catch.hpp>
#include <cmath>
#include <cstdlib>
#include <fstream>
#include <sstream>
#include <string>
#include <vector>

#include "support.hpp"

namespace {

using gd::test::CsvRow;
using gd::test::csvRows;
using gd::test::grainMass;
using gd::test::joinCells;
using gd::test::slurpFile;

struct WallRow {
  double t;
  std::string wall;
  double fx, fy, fz;
};

// walls.csv's rows (step,t,wall,fx,fy,fz).
std::vector<WallRow> wallRows(const std::string& path) {
  const std::vector<CsvRow> lines = csvRows(path);
  REQUIRE(!lines.empty());
  REQUIRE(joinCells(lines[0]) == "step,t,wall,fx,fy,fz");
  std::vector<WallRow> rows;
  for (std::size_t r = 1; r < lines.size(); ++r) {
    const CsvRow& c = lines[r];
    REQUIRE(c.size() == 6);
    rows.push_back({std::stod(c[1]), c[2], std::stod(c[3]), std::stod(c[4]), std::stod(c[5])});
  }
  return rows;
}

// The last row's value of column `k` (0-based) of trajectory.csv.
double lastTrajectoryValue(const std::string& path, int k) {
  const std::vector<CsvRow> lines = csvRows(path);
  REQUIRE(!lines.empty());
  return std::stod(lines.back().at(std::size_t(k)));
}

// A grain 5 um above a plane, without gravity, at `velocity` and `spin` (TOML arrays, m/s and rad/s), with
// trajectory.csv and walls.csv every 2e-5 s.
std::string bounceScene(double friction, const std::string& velocity, const std::string& spin) {
  return R"([simulation]
duration = 2e-4
dt_over_tc = 0.02
gravity = [0.0, 0.0, 0.0]
[material]
diameter = 200e-6
friction = )" +
         std::to_string(friction) +
         R"(
[[grains]]
position = [0.0, 0.0, 1.05e-4]
velocity = )" +
         velocity + "\nangular_velocity = " + spin + R"(
[[walls]]
type = "plane"
point = [0.0, 0.0, 0.0]
normal = [0.0, 0.0, 1.0]
[output]
every = 2e-5
trajectory = true
wall_forces = true
)";
}

// The plane's impulse over the run (N s): walls.csv's mean forces times the spans of their intervals (every
// row is walls[0]'s).
gd::Vec3 planeImpulse(const std::string& path) {
  gd::Vec3 j{};
  double t = 0.0;
  for (const WallRow& r : wallRows(path)) {
    CHECK(r.wall == "walls[0]");
    j.x += r.fx * (r.t - t), j.y += r.fy * (r.t - t), j.z += r.fz * (r.t - t);
    t = r.t;
  }
  return j;
}

int run(const std::string& scene, const std::string& name, const std::string& options) {
  std::ofstream(name + ".toml") << scene;
  return gd::test::graindrop("run " + name + ".toml --quiet --out " + name + "_out " + options);
}

}  // namespace

TEST_CASE("a grain's impulse on a plane is m (1 + e) v, the opposite of its momentum change",
          "[walls][analytic][cli]") {
  // Falling at 0.1 m/s onto the plane; the rows' mean forces times their spans add up to the impulse.
  const std::string scene = bounceScene(0.0, "[0.0, 0.0, -0.1]", "[0.0, 0.0, 0.0]");
  const double m = grainMass(), v = 0.1;
  for (const double e : {0.4, 0.88}) {
    INFO("e = " << e);
    const std::string name = "wall_impulse_" + std::to_string(int(100 * e));
    REQUIRE(run(scene, name, "--set material.restitution=" + std::to_string(e)) == 0);
    const gd::Vec3 j = planeImpulse(name + "_out/walls.csv");
    const double vzEnd = lastTrajectoryValue(name + "_out/trajectory.csv", 8);
    CHECK(vzEnd > 0.0);  // it has rebounded
    // The wall is pushed down by the grain's whole change of momentum, m (1 + e) v (e within 0.5 %, as the
    // restitution tests), and by nothing else.
    CHECK(-j.z == Approx(m * (1.0 + e) * v).epsilon(0.005));
    CHECK(-j.z == Approx(m * (vzEnd + v)).epsilon(1e-12));
    CHECK(j.x == 0.0);
  }
}

TEST_CASE("a spinning grain's oblique bounce pushes the plane along it by its tangential momentum change",
          "[walls][friction][cli]") {
  // With friction the contact's onset adds a tangential event impulse (TangentialSpringCoulomb::onsetStep)
  // to the grain and its opposite to the wall: the wall's impulse stays the opposite of the grain's momentum
  // change in every direction.
  const double m = grainMass();
  REQUIRE(run(bounceScene(0.5, "[0.03, 0.0, -0.1]", "[0.0, 1500.0, 0.0]"), "wall_impulse_spin", "") == 0);
  const gd::Vec3 j = planeImpulse("wall_impulse_spin_out/walls.csv");
  const double vxEnd = lastTrajectoryValue("wall_impulse_spin_out/trajectory.csv", 6);
  const double vzEnd = lastTrajectoryValue("wall_impulse_spin_out/trajectory.csv", 8);
  INFO("v_x " << vxEnd << " m/s, v_z " << vzEnd << " m/s after the bounce");
  // r w_y = 0.15 m/s against v_x = 0.03 m/s: the contact point slips backwards and friction pushes the grain
  // forwards.
  CHECK(vxEnd > 0.03 + 0.01);
  CHECK(-j.x == Approx(m * (vxEnd - 0.03)).epsilon(1e-12));
  CHECK(-j.z == Approx(m * (vzEnd + 0.1)).epsilon(1e-12));
  CHECK(j.y == 0.0);
}

TEST_CASE("a settled column weighs on its base plane with its weight, on 1 and 2 threads",
          "[walls][analytic][cli][determinism]") {
  // Three grains stacked on a plane, touching at the start. Their oscillation decays (measured: the mean
  // force over the second millisecond is 8e-6 off the weight, over the third 5e-8), and the base carries
  // 3 m g over the third millisecond.
  const std::string scene = R"([simulation]
duration = 3e-3
dt_over_tc = 0.02
[material]
diameter = 200e-6
[[grains]]
position = [0.0, 0.0, 1e-4]
[[grains]]
position = [0.0, 0.0, 3e-4]
[[grains]]
position = [0.0, 0.0, 5e-4]
[[walls]]
type = "plane"
point = [0.0, 0.0, 0.0]
normal = [0.0, 0.0, 1.0]
[[walls]]
type = "plane"
point = [0.0, 0.0, 2e-3]
normal = [0.0, 0.0, -1.0]
[output]
every = 1e-3
wall_forces = true
)";
  REQUIRE(run(scene, "wall_column_1", "--threads 1") == 0);
  REQUIRE(run(scene, "wall_column_2", "--threads 2") == 0);
  const std::vector<WallRow> rows = wallRows("wall_column_1_out/walls.csv");
  // Two walls at 1, 2 and 3 ms (to a step), and at the last step.
  REQUIRE(rows.size() == 8);
  const WallRow &base = rows[4], &lid = rows[5];
  CHECK(base.t == Approx(3e-3).epsilon(1e-3));
  CHECK(base.wall == "walls[0]");
  CHECK(lid.wall == "walls[1]");
  CHECK(base.fz == Approx(-3.0 * grainMass() * 9.81).epsilon(1e-6));
  CHECK(base.fx == 0.0);
  CHECK(base.fy == 0.0);
  CHECK(lid.fz == 0.0);  // nothing touches the lid
  CHECK(slurpFile("wall_column_1_out/walls.csv") == slurpFile("wall_column_2_out/walls.csv"));
}
