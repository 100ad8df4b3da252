// Sweeps: a scene's [[sweep]] entries run it once per combination of their values, each run in its own
// directory, indexed by sweep.csv. Checked through the real command line against the analytic head-on
// collision of each combination (its restitution and contact time), so that a value that did not reach its
// run fails the test. The sweep's errors are in test_scene_errors.cpp.
#include <sys/wait.h>

#include <catch2/catch.hpp>
#include <cmath>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <string>
#include <vector>

#include "contact/laws.hpp"
#include "support.hpp"

namespace {

using gd::test::slurpFile;

// Two equal grains approaching head-on at 0.1 m/s, no gravity, no friction; e and k_n are swept.
const char* kScene = R"([simulation]
duration = 4e-5
dt_over_tc = 0.02
gravity = [0.0, 0.0, 0.0]
[material]
density = 2500.0
diameter = 200e-6
kn = 500.0
restitution = 0.61
friction = 0.0
[[grains]]
position = [0.0, 0.0, 0.0]
velocity = [0.05, 0.0, 0.0]
[[grains]]
position = [201e-6, 0.0, 0.0]
velocity = [-0.05, 0.0, 0.0]
[output]
trajectory = true
[[sweep]]
key = "material.restitution"
values = [0.4, 0.88]
[[sweep]]
key = "material.kn"
values = ["500 N/m", 2000.0]
)";

// x velocities of grains 0 and 1 in the last frame of a trajectory.csv.
std::pair<double, double> finalVelocities(const std::string& path) {
  std::ifstream in(path);
  std::string line, last0, last1;
  std::getline(in, line);  // header
  while (std::getline(in, line)) {
    std::stringstream s(line);
    std::string step, t, id;
    std::getline(s, step, ',');
    std::getline(s, t, ',');
    std::getline(s, id, ',');
    (id == "0" ? last0 : last1) = line;
  }
  auto vx = [](const std::string& row) {
    std::stringstream s(row);
    std::string field;
    for (int k = 0; k < 7; ++k)
      std::getline(s, field, ',');  // step, t, id, x, y, z, vx
    return std::stod(field);
  };
  return {vx(last0), vx(last1)};
}

}  // namespace

TEST_CASE("a [[sweep]] runs every combination, each with its own values", "[scene][cli][sweep]") {
  const std::string out = "sweep_out";
  std::filesystem::remove_all(out);
  std::ofstream("sweep.toml") << kScene;
  const int status = std::system(
      (std::string(GRAINDROP_BINARY) + " run sweep.toml --quiet --out " + out + " 2> sweep.err").c_str());
  INFO(slurpFile("sweep.err"));
  REQUIRE(WIFEXITED(status));
  REQUIRE(WEXITSTATUS(status) == 0);

  // The index: one row per combination, the first entry's values varying slowest, all done.
  struct Point {
    double e, kn;
    std::string dir;
  };
  const std::vector<Point> points = {{0.4, 500.0, "material.restitution=0.4,material.kn=500_N_m"},
                                     {0.4, 2000.0, "material.restitution=0.4,material.kn=2000"},
                                     {0.88, 500.0, "material.restitution=0.88,material.kn=500_N_m"},
                                     {0.88, 2000.0, "material.restitution=0.88,material.kn=2000"}};
  std::string index = "directory,material.restitution,material.kn,status\n";
  for (const Point& p : points)
    index += "\"" + p.dir + "\"," + (p.e == 0.4 ? "0.4" : "0.88") + "," +
             (p.kn == 500.0 ? "500 N/m" : "2000") + ",done\n";
  CHECK(slurpFile(out + "/sweep.csv") == index);

  const double m = 2500.0 * gd::sphereVolume(200e-6), meff = 0.5 * m;
  for (const Point& p : points) {
    INFO(p.dir);
    const std::string dir = out + "/" + p.dir;
    REQUIRE(std::filesystem::exists(dir + "/trajectory.csv"));
    // Restitution of the run's own e (Silbert's gamma_n from e, so e is exact up to the time step's error,
    // 0.5 % at t_c/50 as in test_collisions).
    const auto [v0, v1] = finalVelocities(dir + "/trajectory.csv");
    CHECK((v1 - v0) / 0.1 == Approx(p.e).epsilon(0.005));
    // Contact time of its own k_n and e: t_c = pi / (omega_0 sqrt(1 - zeta^2)), zeta = -ln e / sqrt(pi^2 +
    // ln^2 e), omega_0 = sqrt(k_n / m_eff).
    const double l = std::log(p.e), zeta = -l / std::sqrt(M_PI * M_PI + l * l);
    const double tc = M_PI / (std::sqrt(p.kn / meff) * std::sqrt(1.0 - zeta * zeta));
    const std::string summary = slurpFile(dir + "/summary.json");
    const auto at = summary.find("\"contact_time_s\": ");
    REQUIRE(at != std::string::npos);
    CHECK(std::stod(summary.substr(at + 18, 30)) == Approx(tc).epsilon(1e-12));
    // The summary names the run's values.
    CHECK(summary.find(std::string("\"material.restitution\": \"") + (p.e == 0.4 ? "0.4" : "0.88") + "\"") !=
          std::string::npos);
  }
}
