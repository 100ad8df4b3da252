// Coulomb friction with the tangential spring-dashpot (Silbert et al. 2001), against rigid-body mechanics:
// a sphere launched sliding without spin decelerates at mu g and rolls without slipping at 5/7 of its
// initial speed; on an incline it rolls at 5/7 g sin(theta) or slides, as tan(theta) is below or above
// 7 mu / 2. The Coulomb limit uses the repulsive normal force k_n delta + dashpot (clamped at zero), without
// subtracting the cohesive pull; the two cases after the incline test exactly that choice. A plane set
// moving under a resting sphere (a conveyor) brings it to 2/7 of its speed, rolling; a removed one lets the
// sphere fall freely.
#include <array>
#include <catch2/catch.hpp>
#include <cmath>
#include <vector>

#include "reference_oblique.hpp"
#include "support.hpp"

using namespace gd;
using namespace gd::test;

namespace {

struct Slide {
  double deceleration;  // m/s^2 during the sliding phase
  double finalSpeed;    // m/s, well after rolling set in
  double finalSlip;     // m/s, v - r w at the end
};

Slide slideOnPlane(double mu, double wallCohesion, double v0) {
  WorldSettings s = collisionSettings(0.61);
  s.gravity = {0, 0, -9.81};
  s.wallContacts.friction = mu;
  s.wallContacts.cohesionForce = wallCohesion;
  s.wallContacts.cohesionRange = 100e-9;
  const double m = grainMass(), r = 0.5 * kDiameter, g = 9.81;
  s.dt = s.grainContacts.contactTime(0.5 * m) / 50.0;
  World w(s);
  w.addWall(planeWall({0, 0, 0}, {0, 0, 1}));
  const double load = m * g + wallCohesion;
  w.addGrain({0, 0, r - load / s.wallContacts.normalStiffness}, r, {v0, 0, 0});
  const double a = mu * load / m;
  const double tRoll = 2.0 * v0 / (7.0 * a);  // rigid-body prediction of when rolling starts
  auto speedAt = [&](double t) {
    while (w.time() < t)
      w.step();
    return w.grains().velocity[0].x;
  };
  const double t1 = 0.2 * tRoll, t2 = 0.6 * tRoll;
  const double v1 = speedAt(t1), v2 = speedAt(t2);
  const double vEnd = speedAt(3.0 * tRoll);
  const double slip = vEnd - r * w.grains().angularVelocity[0].y;
  return {(v1 - v2) / (t2 - t1), vEnd, slip};
}

// The largest errors of a sphere's oblique rebounds on the plane z = 0 against `reference` (s's wall
// contacts, no spin at first touch): of v_x and r w_y, over the incoming v_t, among v_t/v_n = 0.1 to 10
// (v_n = 0.1 m/s) and four onset phases within the step, at dt = t_c/50, t_c/100, ..., `count` of them.
std::vector<double> largestObliqueErrors(WorldSettings s, const ObliqueImpact& reference, double tc,
                                         int count) {
  const double r = 0.5 * kDiameter, vn = 0.1;
  std::vector<double> worst(std::size_t(count), 0.0);
  for (const double tangent : {0.1, 0.5, 1.0, 3.0, 10.0}) {
    const ObliqueImpact::Rebound expected = reference.rebound(tangent * vn, -vn);
    for (int d = 0; d < count; ++d) {
      s.dt = tc / (50.0 * double(1 << d));
      const PhasedErrors e = phasedPlaneErrors(s, r, tangent * vn, vn, expected.vx, expected.wy, tc);
      worst[std::size_t(d)] = std::max({worst[std::size_t(d)], e.vx, e.spin});
    }
  }
  return worst;
}

}  // namespace

TEST_CASE("a sliding sphere decelerates at mu g and rolls at 5/7 of its speed", "[friction][analytic]") {
  const double mu = 0.5, v0 = 0.05;
  const Slide s = slideOnPlane(mu, 0.0, v0);
  INFO("deceleration " << s.deceleration << " m/s^2 (mu g = " << mu * 9.81 << "), final speed "
                       << s.finalSpeed << " m/s (5/7 v0 = " << 5.0 / 7.0 * v0 << "), slip " << s.finalSlip
                       << " m/s");
  CHECK(std::fabs(s.deceleration / (mu * 9.81) - 1.0) < 0.005);
  CHECK(std::fabs(s.finalSpeed / (5.0 / 7.0 * v0) - 1.0) < 0.005);
  CHECK(std::fabs(s.finalSlip) < 1e-3 * v0);
}

TEST_CASE("on an incline a sphere rolls at 5/7 g sin(theta) below tan(theta) = 7 mu / 2 and slides above",
          "[friction][analytic]") {
  // A solid sphere released at rest on a plane tilted by theta (gravity tilted instead, the plane z = 0):
  // rolling without slipping needs the friction (2/7) m g sin(theta) <= mu m g cos(theta); then the centre
  // accelerates at (5/7) g sin(theta) with v = r w, and otherwise at g (sin(theta) - mu cos(theta)) while
  // the slip grows at g sin(theta) - (7/2) mu g cos(theta): whatever the sphere's size. With a second,
  // smaller sphere far from the first, the kernels take their general path (per-grain radii and masses).
  struct Case {
    double thetaDeg, mu;
  };
  const Case c = GENERATE(Case{20.0, 0.5}, Case{30.0, 0.3}, Case{45.0, 0.1}, Case{60.0, 0.4});
  const bool twoSizes = GENERATE(false, true);
  const double th = c.thetaDeg * kPi / 180.0, g = 9.81;
  const std::size_t n = twoSizes ? 2 : 1;
  const double r[2] = {0.5 * kDiameter, 0.3 * kDiameter};
  WorldSettings s = collisionSettings(0.61);
  s.gravity = {g * std::sin(th), 0, -g * std::cos(th)};
  s.wallContacts.friction = c.mu;
  s.dt = s.wallContacts.contactTime(grainMass(2 * r[n - 1])) / 50.0;
  World w(s);
  w.addWall(planeWall({0, 0, 0}, {0, 0, 1}));
  for (std::size_t k = 0; k < n; ++k)
    w.addGrain(
        {0, 5e-3 * double(k), r[k] - grainMass(2 * r[k]) * g * std::cos(th) / s.wallContacts.normalStiffness},
        r[k], {0, 0, 0});
  auto stateAt = [&](double t) {
    while (w.time() < t)
      w.step();
    std::array<std::pair<double, double>, 2> v;  // per grain: the centre's speed and the slip, m/s
    for (std::size_t k = 0; k < n; ++k)
      v[k] = {w.grains().velocity[k].x, w.grains().velocity[k].x - r[k] * w.grains().angularVelocity[k].y};
    return v;
  };
  // Accelerations from two instants well after the spring's settling (its period is a few t_c).
  const double t1 = 2e-3, t2 = 6e-3;
  const auto early = stateAt(t1);
  const auto late = stateAt(t2);
  const bool rolls = std::tan(th) <= 3.5 * c.mu;
  const double expected = rolls ? 5.0 / 7.0 * g * std::sin(th) : g * (std::sin(th) - c.mu * std::cos(th));
  const double expectedSlipRate = rolls ? 0.0 : g * std::sin(th) - 3.5 * c.mu * g * std::cos(th);
  for (std::size_t k = 0; k < n; ++k) {
    const double a = (late[k].first - early[k].first) / (t2 - t1);
    const double slipRate = (late[k].second - early[k].second) / (t2 - t1);
    INFO("theta " << c.thetaDeg << " deg, mu " << c.mu << ", radius " << r[k] << " m"
                  << (rolls ? ": rolls" : ": slides") << "; acceleration " << a << " m/s^2, expected "
                  << expected << "; slip rate " << slipRate << " m/s^2, expected " << expectedSlipRate);
    CHECK(std::fabs(a / expected - 1.0) < 1e-3);
    CHECK(std::fabs(slipRate - expectedSlipRate) < 1e-3 * g);
  }
}

TEST_CASE("the Coulomb limit counts the load the cohesive pull adds, not the pull itself",
          "[friction][cohesion]") {
  // With wall cohesion F_w the contact carries k delta = m g + F_w: friction mu (m g + F_w). Subtracting the
  // pull from F_n would give mu m g instead.
  const double mu = 0.5, v0 = 0.05, m = grainMass(), pull = m * 9.81;
  const Slide s = slideOnPlane(mu, pull, v0);
  const double expected = mu * (9.81 + pull / m);
  INFO("deceleration " << s.deceleration << " m/s^2, expected mu (g + F_w/m) = " << expected);
  CHECK(std::fabs(s.deceleration / expected - 1.0) < 0.005);
  CHECK(std::fabs(s.finalSpeed / (5.0 / 7.0 * v0) - 1.0) < 0.005);
}

TEST_CASE("the Coulomb limit includes the normal dashpot", "[friction][analytic]") {
  // An oblique impact fast enough along the wall to slide throughout: the tangential impulse is
  // mu * integral of max(0, k delta + gamma m delta') dt over the analytic normal motion.
  const double e = 0.4, mu = 0.3, vn = 0.05, vt = 1.0;
  WorldSettings s = collisionSettings(e);
  s.wallContacts.friction = mu;
  const double m = grainMass(), r = 0.5 * kDiameter;
  const double tc = s.wallContacts.contactTime(m);
  s.dt = tc / 200.0;
  World w(s);
  w.addWall(planeWall({0, 0, 0}, {0, 0, 1}));
  w.addGrain({0, 0, r + 10.37 * vn * s.dt}, r, {vt, 0, -vn});
  while (w.time() < 30.0 * s.dt + 2.0 * tc)
    w.step();
  const double lostTangential = vt - w.grains().velocity[0].x;

  // Reference: delta(t) = (vn/wd) exp(-gamma t/2) sin(wd t) on [0, pi/wd].
  const double w0 = std::sqrt(500.0 / m), l = std::log(e);
  const double gamma = 2.0 * w0 * (-l) / std::sqrt(kPi * kPi + l * l),
               wd = std::sqrt(w0 * w0 - gamma * gamma / 4);
  double impulse = 0.0, elasticOnly = 0.0;
  const int n = 200000;
  for (int k = 0; k < n; ++k) {
    const double t = (k + 0.5) * (kPi / wd) / n;
    const double ex = std::exp(-0.5 * gamma * t);
    const double d = vn / wd * ex * std::sin(wd * t);
    const double dd = vn / wd * ex * (wd * std::cos(wd * t) - 0.5 * gamma * std::sin(wd * t));
    impulse += std::max(0.0, 500.0 * d + gamma * m * dd) * (kPi / wd) / n;
    elasticOnly += 500.0 * d * (kPi / wd) / n;
  }
  const double expected = mu * impulse / m;
  INFO("tangential speed lost " << lostTangential << " m/s; with the dashpot in F_n " << expected
                                << " m/s; elastic force only " << mu * elasticOnly / m << " m/s");
  CHECK(std::fabs(lostTangential / expected - 1.0) < 0.01);
}

TEST_CASE("carrying the tangential spring into a new tangent plane is a rotation, and stays finite",
          "[friction][analytic]") {
  // A spring in the old tangent plane, the normal turned by 1e-3 rad: the carried spring lies in the new
  // tangent plane with its length kept.
  const double a = 1e-3;
  const Vec3 n{std::sin(a), 0.0, std::cos(a)};
  const Vec3 xi = TangentialSpringCoulomb::carry({2e-9, 0.0, 0.0}, n, {0, 0, 0});
  CHECK(std::fabs(dot(xi, n)) < 1e-24);
  CHECK(norm(xi) == Approx(2e-9).epsilon(1e-14));
  // At any turn, through the series (up to kSeriesTurn) or the square root beyond it, the length is kept to
  // rounding.
  for (const double turn : {1e-8, 3e-6, 1e-4, 3e-3, 0.0099, 0.0101, 0.05, 0.3, 1.2}) {
    const Vec3 m{std::sin(turn), 0.0, std::cos(turn)};
    const Vec3 carried = TangentialSpringCoulomb::carry({2e-9, 0.0, 0.0}, m, {0, 0, 0});
    INFO("turn " << turn << " rad");
    CHECK(std::fabs(dot(carried, m)) < 1e-24);
    CHECK(std::fabs(norm(carried) / 2e-9 - 1.0) < 1e-15);
  }
  // A spring along the normal to rounding, where |xi|^2 - (xi.n)^2 rounds to zero or below: nothing is left
  // to restore, and nothing may turn into NaN.
  int degenerate = 0;
  for (int k = 1; k <= 200; ++k) {
    const Vec3 m = Vec3{1.0, 0.1 * k, 0.3} * (1.0 / norm(Vec3{1.0, 0.1 * k, 0.3}));
    const Vec3 along = m * (1e-21 * k);
    const double before = norm2(along), p = dot(along, m);
    degenerate += before - p * p <= 0.0;
    const Vec3 out = TangentialSpringCoulomb::carry(along, m, {0, 0, 0});
    CHECK(std::isfinite(out.x));
    CHECK(std::isfinite(out.y));
    CHECK(std::isfinite(out.z));
    CHECK(norm(out) <= 1e-3 * norm(along));
  }
  CHECK(degenerate > 0);  // the case was met
}

TEST_CASE("an oblique impact on a plane rebounds with the reference's spin and slip at dt = t_c/50",
          "[friction][collision][reference]") {
  // The spring advances by the trapezoid rule (its stored value is xi + u dt/2): the rebound spin was 2.5 %
  // off at t_c/50 (v_t / v_n = 0.5) when it advanced by u dt with the predicted u. From sticking (small
  // angles) to sliding throughout (large ones). What is left is at most 0.31 %, where the contact sticks; the
  // onset's tangential impulse took it down from 0.48 % (0.37 % before the onset step of
  // TangentialSpringCoulomb::onsetStep), and the test below follows such errors to dt^2.
  WorldSettings s = collisionSettings(0.61);
  s.gravity = {0, 0, 0};
  s.wallContacts.friction = 0.5;
  const double m = grainMass(), r = 0.5 * kDiameter, vn = 0.1;
  const double tc = s.wallContacts.contactTime(m);
  s.dt = tc / 50.0;
  const ObliqueImpact reference{
      s.wallContacts.normalStiffness, s.wallContacts.tangentialStiffness, m, r, 0.61, 0.5};
  for (const double tangent : {0.1, 0.5, 1.0, 3.0}) {
    const ObliqueImpact::Rebound expected = reference.rebound(tangent * vn, -vn);
    // It touches within the first step.
    const auto [v, spin] = planeRebound(s, r, {tangent * vn, 0, -vn}, {}, 0.37 * vn * s.dt, tc);
    INFO("v_t / v_n = " << tangent << ": v_x " << v.x << " (reference " << expected.vx << "), w_y " << spin.y
                        << " (reference " << expected.wy << "), v_z " << v.z << " (reference " << expected.vz
                        << ")");
    CHECK(std::fabs(v.x / expected.vx - 1.0) < 0.006);
    CHECK(std::fabs(spin.y / expected.wy - 1.0) < 0.006);
    CHECK(std::fabs(v.z / expected.vz - 1.0) < 0.005);
  }
}

TEST_CASE("oblique impacts of two grains, equal and unequal, rebound as the plane's reference with m_eff",
          "[friction][collision][reference]") {
  // Two spheres reduce to the sphere-on-plane problem: the relative velocity v = v_b - v_a obeys
  // m_eff v' = F, and s = r_a w_a + r_b w_b (the contact's rolling part) obeys s' = -(5/2) F / m_eff, as a
  // sphere of mass m_eff does on a plane (R w' = -R^2 F / I). So ObliqueImpact with mass m_eff gives v and
  // R w_y = s; the pair's damping c_n = c_t = gamma m_eff, as the engine's per-pair e asks. The reduction
  // holds while the line of centres keeps its direction: it turns by about v_t t_c / (r_a + r_b) during the
  // contact (0.9 % at v_t = 0.3 m/s with the paper's k_n, which the plane does not see), so the springs are
  // 100 times stiffer here (0.09 %).
  const double rb = GENERATE(0.5 * kDiameter, 0.3 * kDiameter);
  WorldSettings s = collisionSettings(0.61);
  s.gravity = {0, 0, 0};
  s.grainContacts.friction = 0.5;
  s.grainContacts.normalStiffness = s.grainContacts.tangentialStiffness = 5e4;  // N/m
  const double ra = 0.5 * kDiameter, ma = grainMass(2 * ra), mb = grainMass(2 * rb), vn = 0.1;
  const double meff = ma * mb / (ma + mb), tc = s.grainContacts.contactTime(meff), R = 1e-4;
  s.dt = tc / 50.0;
  const ObliqueImpact reference{
      s.grainContacts.normalStiffness, s.grainContacts.tangentialStiffness, meff, R, 0.61, 0.5};
  for (const double tangent : {0.1, 0.5, 1.0, 3.0}) {
    const ObliqueImpact::Rebound expected = reference.rebound(tangent * vn, -vn);
    const Vec3 v{tangent * vn, 0, -vn};  // b relative to a; zero total momentum
    World w(s);
    w.addGrain({0, 0, 0}, ra, v * (-mb / (ma + mb)));
    w.addGrain({0, 0, ra + rb + 0.37 * vn * s.dt}, rb,
               v * (ma / (ma + mb)));  // touches within the first step
    while (w.time() < 3.0 * tc)
      w.step();
    const Grains& g = w.grains();
    const Vec3 rel = g.velocity[1] - g.velocity[0];
    const double rolling = ra * g.angularVelocity[0].y + rb * g.angularVelocity[1].y;
    INFO("r_b " << rb << " m, v_t / v_n = " << tangent << ": v_x " << rel.x << " (reference " << expected.vx
                << "), s " << rolling << " (reference " << R * expected.wy << "), v_z " << rel.z
                << " (reference " << expected.vz << ")");
    CHECK(std::fabs(rel.x / expected.vx - 1.0) < 0.006);
    CHECK(std::fabs(rolling / (R * expected.wy) - 1.0) < 0.006);
    CHECK(std::fabs(rel.z / expected.vz - 1.0) < 0.005);
  }
}

TEST_CASE(
    "impacts with spin, on a plane and of unequal grains, rebound as the reference at second order in dt",
    "[friction][collision][reference][convergence]") {
  // Chung & Ooi (2011), tests 6 and 8: a normal impact at v_n with spin, r w_y from 0.3 to 3 times v_n, so
  // that the contact point slips from the first touch. The tangential force jumps there, to the dashpot's
  // -c_t u cut at mu c_n v_n, as the normal force does to c_n v_n; the onset's impulse corrects the
  // trapezoid for both (TangentialSpringCoulomb::onsetStep), and the errors fall as dt^2: on the plane
  // from at most 0.8 % at t_c/50 to 3e-5 at t_c/800. Without the tangential impulse they fell as dt, to
  // 1.2e-4 to 2.3e-4 at t_c/800. The pair's errors stop falling at 2.4e-4, where its line of centres turns.
  WorldSettings s = collisionSettings(0.61);
  s.gravity = {0, 0, 0};
  s.wallContacts.friction = s.grainContacts.friction = 0.5;
  const bool pair = GENERATE(false, true);
  // The pair's springs 100 times stiffer, so that its line of centres keeps its direction (as above).
  if (pair) s.grainContacts.normalStiffness = s.grainContacts.tangentialStiffness = 5e4;  // N/m
  const double ra = 0.5 * kDiameter, rb = 0.3 * kDiameter, vn = 0.1, R = pair ? 1e-4 : ra;
  const double ma = grainMass(2 * ra), mb = grainMass(2 * rb), meff = pair ? ma * mb / (ma + mb) : ma;
  const InteractionParameters& p = pair ? s.grainContacts : s.wallContacts;
  const double tc = p.contactTime(meff);
  const ObliqueImpact reference{p.normalStiffness, p.tangentialStiffness, meff, R, 0.61, 0.5};
  for (const double spin : {0.3, 0.7, 1.5, 3.0}) {
    const double wy0 = spin * vn / R;  // the reduced sphere's spin, rad/s
    const ObliqueImpact::Rebound expected = reference.rebound(0.0, -vn, wy0);
    for (const double steps : {50.0, 800.0}) {
      s.dt = tc / steps;
      World w(s);
      if (pair) {
        // s = r_a w_a + r_b w_b is the reduced sphere's R w_y: both grains spin at R w_y0 / (r_a + r_b).
        const Vec3 rel{0, 0, -vn}, w0{0, R * wy0 / (ra + rb), 0};
        w.addGrain({0, 0, 0}, ra, rel * (-mb / (ma + mb)), w0);
        w.addGrain({0, 0, ra + rb + 0.37 * vn * s.dt}, rb, rel * (ma / (ma + mb)), w0);
      } else {
        w.addWall(planeWall({0, 0, 0}, {0, 0, 1}));
        w.addGrain({0, 0, ra + 0.37 * vn * s.dt}, ra, {0, 0, -vn}, {0, wy0, 0});
      }
      while (w.time() < 3.0 * tc)
        w.step();
      const Grains& g = w.grains();
      const double vx = pair ? g.velocity[1].x - g.velocity[0].x : g.velocity[0].x;
      const double sy =
          pair ? ra * g.angularVelocity[0].y + rb * g.angularVelocity[1].y : ra * g.angularVelocity[0].y;
      const double error =
          std::max(std::fabs(vx / expected.vx - 1.0), std::fabs(sy / (R * expected.wy) - 1.0));
      INFO((pair ? "pair" : "plane") << ", r w / v_n = " << spin << ", dt = t_c/" << steps << ": v_x " << vx
                                     << " (reference " << expected.vx << "), r w_y " << sy << " (reference "
                                     << R * expected.wy << ")");
      CHECK(error < (steps == 50.0 ? 1e-2 : pair ? 4e-4 : 5e-5));
    }
  }
}

TEST_CASE(
    "at strong normal damping (e = 0.04) with a tangential dashpot of its own (e_t), oblique impacts rebound "
    "as the reference, at second order in dt",
    "[friction][collision][reference][convergence]") {
  // tangential_restitution sets gamma_t from k_t and e_t: c_t = 2 zeta(e_t) (k_t m_eff)^(1/2), with the
  // normal dashpot's c_n = 2 zeta(e) (k_n m_eff)^(1/2) left at e = 0.04, where the normal force jumps most at
  // the onset (its dashpot's c_n v_n) and turns to a pull before the overlap ends. The reference takes the
  // same c_t (gamma_t = gamma_n: the next test). With e_t = 0.61 or 1 the errors are at most 0.54 % at t_c/50
  // and fall as dt^2. Errors over the incoming v_t (the spin after a sticking impact can be near zero), the
  // largest over four onset phases within the step.
  const double e = 0.04, et = GENERATE(0.61, 1.0);
  const double m = grainMass(), r = 0.5 * kDiameter, k = 500.0, mu = 0.5;
  ObliqueImpact reference{k, k, m, r, e, mu};
  reference.tangentialDampingRatio = dampingRatio(et) / dampingRatio(e);  // k_t = k_n: c_t / c_n
  WorldSettings s = collisionSettings(e);
  s.wallContacts.friction = mu;
  s.wallContacts.tangentialRestitution = et;
  const std::vector<double> worst = largestObliqueErrors(s, reference, contactTime(e, k, m), 3);
  INFO("e_t = " << et << ": largest errors " << worst[0] << ", " << worst[1] << ", " << worst[2]);
  CHECK(worst[0] < 8e-3);
  // Second order: halving dt from t_c/100 divides the largest error by 2^1.7 at least (measured 2^1.95).
  CHECK(worst[1] / worst[2] > std::pow(2.0, 1.7));
}

TEST_CASE(
    "at strong damping with gamma_t = gamma_n (e = 0.04 and 0.1), oblique impacts rebound as the reference "
    "within 0.6 % at t_c/50",
    "[friction][collision][reference]") {
  // The paper's gamma_t = gamma_n makes the tangential dashpot strongest where e is small: the slip relaxes
  // in m_eff / (3.5 c_t), t_c / 22.6 at e = 0.04, two steps at t_c/50 (a = 3.5 c_t dt / m_eff = 0.45). Most
  // impacts start sliding (the dashpot's c_t v_t beyond mu c_n v_n) and stick within a few steps, so the
  // state the onset's step leaves decides the rebound. Spring and dashpot from the predicted slip velocity,
  // which holds none of the contact's force yet, left errors of up to 3.3 % of v_t (e = 0.04) and 0.72 %
  // (e = 0.1) at t_c/50, falling as dt; the onset's own implicit step (TangentialSpringCoulomb::onsetStep)
  // leaves 0.44 and 0.15 % (bench/oblique). The largest over v_t/v_n = 0.1 to 10 and four onset phases.
  const double e = GENERATE(0.04, 0.1);
  const double m = grainMass(), r = 0.5 * kDiameter, k = 500.0, mu = 0.5;
  const ObliqueImpact reference{k, k, m, r, e, mu};
  WorldSettings s = collisionSettings(e);
  s.wallContacts.friction = mu;
  const std::vector<double> worst = largestObliqueErrors(s, reference, contactTime(e, k, m), 2);
  INFO("e = " << e << ": largest errors " << worst[0] << ", " << worst[1]);
  CHECK(worst[0] < 6e-3);
  CHECK(worst[1] < 3e-3);
}

TEST_CASE(
    "a plane set moving under a resting sphere carries it to 2/7 of its speed, rolling; removed, it lets the "
    "sphere fall freely",
    "[friction][walls][analytic]") {
  // A conveyor: the plane starts moving at u once the sphere rests on it. Every force on the sphere acts
  // through the contact point, which moves parallel to the centre, so the angular momentum about it stays
  // zero: m r v + I w_y = 0; friction acts until the contact point moves with the plane, v - r w_y = u. With
  // I = (2/5) m r^2: v = 2u/7 and w_y = -5u/(7r).
  const double m = grainMass(), r = 0.5 * kDiameter, g = 9.81, u = 0.01;
  WorldSettings s = collisionSettings(0.61);
  s.gravity = {0, 0, -g};
  s.wallContacts.friction = 0.5;
  s.dt = s.grainContacts.contactTime(0.5 * m) / 50.0;
  {
    World w(s);
    WallMotion belt;
    belt.velocity = {u, 0, 0};
    belt.moveStart = 1e-3;
    w.addWall(planeWall({0, 0, 0}, {0, 0, 1}), belt);
    w.addGrain({0, 0, r - m * g / s.wallContacts.normalStiffness}, r);
    // Slipping lasts (2u/7) / (mu g) = 0.6 ms.
    while (w.time() < 5e-3)
      w.step();
    const Vec3 v = w.grains().velocity[0], spin = w.grains().angularVelocity[0];
    INFO("v = (" << v.x << ", " << v.y << ", " << v.z << ") m/s, w_y = " << spin.y << " rad/s");
    CHECK(v.x == Approx(2.0 * u / 7.0).epsilon(1e-6));
    CHECK(spin.y == Approx(-5.0 * u / (7.0 * r)).epsilon(1e-6));
    CHECK(std::fabs(v.y) + std::fabs(spin.x) + std::fabs(spin.z) < 1e-12);
  }
  {
    // The plane removed at 1 ms under the resting sphere: from then on, free fall from rest.
    World w(s);
    WallMotion plug;
    plug.removeAt = 1e-3;
    w.addWall(planeWall({0, 0, 0}, {0, 0, 1}), plug);
    w.addGrain({0, 0, r - m * g / s.wallContacts.normalStiffness}, r);
    while (w.time() < plug.removeAt - s.dt)
      w.step();
    const double resting = w.grains().position[0].z;
    CHECK(std::fabs(w.grains().velocity[0].z) < 1e-6);
    while (w.time() < 3e-3)
      w.step();
    const double fall = w.time() - plug.removeAt;
    INFO("v_z = " << w.grains().velocity[0].z << " m/s after " << fall << " s");
    CHECK(std::fabs(w.grains().velocity[0].z + g * fall) < 2.0 * g * s.dt);
    CHECK(std::fabs(resting - w.grains().position[0].z - 0.5 * g * fall * fall) < 2.0 * g * s.dt * fall);
  }
}
