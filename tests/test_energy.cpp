// Energy conservation of an elastic (e = 1), frictionless dense gas in a box, without gravity.
//
// The bound. Between contacts a grain flies freely and velocity Verlet is exact. A contact is a linear
// spring switched on at delta = 0; with the event correction the discrete rebound differs from the elastic
// one by a relative error eps(dt) in the normal relative speed, so one collision changes the energy by at
// most 2 eps E_n, E_n <= the pair's kinetic energy of normal approach. Summed over the collisions C of the
// run, with E_n averaged over them, |E(T) - E(0)| <= 2 eps C <E_n> + (instantaneous term), and the
// instantaneous term (the shadow energy of the contacts active at T) is at most (w0 dt)^2/8 of the
// energy stored in them. The test measures eps from a head-on collision at the same dt (several phases,
// the largest value), counts C and <E_n> by brute force from sampled states, and checks the drift.
#include <catch2/catch.hpp>
#include <cmath>
#include <set>
#include <utility>

#include "support.hpp"

using namespace gd;
using namespace gd::test;

namespace {

double storedEnergy(const World& w, double stiffness, double L) {
  const Grains& g = w.grains();
  double e = 0.0;
  for (std::size_t i = 0; i < g.size(); ++i) {
    for (std::size_t j = i + 1; j < g.size(); ++j) {
      const double d = g.radius[i] + g.radius[j] - norm(g.position[i] - g.position[j]);
      if (d > 0) e += 0.5 * stiffness * d * d;
    }
    for (int k = 0; k < 3; ++k)
      for (double wall : {0.0, L}) {
        const double d = g.radius[i] - std::fabs(g.position[i][k] - wall);
        if (d > 0) e += 0.5 * stiffness * d * d;
      }
  }
  return e;
}

}  // namespace

TEST_CASE("an elastic frictionless gas conserves energy within the derived bound", "[energy][analytic]") {
  WorldSettings s = collisionSettings(1.0);
  const double m = grainMass(), r = 0.5 * kDiameter, k = 500.0;
  const double tc = s.grainContacts.contactTime(0.5 * m);
  s.dt = tc / 50.0;

  // The single-collision error eps at this dt, the largest over the phase of the onset within a step.
  double eps = 0.0;
  for (double phase : {0.05, 0.25, 0.5, 0.75, 0.95})
    for (bool wall : {false, true}) {
      HeadOnSetup h;
      h.settings = s;
      h.phase = phase;
      h.againstWall = wall;
      eps = std::max(eps, std::fabs(headOn(h).restitution - 1.0));
    }

  // 6 x 6 x 6 grains at packing fraction ~0.25 in a box of six elastic planes, random velocities.
  const double L = 1.53e-3;
  World w(s);
  for (int a = 0; a < 3; ++a) {
    Vec3 n{0, 0, 0};
    (&n.x)[a] = 1.0;
    w.addWall(planeWall({0, 0, 0}, n));
    w.addWall(planeWall(n * L, -n));
  }
  std::uint64_t state = 12345;
  auto uniform = [&] {
    state = state * 6364136223846793005ull + 1442695040888963407ull;
    return double(state >> 11) / 9007199254740992.0;
  };
  const double spacing = L / 6.0;
  for (int x = 0; x < 6; ++x)
    for (int y = 0; y < 6; ++y)
      for (int z = 0; z < 6; ++z) {
        const Vec3 p{(x + 0.5) * spacing, (y + 0.5) * spacing, (z + 0.5) * spacing};
        const Vec3 v{0.2 * uniform() - 0.1, 0.2 * uniform() - 0.1, 0.2 * uniform() - 0.1};
        w.addGrain(p, r, v);
      }
  const double e0 = kineticEnergy(w.grains()) + storedEnergy(w, k, L);

  // Run, sampling contacts every 20 steps (a contact lasts 50): count collisions and their normal energy.
  const std::uint64_t steps = 100000;
  std::set<std::pair<std::uint64_t, std::uint64_t>> touching;
  std::uint64_t collisions = 0;
  double normalEnergy = 0.0;
  for (std::uint64_t step = 0; step < steps; ++step) {
    w.step();
    if (step % 20) continue;
    const Grains& g = w.grains();
    std::set<std::pair<std::uint64_t, std::uint64_t>> now;
    for (std::size_t i = 0; i < g.size(); ++i)
      for (std::size_t j = i + 1; j < g.size(); ++j) {
        const Vec3 d = g.position[j] - g.position[i];
        if (norm2(d) >= 4 * r * r) continue;
        const auto key = std::minmax(g.id[i], g.id[j]);
        now.insert(key);
        if (!touching.count(key)) {
          ++collisions;
          const double un = dot(g.velocity[j] - g.velocity[i], d) / norm(d);
          normalEnergy += 0.25 * m * un * un;  // an upper bound: the approach speed only falls in contact
        }
      }
    touching = std::move(now);
  }
  const double e1 = kineticEnergy(w.grains()) + storedEnergy(w, k, L);
  const double w0dt = std::sqrt(k / (0.5 * m)) * s.dt;
  // Collisions of a sampled pair already in contact at its first sample have lost part of their approach
  // energy to the spring: count them with the whole stored energy bound (k delta^2/2 <= pair KE) instead.
  const double bound = 2.0 * eps * normalEnergy + 0.125 * w0dt * w0dt * storedEnergy(w, k, L) + 1e-15 * e0;
  INFO("E0 = " << e0 << " J, drift " << (e1 - e0) << " J (" << (e1 - e0) / e0 << " relative) over "
               << collisions << " collisions; single-collision eps = " << eps << "; bound " << bound << " J ("
               << bound / e0 << " relative)");
  CHECK(collisions > 2000);  // a dense gas: ~20 collisions per grain
  CHECK(withinLimit("e = 1: elastic gas of 216 grains, 1e5 steps at t_c/50", "|E_end - E_0| / derived bound",
                    std::fabs(e1 - e0) / bound, 1.0));
}
