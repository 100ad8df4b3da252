// Numerical stability on hard cases (issue "Speed against error"): each with a stated pass criterion.
// (Elsewhere: e = 0.04 and e = 1 head-on collisions, test_collisions.cpp; the elastic gas's energy,
// test_energy.cpp; positions at z = -0.2 m, test_collisions.cpp; a fast impact on a thin plate,
// test_geometry.cpp; a dt above the limit and overlapping explicit grains, test_scene_errors.cpp.)
#include <catch2/catch.hpp>
#include <cmath>
#include <set>
#include <utility>

#include "support.hpp"

using namespace gd;
using namespace gd::test;

TEST_CASE(
    "the strongest cohesion of the paper (2000 nN): a dense packing stays bounded and never gains energy",
    "[hard][cohesion]") {
  // 5 x 5 x 5 grains, 50 nm apart (inside each other's shell... once touched), random velocities of 5 mm/s,
  // no gravity, no friction (so the energy is known from positions and velocities), e = 0.61.
  // Energy: kinetic + (k/2) delta^2 over overlaps + the cohesive potential -F_coh delta of every pair that
  // has touched and not yet left the shell (delta < 0: the gap). Hysteresis only ever removes energy: E(t)
  // may not exceed E(0) by more than the integrator's own fluctuation, bounded here by 1e-6 E(0).
  WorldSettings s = collisionSettings(0.61);
  const double F = 2000e-9, lc = 100e-9, r = 0.5 * kDiameter, m = grainMass();
  s.grainContacts.cohesionForce = F;
  s.grainContacts.cohesionRange = lc;
  s.dt = s.grainContacts.contactTime(0.5 * m) / 50.0;
  World w(s);
  std::uint64_t state = 21;
  auto u = [&] {
    state = state * 6364136223846793005ull + 1442695040888963407ull;
    return double(state >> 11) / 9007199254740992.0 - 0.5;
  };
  for (int k = 0; k < 125; ++k) {
    const Vec3 p{double(k % 5), double((k / 5) % 5), double(k / 25)};
    w.addGrain(p * (2 * r + 50e-9), r, Vec3{u(), u(), u()} * 0.01);
  }
  std::set<std::pair<std::uint64_t, std::uint64_t>> touched;  // the test's own hysteresis bookkeeping
  auto energy = [&] {
    const Grains& g = w.grains();
    double e = kineticEnergy(g);
    for (std::size_t i = 0; i < g.size(); ++i)
      for (std::size_t j = i + 1; j < g.size(); ++j) {
        const double delta = g.radius[i] + g.radius[j] - norm(g.position[i] - g.position[j]);
        const auto key = std::minmax(g.id[i], g.id[j]);
        if (delta > 0) touched.insert(key);
        if (delta < -lc) touched.erase(key);
        if (delta > 0) e += 0.5 * 500.0 * delta * delta;
        if (touched.count(key)) e += -F * delta;
      }
    return e;
  };
  const double e0 = energy();
  double worst = -1e300, maxSpeed = 0.0;
  for (int step = 0; step < 20000; ++step) {
    w.step();
    worst = std::max(worst, energy() - e0);
    for (const Vec3& v : w.grains().velocity)
      maxSpeed = std::max(maxSpeed, norm(v));
  }
  const double e1 = energy();
  INFO("E0 = " << e0 << " J, E(end) = " << e1 << " J, largest gain " << worst << " J, largest speed "
               << maxSpeed << " m/s, largest overlap " << w.tally().maxOverlapRatio << " d, "
               << touched.size() << " bonds");
  const std::string name = "F_coh = 2000 nN: dense cohesive packing, 2e4 steps";
  CHECK(withinLimit(name, "largest energy gain / |E_0|", worst / std::fabs(e0), 1e-6));
  CHECK(e1 < e0);                                                                    // it dissipated
  CHECK(withinLimit(name, "largest grain speed (m/s)", maxSpeed, 0.05));             // nothing was flung out
  CHECK(withinLimit(name, "largest overlap / d", w.tally().maxOverlapRatio, 1e-3));  // contacts stay resolved
  CHECK(touched.size() > 200);  // a cohesive cluster formed
}

namespace {

// A simple cubic stack of 6 x 6 x 8 grains resting on a floor inside a box, under gravity.
struct StaticBed {
  double kineticAt25 = 0.0, kineticEnd = 0.0, kineticPeak = 0.0, creep = 0.0;
};

// dt: s, or 0 for t_c/50.
StaticBed staticBed(double restitution, std::uint64_t steps, Integrator scheme = Integrator::Verlet,
                    double dt = 0.0) {
  WorldSettings s = collisionSettings(restitution, scheme);
  s.gravity = {0, 0, -9.81};
  s.grainContacts.friction = 0.5;
  s.wallContacts = s.grainContacts;
  const double r = 0.5 * kDiameter, m = grainMass();
  s.dt = dt > 0.0 ? dt : s.grainContacts.contactTime(0.5 * m) / 50.0;
  World w(s);
  const double side = 6 * kDiameter;
  w.addWall(planeWall({0, 0, 0}, {0, 0, 1}));
  w.addWall(planeWall({0, 0, 0}, {1, 0, 0}));
  w.addWall(planeWall({side, 0, 0}, {-1, 0, 0}));
  w.addWall(planeWall({0, 0, 0}, {0, 1, 0}));
  w.addWall(planeWall({0, side, 0}, {0, -1, 0}));
  for (int k = 0; k < 288; ++k)
    w.addGrain(Vec3{(k % 6) + 0.5, ((k / 6) % 6) + 0.5, (k / 36) + 0.5} * kDiameter, r);
  StaticBed out;
  std::vector<Vec3> half;
  for (std::uint64_t k = 1; k <= steps; ++k) {
    w.step();
    const double ke = kineticEnergy(w.grains());
    out.kineticPeak = std::max(out.kineticPeak, ke);
    if (k == steps / 4) out.kineticAt25 = ke;
    if (k == steps / 2) half = w.grains().position;
  }
  out.kineticEnd = kineticEnergy(w.grains());
  for (std::size_t i = 0; i < half.size(); ++i)
    out.creep = std::max(out.creep, norm(w.grains().position[i] - half[i]));
  return out;
}

}  // namespace

TEST_CASE("a static bed under gravity for 1e5 steps: the kinetic energy decays and nothing creeps",
          "[hard][bed]") {
  for (double e : {0.61, 0.04}) {
    const StaticBed b = staticBed(e, 100000);
    INFO("e = " << e << ": kinetic energy peak " << b.kineticPeak << " J, at 25 % " << b.kineticAt25
                << " J, at the end " << b.kineticEnd << " J; largest displacement over the last 50,000 steps "
                << b.creep << " m");
    // Settling under its own weight compresses each contact by m g / k ~ 0.2 nm per layer: the energy
    // involved is tiny and must die away, and over the second half nothing may move by even 1e-12 m (a
    // picometre).
    const std::string name =
        "static bed of 288 grains, 1e5 steps, e = " + std::string(e == 0.04 ? "0.04" : "0.61");
    CHECK(withinLimit(name, "final / peak kinetic energy", b.kineticEnd / b.kineticPeak, 1e-6));
    CHECK(b.kineticEnd <= std::max(b.kineticAt25, 1e-15 * b.kineticPeak));  // down to round-off, then stays
    CHECK(withinLimit(name, "largest displacement over the last 5e4 steps (m)", b.creep, 1e-12));
  }
}

TEST_CASE("at the tangential contact's bound on dt a frictional bed settles and a sphere ends rolling",
          "[hard][bed][friction]") {
  // The bound (contact/laws.hpp, tangentialBound) keeps one sticking contact's step map, with twice the
  // feedback, within a growth of 1e-4 a step. Beyond it this bed's sticking contacts chattered at the
  // Coulomb limit: e = 0.04 at t_c/10 flung grains 0.47 m, and e = 0.04 at t_c/30 or e = 0.2 at t_c/15 never
  // settled (kinetic energy held at 1e-15 to 1e-14 J, creep of 0.5 nm).
  const double m = grainMass(), r = 0.5 * kDiameter;
  auto bound = [&](const WorldSettings& s) {
    const double tc = s.grainContacts.contactTime(0.5 * m);
    return tangentialBound(s.grainContacts, s.wallContacts, m, true, true,
                           s.integrator == Integrator::VerletHalfStep, s.maxDtOverTc * tc)
        .dt;
  };
  for (const auto& [e, scheme] : {std::pair{0.04, Integrator::Verlet}, std::pair{0.2, Integrator::Verlet},
                                  std::pair{0.2, Integrator::VerletHalfStep}}) {
    WorldSettings s = collisionSettings(e, scheme);
    s.grainContacts.friction = 0.5;
    s.wallContacts = s.grainContacts;
    const double dt = bound(s), tc = s.grainContacts.contactTime(0.5 * m);
    const StaticBed b = staticBed(e, 100000, scheme, dt);
    const std::string name = "frictional static bed, e = " + std::string(e == 0.04 ? "0.04" : "0.2") + ", " +
                             integratorName(scheme) + " at the tangential contact's bound";
    INFO(name << " (dt = t_c/" << tc / dt << "): kinetic energy peak " << b.kineticPeak << " J, at 25 % "
              << b.kineticAt25 << " J, at the end " << b.kineticEnd
              << " J; largest displacement over the last 50,000 steps " << b.creep << " m");
    CHECK(tc / dt > (scheme == Integrator::Verlet ? 20.0 : 10.0));  // it binds
    CHECK(withinLimit(name, "final / peak kinetic energy", b.kineticEnd / b.kineticPeak, 1e-6));
    CHECK(withinLimit(name, "largest displacement over the last 5e4 steps (m)", b.creep, 1e-12));
  }
  // Weak damping (e = 0.99) and a stiff spring (k_t = 10 k_n, e = 0.61): a sphere set sliding at v_0 on a
  // plane ends rolling at 5/7 v_0 without slip (m r v + I w is kept about the contact point). Beyond the
  // bound (1.1 times the single contact's limit, about 2.2 times the bound) it kept a slip of 1.6e-5 and
  // 8.9e-6 m/s with the force flipping between +-mu F_n.
  for (const auto& [e, stiffness] : {std::pair{0.99, 500.0}, std::pair{0.61, 5000.0}}) {
    WorldSettings s = collisionSettings(e);
    s.gravity = {0, 0, -9.81};
    s.wallContacts.friction = s.grainContacts.friction = 0.5;
    s.wallContacts.tangentialStiffness = s.grainContacts.tangentialStiffness = stiffness;
    s.dt = bound(s);
    World w(s);
    w.addWall(planeWall({0, 0, 0}, {0, 0, 1}));
    w.addGrain({0, 0, r - m * 9.81 / 500.0}, r, {0.05, 0, 0});
    while (w.time() < 0.02)  // rolling from 2.9 ms on
      w.step();
    const double v = w.grains().velocity[0].x, slip = v - r * w.grains().angularVelocity[0].y;
    INFO("e = " << e << ", k_t = " << stiffness << " N/m, dt = t_c/"
                << s.grainContacts.contactTime(0.5 * m) / s.dt << ": v_x = " << v << " m/s, slip " << slip
                << " m/s");
    CHECK(s.dt < 0.06 * s.grainContacts.contactTime(0.5 * m));  // it binds
    CHECK(v == Approx(0.05 * 5.0 / 7.0).epsilon(1e-9));
    CHECK(std::fabs(slip) < 1e-12);
  }
}

TEST_CASE("a grain added to a stepping world that would put dt above t_c/10 is refused, and nothing is added",
          "[world]") {
  // createBullet checks the grains a world starts with; one added later may shorten t_c: the second grain
  // (the first pair, m_eff = m/2 where a lone grain's wall contact had m) or a lighter one.
  WorldSettings s = collisionSettings(0.61);
  const double m = grainMass(), r = 0.5 * kDiameter;
  s.dt = 0.09 * s.wallContacts.contactTime(m);  // within the lone grain's limit, 0.127 of the pair's t_c
  World lone(s);
  lone.addWall(planeWall({0, 0, 0}, {0, 0, 1}));
  lone.addGrain({0, 0, 1e-3}, r);
  lone.step();
  CHECK_THROWS_WITH(lone.addGrain({0, 0, 3e-3}, r), Catch::Contains("above the limit"));
  CHECK(lone.grains().size() == 1);
  CHECK_NOTHROW(lone.step());
  World empty(s);  // stepped without grains: its first grain is checked against its wall contact
  empty.addWall(planeWall({0, 0, 0}, {0, 0, 1}));
  empty.step();
  CHECK_THROWS_WITH(empty.addGrain({0, 0, 1e-3}, 0.5 * r), Catch::Contains("above the limit"));
  CHECK(empty.grains().size() == 0);
  CHECK_NOTHROW(empty.addGrain({0, 0, 1e-3}, r));
  s.dt = 0.05 * s.grainContacts.contactTime(0.5 * m);
  World pair(s);
  pair.addGrain({0, 0, 0}, r);
  pair.addGrain({0, 0, 1e-3}, r);
  pair.step();
  CHECK_THROWS_WITH(pair.addGrain({0, 0, 2e-3}, 0.25 * r), Catch::Contains("above the limit"));  // t_c / 8
  CHECK(pair.grains().size() == 2);
  CHECK_NOTHROW(pair.addGrain({0, 0, 2e-3}, 0.8 * r));  // 0.512 m: t_c 0.716 times, dt = 0.070 of it
  CHECK_NOTHROW(pair.addGrain({0, 0, 3e-3}, r));
  CHECK(pair.grains().size() == 4);
  CHECK_NOTHROW(pair.step());
}

TEST_CASE("a world's tangential bound counts the contacts its grains can form, and does not refuse a step",
          "[friction]") {
  // The bound needs the lightest grain's mass: a world that starts empty (a hopper rains its grains in) has
  // none. A lone grain has only its wall contact (m_eff = m), two grains also their pair (m/2). A dt above
  // the bound runs (only sticking contacts suffer; the scene warns of it): a head-on bounce is as exact.
  WorldSettings s = collisionSettings(0.04);
  s.wallContacts.friction = s.grainContacts.friction = 0.5;
  const double m = grainMass(), r = 0.5 * kDiameter;
  // Strong damping: the bound in closed form (a = 0.5, dampedTangentialBound).
  auto closedForm = [&](double meff) { return dampedTangentialBound(0.04, 500.0, meff); };
  s.dt = 1e-6;  // 3.1 times the bound for two 200 um grains
  World empty(s);
  empty.addWall(planeWall({0, 0, 0}, {0, 0, 1}));
  CHECK(std::isinf(empty.tangentialLimit().dt));
  CHECK_NOTHROW(empty.step());
  s.dt = 0.9 * closedForm(m);  // within the wall contact's bound, above the pair's (m/2: 1/sqrt 2 of it)
  World lone(s);
  lone.addWall(planeWall({0, 0, 0}, {0, 0, 1}));
  lone.addGrain({0, 0, 1.01 * r}, r, {0, 0, -0.01});
  CHECK(lone.tangentialLimit().dt == Approx(closedForm(m)).epsilon(2e-4));
  CHECK(lone.tangentialLimit().againstWall);
  CHECK(lone.contactTime() == Approx(s.wallContacts.contactTime(m)).epsilon(1e-12));
  World pair(s);
  pair.addWall(planeWall({0, 0, 0}, {0, 0, 1}));
  pair.addGrain({0, 0, 1.01 * r}, r, {0, 0, -0.01});
  pair.addGrain({0, 0, 1e-3}, r);
  CHECK(pair.tangentialLimit().dt == Approx(closedForm(0.5 * m)).epsilon(2e-4));
  CHECK_FALSE(pair.tangentialLimit().againstWall);
  CHECK(pair.contactTime() == Approx(s.grainContacts.contactTime(0.5 * m)).epsilon(1e-12));
  // Above the lone grain's bound too, its head-on bounce still rebounds with e (the tangential force is
  // zero throughout).
  s.dt = 1.5 * closedForm(m);
  World fast(s);
  fast.addWall(planeWall({0, 0, 0}, {0, 0, 1}));
  fast.addGrain({0, 0, 1.01 * r}, r, {0, 0, -0.01});
  while (fast.time() < 20.0 * s.wallContacts.contactTime(m))
    fast.step();
  INFO("dt = " << s.dt / fast.tangentialLimit().dt << " times the bound: rebound "
               << fast.grains().velocity[0].z << " m/s");
  CHECK(fast.tangentialLimit().dt < s.dt);
  CHECK(fast.grains().velocity[0].z == Approx(0.04 * 0.01).epsilon(5e-3));
  CHECK(fast.grains().angularVelocity[0].y == 0.0);
}

TEST_CASE("a collision 100 m from the origin gives the restitution of one at the origin",
          "[hard][precision]") {
  HeadOnSetup near, far;
  near.settings = far.settings = collisionSettings(0.61);
  far.origin = {100.0, -100.0, 100.0};
  const HeadOn a = headOn(near), b = headOn(far);
  INFO("at the origin " << a.restitution << ", 100 m away " << b.restitution);
  // Positions there have a resolution of 1.4e-14 m against overlaps of 3e-7 m.
  CHECK(withinLimit("a collision at (100, -100, 100) m, e = 0.61", "|e_far - e_origin|",
                    std::fabs(a.restitution - b.restitution), 1e-6));
}

TEST_CASE("heavy damping (e = 0.04) at the largest allowed dt, t_c/10, is stable with the right restitution",
          "[hard][damping]") {
  // An explicit dashpot is unstable once gamma_n dt > 2; as e -> 0 gamma_n approaches 2 (k_n/m_eff)^(1/2),
  // critical damping. Both schemes must stay stable; verlet's implicit dashpot also keeps the restitution.
  for (Integrator scheme : {Integrator::Verlet, Integrator::VerletHalfStep})
    for (bool wall : {false, true}) {
      double worst = 0.0, largestSpeed = 0.0;
      for (double phase : {0.05, 0.37, 0.71, 0.95}) {
        HeadOnSetup setup;
        setup.settings = collisionSettings(0.04, scheme);
        setup.againstWall = wall;
        setup.phase = phase;
        // The limit is set by the shortest contact, grain-grain (a grain-wall contact lasts sqrt(2) longer).
        setup.settings.dt = setup.settings.grainContacts.contactTime(0.5 * grainMass()) / 10.0;
        const HeadOn h = headOn(setup);
        worst = std::max(worst, std::fabs(h.restitution / 0.04 - 1.0));
        largestSpeed = std::max(largestSpeed, std::fabs(h.finalSpeed));
      }
      const std::string name = std::string("e = 0.04 at dt = t_c/10, ") + integratorName(scheme) + ", " +
                               (wall ? "grain-wall" : "grain-grain");
      INFO(name << ": largest restitution error " << worst << ", largest final speed " << largestSpeed
                << " m/s");
      CHECK(withinLimit(name, "final speed / impact speed (stable: < 1)", largestSpeed / 0.1, 1.0));
      // verlet promises the restitution within 5 % here; LAMMPS's scheme (explicit dashpot at the half step)
      // only stays stable, its rebound much too weak: |e/e - 1| <= 1 bounds it to [0, 2e].
      if (scheme == Integrator::Verlet)
        CHECK(withinLimit(name, "|e_measured / e - 1|", worst, 0.05));
      else
        CHECK(withinLimit(name, "|e_measured / e - 1| (bounded only: no accuracy promised)", worst, 1.0));
    }
}
