#include "support.hpp"

#include <sys/wait.h>

#include <catch2/catch.hpp>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <fstream>
#include <sstream>

namespace gd::test {

WorldSettings collisionSettings(double restitution, Integrator integrator) {
  WorldSettings s;
  s.grainContacts.normalStiffness = 500.0;
  s.grainContacts.tangentialStiffness = 500.0;
  s.grainContacts.restitution = restitution;
  s.grainContacts.friction = 0.0;
  s.grainContacts.cohesionForce = 0.0;
  s.grainContacts.cohesionRange = 100e-9;
  s.wallContacts = s.grainContacts;
  s.density = kDensity;
  s.gravity = {0, 0, 0};
  s.integrator = integrator;
  s.threads = 1;
  return s;
}

double kineticEnergy(const Grains& g) {
  double e = 0.0;
  for (std::size_t i = 0; i < g.size(); ++i)
    e += 0.5 * g.mass[i] * norm2(g.velocity[i]) + 0.5 / g.inverseInertia[i] * norm2(g.angularVelocity[i]);
  return e;
}

bool withinLimit(const std::string& hardCase, const std::string& criterion, double measured, double limit) {
  if (const char* path = std::getenv("GRAINDROP_MARGINS")) {
    auto quoted = [](const std::string& text) {
      std::string q = "\"";
      for (char c : text)
        q += c == '"' ? std::string("\\\"") : std::string(1, c);
      return q + "\"";
    };
    if (FILE* f = std::fopen(path, "a")) {
      std::fprintf(f, "{\"case\": %s, \"criterion\": %s, \"measured\": %.17g, \"limit\": %.17g}\n",
                   quoted(hardCase).c_str(), quoted(criterion).c_str(), measured, limit);
      std::fclose(f);
    }
  }
  return measured <= limit;
}

namespace {

// The second grain's radius, m: the setup's, else the first's.
double secondRadius(const HeadOnSetup& in) {
  return in.secondRadius > 0 ? in.secondRadius : 0.5 * kDiameter;
}

}  // namespace

double effectiveMass(const HeadOnSetup& in) {
  const double m = grainMass(), mb = grainMass(2 * secondRadius(in));
  return in.againstWall ? m : m * mb / (m + mb);
}

HeadOn headOn(const HeadOnSetup& in) {
  WorldSettings s = in.settings;
  const double r = 0.5 * kDiameter, m = grainMass();
  const double rb = secondRadius(in), mb = grainMass(2 * rb);
  const InteractionParameters& law = in.againstWall ? s.wallContacts : s.grainContacts;
  const double tc = law.contactTime(effectiveMass(in));
  if (s.dt <= 0) s.dt = tc / 50.0;
  const Vec3 n = in.direction * (1.0 / norm(in.direction));
  World w(s);
  // Start the gap so that the surfaces meet `phase` of a step after step `approachSteps`.
  const double gap = in.speed * s.dt * (in.approachSteps + in.phase);
  std::uint32_t a = 0, b = 1;
  if (in.againstWall) {
    w.addWall(in.wall ? *in.wall : planeWall(in.origin, n));
    w.addGrain(in.origin + n * (r + gap), r, n * (-in.speed));
  } else {
    w.addGrain(in.origin, r, n * (0.5 * in.speed));
    w.addGrain(in.origin + n * (r + rb + gap), rb, n * (-0.5 * in.speed));
  }
  auto momentum = [&](const Grains& g) { return g.velocity[a] * m + g.velocity[b] * mb; };
  const Vec3 momentumBefore = in.againstWall ? Vec3{} : momentum(w.grains());
  auto separation = [&](const Grains& g) {
    // Normal gap between the surfaces (negative: overlap) and the separation speed.
    if (in.againstWall) return std::make_pair(dot(g.position[0] - in.origin, n) - r, dot(g.velocity[0], n));
    return std::make_pair(dot(g.position[b] - g.position[a], n) - r - rb,
                          dot(g.velocity[b] - g.velocity[a], n));
  };
  HeadOn out;
  auto [gapPrev, speedPrev] = separation(w.grains());
  const double before = -speedPrev;
  double tIn = -1, tOut = -1;
  const double shell = law.hasCohesion() ? law.cohesionRange : 0.0;
  const std::uint64_t maxSteps =
      in.duration > 0 ? std::uint64_t(in.duration / s.dt) : std::uint64_t(400.0 * tc / s.dt) + 1000;
  std::uint64_t quietSteps = 0;
  int contacts = 0;
  for (std::uint64_t k = 0; k < maxSteps; ++k) {
    w.step();
    out.flying = std::max(out.flying, w.grainsInFlight());
    auto [gapNow, speedNow] = separation(w.grains());
    out.peakOverlap = std::max(out.peakOverlap, -gapNow);
    const double t = w.time();
    if (gapPrev > 0 && gapNow <= 0) {
      ++contacts;
      if (tIn < 0) tIn = t - s.dt * gapNow / (gapNow - gapPrev);
    }
    if (gapPrev < 0 && gapNow >= 0 && tIn >= 0 && tOut < 0) tOut = t - s.dt * gapNow / (gapNow - gapPrev);
    gapPrev = gapNow;
    speedPrev = speedNow;
    if (contacts >= 2 && in.duration <= 0) {
      out.captured = true;
      break;
    }
    // Done once outside the shell and moving apart (no force acts any more).
    quietSteps = (gapNow > shell && speedNow > 0) ? quietSteps + 1 : 0;
    if (in.duration <= 0 && quietSteps > 5) break;
  }
  out.separated = gapPrev > shell && speedPrev > 0;
  out.finalSpeed = speedPrev;
  out.restitution = speedPrev / before;
  out.contactTime = (tIn >= 0 && tOut >= 0) ? tOut - tIn : 0.0;
  if (!in.againstWall) out.momentumChange = norm(momentum(w.grains()) - momentumBefore);
  if (in.againstWall) {
    out.grainMomentumGained = m * (speedPrev + before);
    out.wallImpulseAlong = dot(w.wallImpulse(0), n);
  }
  return out;
}

std::string slurpFile(const std::string& path) {
  std::ifstream in(path);
  std::stringstream s;
  s << in.rdbuf();
  return s.str();
}

double jsonNumber(const std::string& json, const std::string& key) {
  const std::string field = "\"" + key + "\": ";
  const std::size_t at = json.find(field);
  INFO("no " << field << " in the JSON");
  REQUIRE(at != std::string::npos);
  return std::stod(json.substr(at + field.size(), 32));
}

int graindrop(const std::string& args) {
  const int status = std::system((std::string(GRAINDROP_BINARY) + " " + args).c_str());
  return WIFEXITED(status) ? WEXITSTATUS(status) : -1;
}

std::vector<CsvRow> csvRows(const std::string& path) {
  std::istringstream in(slurpFile(path));
  std::vector<CsvRow> rows;
  std::string line;
  while (std::getline(in, line)) {
    CsvRow cells(1);
    bool quoted = false;
    for (const char ch : line)
      if (ch == '"')
        quoted = !quoted, cells.back() += ch;
      else if (ch == ',' && !quoted)
        cells.emplace_back();
      else
        cells.back() += ch;
    rows.push_back(std::move(cells));
  }
  return rows;
}

std::string joinCells(const CsvRow& cells, std::size_t first) {
  std::string line;
  for (std::size_t k = first; k < cells.size(); ++k)
    line += (k > first ? "," : "") + cells[k];
  return line;
}

}  // namespace gd::test
