// Hysteretic cohesion (paper Appendix): capture below a threshold speed and the rebound speed above it,
// against the independent one-dimensional reference of reference_normal_1d.hpp.
#include <catch2/catch.hpp>
#include <cmath>

#include "reference_normal_1d.hpp"
#include "support.hpp"

using namespace gd;
using namespace gd::test;

namespace {

HeadOnSetup cohesiveCollision(double cohesionForce, double restitution, double speed) {
  HeadOnSetup setup;
  setup.settings = collisionSettings(restitution);
  setup.settings.grainContacts.cohesionForce = cohesionForce;
  setup.settings.grainContacts.cohesionRange = 100e-9;
  setup.settings.dt = setup.settings.grainContacts.contactTime(0.5 * grainMass()) / 50.0;
  setup.speed = speed;
  return setup;
}

}  // namespace

TEST_CASE("cohesive pairs stick below the capture speed and rebound as the reference above it",
          "[cohesion][reference]") {
  const double force = GENERATE(100e-9, 1000e-9);
  const double e = 0.61;
  const NormalContact1D reference{500.0, 0.5 * grainMass(), e, force, 100e-9};
  const double threshold = reference.captureSpeed();

  // The engine's threshold, by bisection on what the simulated pair does.
  double lo = 0.5 * threshold, hi = 2.0 * threshold;
  REQUIRE(headOn(cohesiveCollision(force, e, lo)).captured);
  REQUIRE(headOn(cohesiveCollision(force, e, hi)).separated);
  for (int k = 0; k < 24; ++k) {
    const double mid = 0.5 * (lo + hi);
    (headOn(cohesiveCollision(force, e, mid)).separated ? hi : lo) = mid;
  }
  const double measured = 0.5 * (lo + hi);
  InteractionParameters p;
  p.restitution = e;
  p.cohesionForce = force;
  p.cohesionRange = 100e-9;
  const double paper = p.paperCaptureSpeed(0.5 * grainMass());
  INFO("F_coh = " << force * 1e9 << " nN: capture speed " << measured << " m/s, reference " << threshold
                  << " m/s, paper's closed form " << paper << " m/s (" << 100 * (paper / threshold - 1) << " %)");
  CHECK(std::fabs(measured / threshold - 1.0) < 0.01);

  for (double factor : {1.2, 2.0, 5.0}) {
    const double v = factor * threshold;
    const double expected = *reference.reboundSpeed(v);
    const HeadOn h = headOn(cohesiveCollision(force, e, v));
    INFO("impact at " << factor << " x threshold: rebound " << h.finalSpeed << " m/s, reference " << expected
                      << " m/s, paper's e_eff gives " << p.paperEffectiveRestitution(0.5 * grainMass(), v) * v << " m/s");
    CHECK(h.separated);
    CHECK(std::fabs(h.finalSpeed / expected - 1.0) < 0.01);
  }
}
