// Sweeps: a scene's [[sweep]] entries run it once per combination of their values, each run in its own
// directory, indexed by sweep.csv. Checked through the real command line against the analytic head-on
// collision of each combination (its restitution and contact time), so that a value that did not reach its
// run fails the test. The sweep's errors are in test_scene_errors.cpp. Also what a sweep's runs rest on:
// a run started from a checkpoint reports its own peak overlap, and collides with its own e, F_coh and mu.

#include <catch2/catch.hpp>
#include <cmath>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <map>
#include <sstream>
#include <string>
#include <vector>

#include "contact/laws.hpp"
#include "support.hpp"

namespace {

using gd::test::slurpFile;

// Two equal grains approaching head-on at 0.1 m/s, no gravity, no friction; e and k_n are swept.
const char* kBase = R"([simulation]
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
)";

// x velocities of grains 0 and 1 in the last frame of a trajectory.csv.
std::pair<double, double> finalVelocities(const std::string& path) {
  const std::vector<gd::test::CsvRow> rows = gd::test::csvRows(path);
  const gd::test::CsvRow *last0 = nullptr, *last1 = nullptr;
  for (std::size_t r = 1; r < rows.size(); ++r)  // after the header
    (rows[r].at(2) == "0" ? last0 : last1) = &rows[r];
  REQUIRE(last0);
  REQUIRE(last1);
  return {std::stod(last0->at(6)), std::stod(last1->at(6))};  // step, t, id, x, y, z, vx
}

// sweep.csv's rows after the header: for each, its first `fields` columns as text (directory, values,
// status), then the run's largest overlap over the diameter (max_overlap_over_diameter_this_invocation).
struct IndexRow {
  std::string head;
  double maxOverlap;
};
std::vector<IndexRow> indexRows(const std::string& path, const std::string& header, int fields) {
  const std::vector<gd::test::CsvRow> lines = gd::test::csvRows(path);
  REQUIRE(!lines.empty());
  CHECK(gd::test::joinCells(lines[0]) ==
        header + ",status,steps,wall_time_s,max_overlap_over_diameter_this_invocation");
  std::vector<IndexRow> rows;
  for (std::size_t r = 1; r < lines.size(); ++r) {
    const gd::test::CsvRow& cells = lines[r];
    REQUIRE(cells.size() == std::size_t(fields + 3));
    std::string head;
    for (int k = 0; k < fields; ++k)
      head += (k ? "," : "") + cells[std::size_t(k)];
    rows.push_back({head, std::stod(cells.back())});
  }
  return rows;
}

// The largest overlap of the head-on contact, over the diameter: the damped oscillator delta'' + 2 zeta
// omega_0 delta' + omega_0^2 delta = 0 from delta = 0 at the approach speed v peaks at (v / omega_0)
// exp(-zeta / sqrt(1 - zeta^2) atan(sqrt(1 - zeta^2) / zeta)).
double peakOverlapOverDiameter(double e, double kn) {
  const double meff = 0.5 * 2500.0 * gd::sphereVolume(200e-6), w0 = std::sqrt(kn / meff);
  const double l = std::log(e), zeta = -l / std::sqrt(M_PI * M_PI + l * l), r = std::sqrt(1.0 - zeta * zeta);
  return 0.1 / w0 * std::exp(-zeta / r * std::atan(r / zeta)) / 200e-6;
}

// Runs the head-on scene with the given [[sweep]] entries into `out`; the exit code.
int runSweep(const std::string& name, const std::string& sweep, const std::string& out) {
  std::filesystem::remove_all(out);
  std::ofstream(name + ".toml") << kBase << sweep;
  const int code = gd::test::graindrop("run " + name + ".toml --quiet --out " + out + " 2> " + name + ".err");
  INFO(slurpFile(name + ".err"));
  return code;
}

// One run of the sweep: its restitution and contact time are those of its own e and k_n, and its summary
// names its e (shown as `eText`).
void checkRun(const std::string& dir, double e, double kn, const std::string& eText) {
  INFO(dir);
  REQUIRE(std::filesystem::exists(dir + "/trajectory.csv"));
  // Restitution of the run's own e (Silbert's gamma_n from e, so e is exact up to the time step's error,
  // 0.5 % at t_c/50 as in test_collisions).
  const auto [v0, v1] = finalVelocities(dir + "/trajectory.csv");
  CHECK((v1 - v0) / 0.1 == Approx(e).epsilon(0.005));
  // Contact time of its own k_n and e, analytic (contactTime).
  const double meff = 0.5 * 2500.0 * gd::sphereVolume(200e-6);
  const double tc = gd::test::contactTime(e, kn, meff);
  const std::string summary = slurpFile(dir + "/summary.json");
  const auto at = summary.find("\"contact_time_s\": ");
  REQUIRE(at != std::string::npos);
  CHECK(std::stod(summary.substr(at + 18, 30)) == Approx(tc).epsilon(1e-12));
  CHECK(summary.find("\"material.restitution\": \"" + eText + "\"") != std::string::npos);
}

}  // namespace

TEST_CASE("a [[sweep]] runs every combination, each with its own values", "[scene][cli][sweep]") {
  const std::string out = "sweep_out";
  REQUIRE(runSweep("sweep",
                   "[[sweep]]\nkey = \"material.restitution\"\nvalues = [0.4, 0.88]\n"
                   "[[sweep]]\nkey = \"material.kn\"\nvalues = [\"500 N/m\", 2000.0]\n",
                   out) == 0);
  // The index: one row per combination, the first entry's values varying slowest, all done.
  struct Point {
    double e, kn;
    std::string eText, knText, dir;
  };
  const std::vector<Point> points = {
      {0.4, 500.0, "0.4", "500 N/m", "material.restitution=0.4,material.kn=500_N_m"},
      {0.4, 2000.0, "0.4", "2000.0", "material.restitution=0.4,material.kn=2000.0"},
      {0.88, 500.0, "0.88", "500 N/m", "material.restitution=0.88,material.kn=500_N_m"},
      {0.88, 2000.0, "0.88", "2000.0", "material.restitution=0.88,material.kn=2000.0"}};
  const std::vector<IndexRow> rows =
      indexRows(out + "/sweep.csv", "directory,material.restitution,material.kn", 4);
  REQUIRE(rows.size() == points.size());
  for (std::size_t k = 0; k < points.size(); ++k) {
    const Point& p = points[k];
    CHECK(rows[k].head == "\"" + p.dir + "\"," + p.eText + "," + p.knText + ",done");
    // Its results: the largest overlap, sampled at t_c/50 steps (within (pi/50)^2/2 = 0.2 % of the peak).
    CHECK(rows[k].maxOverlap == Approx(peakOverlapOverDiameter(p.e, p.kn)).epsilon(0.005));
  }
  for (const Point& p : points)
    checkRun(out + "/" + p.dir, p.e, p.kn, p.eText);
}

TEST_CASE("a [[sweep]] entry with keys moves them together", "[scene][cli][sweep]") {
  // Two runs, (e, k_n) = (0.4, 2000 N/m) and (0.88, 500 N/m): not the four combinations.
  const std::string out = "sweep_zip_out";
  REQUIRE(runSweep("sweep_zip",
                   "[[sweep]]\nkeys = [\"material.restitution\", \"material.kn\"]\n"
                   "values = [[0.4, 2000.0], [0.88, \"500 N/m\"]]\n",
                   out) == 0);
  const std::vector<IndexRow> rows =
      indexRows(out + "/sweep.csv", "directory,material.restitution,material.kn", 4);
  REQUIRE(rows.size() == 2);
  CHECK(rows[0].head == "\"material.restitution=0.4,material.kn=2000.0\",0.4,2000.0,done");
  CHECK(rows[1].head == "\"material.restitution=0.88,material.kn=500_N_m\",0.88,500 N/m,done");
  checkRun(out + "/material.restitution=0.4,material.kn=2000.0", 0.4, 2000.0, "0.4");
  checkRun(out + "/material.restitution=0.88,material.kn=500_N_m", 0.88, 500.0, "0.88");
  CHECK_FALSE(std::filesystem::exists(out + "/material.restitution=0.4,material.kn=500_N_m"));
}

TEST_CASE("a resumed run reports its own largest overlap beside the whole run's",
          "[scene][cli][checkpoint]") {
  // The head-on collision (e = 0.4) is over by 3e-5 s; a checkpoint there, then 1e-5 s more with the grains
  // apart. The resumed run's summary keeps the whole run's peak (as a straight run reports it), and its own,
  // this invocation's, is zero.
  const auto field = gd::test::jsonNumber;
  std::filesystem::remove_all("resume_first");
  std::filesystem::remove_all("resume_second");
  std::ofstream("resume.toml") << kBase;
  const std::string run = "run resume.toml --quiet --set material.restitution=0.4 ";
  REQUIRE(gd::test::graindrop(
              run + "--out resume_first --set simulation.duration=3e-5 --set output.checkpoint_every=3e-5") ==
          0);
  REQUIRE(gd::test::graindrop(run + "--out resume_second --set simulation.duration=1e-5 "
                                    "--set simulation.start_from='\"resume_first/checkpoint.bin\"'") == 0);
  const std::string first = slurpFile("resume_first/summary.json"),
                    second = slurpFile("resume_second/summary.json");
  const double peak = peakOverlapOverDiameter(0.4, 500.0);
  CHECK(field(first, "max_overlap_over_diameter") == Approx(peak).epsilon(0.005));
  CHECK(field(first, "max_overlap_over_diameter_this_invocation") ==
        field(first, "max_overlap_over_diameter"));
  CHECK(field(second, "max_overlap_over_diameter") == field(first, "max_overlap_over_diameter"));
  CHECK(field(second, "max_overlap_over_diameter_this_invocation") == 0.0);
}

// Writes `scene` (kBase by default) as <name>.toml and runs it to 5e-6 s, before kBase's grains touch, with
// a checkpoint there, into <name>_first (`extra`: more options); returns the command line that resumes from
// that checkpoint.
std::string checkpointedBase(const std::string& name, const std::string& extra = "",
                             const std::string& scene = kBase) {
  std::filesystem::remove_all(name + "_first");
  std::ofstream(name + ".toml") << scene;
  REQUIRE(gd::test::graindrop("run " + name + ".toml --quiet --out " + name +
                              "_first --set simulation.duration=5e-6 --set output.checkpoint_every=5e-6 " +
                              extra) == 0);
  return "run " + name + ".toml --quiet --set simulation.start_from='\"" + name + "_first/checkpoint.bin\"' ";
}

// Runs `command` into `out`: it must be refused (exit 2) and write nothing. Returns what it printed.
std::string refusal(const std::string& command, const std::string& out) {
  std::filesystem::remove_all(out);
  CHECK(gd::test::graindrop(command + "--out " + out + " 2> " + out + ".err") == 2);
  CHECK_FALSE(std::filesystem::exists(out));
  return slurpFile(out + ".err");
}

TEST_CASE("a run resumed from a checkpoint sizes its step by the checkpoint's lightest grains",
          "[scene][cli][checkpoint]") {
  // kBase with grain 1 of 100 um, checkpointed, then resumed by kBase itself (material 200 um; its own grains
  // are not added). Its t_c is that of two of the lightest grains, m_eff = m/2 of the 100 um grain (the
  // analytic contactTime), 2^(3/2) times shorter than the material's: dt_over_tc = 0.02 is 0.02 of it, as in
  // the run that wrote the checkpoint, and a dt above its t_c/10 is refused naming the key.
  const std::string resume =
      checkpointedBase("sizes", "--set grains.1.diameter=100e-6") + "--set simulation.duration=5e-6 ";
  const double e = 0.61, kn = 500.0, meff = 0.5 * 2500.0 * M_PI / 6.0 * 1e-12;
  const double tc = gd::test::contactTime(e, kn, meff);
  std::filesystem::remove_all("sizes_resumed");
  REQUIRE(gd::test::graindrop(resume + "--out sizes_resumed") == 0);
  for (const char* run : {"sizes_first", "sizes_resumed"}) {
    INFO(run);
    const std::string summary = slurpFile(std::string(run) + "/summary.json");
    CHECK(gd::test::jsonNumber(summary, "dt") == Approx(0.02 * tc).epsilon(1e-12));
    CHECK(gd::test::jsonNumber(summary, "dt_over_tc") == Approx(0.02).epsilon(1e-12));
  }
  // kBase's own two grains are not added (the run has the checkpoint's two), and the run says so; a resumed
  // scene without grains of its own has nothing to warn of.
  const std::string resumed = slurpFile("sizes_resumed/summary.json");
  CHECK(gd::test::jsonNumber(resumed, "grains") == 2.0);
  CHECK(resumed.find("\"start_from_grains\"") != std::string::npos);
  CHECK(resumed.find("the scene's 2 grains ([[grains]] and [[fill]]) are not added") != std::string::npos);
  std::ofstream("sizes_bare.toml")
      << "[simulation]\nduration = 1e-6\nstart_from = \"sizes_first/checkpoint.bin\"\n"
         "[material]\ndiameter = 200e-6\nkn = 500.0\nrestitution = 0.61\n";
  std::filesystem::remove_all("sizes_bare");
  REQUIRE(gd::test::graindrop("run sizes_bare.toml --quiet --out sizes_bare") == 0);
  CHECK(slurpFile("sizes_bare/summary.json").find("\"warnings\": {}") != std::string::npos);
  // 0.09 t_c runs; 0.15 t_c (0.053 of the material's) is refused, naming the key, and writes nothing.
  auto seconds = [](double v) {
    std::ostringstream o;
    o.precision(17);
    o << v;
    return o.str();
  };
  std::filesystem::remove_all("sizes_dt");
  REQUIRE(gd::test::graindrop(resume + "--out sizes_dt --set simulation.dt=" + seconds(0.09 * tc)) == 0);
  CHECK(gd::test::jsonNumber(slurpFile("sizes_dt/summary.json"), "dt_over_tc") ==
        Approx(0.09).epsilon(1e-12));
  const std::string err =
      refusal(resume + "--set simulation.dt=" + seconds(0.15 * tc) + " ", "sizes_refused");
  INFO(err);
  CHECK(err.find("--set simulation.dt=" + seconds(0.15 * tc) + ": key 'simulation.dt'") != std::string::npos);
  CHECK(err.find("above the limit t_c/10") != std::string::npos);
}

TEST_CASE("add_grains adds a resumed scene's grains to the checkpoint's, and refuses one that overlaps them",
          "[scene][cli][checkpoint]") {
  // kBase's pair checkpointed before it touches, then resumed with add_grains: kBase's own two grains, moved
  // 1 and 2 mm aside and set moving along z at +-2 cm/s, join it. The pair collides with e (0.5 % at t_c/50,
  // as above); the added grains fly free, z = v (t - t_0), and take the next ids. kBase's grains where the
  // file puts them overlap the checkpoint's and are refused, naming the first one's line.
  const std::string resume = checkpointedBase("add") + "--set simulation.add_grains=true ";
  std::filesystem::remove_all("add_resumed");
  REQUIRE(gd::test::graindrop(resume + "--out add_resumed --set 'grains.0.position=[0.0, 1e-3, 0.0]' "
                                       "--set 'grains.1.position=[0.0, 2e-3, 0.0]' "
                                       "--set 'grains.0.velocity=[0.0, 0.0, 0.02]' "
                                       "--set 'grains.1.velocity=[0.0, 0.0, -0.02]'") == 0);
  const std::string summary = slurpFile("add_resumed/summary.json");
  CHECK(gd::test::jsonNumber(summary, "grains") == 4.0);
  CHECK(summary.find("\"warnings\": {}") != std::string::npos);
  const std::vector<gd::test::CsvRow> rows = gd::test::csvRows("add_resumed/trajectory.csv");
  REQUIRE(rows.size() == 9);  // the header, then four grains at the start and at the end
  std::map<std::string, const gd::test::CsvRow*> first, last;
  for (std::size_t r = 1; r < rows.size(); ++r)
    (r <= 4 ? first : last)[rows[r].at(2)] = &rows[r];
  REQUIRE(last.size() == 4);
  REQUIRE(last.count("2") == 1);
  REQUIRE(last.count("3") == 1);
  const double v0 = std::stod(last["0"]->at(6)), v1 = std::stod(last["1"]->at(6));
  CHECK((v1 - v0) / 0.1 == Approx(0.61).epsilon(0.005));
  const double flight = std::stod(last["2"]->at(1)) - std::stod(first["2"]->at(1));
  CHECK(std::stod(first["2"]->at(5)) == 0.0);
  CHECK(std::stod(last["2"]->at(5)) == Approx(0.02 * flight).epsilon(1e-9));
  CHECK(std::stod(last["3"]->at(5)) == Approx(-0.02 * flight).epsilon(1e-9));
  CHECK(std::stod(last["3"]->at(4)) == 2e-3);
  const std::string err = refusal(resume, "add_refused");
  INFO(err);
  CHECK(err.find("add.toml:12: key 'grains[0].position'") != std::string::npos);
  CHECK(err.find("overlaps its grain id 0") != std::string::npos);
}

TEST_CASE("add_grains checks the grains it adds against the walls as the checkpoint has them",
          "[scene][cli][checkpoint][walls]") {
  // kBase with a floor at z = -0.5 mm rising at 20 m/s until 5e-6 s (at z = -0.4 mm from then on) and a
  // ceiling at z = 1 mm removed at 2e-6 s, checkpointed at 5e-6 s. A grain added with its centre at z = -0.45
  // mm is in front of the floor at t = 0 but behind it at the checkpoint: refused. One at z = 1.5 mm is
  // behind the ceiling at t = 0, which the checkpoint no longer has: accepted, the run has its four grains.
  const std::string walls =
      "[[walls]]\ntype = \"plane\"\npoint = [0.0, 0.0, -0.5e-3]\nnormal = [0.0, 0.0, 1.0]\n"
      "velocity = [0.0, 0.0, 20.0]\nmove_stop = 5e-6\n"
      "[[walls]]\ntype = \"plane\"\npoint = [0.0, 0.0, 1e-3]\nnormal = [0.0, 0.0, -1.0]\n"
      "remove_at = 2e-6\n";
  const std::string resume = checkpointedBase("moved", "", std::string(kBase) + walls) +
                             "--set simulation.add_grains=true --set 'grains.1.position=[0.0, 3e-3, 0.0]' ";
  const std::string err =
      refusal(resume + "--set 'grains.0.position=[0.0, 1e-3, -0.45e-3]' ", "moved_refused");
  INFO(err);
  CHECK(err.find("key 'grains[0].position'") != std::string::npos);
  CHECK(err.find("is behind walls[0] (the plane of line") != std::string::npos);
  std::filesystem::remove_all("moved_added");
  REQUIRE(gd::test::graindrop(resume + "--out moved_added --set 'grains.0.position=[0.0, 2e-3, 1.5e-3]'") ==
          0);
  const std::string summary = slurpFile("moved_added/summary.json");
  CHECK(gd::test::jsonNumber(summary, "grains") == 4.0);
  // The same grains at t = 0, without the checkpoint, the other way round: the ceiling refuses the second.
  const std::string fresh = "run moved.toml --quiet --set 'grains.1.position=[0.0, 3e-3, 0.0]' ";
  CHECK(gd::test::graindrop(
            fresh + "--out moved_fresh --set 'grains.0.position=[0.0, 1e-3, -0.45e-3]' 2> /dev/null") == 0);
  const std::string ceiling =
      refusal(fresh + "--set 'grains.0.position=[0.0, 2e-3, 1.5e-3]' ", "moved_fresh_refused");
  CHECK(ceiling.find("is behind walls[1]") != std::string::npos);
  // add_grains means nothing without start_from: the scene runs as it is.
  CHECK(gd::test::graindrop("run moved.toml --quiet --out moved_plain --set simulation.add_grains=true") ==
        0);
}

TEST_CASE("a run started from a checkpoint takes the scene's own e, F_coh and mu, not the checkpoint's",
          "[scene][cli][checkpoint]") {
  // The grains of kBase approach at 0.1 m/s and touch at 1e-5 s. A checkpoint at 5e-6 s, with e = 0.61 and
  // no cohesion, then the rest of the collision from it: with e = 0.4 they part at 0.4 of the approach speed
  // (the analytic e of the spring-dashpot, 0.5 % at t_c/50); with F_coh = 1 mN, far above what captures them
  // (v_cap = sqrt(2 l_c F_coh / (m_eff e^2)) = 0.32 m/s), they stick.
  const std::string resume = checkpointedBase("switch") + "--set simulation.duration=4e-5 ";
  for (double e : {0.61, 0.4}) {
    INFO("e = " << e);
    std::filesystem::remove_all("switch_e");
    REQUIRE(gd::test::graindrop(resume + "--out switch_e --set material.restitution=" + std::to_string(e)) ==
            0);
    const auto [v0, v1] = finalVelocities("switch_e/trajectory.csv");
    CHECK((v1 - v0) / 0.1 == Approx(e).epsilon(0.005));
  }
  // Stuck: from the first touch on the centres stay closer than d + l_c (they oscillate about the overlap
  // F_coh / k_n = 2 um as the dashpot damps them), where without cohesion they part.
  for (const char* force : {"0.0", "1e-3"}) {
    INFO("F_coh = " << force << " N");
    std::filesystem::remove_all("switch_coh");
    REQUIRE(gd::test::graindrop(
                resume + "--out switch_coh --set output.every=1e-6 --set material.cohesion_force=" + force) ==
            0);
    const std::vector<gd::test::CsvRow> rows = gd::test::csvRows("switch_coh/trajectory.csv");
    REQUIRE(rows.size() > 40);
    double farthest = 0.0;  // after the first touch
    for (std::size_t r = 1; r + 1 < rows.size(); r += 2) {
      if (std::stod(rows[r].at(1)) < 1.2e-5) continue;
      farthest = std::max(farthest, std::fabs(std::stod(rows[r + 1].at(3)) - std::stod(rows[r].at(3))));
    }
    INFO("farthest apart after touching: " << farthest << " m");
    CHECK((farthest < 200e-6 + 100e-9) == (std::string(force) != "0.0"));
  }
  // Friction: the same checkpoint with grain 0 also moving sideways at 3 cm/s (taken frictionless, as kBase
  // is), resumed with mu = 0 and 0.5. Only friction spins the grains: none without it; with it both alike
  // (equal grains, equal and opposite tangential forces), about z.
  checkpointedBase("switch", "--set 'grains.0.velocity=[0.05, 0.03, 0.0]'");
  for (const char* mu : {"0.0", "0.5"}) {
    INFO("mu = " << mu);
    std::filesystem::remove_all("switch_mu");
    REQUIRE(gd::test::graindrop(resume + "--out switch_mu --set material.friction=" + mu) == 0);
    const std::vector<gd::test::CsvRow> rows = gd::test::csvRows("switch_mu/trajectory.csv");
    REQUIRE(rows.size() == 5);  // the header, then both grains at the start and at the end
    const double spin0 = std::stod(rows[3].at(11)), spin1 = std::stod(rows[4].at(11));  // w_z
    INFO("w_z = " << spin0 << ", " << spin1 << " rad/s");
    if (std::string(mu) == "0.0") {
      CHECK(spin0 == 0.0);
      CHECK(spin1 == 0.0);
    } else {
      CHECK(std::fabs(spin0) > 10.0);  // -93 rad/s: of the order of the sideways 3 cm/s over r
      CHECK(spin1 == Approx(spin0).epsilon(1e-12));
    }
  }
}
