// Hysteretic cohesion (paper Appendix): capture below a threshold speed and the rebound speed above it,
// against the independent one-dimensional reference of reference_normal_1d.hpp; a grain hanging under a
// cohesive ceiling at its static balance, once it has touched it.
#include <catch2/catch.hpp>
#include <cmath>

#include "reference_normal_1d.hpp"
#include "support.hpp"

using namespace gd;
using namespace gd::test;

namespace {

// Grain-grain (m_eff = m/2, or m_i m_j / (m_i + m_j) with a second radius), or a grain against a plane
// whose own cohesion, `[wall_material]`, is set (m_eff = m).
HeadOnSetup cohesiveCollision(double cohesionForce, double restitution, double speed,
                              bool againstWall = false, double secondRadius = 0.0) {
  HeadOnSetup setup;
  setup.settings = collisionSettings(restitution);
  InteractionParameters& law = againstWall ? setup.settings.wallContacts : setup.settings.grainContacts;
  law.cohesionForce = cohesionForce;
  law.cohesionRange = 100e-9;
  setup.speed = speed;
  setup.againstWall = againstWall;
  setup.secondRadius = secondRadius;
  setup.settings.dt = law.contactTime(effectiveMass(setup)) / 50.0;
  return setup;
}

// The engine's capture speed, by bisection on what the simulated collision does, and the rebound speeds at
// 1.2, 2 and 5 times it, against the 1-D reference with the collision's m_eff (the paper's closed forms
// reported beside). Returns the reference's capture speed, m/s.
double checkCaptureAndRebound(double force, double e, bool againstWall, double secondRadius = 0.0) {
  auto collision = [&](double speed) {
    return cohesiveCollision(force, e, speed, againstWall, secondRadius);
  };
  const double meff = effectiveMass(collision(1.0));
  const NormalContact1D reference{500.0, meff, e, force, 100e-9};
  const double threshold = reference.captureSpeed();
  double lo = 0.5 * threshold, hi = 2.0 * threshold;
  REQUIRE(headOn(collision(lo)).captured);
  REQUIRE(headOn(collision(hi)).separated);
  for (int k = 0; k < 24; ++k) {
    const double mid = 0.5 * (lo + hi);
    (headOn(collision(mid)).separated ? hi : lo) = mid;
  }
  const double measured = 0.5 * (lo + hi);
  InteractionParameters p;
  p.restitution = e;
  p.cohesionForce = force;
  p.cohesionRange = 100e-9;
  const double paper = p.paperCaptureSpeed(meff);
  INFO((againstWall ? "wall " : "") << "F_coh = " << force * 1e9 << " nN: capture speed " << measured
                                    << " m/s, reference " << threshold << " m/s, paper's closed form "
                                    << paper << " m/s (" << 100 * (paper / threshold - 1) << " %)");
  CHECK(std::fabs(measured / threshold - 1.0) < 0.01);
  for (double factor : {1.2, 2.0, 5.0}) {
    const double v = factor * threshold;
    const double expected = *reference.reboundSpeed(v);
    const HeadOn h = headOn(collision(v));
    INFO("impact at " << factor << " x threshold: rebound " << h.finalSpeed << " m/s, reference " << expected
                      << " m/s, paper's e_eff gives " << p.paperEffectiveRestitution(meff, v) * v << " m/s");
    CHECK(h.separated);
    CHECK(std::fabs(h.finalSpeed / expected - 1.0) < 0.01);
  }
  return threshold;
}

}  // namespace

TEST_CASE("cohesive pairs stick below the capture speed and rebound as the reference above it",
          "[cohesion][reference]") {
  checkCaptureAndRebound(GENERATE(100e-9, 1000e-9), 0.61, false);
}

TEST_CASE("unequal cohesive grains stick and rebound as the reference with their m_eff",
          "[cohesion][reference]") {
  // Radii 100 and 60 um: the kernels' general path, m_eff = m_i m_j / (m_i + m_j).
  checkCaptureAndRebound(GENERATE(100e-9, 1000e-9), 0.61, false, 0.3 * kDiameter);
}

TEST_CASE("a grain sticks to a cohesive wall below the capture speed and rebounds as the reference above it",
          "[cohesion][reference]") {
  // The wall's own F_coh (grain-wall cohesion, default 0) against the same 1-D reference with m_eff = m.
  const double force = GENERATE(100e-9, 1000e-9);
  const double e = 0.61;
  const double threshold = checkCaptureAndRebound(force, e, true);
  // Without the wall's own cohesion the grain-grain F_coh does not act on the wall: the plain restitution.
  HeadOnSetup plain = cohesiveCollision(force, e, 0.5 * threshold, true);
  plain.settings.wallContacts.cohesionForce = 0.0;
  plain.settings.grainContacts.cohesionForce = force;
  const HeadOn h = headOn(plain);
  CHECK(h.separated);
  CHECK(std::fabs(h.restitution / e - 1.0) < 0.005);
}

TEST_CASE("a grain hangs under a cohesive ceiling at (F_coh - m g) / k_n, once its surface has touched it",
          "[cohesion][walls][analytic]") {
  // F_coh = 1 uN, ten times the weight. Touching is an overlap delta > 0 at a step: placed with 1 nm of
  // overlap the grain settles to the static balance k_n delta = F_coh - m g; placed exactly at its radius
  // (delta = 0) it has not touched, and falls freely.
  const double m = grainMass(), r = 0.5 * kDiameter, g = 9.81, pull = 1e-6;
  WorldSettings s = collisionSettings(0.61);
  s.gravity = {0, 0, -g};
  s.wallContacts.cohesionForce = pull;
  s.wallContacts.cohesionRange = 100e-9;
  s.dt = s.grainContacts.contactTime(0.5 * m) / 50.0;
  for (const double overlap : {1e-9, 0.0}) {
    INFO("placed with an overlap of " << overlap << " m");
    World w(s);
    w.addWall(planeWall({0, 0, r}, {0, 0, -1}));
    w.addGrain({0, 0, overlap}, r);
    while (w.time() < 1e-2)
      w.step();
    const double z = w.grains().position[0].z;
    if (overlap > 0.0) {
      CHECK(z == Approx((pull - m * g) / s.wallContacts.normalStiffness).epsilon(1e-6));
      CHECK(std::fabs(w.grains().velocity[0].z) < 1e-9);
    } else {
      CHECK(w.grains().velocity[0].z == Approx(-g * w.time()).epsilon(1e-3));
    }
  }
}
