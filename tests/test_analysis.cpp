// The stream observables (analysis/stream.hpp) on constructed configurations with known answers.
#include <sys/wait.h>

#include <catch2/catch.hpp>
#include <cmath>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <functional>
#include <sstream>

#include "analysis/observables.hpp"
#include "analysis/stream.hpp"
#include "io/h5md.hpp"
#include "support.hpp"

using namespace gd;

namespace {

constexpr double d = 200e-6, lc = 100e-9;

}  // namespace

TEST_CASE("a chain of touching grains is one network, with two contacts inside and one at each end",
          "[analysis]") {
  std::vector<Vec3> p;
  for (int k = 0; k < 12; ++k)
    p.push_back(Vec3{0, 0, -k * (d - 1e-9)} + Vec3{0.01, 0.0, -0.2});
  const std::vector<double> r(p.size(), 0.5 * d);
  const Networks n = findNetworks(p, r, lc);
  for (std::size_t i = 0; i < p.size(); ++i) {
    CHECK(n.size[n.label[i]] == 12);
    CHECK(n.contactNumber[i] == (i == 0 || i + 1 == p.size() ? 1 : 2));
  }
}

TEST_CASE("two clusters a gap wider than l_c apart are two networks", "[analysis]") {
  std::vector<Vec3> p;
  for (int k = 0; k < 5; ++k)
    p.push_back({k * d, 0, 0});  // cluster of 5, touching
  for (int k = 0; k < 8; ++k)
    p.push_back({4 * d + d + 2 * lc + k * (d + 0.5 * lc), 0, 0});  // 8, inside each other's shell
  const std::vector<double> r(p.size(), 0.5 * d);
  const Networks n = findNetworks(p, r, lc);
  CHECK(n.size[n.label[0]] == 5);
  CHECK(n.size[n.label[5]] == 8);
  CHECK(n.label[4] != n.label[5]);
}

TEST_CASE("a rigidly rotating cluster has the velocity deviation of its rotation", "[analysis]") {
  // v = w x x: v_j - v_i = w x (x_j - x_i), so the deviation is known from the geometry alone.
  const Vec3 w{0, 0, 40.0};  // rad/s about z
  std::vector<Vec3> p, v;
  for (int x = 0; x < 5; ++x)
    for (int y = 0; y < 5; ++y)
      for (int z = 0; z < 3; ++z)
        p.push_back(Vec3{x - 2.0, y - 2.0, double(z)} * d);
  for (const Vec3& x : p)
    v.push_back(cross(w, x));
  const std::vector<double> r(p.size(), 0.5 * d);
  const GrainObservables o = grainObservables(p, v, r, ObservableSettings{});
  for (std::size_t i = 0; i < p.size(); ++i) {
    double sum = 0.0;
    int n = 0;
    for (std::size_t j = 0; j < p.size(); ++j)
      if (j != i && norm(p[j] - p[i]) < 1.5 * d) sum += norm2(cross(w, p[j] - p[i])), ++n;
    if (n < 3) continue;
    CHECK(o.velocityDeviation[i] == Approx(std::sqrt(sum / n)).epsilon(1e-12));
    CHECK(o.axialDeviation2[i] == Approx(0.0).margin(1e-30));  // a rotation about z moves nothing along z
  }
}

TEST_CASE("a prolate cluster has the height and width of its construction", "[analysis]") {
  // 20 layers along a tilted axis, each a centre grain and six around it at distance d: height 19 d + d;
  // width 2 (6 d + 10 d/2) / 10 = 2.2 d (six of the ten 36-degree sectors reach d, the others only the axis).
  const Vec3 axis = Vec3{1, 0, 2} * (1.0 / std::sqrt(5.0));
  const Vec3 e1 = Vec3{0, 1, 0}, e2 = cross(axis, e1);
  std::vector<Vec3> p;
  for (int k = 0; k < 20; ++k) {
    const Vec3 c = axis * (k * d) + Vec3{0.01, 0.02, -0.21};
    p.push_back(c);
    for (int a = 0; a < 6; ++a) {
      const double phi = a * M_PI / 3.0 + 0.1;
      p.push_back(c + (e1 * std::cos(phi) + e2 * std::sin(phi)) * d);
    }
  }
  const DropletShape s = dropletShape(p, d);
  CHECK(s.grains == 140);
  CHECK(std::fabs(std::fabs(dot(s.axis, axis)) - 1.0) < 1e-9);
  CHECK(s.height == Approx(20 * d).epsilon(1e-9));
  CHECK(s.width == Approx(2.2 * d).epsilon(1e-9));
}

TEST_CASE("the tracker recovers the separation of two synthetic droplets", "[analysis]") {
  // Two rigid 7 x 7 clusters fall freely; the lower one leads by dz(t) = dz0 + dv t, t = 0 when their
  // midpoint crosses the aperture. Snapshots every 0.2 ms, droplets measured 5 mm below the aperture.
  const double g = 9.81, vmid = 0.1, dz0 = 3e-3, dvel = 0.02;
  std::vector<Vec3> shape;
  for (int x = 0; x < 7; ++x)
    for (int y = 0; y < 7; ++y)
      shape.push_back(Vec3{x - 3.0, y - 3.0, 0.0} * (d - 1e-9));
  StreamSettings s;
  s.dropletDepth = 5e-3;
  s.saturationDepth = 5e-3;
  s.apertureVelocity = vmid;
  StreamAnalysis a(s);
  std::vector<H5mdFrame> frames;
  for (double t = -0.02; t < 0.03; t += 2e-4) {
    H5mdFrame f;
    f.time = t + 0.02;
    const double mid = vmid * t + 0.5 * g * t * t, vm = vmid + g * t;  // depth and speed of the midpoint
    const double sep = dz0 + dvel * t;
    for (int k = 0; k < 2; ++k) {
      const double depth = mid + (k == 0 ? 0.5 : -0.5) * sep, speed = vm + (k == 0 ? 0.5 : -0.5) * dvel;
      for (std::size_t i = 0; i < shape.size(); ++i) {
        f.position.push_back(shape[i] + Vec3{0, 0, -depth});
        f.velocity.push_back({0, 0, -speed});
        f.radius.push_back(0.5 * d);
        f.id.push_back(k * shape.size() + i);
      }
    }
    frames.push_back(f);
  }
  auto frame = [](const H5mdFrame& h) {
    Frame f;
    f.time = h.time, f.position = &h.position, f.velocity = &h.velocity, f.radius = &h.radius, f.id = &h.id;
    return f;
  };
  for (const auto& f : frames)
    a.add(frame(f));
  REQUIRE(a.droplets().size() == 2);
  CHECK(a.droplets()[0].shape.grains == 49);
  for (const auto& f : frames)
    a.trackDroplets(frame(f));
  a.finish();
  REQUIRE(a.pairs().size() == 1);
  const DropletPair& p = a.pairs()[0];
  INFO("dz0 " << p.dz0 << " m, dv0 " << p.dv0 << " m/s, dvf " << p.dvf << " m/s");
  CHECK(p.dz0 == Approx(dz0).epsilon(1e-6));
  CHECK(p.dv0 == Approx(dvel).epsilon(1e-6));
  CHECK(p.dvf == Approx(dvel).epsilon(1e-6));
  CHECK(a.separationSlope() == Approx(dvel / (dz0 / d)).epsilon(1e-6));
}

TEST_CASE("snapshots written as H5MD read back exactly", "[analysis][h5md]") {
  Grains g;
  g.resize(3);
  for (std::size_t i = 0; i < 3; ++i) {
    g.position[i] = {0.1 * i, -0.2, 1e-9 * i};
    g.velocity[i] = {1.0, 2.0, 3.0 + i};
    g.radius[i] = 1e-4;
    g.id[i] = 10 + i;
  }
  {
    H5mdWriter w("snap.h5", {{"diameter", 2e-4}});
    w.append(0, 0.0, g);
    Grains h = g;
    h.resize(2);  // a grain left
    w.append(7, 1.5e-6, h);
    // The engine's own order (a spatial sort): the frame lists the grains by id all the same.
    Grains p = g;
    p.permute({2, 0, 1});
    REQUIRE(p.id[0] == 12);
    w.append(9, 2e-6, p);
    w.close();
  }
  H5mdReader r("snap.h5");
  REQUIRE(r.frames() == 3);
  const H5mdFrame c = r.frame(2);
  CHECK(c.id == g.id);
  CHECK(c.position == g.position);
  CHECK(c.velocity == g.velocity);
  CHECK(r.parameters().at("diameter") == 2e-4);
  const H5mdFrame a = r.frame(0), b = r.frame(1);
  CHECK(a.position == g.position);
  CHECK(a.id == g.id);
  CHECK(b.step == 7);
  CHECK(b.time == 1.5e-6);
  CHECK(b.id.size() == 2);
  CHECK(b.velocity[1] == g.velocity[1]);
}

namespace {

using gd::test::slurpFile;

// A run directory as `graindrop run` leaves it: snapshots.h5, summary.json and stream.csv. A steady stream
// of 200 um grains 0.6 to 12 mm below the aperture, in slabs 0.25 mm apart of 8 grains 1 mm apart (isolated);
// a share pairShare(depth) of them have a touching partner (a dimer: C = 1 for both, network size 2).
// `stalled`: the share of stream.csv intervals with no flow through the aperture.
void writeSyntheticRun(const std::string& dir, const std::function<double(double)>& pairShare,
                       double stalled) {
  std::filesystem::remove_all(dir);
  std::filesystem::create_directories(dir);
  Grains g;
  for (double depth = 0.6e-3; depth < 12e-3; depth += 0.25e-3)
    for (int k = 0; k < 8; ++k) {
      const Vec3 at{1e-3 * (k % 4), 1e-3 * (k / 4), -depth};
      const double v = -std::sqrt(0.01 + 2 * 9.81 * depth);
      auto add = [&](const Vec3& x) {
        g.position.push_back(x), g.velocity.push_back({0, 0, v}), g.radius.push_back(0.5 * d);
        g.id.push_back(g.id.size());
      };
      add(at);
      // Deterministic dithering of the share: the k-th grain of a slab is paired when k < 8 share.
      if (k < pairShare(depth) * 8.0 - 1e-9) add(at + Vec3{d + 0.5 * lc, 0, 0});
    }
  {
    H5mdWriter w(dir + "/snapshots.h5", {{"diameter", d},
                                         {"density", 2500.0},
                                         {"restitution", 0.61},
                                         {"cohesion_force", 100e-9},
                                         {"cohesion_range", lc},
                                         {"gravity_z", -9.81}});
    for (int f = 0; f < 20; ++f)
      w.append(std::uint64_t(f), 2e-4 * f, g);
    w.close();
  }
  std::ofstream(dir + "/summary.json") << "{\n  \"hopper\": {\n    \"opened_at_s\": 0.0,\n"
                                          "    \"aperture_velocity_vz0_m_per_s\": -0.1\n  }\n}\n";
  std::ofstream csv(dir + "/stream.csv");
  csv << "t_s,grains_hopper,grains_stream,crossed,flow_rate_kg_per_s,vz0_m_per_s\n";
  for (int k = 0; k < 20; ++k)
    csv << 2e-4 * k << ",100,10," << k << ',' << (k < 20 * stalled ? 0.0 : 1e-3) << ",-0.1\n";
}

std::string analyzeRegime(const std::string& dir) {
  REQUIRE(gd::test::graindrop("analyze " + dir + " --no-plots --transient 0 2> " + dir + ".err") == 0);
  const std::string json = slurpFile(dir + "/analysis/analysis.json");
  const auto at = json.find("\"regime\": \"");
  REQUIRE(at != std::string::npos);
  return json.substr(at + 11, json.find('"', at + 11) - at - 11);
}

}  // namespace

TEST_CASE("graindrop analyze labels a stream that loses contacts a spray and one that gains them a cluster",
          "[analysis][cli]") {
  // Contacts lost downstream: C(z)/C_0 decreases (paper: non-cohesive streams).
  writeSyntheticRun(
      "synthetic_spray", [](double z) { return std::max(0.0, 1.0 - z / 12e-3); }, 0.0);
  CHECK(analyzeRegime("synthetic_spray") == "spray");
  // C_0: the mean C of the grains within 0.5 mm of z = 1 mm (the slabs at 0.6, 0.85, 1.1 and 1.35 mm).
  const std::string json = slurpFile("synthetic_spray/analysis/analysis.json");
  double contacts = 0.0, grains = 0.0;
  int slabs = 0;
  for (double z = 0.6e-3; z < 1.5e-3; z += 0.25e-3, ++slabs) {
    const double paired = std::ceil(8.0 * (1.0 - z / 12e-3) - 1e-9);  // dimers of the slab
    contacts += 2.0 * paired, grains += 8.0 + paired;
  }
  const auto at = json.find("\"contact_number_C0\": ");
  REQUIRE(at != std::string::npos);
  CHECK(std::stod(json.substr(at + 21)) == Approx(contacts / grains).epsilon(1e-12));
  CHECK(slabs == 4);
  // The run's summary.json now carries the analysis, and the profiles have headers with units.
  CHECK(slurpFile("synthetic_spray/summary.json").find("\"analysis\": {") != std::string::npos);
  CHECK(slurpFile("synthetic_spray/analysis/contact_profile.csv").rfind("depth_m,mean_contact_number", 0) ==
        0);
  CHECK(slurpFile("synthetic_spray/analysis/deviation_profile.csv").rfind("depth_m,dv2_total_m2_s2", 0) == 0);

  // Contacts gained downstream, small networks (capture into dimers): a cluster stream.
  writeSyntheticRun(
      "synthetic_cluster", [](double z) { return std::min(1.0, z / 12e-3); }, 0.0);
  CHECK(analyzeRegime("synthetic_cluster") == "cluster");
  // No steady outflow through the aperture: drip, whatever the profiles.
  writeSyntheticRun(
      "synthetic_drip", [](double z) { return std::min(1.0, z / 12e-3); }, 0.5);
  CHECK(analyzeRegime("synthetic_drip") == "drip");
}

TEST_CASE(
    "graindrop analyze of several runs writes the lambda_0 fit next to them, trailing slashes or not, "
    "and takes a sweep's directory for its finished runs",
    "[analysis][cli]") {
  // A sweep's layout: runs in directories below one (as `renders/x/*/` hands them over from a shell).
  std::filesystem::remove_all("synthetic_sweep");
  writeSyntheticRun(
      "synthetic_sweep/a", [](double) { return 0.0; }, 0.0);
  writeSyntheticRun(
      "synthetic_sweep/b", [](double) { return 0.0; }, 0.0);
  REQUIRE(gd::test::graindrop("analyze synthetic_sweep/a/ synthetic_sweep/b/ --no-plots --transient 0 2> "
                              "synthetic_sweep.err") == 0);
  CHECK_FALSE(std::filesystem::exists("synthetic_sweep/a/analysis_lambda0.json"));
  const std::string fit = slurpFile("synthetic_sweep/analysis_lambda0.json");
  INFO(fit);
  // Isolated grains only: no droplets, so no lambda_0 and no fit, and the message says so.
  CHECK(fit.find("\"runs_fitted\": 0") != std::string::npos);
  CHECK(fit.find("\"s_N_per_m2\": null") != std::string::npos);
  CHECK(slurpFile("synthetic_sweep.err").find("no fit") != std::string::npos);

  // The sweep's directory itself stands for its finished runs, as its sweep.csv lists them.
  std::filesystem::remove("synthetic_sweep/analysis_lambda0.json");
  std::ofstream("synthetic_sweep/sweep.csv") << "directory,material.cohesion_force,status\n"
                                                "a,\"100 nN\",done\nb,200 nN,done\nc,300 nN,not run\n";
  REQUIRE(gd::test::graindrop("analyze synthetic_sweep --no-plots --transient 0 2> synthetic_sweep.err") ==
          0);
  const std::string both = slurpFile("synthetic_sweep/analysis_lambda0.json");
  INFO(both);
  CHECK(both.find("\"synthetic_sweep/a\"") != std::string::npos);
  CHECK(both.find("\"synthetic_sweep/b\"") != std::string::npos);
  CHECK(both.find("synthetic_sweep/c") == std::string::npos);
}

TEST_CASE("analyze plots a run whose observables are undefined, and refuses depths and counts out of range",
          "[analysis][cli]") {
  // Isolated grains only: C_0 and the free-fall fit's neighbourhood are null in analysis.json, which the
  // plot titles once took as numbers (a TypeError, and no figures).
  std::filesystem::remove_all("synthetic_isolated");
  writeSyntheticRun(
      "synthetic_isolated", [](double) { return 0.0; }, 0.0);
  REQUIRE(gd::test::graindrop("analyze synthetic_isolated --transient 0 2> synthetic_isolated.err") == 0);
  const std::string err = slurpFile("synthetic_isolated.err");
  INFO(err);
  CHECK(err.find("Traceback") == std::string::npos);
  if (std::system("/usr/bin/python3 -c 'import matplotlib' 2> /dev/null") == 0) {
    CHECK(err.find("warning") == std::string::npos);
    CHECK(std::filesystem::exists("synthetic_isolated/analysis/fig6_contacts_networks.png"));
  } else {
    CHECK(err.find("need python3-matplotlib") != std::string::npos);
  }
  // Without matplotlib (-S: no site packages) the script says which package, with the code analyze reads.
  const std::string script = std::string(GRAINDROP_SOURCE_DIR) + "/scripts/plot_analysis.py";
  const int code = std::system(
      ("/usr/bin/python3 -S " + script + " synthetic_isolated/analysis 2> synthetic_isolated_nompl.err")
          .c_str());
  CHECK(WEXITSTATUS(code) == 3);
  CHECK(slurpFile("synthetic_isolated_nompl.err").find("python3-matplotlib is not installed") !=
        std::string::npos);
  // Usage errors: exit 2 and the option named.
  for (const auto& [option, message] :
       {std::pair<std::string, std::string>{"--transient -1", "must be at least 0"},
        {"--saturation-depth 0", "must be above 0"},
        {"--droplet-depth -0.1", "must be above 0"},
        {"--droplet-minimum 0", "must be at least 1"},
        {"--skip-droplets -1", "must be at least 0"}}) {
    INFO(option);
    CHECK(gd::test::graindrop("analyze synthetic_isolated --no-plots " + option +
                              " 2> synthetic_isolated.err") == 2);
    const std::string usage = slurpFile("synthetic_isolated.err");
    CHECK(usage.find(option.substr(0, option.find(' ')) + ": " + message) != std::string::npos);
  }
}

TEST_CASE("analyze says in one line that a snapshots.h5 is not HDF5", "[analysis][cli]") {
  std::filesystem::create_directories("junk_snapshots");
  std::ofstream("junk_snapshots/snapshots.h5") << "not HDF5\n";
  CHECK(gd::test::graindrop("analyze junk_snapshots --no-plots 2> junk_snapshots.err") == 1);
  // Ours alone: HDF5's own diagnostic stack (ten lines) is switched off.
  CHECK(gd::test::slurpFile("junk_snapshots.err") ==
        "graindrop: error: junk_snapshots/snapshots.h5: not an HDF5 file\n");
}

TEST_CASE("analyze refuses a run without a hopper, and one whose hopper did not open", "[analysis][cli]") {
  writeSyntheticRun(
      "synthetic_nohopper", [](double) { return 0.0; }, 0.0);
  std::ofstream("synthetic_nohopper/summary.json") << "{\n  \"steps\": 10\n}\n";
  CHECK(gd::test::graindrop("analyze synthetic_nohopper --no-plots 2> synthetic_nohopper.err") == 1);
  CHECK(slurpFile("synthetic_nohopper.err").find("synthetic_nohopper: not a hopper run") !=
        std::string::npos);
  CHECK_FALSE(std::filesystem::exists("synthetic_nohopper/analysis"));
  writeSyntheticRun(
      "synthetic_plugged", [](double) { return 0.0; }, 0.0);
  std::ofstream("synthetic_plugged/summary.json") << "{\n  \"hopper\": {\n    \"opened_at_s\": null,\n"
                                                     "    \"aperture_velocity_vz0_m_per_s\": null\n  }\n}\n";
  CHECK(gd::test::graindrop("analyze synthetic_plugged --no-plots 2> synthetic_plugged.err") == 1);
  CHECK(slurpFile("synthetic_plugged.err").find("the hopper did not open in this run") != std::string::npos);
  // Among several runs, the one without a stream is said and left out; the others are analysed.
  writeSyntheticRun(
      "synthetic_good", [](double) { return 0.5; }, 0.0);
  CHECK(gd::test::graindrop("analyze synthetic_good synthetic_plugged --no-plots --transient 0 2> "
                            "synthetic_two.err") == 1);
  CHECK(slurpFile("synthetic_two.err")
            .find("did not open in this run (hopper.opened_at_s is null): no stream "
                  "to analyse (left out)") != std::string::npos);
  CHECK(std::filesystem::exists("synthetic_good/analysis/analysis.json"));
  CHECK_FALSE(std::filesystem::exists("synthetic_plugged/analysis"));
  std::filesystem::remove("synthetic_plugged/summary.json");
  CHECK(gd::test::graindrop("analyze synthetic_plugged --no-plots 2> synthetic_plugged.err") == 1);
  CHECK(slurpFile("synthetic_plugged.err").find("no summary.json") != std::string::npos);
}
