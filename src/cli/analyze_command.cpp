#include "cli/analyze_command.hpp"

#include <spawn.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <sstream>
#include <vector>

#include "analysis/stream.hpp"
#include "contact/laws.hpp"
#include "core/data_directory.hpp"
#include "io/h5md.hpp"
#include "io/output.hpp"

extern char** environ;

namespace gd {

namespace {

std::string slurp(const std::string& path) {
  std::ifstream in(path);
  std::stringstream s;
  s << in.rdbuf();
  return s.str();
}

// The finished runs of a sweep's directory (its sweep.csv rows with status done), as run directories.
std::vector<std::string> sweepRuns(const std::string& dir) {
  std::ifstream in(dir + "/sweep.csv");
  std::string line;
  std::getline(in, line);
  const std::vector<std::string> header = csvCells(line);
  const auto status = std::find(header.begin(), header.end(), "status");
  if (header.empty() || header[0] != "directory" || status == header.end())
    throw std::runtime_error(dir + "/sweep.csv: not a sweep's index (directory, ..., status)");
  const std::size_t at = std::size_t(status - header.begin());
  std::vector<std::string> runs;
  while (std::getline(in, line)) {
    const std::vector<std::string> cells = csvCells(line);
    if (cells.size() > at && cells[at] == "done") runs.push_back(dir + "/" + cells[0]);
  }
  if (runs.empty()) throw std::runtime_error(dir + "/sweep.csv: no finished run to analyse");
  return runs;
}

// The number after "key": in our own summary.json (the keys read here are unique within it; the walls'
// vectors repeat x, y and z).
double jsonNumber(const std::string& json, const std::string& key, double fallback = NAN) {
  const auto at = json.find("\"" + key + "\":");
  if (at == std::string::npos) return fallback;
  const char* p = json.c_str() + at + key.size() + 3;
  char* end = nullptr;
  const double v = std::strtod(p, &end);
  return end == p ? fallback : v;
}

// Share of the measured intervals after the opening with no grain through the aperture (stream.csv).
double stalledFraction(const std::string& path, double after) {
  std::ifstream in(path);
  std::string line;
  std::getline(in, line);
  std::size_t intervals = 0, stalled = 0;
  while (std::getline(in, line)) {
    std::stringstream s(line);
    std::string f[6];
    for (auto& x : f)
      std::getline(s, x, ',');
    if (std::stod(f[0]) < after) continue;
    ++intervals;
    stalled += std::stod(f[4]) == 0.0;
  }
  return intervals ? double(stalled) / double(intervals) : 0.0;
}

std::string findPlotScript() {
#ifdef GRAINDROP_SOURCE_SCRIPTS
  const char* source = GRAINDROP_SOURCE_SCRIPTS;
#else
  const char* source = nullptr;
#endif
  const std::string d = findDataDirectory("GRAINDROP_SCRIPTS", "scripts", source, {"plot_analysis.py"});
  return d.empty() ? d : d + "/plot_analysis.py";
}

bool plot(const std::string& directory) {
  const std::string script = findPlotScript();
  if (script.empty()) {
    std::cerr << "graindrop: warning: plot_analysis.py not found: no plots\n";
    return false;
  }
  // Debian's interpreter, where python3-matplotlib lives, else the first python3 on PATH.
  const std::string python = access("/usr/bin/python3", X_OK) == 0 ? "/usr/bin/python3" : "python3";
  std::vector<std::string> args = {python, script, directory};
  std::vector<char*> argv;
  for (auto& a : args)
    argv.push_back(a.data());
  argv.push_back(nullptr);
  pid_t pid;
  if (posix_spawnp(&pid, python.c_str(), nullptr, nullptr, argv.data(), environ) != 0) {
    std::cerr << "graindrop: warning: cannot start " << python << ": no plots\n";
    return false;
  }
  int status = 0;
  waitpid(pid, &status, 0);
  if (WIFEXITED(status) && WEXITSTATUS(status) == 3) {  // the script's code for a missing matplotlib
    std::cerr << "graindrop: warning: no plots: they need python3-matplotlib (Debian package)\n";
    return false;
  }
  if (!WIFEXITED(status) || WEXITSTATUS(status) != 0) {
    std::cerr << "graindrop: warning: the plots failed (plot_analysis.py's messages above); the CSV and JSON "
                 "results are written\n";
    return false;
  }
  return true;
}

struct RunResult {
  double cohesionForce = NAN, lambda0 = NAN;
};

RunResult analyzeRun(const std::string& run, const AnalyzeOptions& o) {
  const std::string h5 = run + "/snapshots.h5";
  if (!std::filesystem::exists(h5))
    throw std::runtime_error(run + ": no snapshots.h5 (run the scene with [output] snapshots = true)");
  const auto t0 = std::chrono::steady_clock::now();
  H5mdReader reader(h5);
  const auto& par = reader.parameters();
  const std::string summary = slurp(run + "/summary.json");
  // The analysis measures the stream below a hopper's aperture, from its opening on.
  if (summary.empty()) throw std::runtime_error(run + ": no summary.json (or an empty one)");
  if (summary.find("\"hopper\":") == std::string::npos)
    throw std::runtime_error(run +
                             ": not a hopper run (summary.json has no \"hopper\"): the analysis measures "
                             "the stream below a hopper's aperture");
  const double opened = jsonNumber(summary, "opened_at_s");
  if (!std::isfinite(opened))
    throw std::runtime_error(run +
                             ": the hopper did not open in this run (hopper.opened_at_s is null): no "
                             "stream to analyse");
  auto parameter = [&](const char* key) {
    auto it = par.find(key);
    if (it == par.end()) throw std::runtime_error(h5 + ": no parameter " + key);
    return it->second;
  };
  StreamSettings s;
  s.diameter = parameter("diameter");
  s.cohesionRange = parameter("cohesion_range");
  s.gravity = std::fabs(parameter("gravity_z"));
  s.startTime = opened + o.transient;
  s.apertureVelocity = -jsonNumber(summary, "aperture_velocity_vz0_m_per_s");
  s.saturationDepth = o.saturationDepth;
  s.dropletDepth = o.dropletDepth;
  s.dropletMinimum = o.dropletMinimum;
  s.dropletSkip = o.dropletSkip;
  StreamAnalysis a(s);
  auto frameOf = [](const H5mdFrame& h) {
    Frame f;
    f.time = h.time, f.position = &h.position, f.velocity = &h.velocity, f.radius = &h.radius, f.id = &h.id;
    return f;
  };
  double slowest = 0.0;
  for (std::size_t k = 0; k < reader.frames(); ++k) {
    const H5mdFrame h = reader.frame(k);
    const auto f0 = std::chrono::steady_clock::now();
    a.add(frameOf(h));
    slowest = std::max(slowest, std::chrono::duration<double>(std::chrono::steady_clock::now() - f0).count());
  }
  if (a.droplets().size() >= 2)
    for (std::size_t k = 0; k < reader.frames(); ++k)
      a.trackDroplets(frameOf(reader.frame(k)));
  a.finish();

  const std::string dir = run + "/analysis";
  std::filesystem::create_directories(dir);
  std::ostringstream c;
  c.precision(10);
  const double c0 = a.contactZero();
  c << "depth_m,mean_contact_number,normalised_by_C0,samples\n";
  for (const ProfileBin& b : a.contactProfile())
    c << b.depth << ',' << b.mean << ',' << b.mean / c0 << ',' << b.samples << '\n';
  writeFileAtomically(dir + "/contact_profile.csv", c.str());
  std::ostringstream nw;
  nw.precision(10);
  nw << "depth_m,mean_network_size,samples\n";
  double peak = 0.0, deep = NAN;
  for (const ProfileBin& b : a.networkProfile()) {
    nw << b.depth << ',' << b.mean << ',' << b.samples << '\n';
    if (b.depth > 0 && b.samples >= 20) peak = std::max(peak, b.mean), deep = b.mean;
  }
  writeFileAtomically(dir + "/network_profile.csv", nw.str());
  std::ostringstream dv;
  dv.precision(10);
  const double dz = a.fitAxialNeighbourhood();
  dv << "depth_m,dv2_total_m2_s2,dv2_radial_m2_s2,dv2_axial_m2_s2,samples,axial_free_fall_fit_m2_s2\n";
  double vrel = NAN;
  for (const DeviationBin& b : a.deviationProfile()) {
    dv << b.depth << ',' << b.total << ',' << b.radial << ',' << b.axial << ',' << b.samples << ','
       << (std::isfinite(dz) && b.depth > 0
               ? StreamAnalysis::freeFallAxialDeviation(b.depth, dz, s.apertureVelocity, s.gravity)
               : NAN)
       << '\n';
    if (b.depth > 0 && b.depth < 1e-3 && std::isnan(vrel)) vrel = std::sqrt(b.total);
  }
  writeFileAtomically(dir + "/deviation_profile.csv", dv.str());
  std::ostringstream dr;
  dr.precision(10);
  dr << "time_s,grains,depth_m,height_m,width_m,aspect_ratio\n";
  for (const Droplet& d : a.droplets())
    dr << d.time << ',' << d.shape.grains << ',' << -d.shape.centre.z << ',' << d.shape.height << ','
       << d.shape.width << ',' << d.shape.height / d.shape.width << '\n';
  writeFileAtomically(dir + "/droplets.csv", dr.str());
  std::ostringstream sp, tr;
  sp.precision(10), tr.precision(10);
  sp << "pair,dz0_m,dv0_m_per_s,dvf_m_per_s\n";
  tr << "pair,t_s,dz_m,dv_m_per_s\n";
  double lambdaSum = 0.0;
  int lambdaCount = 0;
  for (std::size_t k = 0; k < a.pairs().size(); ++k) {
    const DropletPair& p = a.pairs()[k];
    sp << k << ',' << p.dz0 << ',' << p.dv0 << ',' << p.dvf << '\n';
    for (std::size_t i = 0; i < p.t.size(); ++i)
      tr << k << ',' << p.t[i] << ',' << p.dz[i] << ',' << p.dv[i] << '\n';
    if (std::isfinite(p.dz0)) lambdaSum += p.dz0, ++lambdaCount;
  }
  writeFileAtomically(dir + "/separations.csv", sp.str());
  writeFileAtomically(dir + "/separation_tracks.csv", tr.str());

  // Per-run numbers: capture speed and effective restitution (paper eqs. 4-5), the regime.
  const double m = parameter("density") * sphereVolume(s.diameter);
  InteractionParameters law;
  law.restitution = parameter("restitution"), law.cohesionForce = parameter("cohesion_force");
  law.cohesionRange = s.cohesionRange;
  const double F = law.cohesionForce, vcap = law.paperCaptureSpeed(0.5 * m);
  const double trend = a.contactTrend();
  const double stalled =
      std::filesystem::exists(run + "/stream.csv") ? stalledFraction(run + "/stream.csv", s.startTime) : 0.0;
  const std::string regime = streamRegime(trend, peak, deep, stalled);
  RunResult result{F, lambdaCount ? lambdaSum / lambdaCount : NAN};
  Json j;
  j.begin();
  j.field("frames_used", std::uint64_t(a.framesUsed())).field("from_time_s", s.startTime);
  j.field("contact_number_C0", c0).field("contact_trend_per_m", trend);
  j.field("saturation_network_size", a.saturationNetworkSize())
      .field("saturation_depth_m", s.saturationDepth);
  j.field("peak_network_size", peak).field("droplets", std::uint64_t(a.droplets().size()));
  j.field("droplet_pairs", std::uint64_t(a.pairs().size()));
  j.field("separation_slope_alpha_m_per_s", a.separationSlope());
  j.field("free_fall_gd_over_vz0_m_per_s", s.gravity * s.diameter / s.apertureVelocity);
  j.field("axial_fit_neighbourhood_dz_m", dz).field("lambda0_m", result.lambda0);
  j.field("capture_speed_m_per_s", vcap).field("relative_speed_at_aperture_m_per_s", vrel);
  j.field("effective_restitution", law.paperEffectiveRestitution(0.5 * m, vrel));
  j.field("stalled_fraction", stalled).field("regime", regime);
  j.field("seconds", std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count());
  j.field("slowest_snapshot_s", slowest);
  j.end();
  writeFileAtomically(dir + "/analysis.json", j.str());
  // The run's summary.json gets the same numbers under "analysis".
  std::string text = slurp(run + "/summary.json");
  if (!text.empty()) {
    const auto old = text.find(",\n  \"analysis\":");
    if (old != std::string::npos) text = text.substr(0, old) + "\n}\n";
    const auto close = text.rfind('}');
    std::string block = j.str();
    while (!block.empty() && (block.back() == '\n'))
      block.pop_back();
    std::string indented;
    for (char ch : block)
      indented += ch == '\n' ? std::string("\n  ") : std::string(1, ch);
    text = text.substr(0, close);
    while (!text.empty() && (text.back() == '\n' || text.back() == ' '))
      text.pop_back();
    text += ",\n  \"analysis\": " + indented + "\n}\n";
    writeFileAtomically(run + "/summary.json", text);
  }
  if (o.plots) plot(dir);
  std::cerr << "graindrop: " << run << ": " << a.framesUsed() << " snapshots, regime " << regime << ", "
            << a.droplets().size() << " droplets; results in " << dir << "/\n";
  return result;
}

}  // namespace

int analyzeCommand(const AnalyzeOptions& options) {
  // Run directories without trailing slashes ("renders/x/*/" from a shell), so that "next to the first run"
  // is its parent.
  AnalyzeOptions o = options;
  o.runs.clear();
  try {
    for (std::string run : options.runs) {
      while (run.size() > 1 && run.back() == '/')
        run.pop_back();
      // A sweep's directory stands for its finished runs.
      if (!std::filesystem::exists(run + "/snapshots.h5") && std::filesystem::exists(run + "/sweep.csv")) {
        const std::vector<std::string> runs = sweepRuns(run);
        o.runs.insert(o.runs.end(), runs.begin(), runs.end());
      } else {
        o.runs.push_back(run);
      }
    }
    // Of several runs, one that cannot be analysed (no stream, say) is said and left out of the fit; the
    // command then exits with 1 after the others.
    std::vector<double> forces, lambdas;
    std::vector<std::string> analysed;
    bool failed = false;
    for (const std::string& run : o.runs) {
      RunResult r;
      try {
        r = analyzeRun(run, o);
      } catch (const std::exception& e) {
        if (o.runs.size() == 1) throw;
        std::cerr << "graindrop: error: " << e.what() << " (left out)\n";
        failed = true;
        continue;
      }
      analysed.push_back(run);
      forces.push_back(r.cohesionForce);
      lambdas.push_back(r.lambda0);
    }
    o.runs = analysed;
    if (o.runs.size() > 1) {
      const double stress = fitDropletStress(forces, lambdas);
      std::size_t fitted = 0;  // the runs the fit can use: droplets (a lambda_0) and F_coh > 0
      for (std::size_t k = 0; k < forces.size(); ++k)
        fitted += std::isfinite(lambdas[k]) && forces[k] > 0.0 ? 1 : 0;
      Json j;
      j.begin();
      j.field("fit", "lambda0 = (F_coh / s)^(1/2)")
          .field("s_N_per_m2", stress)
          .field("s_nN_per_mm2", stress * 1e3)
          .field("runs_fitted", std::uint64_t(fitted));
      j.key("runs").begin();
      for (std::size_t k = 0; k < o.runs.size(); ++k)
        j.key(o.runs[k]).begin().field("cohesion_force_N", forces[k]).field("lambda0_m", lambdas[k]).end();
      j.end();
      j.end();
      const std::string path =
          (std::filesystem::path(o.runs[0]).parent_path() / "analysis_lambda0.json").string();
      writeFileAtomically(path, j.str());
      if (std::isfinite(stress))
        std::cerr << "graindrop: lambda0 = (F_coh/s)^(1/2) over " << fitted << " of " << o.runs.size()
                  << " runs: s = " << stress * 1e3 << " nN/mm^2 (" << path << ")\n";
      else
        std::cerr << "graindrop: lambda0 = (F_coh/s)^(1/2): no fit, no run has both droplets and F_coh > 0 ("
                  << path << ")\n";
    }
    if (failed) return 1;
  } catch (const std::exception& e) {
    std::cerr << "graindrop: error: " << e.what() << "\n";
    return 1;
  }
  return 0;
}

}  // namespace gd
