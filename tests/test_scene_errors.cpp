// Bad input: every class of error names the file, the line and the key, exits with code 2, and writes
// nothing; a file whose writes fail is not kept. Scenes are written inline and run through the real command
// line. Also what a scene's values and random fills produce.
#include <sys/resource.h>
#include <unistd.h>

#include <catch2/catch.hpp>
#include <cmath>
#include <csignal>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <functional>
#include <sstream>
#include <string>

#include "io/output.hpp"
#include "scene/fill.hpp"
#include "scene/scene.hpp"
#include "scene/units.hpp"
#include "support.hpp"

using gd::test::withinLimit;

namespace {

const char* kGood = R"([simulation]
duration = 1e-5
dt = 2e-7
gravity = [0.0, 0.0, -9.81]
integrator = "verlet"
seed = 1
[material]
density = 2500.0
diameter = 200e-6
kn = 500.0
kt = 500.0
restitution = 0.61
friction = 0.5
cohesion_force = 100e-9
cohesion_range = 100e-9
[[grains]]
position = [0.0, 0.0, 0.0]
velocity = [0.0, 0.0, 0.0]
angular_velocity = [0.0, 0.0, 0.0]
[[grains]]
position = [0.0, 0.0, 3e-4]
[[walls]]
type = "plane"
point = [0.0, 0.0, -1e-4]
normal = [0.0, 0.0, 1.0]
[output]
every = 1e-5
trajectory = true
)";

struct Outcome {
  int code;
  std::string err;
  bool wroteOutput;
};

std::string replace(std::string s, const std::string& from, const std::string& to) {
  const auto at = s.find(from);
  REQUIRE(at != std::string::npos);
  return s.replace(at, from.size(), to);
}

Outcome run(const std::string& name, const std::string& scene, const std::string& extra = "") {
  const std::string file = name + ".toml", out = name + "_out";
  std::filesystem::remove_all(out);
  std::ofstream(file) << scene;
  const int code =
      gd::test::graindrop("run " + file + " --quiet --out " + out + " " + extra + " 2> " + name + ".err");
  return {code, gd::test::slurpFile(name + ".err"), std::filesystem::exists(out)};
}

void expectError(const Outcome& o, const std::string& file, int line, const std::string& key,
                 const std::string& what) {
  INFO("stderr: " << o.err);
  CHECK(o.code == 2);
  CHECK_FALSE(o.wroteOutput);
  if (line > 0) CHECK(o.err.find(file + ":" + std::to_string(line) + ":") != std::string::npos);
  if (!key.empty()) CHECK(o.err.find("'" + key + "'") != std::string::npos);
  CHECK(o.err.find(what) != std::string::npos);
}

// A scene's grains checked by brute force: those not wholly inside their fill's region (fillOf(i): the
// index of grain i's fill, or -1 for an explicit grain), and the pairs that overlap.
struct Placement {
  std::size_t outside = 0, overlapping = 0;
};
Placement placement(const gd::SceneDesc& s, const std::function<int(std::size_t)>& fillOf) {
  Placement p;
  for (std::size_t i = 0; i < s.grains.size(); ++i) {
    const gd::GrainDesc& a = s.grains[i];
    const double r = 0.5 * a.diameter;
    if (const int k = fillOf(i); k >= 0) {
      const gd::FillDesc& f = s.fills[std::size_t(k)];
      for (int c = 0; c < 3; ++c) {
        const double x = (&a.position.x)[c];
        p.outside += x - r < (&f.min.x)[c] || x + r > (&f.max.x)[c] ? 1 : 0;
      }
    }
    for (std::size_t j = 0; j < i; ++j)
      p.overlapping += gd::norm(a.position - s.grains[j].position) < r + 0.5 * s.grains[j].diameter ? 1 : 0;
  }
  return p;
}

// The sites of an n x n lattice of grains of radius r at x, y in +-{s/2, 3s/2, ...} (s = 2r) about the axis
// of a cylinder of radius R: those whose grain straddles its wall (R - r < rho < R + r) and the others.
struct CylinderSites {
  std::size_t straddling = 0, clear = 0;
};
CylinderSites cylinderSites(int n, double R, double r) {
  CylinderSites c;
  const double s = 2.0 * r, first = -0.5 * s * (n - 1);
  for (int i = 0; i < n; ++i)
    for (int j = 0; j < n; ++j) {
      const double rho = std::hypot(first + s * i, first + s * j);
      (rho > R - r && rho < R + r ? c.straddling : c.clear) += 1;
    }
  return c;
}

// The scene's grains from index `from` on that touch the wall of a cylinder of radius R about the z axis (a
// part in 10^9 of r either way is not touching).
std::size_t touchingCylinder(const gd::SceneDesc& s, std::size_t from, double R, double r) {
  std::size_t touching = 0;
  for (std::size_t i = from; i < s.grains.size(); ++i) {
    const double rho = std::hypot(s.grains[i].position.x, s.grains[i].position.y);
    touching += rho > R - r * (1.0 + 1e-9) && rho < R + r * (1.0 - 1e-9) ? 1 : 0;
  }
  return touching;
}

}  // namespace

TEST_CASE("the reference scene of the issue runs", "[scene][cli]") {
  const Outcome o = run("good", kGood);
  INFO(o.err);
  CHECK(o.code == 0);
  CHECK(std::filesystem::exists("good_out/summary.json"));
  CHECK(std::filesystem::exists("good_out/trajectory.csv"));
}

TEST_CASE("a run's summary holds the issue's keys, and its progress goes to stderr as asked", "[cli]") {
  // kGood: 2 grains, 1e-5 s of 2e-7 s steps.
  std::filesystem::remove_all("progress_out");
  std::ofstream("progress.toml") << kGood;
  REQUIRE(gd::test::graindrop("run progress.toml --out progress_out --set output.checkpoint_every=1e-5 2> "
                              "progress.err") == 0);
  const std::string summary = gd::test::slurpFile("progress_out/summary.json");
  INFO(summary);
  auto number = [&](const std::string& key) { return gd::test::jsonNumber(summary, key); };
  CHECK(number("steps") == 50);
  CHECK(number("simulated_time") == Approx(1e-5).epsilon(1e-12));
  CHECK(number("grains") == 2);
  CHECK(number("wall_time_s") > 0.0);
  CHECK(number("particle_steps_per_s") > 0.0);
  // The lower grain starts touching the plane at rest and sinks into it under gravity (the upper one never
  // reaches it): the damped oscillator's d'' + gamma d' + omega^2 d = g from rest, with omega^2 = k_n/m and
  // gamma = 2 zeta omega, zeta = -ln e / sqrt(pi^2 + ln^2 e); at t = 1e-5 s it is still going down.
  const double d = 200e-6, m = 2500.0 * M_PI / 6.0 * d * d * d, omega = std::sqrt(500.0 / m),
               zeta = -std::log(0.61) / std::sqrt(M_PI * M_PI + std::log(0.61) * std::log(0.61)),
               omegaD = omega * std::sqrt(1.0 - zeta * zeta), t = 1e-5;
  const double sunk = 9.81 / (omega * omega) *
                      (1.0 - std::exp(-zeta * omega * t) *
                                 (std::cos(omegaD * t) + zeta * omega / omegaD * std::sin(omegaD * t)));
  CHECK(number("max_overlap_over_diameter") == Approx(sunk / d).epsilon(1e-3));
  for (const char* stage : {"pairs_s", "forces_s", "integration_s", "output_s"})
    CHECK(number(stage) >= 0.0);
  // The world's set-up (Bullet's world, the first pairs and forces) is a stage of its own, and the rate of
  // stepping leaves it out with the outputs: the steps' time holds the stages, and fits in the wall time
  // beside the set-up and the outputs.
  const double setup = number("setup_s"),
               stepping = number("grains") * number("steps") / number("particle_steps_per_s");
  CHECK(setup > 0.0);
  CHECK(stepping >= number("pairs_s") + number("forces_s") + number("integration_s"));
  CHECK(stepping + setup + number("output_s") <= number("wall_time_s"));
  // Off a terminal: plain lines, the last at 100 % with the simulated time.
  const std::string err = gd::test::slurpFile("progress.err");
  INFO(err);
  CHECK(err.find("graindrop: step 50/50 (100%), t = 1e-05 s, ") != std::string::npos);
  CHECK(err.find('\r') == std::string::npos);
  // Resumed, the time is the run's, from its checkpoint's on.
  REQUIRE(gd::test::graindrop("run progress.toml --out progress_resumed --set "
                              "simulation.start_from='\"progress_out/checkpoint.bin\"' 2> progress.err") ==
          0);
  CHECK(gd::test::slurpFile("progress.err").find("graindrop: step 50/50 (100%), t = 2e-05 s, ") !=
        std::string::npos);
  // On a terminal (script(1) of bsdutils gives it one, where the machine can open a pseudo-terminal): the
  // bar, redrawn in place.
  if (std::system("script -qec true /dev/null > /dev/null 2>&1") == 0) {
    REQUIRE(std::system(("script -qec '" + std::string(GRAINDROP_BINARY) +
                         " run progress.toml --out progress_tty' /dev/null > progress_tty.out 2>&1")
                            .c_str()) == 0);
    const std::string tty = gd::test::slurpFile("progress_tty.out");
    INFO(tty);
    CHECK(tty.find("\r[==============================] 100%  t = 1e-05 s ") != std::string::npos);
  }
  // --quiet: nothing.
  REQUIRE(gd::test::graindrop("run progress.toml --out progress_out --quiet 2> progress.err") == 0);
  CHECK(gd::test::slurpFile("progress.err").empty());
}

TEST_CASE("outputs go to renders/<scene name>/, or to [output] directory, or to --out", "[cli]") {
  std::filesystem::remove_all("renders/where_default");
  std::filesystem::remove_all("where_set");
  std::filesystem::remove_all("where_flag");
  std::ofstream("where_default.toml") << kGood;
  REQUIRE(gd::test::graindrop("run where_default.toml --quiet") == 0);
  CHECK(std::filesystem::exists("renders/where_default/summary.json"));
  CHECK(std::filesystem::exists("renders/where_default/trajectory.csv"));
  REQUIRE(gd::test::graindrop("run where_default.toml --quiet --set output.directory='\"where_set\"'") == 0);
  CHECK(std::filesystem::exists("where_set/summary.json"));
  REQUIRE(gd::test::graindrop(
              "run where_default.toml --quiet --set output.directory='\"where_set\"' --out where_flag") == 0);
  CHECK(std::filesystem::exists("where_flag/summary.json"));
}

TEST_CASE(
    "a scene models only what it needs: the kernel and the neighbour cutoff follow cohesion and friction",
    "[cli]") {
  // Two grains at rest without gravity, their surfaces skin + 50 nm apart (skin 40 um): inside the cohesive
  // reach d + l_c + skin (l_c = 100 nm), outside the cohesionless d + skin.
  const std::string scene =
      replace(replace(kGood, "position = [0.0, 0.0, 3e-4]", "position = [0.0, 0.0, 240.05e-6]"),
              "gravity = [0.0, 0.0, -9.81]", "gravity = [0.0, 0.0, 0.0]\nskin = 40e-6");
  struct Case {
    const char* name;
    const char* set;
    bool friction, cohesion, wallCohesion;
    double cutoff;
    int candidates;
  };
  // Grain-wall cohesion is [wall_material]'s own, 0 unless given, whatever the grains' is.
  for (const Case& k :
       {Case{"model_full", "", true, true, false, 40.1e-6, 1},
        Case{"model_dry", "--set material.cohesion_force=0.0", true, false, false, 40e-6, 0},
        Case{"model_smooth", "--set material.cohesion_force=0.0 --set material.friction=0.0", false, false,
             false, 40e-6, 0},
        Case{"model_wall", "--set wall_material.cohesion_force=1e-7", true, true, true, 40.1e-6, 1}}) {
    INFO(k.name);
    REQUIRE(run(k.name, scene, k.set).code == 0);
    const std::string summary = gd::test::slurpFile(std::string(k.name) + "_out/summary.json");
    INFO(summary);
    CHECK(summary.find(std::string("\"friction\": ") + (k.friction ? "true" : "false")) != std::string::npos);
    CHECK(summary.find(std::string("\"cohesion\": ") + (k.cohesion ? "true" : "false")) != std::string::npos);
    CHECK(summary.find(std::string("\"wall_cohesion\": ") + (k.wallCohesion ? "true" : "false")) !=
          std::string::npos);
    CHECK(gd::test::jsonNumber(summary, "neighbour_cutoff_beyond_contact_m") ==
          Approx(k.cutoff).epsilon(1e-12));
    CHECK(summary.find("\"candidate_pairs\": " + std::to_string(k.candidates) + ",") != std::string::npos);
  }
}

TEST_CASE("scene errors name the file, the line and the key, exit 2 and write nothing",
          "[scene][cli][errors]") {
  SECTION("unknown key") {
    expectError(run("unknown", replace(kGood, "friction = 0.5", "friction = 0.5\nfrictoin = 0.3")),
                "unknown.toml", 14, "material.frictoin", "unknown key");
  }
  SECTION("no scene file, or a directory") {
    std::filesystem::create_directories("scene_dir");
    for (const auto& [path, what] :
         {std::pair<std::string, std::string>{"no_such_scene.toml", "cannot open scene file"},
          {"scene_dir", "is a directory, not a scene file"}}) {
      INFO(path);
      Outcome o;
      o.code = gd::test::graindrop("run " + path + " --quiet --out no_scene_out 2> no_scene.err");
      o.err = gd::test::slurpFile("no_scene.err");
      o.wroteOutput = std::filesystem::exists("no_scene_out");
      expectError(o, path, 0, "", path + ": " + what);
    }
  }
  SECTION("unknown section") {
    expectError(run("section", std::string(kGood) + "[materials]\ndensity = 1.0\n"), "section.toml", 29,
                "materials", "unknown section");
  }
  SECTION("wrong type") {
    expectError(run("type", replace(kGood, "diameter = 200e-6", "diameter = true")), "type.toml", 9,
                "material.diameter", "expected a number");
  }
  SECTION("a unit that measures something else") {
    expectError(run("unit", replace(kGood, "diameter = 200e-6", "diameter = \"200 nN\"")), "unit.toml", 9,
                "material.diameter", "does not measure");
  }
  SECTION("missing value") {
    expectError(run("missing", replace(kGood, "duration = 1e-5\n", "")), "missing.toml", 1,
                "simulation.duration", "missing required value");
  }
  SECTION("restitution outside (0, 1]") {
    expectError(run("e_high", replace(kGood, "restitution = 0.61", "restitution = 1.5")), "e_high.toml", 12,
                "material.restitution", "(0, 1]");
    expectError(run("e_zero", replace(kGood, "restitution = 0.61", "restitution = 0.0")), "e_zero.toml", 12,
                "material.restitution", "(0, 1]");
  }
  SECTION("negative sizes") {
    expectError(run("negative", replace(kGood, "diameter = 200e-6", "diameter = -200e-6")), "negative.toml",
                9, "material.diameter", "must be positive");
    expectError(run("negative_k", replace(kGood, "kn = 500.0", "kn = -5.0")), "negative_k.toml", 10,
                "material.kn", "must be positive");
  }
  SECTION("negative skins") {
    expectError(run("skin_time", replace(kGood, "seed = 1", "seed = 1\nskin_time = -1e-4")), "skin_time.toml",
                7, "simulation.skin_time", "must not be negative");
    expectError(run("skin_max", replace(kGood, "seed = 1", "seed = 1\nskin_max = \"-40 um\"")),
                "skin_max.toml", 7, "simulation.skin_max", "must not be negative");
  }
  SECTION("a perspective view's field of view outside (0, 180) degrees") {
    for (const char* fov : {"0.0", "180.0", "-10.0"})
      expectError(
          run("fov", std::string(kGood) + "[[render]]\nprojection = \"perspective\"\nfov = " + fov + "\n"),
          "fov.toml", 31, "render[0].fov", "must be between 0 and 180 degrees");
  }
  SECTION("a view's projection or camera motion that is not one of the choices") {
    expectError(run("projection", std::string(kGood) + "[[render]]\nprojection = \"fisheye\"\n"),
                "projection.toml", 30, "render[0].projection",
                "unknown projection 'fisheye' (orthographic, perspective)");
    expectError(run("follow", std::string(kGood) + "[[render]]\nfollow = \"tracking\"\n"), "follow.toml", 30,
                "render[0].follow", "unknown camera motion 'tracking' (fixed, comoving)");
  }
  SECTION("a comoving view's depths that are negative or not finite") {
    // A slab never reaches a negative depth, nor a nan one: the view would wait for it and draw nothing more.
    const std::string view = "[[render]]\nfollow = \"comoving\"\nstart = 0.0\ndepths = ";
    expectError(run("depth_negative", std::string(kGood) + view + "[0.01, -0.02]\n"), "depth_negative.toml",
                32, "render[0].depths", "must not be negative, got -0.02");
    expectError(run("depth_nan", std::string(kGood) + view + "[0.01, nan]\n"), "depth_nan.toml", 32,
                "render[0].depths", "must be a finite number, got nan");
    // Values with units are read, and the depths sorted.
    const gd::SceneDesc s =
        gd::parseScene(std::string(kGood) + view + "[\"1.9 cm\", \"7 mm\"]\n", "depths.toml");
    CHECK(s.renders.at(0).depths == std::vector<double>{0.007, 0.019});
  }
  SECTION("a comoving view with nothing to start it") {
    expectError(run("comoving", std::string(kGood) + "[[render]]\nfollow = \"comoving\"\n"), "comoving.toml",
                29, "render[0].follow", "needs `start`");
    // A sweep checks it before its first run (nothing written).
    expectError(
        run("comoving_sweep", std::string(kGood) + "[[render]]\nfollow = \"comoving\"\n[[sweep]]\n"
                                                   "key = \"material.restitution\"\nvalues = [0.5, 0.6]\n"),
        "comoving_sweep.toml", 29, "render[0].follow", "needs `start`");
    CHECK(
        run("comoving_start", std::string(kGood) + "[[render]]\nfollow = \"comoving\"\nstart = 0.0\n").code ==
        0);
  }
  SECTION("a start_from that is not a checkpoint, is cut short or holds another scene") {
    // Each named by the start_from line; the first before anything is built (as a sweep checks its runs).
    auto from = [](const std::string& path) {
      return replace(kGood, "seed = 1", "seed = 1\nstart_from = \"" + path + "\"");
    };
    std::ofstream("not_a_checkpoint.bin") << "{\"steps\": 10}\n";
    expectError(run("from_junk", from("not_a_checkpoint.bin")), "from_junk.toml", 7, "simulation.start_from",
                "not_a_checkpoint.bin: not a graindrop checkpoint");
    REQUIRE(run("from_good", kGood, "--set output.checkpoint_every=4e-6").code == 0);
    const std::string whole = gd::test::slurpFile("from_good_out/checkpoint.bin");
    std::ofstream("cut_checkpoint.bin", std::ios::binary) << whole.substr(0, whole.size() / 2);
    expectError(run("from_cut", from("cut_checkpoint.bin")), "from_cut.toml", 7, "simulation.start_from",
                "cut_checkpoint.bin: bad checkpoint: the file ends early");
    // The scene without its wall.
    std::rename("from_good_out/checkpoint.bin", "walled_checkpoint.bin");
    const std::string wall =
        "[[walls]]\ntype = \"plane\"\npoint = [0.0, 0.0, -1e-4]\nnormal = [0.0, 0.0, 1.0]\n";
    expectError(run("from_other", replace(from("walled_checkpoint.bin"), wall, "")), "from_other.toml", 7,
                "simulation.start_from", "another number of walls");
    // Given by --set, the --set is named.
    expectError(run("from_set", kGood, "--set simulation.start_from='\"not_a_checkpoint.bin\"'"), "", 0,
                "simulation.start_from", "--set simulation.start_from=\"not_a_checkpoint.bin\"");
    CHECK(run("from_walled", from("walled_checkpoint.bin")).code == 0);
    // Swept, the error names the [[sweep]]'s line and which of its values it was, after the good run.
    const Outcome swept =
        run("from_swept", std::string(kGood) +
                              "[[sweep]]\nkey = \"simulation.start_from\"\n"
                              "values = [\"walled_checkpoint.bin\", \"cut_checkpoint.bin\"]\n");
    INFO(swept.err);
    CHECK(swept.code == 2);
    CHECK(swept.err.find(
              "from_swept.toml:31: key 'simulation.start_from': cut_checkpoint.bin: bad checkpoint") !=
          std::string::npos);
    CHECK(swept.err.find("(the [[sweep]] value simulation.start_from=\"cut_checkpoint.bin\")") !=
          std::string::npos);
  }
  SECTION("a hopper narrower than a grain") {
    expectError(
        run("narrow", std::string(kGood) + "[hopper]\ndiameter = 1e-4\naperture = 5e-5\ngrains = 10\n"),
        "narrow.toml", 30, "hopper.diameter", "must exceed the grain diameter");
  }
  SECTION("a hopper opening at a text that is neither a time nor \"settled\"") {
    expectError(run("open_at",
                    std::string(kGood) +
                        "[hopper]\ndiameter = 4e-3\naperture = 1.8e-3\ngrains = 100\nopen_at = \"soon\"\n"),
                "open_at.toml", 33, "hopper.open_at",
                "'soon' is not a number (with an optional unit); open_at is a time");
    CHECK(run("open_at_ms",
              std::string(kGood) +
                  "[hopper]\ndiameter = 4e-3\naperture = 1.8e-3\ngrains = 100\nopen_at = \"2 ms\"\n")
              .code == 0);
  }
  SECTION("a hopper batch of no grains") {
    expectError(run("batch", std::string(kGood) +
                                 "[hopper]\ndiameter = 4e-3\naperture = 1.8e-3\ngrains = 100\nbatch = 0\n"),
                "batch.toml", 33, "hopper.batch", "at least 1 grain");
  }
  SECTION("a diameter spread outside [0, 1)") {
    expectError(
        run("spread", std::string(kGood) +
                          "[[fill]]\ntype = \"random\"\nmin = [1e-3, 0.0, 0.0]\nmax = [2e-3, 1e-3, 1e-3]\n"
                          "count = 10\ndiameter_spread = 1.0\n"),
        "spread.toml", 34, "fill[0].diameter_spread", "must be in [0, 1)");
  }
  SECTION("nan and inf, which TOML writes as numbers") {
    // Once accepted: a nan position ran to the end (exit 0), an inf one too.
    expectError(
        run("nan_position", replace(kGood, "position = [0.0, 0.0, 0.0]", "position = [nan, 0.0, 0.0]")),
        "nan_position.toml", 17, "grains[0].position", "must be a finite number, got nan");
    expectError(
        run("inf_velocity", replace(kGood, "velocity = [0.0, 0.0, 0.0]", "velocity = [0.0, -inf, 0.0]")),
        "inf_velocity.toml", 18, "grains[0].velocity", "must be a finite number, got -inf");
    expectError(run("inf_duration", replace(kGood, "duration = 1e-5", "duration = inf")), "inf_duration.toml",
                2, "simulation.duration", "must be a finite number, got inf");
    expectError(
        run("nan_gravity", replace(kGood, "gravity = [0.0, 0.0, -9.81]", "gravity = [0.0, 0.0, nan]")),
        "nan_gravity.toml", 4, "simulation.gravity", "must be a finite number, got nan");
    // A key whose default is infinite says so.
    expectError(run("inf_remove",
                    replace(kGood, "normal = [0.0, 0.0, 1.0]", "normal = [0.0, 0.0, 1.0]\nremove_at = inf")),
                "inf_remove.toml", 26, "walls[0].remove_at", "leave the key out for infinite");
  }
  SECTION("overlapping explicit grains") {
    const Outcome o =
        run("overlap", replace(kGood, "position = [0.0, 0.0, 3e-4]", "position = [0.0, 0.0, 1.5e-4]"));
    expectError(o, "overlap.toml", 21, "grains[1].position", "overlaps grains[0]");
    CHECK(withinLimit("a start with overlapping grains (50 um overlap)",
                      "runs accepted (must be a clear error)", o.code == 2 ? 0.0 : 1.0, 0.0));
  }
  SECTION("a grain behind a plane, explicit or filled") {
    // The plane's normal turned away from the grains: both centres are on its solid side.
    expectError(run("behind", replace(kGood, "normal = [0.0, 0.0, 1.0]", "normal = [0.0, 0.0, -1.0]")),
                "behind.toml", 17, "grains[0].position", "is behind walls[0] (the plane of line 22");
    // A lattice whose box reaches 400 um below the plane at z = -100 um.
    expectError(
        run("fill_behind", std::string(kGood) + "[[fill]]\ntype = \"lattice\"\nmin = [1e-3, 0.0, -5e-4]\n"
                                                "max = [2e-3, 1e-3, 1e-3]\n"),
        "fill_behind.toml", 31, "fill[0].min", "reaches behind a plane");
    // Pressed into the plane by half its radius, its centre on the free side: a start the scene may want.
    const Outcome pressed =
        run("pressed", replace(kGood, "position = [0.0, 0.0, 0.0]", "position = [0.0, 0.0, -5e-5]"));
    INFO(pressed.err);
    CHECK(pressed.code == 0);
  }
  SECTION("dt above the limit of a stiff wall's contact") {
    // k_n = 1e5 N/m against a wall: t_c = pi (m / k_n)^(1/2) / (1 - zeta^2)^(1/2) = 1.02914e-6 s for the 200
    // um grain (m = 1.0472e-8 kg, e = 0.61), shorter than the grains' 1.02914e-5 s.
    const Outcome o = run("dt_wall", std::string(kGood) + "[wall_material]\nkn = 1e5\n");
    expectError(
        o, "dt_wall.toml", 3, "simulation.dt",
        "above the limit t_c/10 = 1.02914e-07 s (contact time t_c = 1.02914e-06 s of a grain against a wall");
    CHECK(run("dt_wall_soft", std::string(kGood) + "[wall_material]\nkn = 1e3\n").code == 0);
  }
  SECTION("dt above the limit states the limit") {
    const Outcome o = run("dt", replace(kGood, "dt = 2e-7", "dt = 2e-6"));
    expectError(o, "dt.toml", 3, "simulation.dt", "above the limit t_c/10 = 1.02914e-06 s");
    // Just above: 1 % over t_c/10 (t_c = pi (m_eff/k_n)^(1/2) / (1 - zeta^2)^(1/2) = 1.02914e-5 s here).
    const Outcome just = run("dt_just", replace(kGood, "dt = 2e-7", "dt = 1.0395e-6"));
    expectError(just, "dt_just.toml", 3, "simulation.dt", "above the limit t_c/10 = 1.02914e-06 s");
    CHECK(withinLimit("dt 1 % above the limit t_c/10", "runs accepted (must be refused, naming the limit)",
                      just.code == 2 && just.err.find("1.02914e-06 s") != std::string::npos ? 0.0 : 1.0,
                      0.0));
    const Outcome r = run("ratio", replace(kGood, "dt = 2e-7", "dt_over_tc = 0.2"));
    expectError(r, "ratio.toml", 3, "simulation.dt_over_tc", "above the limit");
  }
  SECTION("syntax error") {
    expectError(run("syntax", replace(kGood, "kt = 500.0", "kt = = 500.0")), "syntax.toml", 11, "",
                "TOML syntax");
  }
  SECTION("a bad --set names the override") {
    const Outcome o = run("set", kGood, "--set material.restitution=2");
    INFO(o.err);
    CHECK(o.code == 2);
    CHECK_FALSE(o.wroteOutput);
    CHECK(o.err.find("--set material.restitution=2") != std::string::npos);
    CHECK(o.err.find("(0, 1]") != std::string::npos);
    const Outcome u = run("set_unknown", kGood, "--set material.colour=2");
    CHECK(u.code == 2);
    CHECK(u.err.find("'material.colour'") != std::string::npos);
    // Three parts address an entry of an array of tables: [material] is none, [[walls]] has no entry 7.
    const Outcome deep = run("set_deep", kGood, "--set material.kn.x=1");
    CHECK(deep.code == 2);
    CHECK(deep.err.find("[material] is a table, not an array of tables") != std::string::npos);
    const Outcome entry = run("set_entry", kGood, "--set walls.7.type=plane");
    CHECK(entry.code == 2);
    CHECK(entry.err.find("no [[walls]] entry number 7") != std::string::npos);
  }
  SECTION("a bad [[sweep]] value names the scene's [[sweep]] line, and no run starts") {
    // Every combination is checked before the first runs: the good value 0.4 must not have run either.
    const std::string sweep = "[[sweep]]\nkey = \"material.restitution\"\nvalues = [0.4, ";  // lines 29-31
    expectError(run("sweep_value", std::string(kGood) + sweep + "1.5]\n"), "sweep_value.toml", 31,
                "material.restitution", "must be in (0, 1], got 1.5 (the [[sweep]] value");
    expectError(run("sweep_key", replace(std::string(kGood) + sweep + "0.5]\n", "material.restitution\"",
                                         "material.restitutoin\"")),
                "sweep_key.toml", 31, "material.restitutoin", "unknown key");
    expectError(run("sweep_same", std::string(kGood) + sweep + "0.40]\n"), "sweep_same.toml", 31,
                "sweep[0].values", "the same run directory name '0.4'");
    expectError(run("sweep_empty", std::string(kGood) + "[[sweep]]\nkey = \"material.kn\"\nvalues = []\n"),
                "sweep_empty.toml", 31, "sweep[0].values", "non-empty array");
    const Outcome set =
        run("sweep_set", std::string(kGood) + sweep + "0.5]\n", "--set material.restitution=0.3");
    expectError(set, "", 0, "material.restitution", "swept by [[sweep]] (sweep_set.toml:31)");
    CHECK(set.err.find("--set material.restitution=0.3") != std::string::npos);
    // A float stays a float: an integer key refuses 2.0 from a sweep as it would in the scene.
    expectError(
        run("sweep_float", std::string(kGood) + "[[sweep]]\nkey = \"simulation.seed\"\nvalues = [1, 2.0]\n"),
        "sweep_float.toml", 31, "simulation.seed", "expected an integer");
    // Keys that move together take one value each per step.
    expectError(run("sweep_zip", std::string(kGood) +
                                     "[[sweep]]\nkeys = [\"material.restitution\", \"material.kn\"]\n"
                                     "values = [[0.4, 500.0], [0.5]]\n"),
                "sweep_zip.toml", 31, "sweep[0].values", "an array of 2 values, one per key");
    expectError(run("sweep_both", std::string(kGood) + "[[sweep]]\nkey = \"material.kn\"\n"
                                                       "keys = [\"material.kt\"]\nvalues = [1.0]\n"),
                "sweep_both.toml", 30, "sweep[0].key", "either key (one) or keys");
    // Values given by --set are that --set's.
    const Outcome values =
        run("sweep_values", std::string(kGood) + sweep + "0.5]\n", "--set 'sweep.0.values=[0.5, 1.5]'");
    expectError(values, "", 0, "material.restitution", "must be in (0, 1], got 1.5");
    CHECK(values.err.find("--set sweep.0.values=[0.5, 1.5]: ") != std::string::npos);
  }
  SECTION("a random fill denser than random insertion can pack") {
    // 1,000 grains of 200 um in a 2 mm cube fill 0.524 of it; random sequential insertion saturates at
    // 0.384 (Torquato et al. 2006), so the count is refused before any attempt.
    expectError(
        run("dense_fill", std::string(kGood) + "[[fill]]\ntype = \"random\"\nmin = [1e-3, 1e-3, 1e-3]\n"
                                               "max = [3e-3, 3e-3, 3e-3]\ncount = 1000\n"),
        "dense_fill.toml", 33, "fill[0].count", "0.523599 of the region's volume, beyond the 0.384");
  }
  SECTION("more grains than the engine can index or this machine can hold") {
    // Refused before a grain is made: a lattice's count from its region and spacing (here ~1e27), a random
    // fill's as given, a hopper's N_hop with the scene's two grains. Without the check the first two ran on,
    // filling, without a word.
    expectError(run("huge_lattice", std::string(kGood) +
                                        "[[fill]]\ntype = \"lattice\"\nmin = [0.0, 0.0, 1e-3]\n"
                                        "max = [1.0, 1.0, 1.0]\nspacing = 1e-9\nallow_overlap = true\n"),
                "huge_lattice.toml", 32, "fill[0].max", "grains are more than the engine's 4294967294");
    expectError(run("huge_hopper",
                    std::string(kGood) + "[hopper]\ndiameter = 1.0\naperture = 0.1\ngrains = 10000000000\n"),
                "huge_hopper.toml", 32, "hopper.grains", "10000000002 grains are more than the engine's");
    // Twice as many grains as this machine's memory holds at 1 KiB a grain, in a region they fill to 0.4 %.
    const double memory = double(sysconf(_SC_PHYS_PAGES)) * double(sysconf(_SC_PAGESIZE));
    const auto count = std::uint64_t(memory / 512.0);
    const bool indexLimit = count > 4294967294ull;
    expectError(
        run("huge_random", std::string(kGood) +
                               "[[fill]]\ntype = \"random\"\nmin = [0.0, 0.0, 1e-3]\n"
                               "max = [10.0, 10.0, 10.0]\ncount = " +
                               std::to_string(count) + "\n"),
        "huge_random.toml", 33, "fill[0].count",
        indexLimit ? "grains are more than the engine's" : "grains need more memory than this machine's");
  }
  SECTION("unknown wall type and bad wall geometry") {
    expectError(run("wall", replace(kGood, "type = \"plane\"", "type = \"sphere\"")), "wall.toml", 23,
                "walls[0].type", "unknown wall type");
    expectError(run("normal", replace(kGood, "normal = [0.0, 0.0, 1.0]", "normal = [0.0, 0.0, 0.0]")),
                "normal.toml", 25, "walls[0].normal", "zero vector");
  }
}

TEST_CASE("a bad command line exits with 2 and says what is wrong", "[cli][errors]") {
  std::ofstream("usage.toml") << kGood;
  const std::pair<std::string, std::string> cases[] = {
      {"frobnicate usage.toml", "unknown command 'frobnicate'"},
      {"run usage.toml --threads 0", "--threads: must be at least 1, got 0"},
      {"run usage.toml --threads two", "--threads: expected a number, got 'two'"},
      {"run usage.toml --frob", "--frob"},
      {"run", "scene is required"},
      {"movie usage_frames --fps 0", "--fps: must be at least"},
  };
  for (const auto& [args, what] : cases) {
    INFO(args);
    CHECK(gd::test::graindrop(args + " --quiet 2> usage.err > /dev/null") == 2);
    const std::string err = gd::test::slurpFile("usage.err");
    INFO(err);
    CHECK(err.rfind("graindrop: error: ", 0) == 0);
    CHECK(err.find(what) != std::string::npos);
  }
  CHECK_FALSE(std::filesystem::exists("renders/usage"));
  CHECK(gd::test::graindrop("run --help > usage.out") == 0);
  CHECK(gd::test::slurpFile("usage.out").find("--threads") != std::string::npos);
}

TEST_CASE("a run warns of overlaps far beyond the linear contact's and of grains through walls", "[cli]") {
  // 1000 m/s onto a plane: the k_n = 500 N/m spring alone would stop the grain v (m / k_n)^(1/2) = 4.6 mm
  // deep (23 diameters; the dashpot makes it less), its centre far past the wall's surface. At 0.1 m/s, at
  // most 0.46 um deep: no warning.
  const std::string scene = replace(kGood, "velocity = [0.0, 0.0, 0.0]", "velocity = [0.0, 0.0, -1000.0]");
  std::ofstream("warn_fast.toml") << replace(scene, "duration = 1e-5", "duration = 2e-5");
  REQUIRE(gd::test::graindrop("run warn_fast.toml --quiet --out warn_fast_out 2> warn_fast.err") == 0);
  const std::string fast = gd::test::slurpFile("warn_fast.err");
  INFO(fast);
  CHECK(fast.find("graindrop: warning: the largest overlap was") != std::string::npos);
  CHECK(fast.find("past a wall's surface") != std::string::npos);
  // And in summary.json, by key.
  const std::string summary = gd::test::slurpFile("warn_fast_out/summary.json");
  CHECK(summary.find("\"large_overlap\": \"the largest overlap was") != std::string::npos);
  CHECK(summary.find("\"past_walls\": \"") != std::string::npos);
  std::ofstream("warn_slow.toml") << replace(kGood, "velocity = [0.0, 0.0, 0.0]",
                                             "velocity = [0.0, 0.0, -0.1]");
  REQUIRE(gd::test::graindrop("run warn_slow.toml --quiet --out warn_slow_out 2> warn_slow.err") == 0);
  CHECK(gd::test::slurpFile("warn_slow.err").find("warning") == std::string::npos);
  CHECK(gd::test::slurpFile("warn_slow_out/summary.json").find("\"warnings\": {}") != std::string::npos);
}

TEST_CASE("a failed run keeps what an earlier run wrote", "[scene][cli][errors]") {
  REQUIRE(run("keep", kGood).code == 0);
  const auto before = std::filesystem::file_size("keep_out/trajectory.csv");
  CHECK(gd::test::graindrop("run keep.toml --quiet --out keep_out --set material.kn=-1 2>/dev/null") == 2);
  CHECK(std::filesystem::file_size("keep_out/trajectory.csv") == before);
}

TEST_CASE("values with units and overrides are read in SI", "[scene]") {
  std::string text = replace(kGood, "cohesion_force = 100e-9", "cohesion_force = \"250 nN\"");
  text = replace(text, "diameter = 200e-6", "diameter = \"0.2 mm\"");
  const gd::SceneDesc s = gd::parseScene(
      text, "units.toml",
      {gd::parseOverride("material.restitution=0.4"), gd::parseOverride("walls.0.remove_at=5e-6")});
  CHECK(s.grainContacts.cohesionForce == Approx(250e-9).epsilon(1e-15));
  CHECK(s.diameter == Approx(200e-6).epsilon(1e-15));
  CHECK(s.grainContacts.restitution == 0.4);
  CHECK(s.walls[0].motion.removeAt == 5e-6);
  CHECK(s.steps() == 50);
  CHECK(s.wallContacts.cohesionForce == 0.0);  // grain-wall cohesion is its own parameter, default 0
}

TEST_CASE("clear_of_walls finds every triangle of a large mesh near a grain", "[scene]") {
  // A 400-sided prism of circumradius 4 mm (20,000 triangles in 25 rings) around a lattice whose box reaches
  // past it: a grain is clear inside when its centre lies within the polygon's inradius 4 cos(pi/400) mm
  // less r, and no site lies beyond the polygon (the corners reach 3.96 mm + r). Counted from the sites.
  const int sides = 400, rings = 25;
  const double R = 4e-3, h = 20e-3;
  {
    std::ofstream stl("prism.stl");
    stl.precision(17);
    stl << "solid prism\n";
    auto vertex = [&](int i, int j) {
      const double a = 2.0 * M_PI * i / sides;
      stl << "vertex " << R * std::cos(a) << " " << R * std::sin(a) << " " << h * j / rings << "\n";
    };
    auto facet = [&](int i0, int j0, int i1, int j1, int i2, int j2) {
      stl << "facet normal 0 0 0\nouter loop\n";
      vertex(i0, j0), vertex(i1, j1), vertex(i2, j2);
      stl << "endloop\nendfacet\n";
    };
    for (int i = 0; i < sides; ++i)
      for (int j = 0; j < rings; ++j)
        facet(i, j, i + 1, j + 1, i + 1, j), facet(i, j, i, j + 1, i + 1, j + 1);
    stl << "endsolid prism\n";
  }
  const double r = 1e-4, inner = R * std::cos(M_PI / sides) - r;
  std::size_t clear = 0;
  for (int i = 0; i < 29; ++i)
    for (int j = 0; j < 29; ++j)
      clear += std::hypot(-2.8e-3 + 2e-4 * i, -2.8e-3 + 2e-4 * j) <= inner ? 1 : 0;
  const std::string text = R"([simulation]
duration = 1e-6
dt = 2e-7
[material]
diameter = 200e-6
[[walls]]
type = "mesh"
file = "prism.stl"
[[fill]]
type = "lattice"
min = [-2.9e-3, -2.9e-3, 1e-3]
max = [2.9e-3, 2.9e-3, 3e-3]
)";
  CHECK_THROWS_WITH(gd::parseScene(text, "prism.toml", {}),
                    Catch::Contains("the box reaches into walls[0] (the mesh"));
  const gd::SceneDesc s = gd::parseScene(text + "clear_of_walls = true\n", "prism.toml", {});
  CHECK(s.grains.size() == 10 * clear);
}

TEST_CASE("an override of dt replaces the file's dt_over_tc, and the other way round", "[scene]") {
  // kGood gives dt = 2e-7 s; t_c = 1.02914e-5 s for its grains (m_eff = m/2 = 5.236e-9 kg, e = 0.61).
  const double tc = gd::parseScene(kGood, "dt.toml", {}).dt / gd::parseScene(kGood, "dt.toml", {}).dtOverTc;
  CHECK(tc == Approx(1.02914e-5).epsilon(1e-5));
  const gd::SceneDesc byRatio =
      gd::parseScene(kGood, "dt.toml", {gd::parseOverride("simulation.dt_over_tc=0.01")});
  CHECK(byRatio.dt == Approx(0.01 * tc).epsilon(1e-12));
  const std::string ratioFile = replace(kGood, "dt = 2e-7", "dt_over_tc = 0.05");
  const gd::SceneDesc byDt =
      gd::parseScene(ratioFile, "ratio.toml", {gd::parseOverride("simulation.dt=1e-7")});
  CHECK(byDt.dt == 1e-7);
  // Both in the file, or both overridden: a conflict.
  CHECK_THROWS_WITH(
      gd::parseScene(replace(kGood, "dt = 2e-7", "dt = 2e-7\ndt_over_tc = 0.05"), "both.toml", {}),
      Catch::Contains("give either dt or dt_over_tc, not both"));
  CHECK_THROWS_WITH(gd::parseScene(ratioFile, "ratio.toml",
                                   {gd::parseOverride("simulation.dt=1e-7"),
                                    gd::parseOverride("simulation.dt_over_tc=0.01")}),
                    Catch::Contains("give either dt or dt_over_tc, not both"));
}

TEST_CASE("with friction the tangential contact bounds dt: given above, warned of; by default, met",
          "[scene][cli]") {
  // Strong damping: the bound in closed form, a = 3.5 c_t dt / m_eff = 0.5 (dampedTangentialBound); for two
  // of kGood's grains m_eff = m/2 = 5.23599e-9 kg (a grain against the wall, m_eff = m, has the smaller
  // gamma).
  const double m = 2500.0 * M_PI / 6.0 * 8e-12;
  auto damped = [&](double e, double meff) { return gd::test::dampedTangentialBound(e, 500.0, meff); };
  auto limitIn = [](const std::string& err) {  // the number after "above the limit ", s
    const auto at = err.find("above the limit ");
    return at == std::string::npos ? 0.0 : std::stod(err.substr(at + 16));
  };
  // A step above the bound runs, warned of on stderr (also with --quiet) and in summary.json, naming the
  // file, the line and the key as an error does; one within it has no warning.
  auto warned = [](const Outcome& o, const std::string& name, int line, const std::string& key,
                   const std::string& what) {
    INFO("stderr: " << o.err);
    CHECK(o.code == 0);
    CHECK(o.err.find("graindrop: warning: " + name + ".toml:" + std::to_string(line) + ": key '" + key +
                     "'") != std::string::npos);
    CHECK(o.err.find(what) != std::string::npos);
    const std::string summary = gd::test::slurpFile(name + "_out/summary.json");
    CHECK(summary.find("\"tangential_bound\"") != std::string::npos);
  };
  auto quiet = [](const Outcome& o) {
    INFO("stderr: " << o.err);
    CHECK(o.code == 0);
    CHECK(o.err.find("warning") == std::string::npos);
  };
  const std::string e04 = replace(kGood, "restitution = 0.61", "restitution = 0.04");
  const Outcome above = run("td_above", replace(e04, "dt = 2e-7", "dt = 4e-7"));
  warned(above, "td_above", 3, "simulation.dt", "that friction sets (integrator 'verlet')");
  CHECK(limitIn(above.err) == Approx(damped(0.04, 0.5 * m)).epsilon(2e-4));  // 3.22989e-7 s
  warned(run("td_ratio", replace(e04, "dt = 2e-7", "dt_over_tc = 0.1")), "td_ratio", 3,
         "simulation.dt_over_tc", "that friction sets");
  quiet(run("td_below", replace(e04, "dt = 2e-7", "dt = 3.2e-7")));
  {  // a step set from the command line is named as its error would be
    const Outcome set = run("td_set", e04, "--set simulation.dt=4e-7");
    INFO("stderr: " << set.err);
    CHECK(set.code == 0);
    CHECK(set.err.find("graindrop: warning: --set simulation.dt=4e-7: key 'simulation.dt'") !=
          std::string::npos);
  }
  // Without friction (grains and wall) there is no bound; verlet_halfstep's is about twice verlet's.
  const std::string frictionless =
      replace(replace(e04, "dt = 2e-7", "dt = 4e-7"), "friction = 0.5", "friction = 0.0") +
      "[wall_material]\nfriction = 0.0\n";
  quiet(run("td_frictionless", frictionless));
  quiet(
      run("td_half", replace(replace(e04, "dt = 2e-7", "dt = 5.5e-7"), "\"verlet\"", "\"verlet_halfstep\"")));
  // A lone grain against the wall has only that contact: its bound (m_eff = m) is sqrt 2 times the pair's,
  // and its t_c is the wall contact's.
  const std::string lone = replace(e04, "[[grains]]\nposition = [0.0, 0.0, 3e-4]\n", "");
  quiet(run("td_lone", replace(lone, "dt = 2e-7", "dt = 4e-7")));
  const Outcome loneAbove = run("td_lone_above", replace(lone, "dt = 2e-7", "dt = 4.7e-7"));
  warned(loneAbove, "td_lone_above", 3, "simulation.dt", "of a grain against a wall");
  CHECK(limitIn(loneAbove.err) == Approx(damped(0.04, m)).epsilon(2e-4));  // 4.56777e-7 s
  const gd::SceneDesc loneRatio =
      gd::parseScene(replace(lone, "dt = 2e-7", "dt_over_tc = 0.02"), "l.toml", {});
  const double wallTc = gd::test::contactTime(0.04, 500.0, m);  // t_c of m_eff = m
  CHECK(loneRatio.dt == Approx(0.02 * wallTc).epsilon(1e-12));
  // Weak damping and stiff springs: e = 0.99 and k_t = 10 k_n (e = 0.61) are bound near t_c/20 (0.050 and
  // 0.043 t_c) where e = 0.61, k_t = k_n is not bound below t_c/10.
  auto at = [&](const std::string& scene, const char* name, double tcs) {
    return run(name, replace(scene, "dt = 2e-7", "dt_over_tc = " + std::to_string(tcs)));
  };
  const std::string e99 = replace(kGood, "restitution = 0.61", "restitution = 0.99");
  const std::string stiff = replace(kGood, "kt = 500.0", "kt = 5000.0");
  warned(at(e99, "td_e99", 0.1), "td_e99", 3, "simulation.dt_over_tc", "that friction sets");
  quiet(at(e99, "td_e99_ok", 0.045));
  warned(at(stiff, "td_stiff", 0.1), "td_stiff", 3, "simulation.dt_over_tc", "k_t = 5000 N/m");
  quiet(at(stiff, "td_stiff_ok", 0.04));
  quiet(at(kGood, "td_plain", 0.1));
  // Left out, the step is the default 0.02 t_c, or the bound where that is above it (e = 0.01: 0.0155 t_c).
  const std::string unset = replace(kGood, "dt = 2e-7\n", "");
  const gd::SceneDesc d04 =
      gd::parseScene(replace(unset, "restitution = 0.61", "restitution = 0.04"), "d.toml", {});
  CHECK(d04.dtOverTc == Approx(0.02).epsilon(1e-12));
  CHECK(d04.warnings.empty());
  const gd::SceneDesc d01 =
      gd::parseScene(replace(unset, "restitution = 0.61", "restitution = 0.01"), "d.toml", {});
  CHECK(d01.dt == Approx(damped(0.01, 0.5 * m)).epsilon(2e-4));
  CHECK(d01.dtOverTc < 0.016);
  CHECK(d01.warnings.empty());
}

TEST_CASE("a value with a unit is the decimal number it names, to the bit", "[scene]") {
  // "100 nN" must read as 100e-9 does (strtod, correctly rounded), not as 100 * 1e-9, which rounds twice
  // (1.0000000000000001e-07): a scene written with units then runs bit for bit as one written in SI.
  struct Case {
    const char* text;
    gd::Quantity q;
    const char* decimal;
  };
  const Case cases[] = {
      {"100 nN", gd::Quantity::Force, "100e-9"},      {"300 nN", gd::Quantity::Force, "300e-9"},
      {"1.5e2 nN", gd::Quantity::Force, "1.5e-7"},    {"3 pN", gd::Quantity::Force, "3e-12"},
      {"0.2 mm", gd::Quantity::Length, "0.2e-3"},     {"12.5 \xC2\xB5m", gd::Quantity::Length, "12.5e-6"},
      {"100 nm", gd::Quantity::Length, "100e-9"},     {"0.2 us", gd::Quantity::Time, "0.2e-6"},
      {"-3 cm/s", gd::Quantity::Velocity, "-3e-2"},   {"2.5 g/cm^3", gd::Quantity::Density, "2.5e3"},
      {"7.1 kN/m", gd::Quantity::Stiffness, "7.1e3"}, {"9.81 m/s^2", gd::Quantity::Acceleration, "9.81"}};
  for (const Case& c : cases) {
    double v = 0.0;
    std::string why;
    INFO(c.text);
    REQUIRE(gd::parseQuantity(c.text, c.q, v, why));
    CHECK(v == std::strtod(c.decimal, nullptr));
  }
  CHECK(100.0 * 1e-9 != 100e-9);  // the double rounding the reading avoids
}

TEST_CASE("a trajectory whose writes fail (a full disk) is an error and never left under its name",
          "[cli][errors]") {
  // A file-size limit stands in for the full disk: past it, writes fail (EFBIG), SIGXFSZ ignored.
  const std::string path = "full_disk.csv";
  std::filesystem::remove(path);
  gd::Grains g;
  g.resize(20000);
  for (std::size_t i = 0; i < g.size(); ++i)
    g.id[i] = i, g.position[i] = {1e-4 * double(i), 0.5, -0.25}, g.velocity[i] = {0.0, 0.0, -1.0 / 3.0};
  rlimit old{};
  REQUIRE(getrlimit(RLIMIT_FSIZE, &old) == 0);
  rlimit small = old;
  small.rlim_cur = 1 << 16;  // bytes; one frame is about 2 MB
  const auto previous = std::signal(SIGXFSZ, SIG_IGN);
  REQUIRE(setrlimit(RLIMIT_FSIZE, &small) == 0);
  bool failed = false, atFrame = true;
  try {
    gd::TrajectoryCsv csv(path);
    csv.write(0, 0.0, g);
    atFrame = false;  // the frame's own write must report it, so that a run stops there
    csv.commit();
  } catch (const std::runtime_error& e) {
    failed = std::string(e.what()).find(path) != std::string::npos;
  }
  REQUIRE(setrlimit(RLIMIT_FSIZE, &old) == 0);
  std::signal(SIGXFSZ, previous);
  CHECK(failed);
  CHECK(atFrame);
  CHECK_FALSE(std::filesystem::exists(path));
  CHECK_FALSE(std::filesystem::exists(path + ".tmp"));
}

TEST_CASE("the overlap check finds the overlapping grains, also on the faces of the centres' box",
          "[scene]") {
  // A row of grains 210 um apart along x from x = 1 mm, on the low face of the centres' box in y and z: the
  // grid's cell of a centre there is a rounding away from the cell below (a grain alone at (1 mm, 0, 0) once
  // made the check read outside its grid).
  std::vector<gd::GrainDesc> grains(1);
  grains[0].position = {1e-3, 0.0, 0.0}, grains[0].diameter = 200e-6;
  std::size_t a = 99, b = 99;
  CHECK_FALSE(gd::findOverlap(grains, 0, a, b));
  for (int k = 1; k < 40; ++k) {
    gd::GrainDesc g = grains[0];
    g.position.x += 210e-6 * k;
    grains.push_back(g);
  }
  CHECK_FALSE(gd::findOverlap(grains, 0, a, b));
  // One more, 150 um from grain 17 (closer than its diameter), found from the grains before it too.
  gd::GrainDesc extra = grains[17];
  extra.position.y += 150e-6;
  grains.push_back(extra);
  for (const std::size_t firstNew : {std::size_t(0), grains.size() - 1}) {
    INFO("firstNew " << firstNew);
    REQUIRE(gd::findOverlap(grains, firstNew, a, b));
    CHECK(a == 17);
    CHECK(b == grains.size() - 1);
  }
  // Among the new ones alone (amongNew false: add_grains's check of a scene's grains against a checkpoint's,
  // where a lattice may let its own grains overlap): the pair is found only while grain 17 is an old one.
  CHECK_FALSE(gd::findOverlap(grains, 17, a, b, false));
  REQUIRE(gd::findOverlap(grains, 18, a, b, false));
  CHECK(a == 17);
  CHECK(b == grains.size() - 1);
}

TEST_CASE("random fills place their count inside their boxes, overlapping no grain placed before",
          "[scene]") {
  // An explicit large grain, then two random fills of two sizes whose boxes overlap, the second crowded (900
  // of its grains could not be placed, 1,000 attempts each); checked pair by pair, by brute force.
  const char* text = R"(
[simulation]
duration = 1e-6
dt = 2e-7
seed = 11
[material]
diameter = 200e-6
[[grains]]
position = [1.0e-3, 1.0e-3, 1.0e-3]
diameter = 800e-6
[[fill]]
type = "random"
min = [0.0, 0.0, 0.0]
max = [2.0e-3, 2.0e-3, 2.0e-3]
count = 150
diameter = 300e-6
[[fill]]
type = "random"
min = [1.0e-3, 0.5e-3, 0.0]
max = [3.0e-3, 2.5e-3, 1.5e-3]
count = 700
diameter = 150e-6
)";
  const gd::SceneDesc s = gd::parseScene(text, "fills.toml", {});
  REQUIRE(s.grains.size() == 1 + 150 + 700);
  const Placement p = placement(s, [](std::size_t i) { return i == 0 ? -1 : i <= 150 ? 0 : 1; });
  CHECK(p.outside == 0);
  CHECK(p.overlapping == 0);
  // The second fill's grains do crowd the first's: some lie within a small diameter of one.
  std::size_t close = 0;
  for (std::size_t i = 151; i < s.grains.size(); ++i)
    for (std::size_t j = 1; j <= 150; ++j)
      close +=
          gd::norm(s.grains[i].position - s.grains[j].position) < 0.5 * (150e-6 + 300e-6) + 150e-6 ? 1 : 0;
  CHECK(close > 50);
}

TEST_CASE("a fill pressed into the hopper's walls is refused too, and clear_of_walls keeps it clear of them",
          "[scene][errors][hopper]") {
  // The hopper's cylinder (D_H = 2 mm: R = 1 mm) and its base plate at z = 0, plugged at the start, are walls
  // as the scene's own are. A 12 x 12 lattice of 200 um grains, sites at x, y in +-{0.1, 0.3, ..., 1.1} mm:
  // those with R - r < rho < R + r straddle the cylinder; a layer at z = 0.05 mm presses 50 um into the base.
  const double R = 1e-3, r = 1e-4;
  const auto [straddling, clear] = cylinderSites(12, R, r);
  REQUIRE(straddling > 0);
  auto scene = [](const std::string& min, const std::string& max, const std::string& extra) {
    return "[simulation]\nduration = 1e-5\ndt = 2e-7\n"  // lines 1-3
           "[material]\ndiameter = 200e-6\n"             // 4-5
           "[[fill]]\ntype = \"lattice\"\nmin = " +
           min + "\nmax = " + max + "\n" +  // 6-9
           extra +                          // 10, or none
           "[hopper]\ndiameter = 2e-3\naperture = 0.8e-3\ngrains = 50\nopen_at = 1.0\n";
  };
  const std::string wide = "[-1.2e-3, -1.2e-3, 0.5e-3]", wideTop = "[1.2e-3, 1.2e-3, 0.72e-3]";
  const Outcome o = run("fill_in_hopper", scene(wide, wideTop, ""));
  expectError(o, "fill_in_hopper.toml", 8, "fill[0].min",
              "the box reaches into the hopper's cylinder ([hopper] of line 10): " +
                  std::to_string(straddling) + " of the fill's 144 grains would start pressed into a wall");
  const Outcome base =
      run("fill_in_hopper_base", scene("[-0.6e-3, -0.6e-3, -0.05e-3]", "[0.6e-3, 0.6e-3, 0.16e-3]", ""));
  expectError(base, "fill_in_hopper_base.toml", 8, "fill[0].min",
              "the box reaches into the hopper's base, its aperture plugged ([hopper] of line 10): 36 of the "
              "fill's 36 grains would start pressed into a wall, by up to 5e-05 m");
  // With clear_of_walls the lattice keeps the sites clear of the cylinder, wholly inside or outside it.
  const gd::SceneDesc s =
      gd::parseScene(scene(wide, wideTop, "clear_of_walls = true\n"), "clear_hopper.toml", {});
  REQUIRE(s.grains.size() == clear);
  CHECK(touchingCylinder(s, 0, R, r) == 0);
}

TEST_CASE("a fill pressed into a wall is refused, and clear_of_walls leaves its grains touching walls out",
          "[scene][errors]") {
  // A 10 x 10 x 2 lattice of 200 um grains, sites at x, y in +-{0.1, 0.3, ..., 0.9} mm and z = 1.1 and 1.3
  // mm, in the square box of a cylinder of radius R = 1 mm: the sites with R - r < rho < R + r straddle its
  // wall. The geometry is counted here from the sites alone.
  const double R = 1e-3, r = 1e-4;
  const CylinderSites layer = cylinderSites(10, R, r);
  const std::size_t straddling = 2 * layer.straddling, clear = 2 * layer.clear;  // two layers
  REQUIRE(straddling > 0);
  const std::string cylinder = "[[walls]]\ntype = \"cylinder\"\nbase = [0.0, 0.0, -1e-4]\nradius = 1e-3\n";
  auto fill = [](const std::string& type, const std::string& extra) {
    return "[[fill]]\ntype = \"" + type + "\"\nmin = [-1e-3, -1e-3, 1e-3]\nmax = [1e-3, 1e-3, 1.4e-3]\n" +
           extra;
  };
  // kGood has 28 lines; the cylinder takes 29-32, the fill's min is on line 35.
  const Outcome o = run("fill_in_cylinder", std::string(kGood) + cylinder + fill("lattice", ""));
  expectError(o, "fill_in_cylinder.toml", 35, "fill[0].min",
              "the box reaches into walls[1] (the cylinder of line 29): " + std::to_string(straddling) +
                  " of the fill's 200 grains would start pressed into a wall");
  CHECK(o.err.find("clear_of_walls = true") != std::string::npos);
  const Outcome random =
      run("random_in_cylinder", std::string(kGood) + cylinder + fill("random", "count = 60\n"));
  expectError(random, "random_in_cylinder.toml", 35, "fill[0].min", "the box reaches into walls[1]");

  // With clear_of_walls, every grain of either fill is wholly inside the cylinder or wholly outside it.
  for (const std::string type : {"lattice", "random"}) {
    const gd::SceneDesc s = gd::parseScene(
        std::string(kGood) + cylinder +
            fill(type, (type == "random" ? "count = 60\n" : "") + std::string("clear_of_walls = true\n")),
        "clear.toml", {});
    INFO(type);
    REQUIRE(s.grains.size() == 2 + (type == "lattice" ? clear : 60));
    CHECK(touchingCylinder(s, 2, R, r) == 0);
    // (Only the random fill: a lattice's neighbours touch, which rounding may count as overlapping.)
    if (type == "random") CHECK(placement(s, [](std::size_t i) { return i < 2 ? -1 : 0; }).overlapping == 0);
  }

  // A lattice whose every site (here its one, at x = 0.95 mm) straddles the wall leaves nothing to place.
  CHECK_THROWS_WITH(gd::parseScene(std::string(kGood) + cylinder +
                                       "[[fill]]\ntype = \"lattice\"\nmin = [0.85e-3, -1.1e-4, 1e-3]\nmax = "
                                       "[1.15e-3, 1.1e-4, 1.25e-3]\nclear_of_walls = true\n",
                                   "straddling.toml", {}),
                    Catch::Contains("every site of the lattice touches a wall (clear_of_walls)"));

  // A horizontal wall through the lattice's layers: a plate (two-sided) or a mesh of two triangles. At z =
  // 1.2 mm each layer's grains touch it flush (a distance of r): accepted. At z = 1.15 mm the lower layer's
  // 100 grains press 50 um into it from below, and the upper layer's are 150 um clear of it.
  std::ofstream("square_wall.stl") << "solid w\n"
                                      "facet normal 0 0 1\nouter loop\nvertex -2 -2 0\nvertex 2 -2 0\n"
                                      "vertex 2 2 0\nendloop\nendfacet\n"
                                      "facet normal 0 0 1\nouter loop\nvertex -2 -2 0\nvertex 2 2 0\n"
                                      "vertex -2 2 0\nendloop\nendfacet\nendsolid w\n";
  auto sheet = [](const std::string& kind, const std::string& z) {
    return kind == "plate" ? "[[walls]]\ntype = \"plate\"\ncenter = [0.0, 0.0, " + z + "]\n"
                           : "[[walls]]\ntype = \"mesh\"\nfile = \"square_wall.stl\"\nscale = 1e-3\noffset = "
                             "[0.0, 0.0, " +
                                 z + "]\n";
  };
  for (const std::string kind : {"plate", "mesh"}) {
    INFO(kind);
    const Outcome flush =
        run("flush_" + kind, std::string(kGood) + sheet(kind, "1.2e-3") + fill("lattice", ""));
    INFO(flush.err);
    CHECK(flush.code == 0);
    const Outcome pressed =
        run("pressed_" + kind, std::string(kGood) + sheet(kind, "1.15e-3") + fill("lattice", ""));
    expectError(pressed, "pressed_" + kind + ".toml", -1, "fill[0].min",
                "(the " + kind +
                    " of line 29): 100 of the fill's 200 grains would start pressed into a wall, by up to "
                    "5e-05 m (0.25 of a diameter)");
    const gd::SceneDesc s = gd::parseScene(
        std::string(kGood) + sheet(kind, "1.15e-3") + fill("lattice", "clear_of_walls = true\n"),
        "sheet.toml", {});
    CHECK(s.grains.size() == 2 + 100);
  }
  // A pre-compressed lattice (allow_overlap, spacing 190 um: its grains press 10 um into each other; one
  // layer, at z = 1.1 mm) may press into a wall as far, not farther.
  auto compressed = [&](const std::string& z) {
    return std::string(kGood) + sheet("plate", z) +
           "[[fill]]\ntype = \"lattice\"\nmin = [-1e-3, -1e-3, 1e-3]\nmax = [1e-3, 1e-3, 1.25e-3]\nspacing = "
           "190e-6\nallow_overlap = true\n";
  };
  const Outcome within = run("compressed_within", compressed("1.005e-3"));  // 5 um in
  INFO(within.err);
  CHECK(within.code == 0);
  expectError(run("compressed_beyond", compressed("1.015e-3")), "compressed_beyond.toml", -1, "fill[0].min",
              "more than the 1e-05 m the lattice allows (its grains' overlap 1e-05 m");
  // A jittered lattice laid flush against walls leaves its box by up to its jitter along each axis, and so
  // presses into them up to sqrt(3) jitter: accepted. The same box 5 um into the plate is not.
  auto jittered = [&](const std::string& z) {
    return std::string(kGood) + sheet("plate", z) +
           "[[fill]]\ntype = \"lattice\"\nmin = [-1e-3, -1e-3, 1e-3]\nmax = [1e-3, 1e-3, 1.4e-3]\nspacing = "
           "210e-6\njitter = 2e-6\n";
  };
  const Outcome flushJitter = run("jitter_flush", jittered("1e-3"));
  INFO(flushJitter.err);
  CHECK(flushJitter.code == 0);
  expectError(run("jitter_into", jittered("1.005e-3")), "jitter_into.toml", -1, "fill[0].min",
              "the lattice allows (its grains' overlap 0 m and sqrt(3) times its jitter)");
}

TEST_CASE("fills with a diameter spread draw sizes uniformly in d (1 +- spread), inside their region, apart",
          "[scene]") {
  const std::string base = R"(
[simulation]
duration = 1e-6
dt_over_tc = 0.02
seed = 4
[material]
diameter = 200e-6
[[fill]]
type = "random"
min = [0.0, 0.0, 0.0]
max = [3.0e-3, 3.0e-3, 3.0e-3]
count = 1500
diameter_spread = 0.25
[[fill]]
type = "lattice"
min = [4.0e-3, 0.0, 0.0]
max = [6.0e-3, 2.0e-3, 2.0e-3]
diameter = 100e-6
diameter_spread = 0.5
)";
  const gd::SceneDesc s = gd::parseScene(base, "spread.toml", {});
  REQUIRE(s.fills.size() == 2);
  const std::size_t random = 1500, lattice = s.grains.size() - random;
  // The lattice's default spacing is the largest diameter, 150 um: 13 sites a side in 2 mm.
  CHECK(lattice == 13 * 13 * 13);
  double sum = 0.0;
  std::size_t small = 0, outsideRange = 0;
  for (std::size_t i = 0; i < s.grains.size(); ++i) {
    const gd::GrainDesc& a = s.grains[i];
    const bool first = i < random;
    const double d = first ? 200e-6 : 100e-6, w = first ? 0.25 : 0.5;
    outsideRange += a.diameter < d * (1 - w) || a.diameter > d * (1 + w) ? 1 : 0;
    if (first) sum += a.diameter, small += a.diameter < d ? 1 : 0;
  }
  const Placement p = placement(s, [&](std::size_t i) { return i < random ? 0 : 1; });
  CHECK(outsideRange == 0);
  CHECK(p.outside == 0);
  CHECK(p.overlapping == 0);
  // Uniform in [150, 250] um: mean 200 um (standard error 0.75 um over 1,500), half of them below it (+- 1.3
  // %).
  CHECK(std::fabs(sum / double(random) / 200e-6 - 1.0) < 0.015);
  CHECK(std::fabs(double(small) / double(random) - 0.5) < 0.05);
  // A lattice spacing below the largest diameter is refused, naming it.
  bool refused = false;
  try {
    gd::parseScene(base + "spacing = 140e-6\n", "spread_spacing.toml", {});
  } catch (const std::exception& e) {
    refused = std::string(e.what()).find("'fill[1].spacing'") != std::string::npos &&
              std::string(e.what()).find("largest diameter") != std::string::npos;
  }
  CHECK(refused);
}
