// Binary collisions against the analytic linear spring-dashpot (paper Appendix, Silbert et al. 2001):
// e = exp(-pi gamma_n / sqrt(4 k_n/m_eff - gamma_n^2)) and t_c = pi / sqrt(k_n/m_eff - gamma_n^2/4).
#include <catch2/catch.hpp>
#include <cmath>

#include "support.hpp"

using namespace gd;
using namespace gd::test;

TEST_CASE("head-on restitution and contact time match the analytic spring-dashpot", "[collision][analytic]") {
  const bool wall = GENERATE(false, true);
  const double e = GENERATE(0.04, 0.4, 0.61, 0.88, 1.0);
  for (double phase : {0.13, 0.5, 0.87}) {
    HeadOnSetup setup;
    setup.settings = collisionSettings(e);
    setup.againstWall = wall;
    setup.phase = phase;
    const double meff = wall ? grainMass() : 0.5 * grainMass();
    const double tc = setup.settings.grainContacts.contactTime(meff);
    setup.settings.dt = tc / 50.0;
    const HeadOn h = headOn(setup);
    INFO((wall ? "grain-wall" : "grain-grain")
         << ", e = " << e << ", phase " << phase << ": measured e = " << h.restitution
         << ", t_c = " << h.contactTime << " s (analytic " << tc << " s)");
    const std::string name = std::string("head-on, ") + (wall ? "grain-wall" : "grain-grain") +
                             ", e = " + std::to_string(e).substr(0, 4) + ", dt = t_c/50";
    CHECK(withinLimit(name, "|e_measured / e - 1|", std::fabs(h.restitution / e - 1.0), 0.005));
    CHECK(withinLimit(name, "|t_c measured / t_c - 1|", std::fabs(h.contactTime / tc - 1.0), 0.005));
    // The wall takes the opposite of the momentum it gives the grain (its forces and event impulses).
    if (wall) CHECK(-h.wallImpulseAlong == Approx(h.grainMomentumGained).epsilon(1e-12));
  }
}

TEST_CASE("grains in flight meet at 2 m/s from ten skins apart: restitution and contact time analytic",
          "[collision][analytic][broadphase]") {
  // At 1 m/s each, faster than skin/skin_time, the grains take straight free-fall paths (no gravity here) as
  // skin references: the pair, 400 um apart at the start, must be a candidate from their relative motion
  // alone, and the contact resolved from its first step.
  const bool wall = GENERATE(false, true);
  const double e = GENERATE(0.61, 1.0);
  HeadOnSetup setup;
  setup.settings = collisionSettings(e);
  setup.againstWall = wall;
  setup.speed = 2.0;
  const double meff = wall ? grainMass() : 0.5 * grainMass();
  const double tc = setup.settings.grainContacts.contactTime(meff);
  setup.settings.dt = tc / 50.0;
  setup.approachSteps = 10.0 * 40e-6 / (setup.speed * setup.settings.dt);  // ten default skins (0.2 d)
  const HeadOn h = headOn(setup);
  INFO((wall ? "grain-wall" : "grain-grain")
       << ", e = " << e << ": measured e = " << h.restitution << ", t_c = " << h.contactTime
       << " s (analytic " << tc << " s), grains in flight " << h.flying);
  CHECK(h.flying == (wall ? 1u : 2u));
  CHECK(std::fabs(h.restitution / e - 1.0) < 0.005);
  CHECK(std::fabs(h.contactTime / tc - 1.0) < 0.005);
}

namespace {

double restitutionError(Integrator scheme, double e, double dtOverTc) {
  HeadOnSetup setup;
  setup.settings = collisionSettings(e, scheme);
  const double tc = setup.settings.grainContacts.contactTime(0.5 * grainMass());
  setup.settings.dt = tc * dtOverTc;
  setup.phase = 0.37;  // the same place within a step at every dt: the error is then a smooth function of dt
  return std::fabs(headOn(setup).restitution / e - 1.0);
}

}  // namespace

TEST_CASE("restitution error falls at the order each integrator promises", "[collision][convergence]") {
  struct Case {
    Integrator scheme;
    double order;  // promised
  };
  for (Case c : {Case{Integrator::Verlet, 2.0}, Case{Integrator::VerletHalfStep, 1.0}}) {
    for (double e : {0.4, 0.88}) {
      const double e1 = restitutionError(c.scheme, e, 1.0 / 40), e2 = restitutionError(c.scheme, e, 1.0 / 80),
                   e3 = restitutionError(c.scheme, e, 1.0 / 160);
      const double p1 = std::log2(e1 / e2), p2 = std::log2(e2 / e3);
      INFO(integratorName(c.scheme) << ", e = " << e << ": errors " << e1 << ", " << e2 << ", " << e3
                                    << "; observed orders " << p1 << ", " << p2);
      if (c.order == 2.0) {
        CHECK(p1 > 1.8);
        CHECK(p2 > 1.8);
      } else {
        CHECK(p1 > 0.8);
        CHECK(p1 < 1.3);
        CHECK(p2 > 0.8);
        CHECK(p2 < 1.3);
      }
    }
  }
}

TEST_CASE("a collision at z = -0.2 m gives the same restitution as at the origin", "[collision][precision]") {
  for (double e : {0.4, 0.88}) {
    HeadOnSetup near, far;
    near.settings = far.settings = collisionSettings(e);
    near.direction = far.direction = {0, 0, 1};
    far.origin = {0.0, 0.0, -0.2};
    const HeadOn a = headOn(near), b = headOn(far);
    INFO("e = " << e << ": at the origin " << a.restitution << ", at z = -0.2 m " << b.restitution);
    CHECK(std::fabs(a.restitution - b.restitution) < 1e-9);
  }
}

TEST_CASE("grains of two sizes hitting a wall rebound with e and each its own contact time",
          "[collision][analytic]") {
  // Unequal grains take the kernels' general path (per-grain masses and radii). With c_n proportional to
  // sqrt(m_eff) the restitution is a material constant, and t_c = pi / sqrt(k_n/m - gamma_n^2/4) grows as
  // sqrt(m): against a wall, m_eff = m.
  const double e = GENERATE(0.4, 0.88);
  WorldSettings s = collisionSettings(e);
  const double r[2] = {0.5 * kDiameter, 0.8 * kDiameter};
  double tc[2];
  for (int k = 0; k < 2; ++k)
    tc[k] = s.wallContacts.contactTime(grainMass(2 * r[k]));
  s.dt = tc[0] / 50.0;
  World w(s);
  w.addWall(planeWall({0, 0, 0}, {0, 0, 1}));
  const double v = 0.1, gap = v * s.dt * 10.37;
  for (int k = 0; k < 2; ++k)
    w.addGrain({4e-3 * k, 0, r[k] + gap * (1 + k)}, r[k], {0, 0, -v});
  double gapPrev[2] = {gap, 2 * gap}, tIn[2] = {-1, -1}, tOut[2] = {-1, -1};
  for (int step = 0; step < 4000 && (tOut[0] < 0 || tOut[1] < 0); ++step) {
    w.step();
    for (int k = 0; k < 2; ++k) {
      const double now = w.grains().position[k].z - r[k], t = w.time();
      if (gapPrev[k] > 0 && now <= 0 && tIn[k] < 0) tIn[k] = t - s.dt * now / (now - gapPrev[k]);
      if (gapPrev[k] < 0 && now >= 0 && tIn[k] >= 0 && tOut[k] < 0)
        tOut[k] = t - s.dt * now / (now - gapPrev[k]);
      gapPrev[k] = now;
    }
  }
  for (int step = 0; step < 20; ++step)  // clear of the wall: no force acts
    w.step();
  for (int k = 0; k < 2; ++k) {
    const double measured = w.grains().velocity[k].z / v;
    INFO("grain of radius " << r[k] << " m, e = " << e << ": measured e = " << measured
                            << ", t_c = " << tOut[k] - tIn[k] << " s (analytic " << tc[k] << " s)");
    CHECK(std::fabs(measured / e - 1.0) < 0.005);
    CHECK(std::fabs((tOut[k] - tIn[k]) / tc[k] - 1.0) < 0.005);
  }
}

TEST_CASE("unequal grains meet head-on with e, the contact time of their m_eff, momentum kept",
          "[collision][analytic]") {
  // The kernels' general path for grain-grain pairs: per-grain radii and masses, c_n from the pair's
  // m_eff = m_i m_j / (m_i + m_j) (radii 100 and 60 um, a mass ratio of 4.6).
  const double e = GENERATE(0.04, 0.4, 0.88, 1.0);
  HeadOnSetup setup;
  setup.settings = collisionSettings(e);
  setup.secondRadius = 0.3 * kDiameter;
  const double meff = effectiveMass(setup), tc = setup.settings.grainContacts.contactTime(meff);
  setup.settings.dt = tc / 50.0;
  const HeadOn h = headOn(setup);
  INFO("e = " << e << ": measured e = " << h.restitution << ", t_c = " << h.contactTime << " s (analytic "
              << tc << " s), momentum change " << h.momentumChange << " kg m/s");
  CHECK(std::fabs(h.restitution / e - 1.0) < 0.005);
  CHECK(std::fabs(h.contactTime / tc - 1.0) < 0.005);
  CHECK(h.momentumChange < 1e-12 * grainMass() * setup.speed);
}
