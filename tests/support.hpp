// Helpers shared by the tests: small worlds written inline, and measurements taken from grain states only
// (never from the engine's internal contact state), so that each test checks physics against theory.
#pragma once

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <optional>
#include <string>
#include <vector>

#include "solver/world.hpp"

namespace gd::test {

constexpr double kDiameter = 200e-6;  // m, the paper's larger grains
constexpr double kDensity = 2500.0;   // kg/m^3

inline double grainMass(double diameter = kDiameter) {
  return kDensity * kPi / 6.0 * diameter * diameter * diameter;
}

// Grain-grain settings of the paper (k_n = k_t = 500 N/m), no gravity, no friction, no cohesion.
WorldSettings collisionSettings(double restitution, Integrator integrator = Integrator::Verlet);

// The damping ratio of the spring-dashpot whose restitution is e: zeta = -ln e / (pi^2 + ln^2 e)^(1/2)
// (header-only, as planeRebound).
inline double dampingRatio(double restitution) {
  return -std::log(restitution) / std::hypot(kPi, std::log(restitution));
}

// The analytic contact time of the linear spring-dashpot, s: t_c = pi / (omega_0 (1 - zeta^2)^(1/2)),
// omega_0 = (k_n / m_eff)^(1/2).
inline double contactTime(double restitution, double normalStiffness, double effectiveMass) {
  const double zeta = dampingRatio(restitution);
  return kPi / (std::sqrt(normalStiffness / effectiveMass) * std::sqrt(1.0 - zeta * zeta));
}

// The tangential contact's bound on dt (s) in closed form where strong damping sets it (verlet, k_t = k_n,
// gamma_t = gamma_n): a = 3.5 c_t dt / m_eff = 0.5, twice the feedback at the single contact's a = 1, with
// c_t = gamma_n m_eff, gamma_n = 2 zeta (k_n / m_eff)^(1/2), zeta = -ln e / (pi^2 + ln^2 e)^(1/2). The
// engine's bisection meets it to the growth it tolerates (1e-4 a step).
inline double dampedTangentialBound(double restitution, double normalStiffness, double effectiveMass) {
  return 0.5 / (3.5 * 2.0 * dampingRatio(restitution) * std::sqrt(normalStiffness / effectiveMass));
}

// A sphere of radius r meeting the plane z = 0 with velocity v and spin w, its surface `gap` (m) above it at
// the start, followed to 3 t_c (s): its velocity and spin after the bounce. Header-only, so that
// bench/oblique, which links the engine alone, runs the same impacts.
struct PlaneRebound {
  Vec3 velocity, spin;
};
inline PlaneRebound planeRebound(const WorldSettings& s, double r, const Vec3& v, const Vec3& w, double gap,
                                 double tc) {
  World world(s);
  world.addWall(planeWall({0, 0, 0}, {0, 0, 1}));
  world.addGrain({0, 0, r + gap}, r, v, w);
  while (world.time() < 3.0 * tc)
    world.step();
  return {world.grains().velocity[0], world.grains().angularVelocity[0]};
}

// The largest errors of planeRebound's bounce with velocity (v_t, 0, -v_n) and no spin against the expected
// v_x and w_y, over four onset phases within the step (the surface 0.1, 0.35, 0.6 and 0.85 of v_n dt above
// the plane at the start: it touches in the first step): of v_x and of r w_y, each over v_t.
struct PhasedErrors {
  double vx = 0.0, spin = 0.0;
};
inline PhasedErrors phasedPlaneErrors(const WorldSettings& s, double r, double vt, double vn,
                                      double expectedVx, double expectedWy, double tc) {
  PhasedErrors out;
  for (int phase = 0; phase < 4; ++phase) {
    const PlaneRebound b = planeRebound(s, r, {vt, 0, -vn}, {}, (0.1 + 0.25 * phase) * vn * s.dt, tc);
    out.vx = std::max(out.vx, std::fabs(b.velocity.x - expectedVx) / vt);
    out.spin = std::max(out.spin, std::fabs(b.spin.y - expectedWy) * r / vt);
  }
  return out;
}

struct HeadOn {
  double restitution = 0.0;     // normal relative speed after / before
  double contactTime = 0.0;     // s, between the interpolated crossings of delta = 0
  double peakOverlap = 0.0;     // m
  bool separated = false;       // the grains left each other's cohesive shell for good
  bool captured = false;        // they came back into contact after the first rebound
  double finalSpeed = 0.0;      // m/s, relative normal speed at the end (positive: separating)
  std::size_t flying = 0;       // most grains whose skin reference was a free-fall path, over the run
  double momentumChange = 0.0;  // kg m/s, |total momentum after - before| (grain-grain)
  // Against a wall: the grain's momentum gained along the line of centres, and the wall's impulse from the
  // grain along it (World::wallImpulse), kg m/s; opposite once the contact is over.
  double grainMomentumGained = 0.0, wallImpulseAlong = 0.0;
};

struct HeadOnSetup {
  WorldSettings settings;
  double speed = 0.1;         // m/s, relative approach speed
  bool againstWall = false;   // grain against a plane instead of two grains
  Vec3 origin{0, 0, 0};       // where the collision happens
  Vec3 direction{1, 0, 0};    // line of centres
  double phase = 0.37;        // where within a step the contact begins (fraction)
  double approachSteps = 10;  // steps from the start to the contact
  double duration = 0.0;      // s; 0: until well separated (or 400 contact times)
  double secondRadius = 0.0;  // m, of the second grain (grain-grain); 0: kDiameter / 2, as the first
  // With againstWall: the wall met instead of the plane through `origin` normal to `direction` (its surface
  // must be that plane near the contact, e.g. a flat triangle mesh).
  std::optional<WallGeometry> wall;
};

// A head-on collision (two grains approaching along `direction`, or one grain onto a plane wall).
HeadOn headOn(const HeadOnSetup& setup);

// m_eff of the setup's collision, kg: m against a wall, m_i m_j / (m_i + m_j) between grains.
double effectiveMass(const HeadOnSetup& setup);

// Kinetic energy (translation and rotation), J.
double kineticEnergy(const Grains& g);

// measured <= limit, for a hard case's pass criterion. With GRAINDROP_MARGINS=FILE in the environment it also
// appends {"case", "criterion", "measured", "limit"} as a JSON line to FILE, for the report of
// bench/speed_vs_error/run.py (the margin of every hard case).
bool withinLimit(const std::string& hardCase, const std::string& criterion, double measured, double limit);

// The whole text of a file ("" if it cannot be read).
std::string slurpFile(const std::string& path);

// The number after the first `"key": ` in a JSON text (summary.json's flat fields); fails the test if absent.
double jsonNumber(const std::string& json, const std::string& key);

// Runs the built command line, `graindrop ARGS`, through the shell (ARGS may redirect); its exit code, or -1
// if it did not exit.
int graindrop(const std::string& args);

// A CSV file's lines, each split into its cells at the commas outside double quotes (the quotes stay in the
// cells, so that joinCells gives the line back); the header is the first. Empty if the file cannot be read.
using CsvRow = std::vector<std::string>;
std::vector<CsvRow> csvRows(const std::string& path);
std::string joinCells(const CsvRow& cells, std::size_t first = 0);  // cells from `first` on, comma-joined

}  // namespace gd::test
