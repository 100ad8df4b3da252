// Where each grain's skin reference is, and how far a grain may stray from it before the broadphase must
// be consulted again (collision/bullet_world.hpp).
//
// A grain at rest or in a packing has a fixed reference: the centre it had when its AABB was set. A grain in
// free fall (the stream below the aperture) has a moving one: its free-fall path
//   p(t) = c + u (t - t0) + g (t - t0)^2 / 2,  t0 <= t <= t1,
// from its centre c and velocity u at t0. A falling grain follows its path exactly (velocity Verlet is
// exact for constant acceleration) and leaves it only through contacts, so it needs a new AABB only when its
// path's window ends, not every time it has fallen half a skin. Two grains in flight move relative to each
// other at their (nearly equal) velocity difference: gravity cancels, so their candidacy is tested on the
// straight line of their relative motion, and neighbours falling side by side stay the only candidates.
#pragma once

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <limits>
#include <vector>

#include "core/vec3.hpp"

namespace gd {

struct SkinPaths {
  std::vector<double> skin;      // (N) m, s_i
  std::vector<double> trigger2;  // (N) m^2, s_i^2/4 for a fixed reference; +inf in flight (see leftFlight)
  std::vector<char> flying;      // (N) 1: the reference moves on the free-fall path
  std::vector<Vec3> velocity;    // (N) m/s, u at t0 (flying only)
  std::vector<double> start;     // (N) s, t0 (flying only)
  std::vector<double> end;       // (N) s, t1 (flying only)

  // The arrays that define the paths (checkpoints store these), and all of them (permutations).
  template <class F>
  void forEachDefining(F&& f) {
    f(skin), f(flying), f(velocity), f(start), f(end);
  }
  template <class F>
  void forEachDefining(F&& f) const {
    const_cast<SkinPaths*>(this)->forEachDefining([&f](const auto& a) { f(a); });
  }
  template <class F>
  void forEachArray(F&& f) {
    forEachDefining(f);
    f(trigger2);
  }
  // The drift check's threshold (m^2): half the skin, squared; a grain in flight is checked on its path.
  static double triggerOf(bool inFlight, double s) {
    return inFlight ? std::numeric_limits<double>::infinity() : 0.25 * s * s;
  }
  // trigger2 from skin and flying (after the defining arrays were read).
  void deriveTriggers() {
    trigger2.resize(skin.size());
    for (std::size_t i = 0; i < skin.size(); ++i)
      trigger2[i] = triggerOf(flying[i], skin[i]);
  }
  std::size_t size() const { return skin.size(); }

  // A fixed reference with skin s for grains [size(), n).
  void resize(std::size_t n, double s) {
    skin.resize(n, s), trigger2.resize(n, triggerOf(false, s)), flying.resize(n, 0),
        velocity.resize(n, Vec3{});
    start.resize(n, 0.0), end.resize(n, 0.0);
  }
  void setFixed(std::uint32_t i, double s) { skin[i] = s, trigger2[i] = triggerOf(false, s), flying[i] = 0; }
  void setFlying(std::uint32_t i, double s, const Vec3& u, double t0, double t1) {
    skin[i] = s, trigger2[i] = triggerOf(true, s), flying[i] = 1;
    velocity[i] = u, start[i] = t0, end[i] = t1;
  }

  // Expected position at time t of grain i with reference c; and its velocity.
  Vec3 expected(std::uint32_t i, const Vec3& c, const Vec3& g, double t) const {
    return flying[i] ? onPath(i, c, g, t) : c;
  }
  // The point of grain i's free-fall path at time t (its reference c at t0), whether or not it flies.
  Vec3 onPath(std::uint32_t i, const Vec3& c, const Vec3& g, double t) const {
    const double tau = t - start[i];
    return c + velocity[i] * tau + g * (0.5 * tau * tau);
  }
  Vec3 expectedVelocity(std::uint32_t i, const Vec3& g, double t) const {
    return flying[i] ? velocity[i] + g * (t - start[i]) : Vec3{};
  }

  // Whether grain i, in flight, at x has left its path (by more than s_i/2, or its window is over) at time t.
  // Without a branch: the per-step scan of the grains in flight (BulletWorld::leftFlightPaths).
  bool leftFlight(std::uint32_t i, const Vec3& x, const Vec3& c, const Vec3& g, double t) const {
    return (t >= end[i]) | (norm2(x - onPath(i, c, g, t)) > triggerOf(false, skin[i]));
  }

  // Corners of the box that holds grain i's path over [t0, t1] (its reference c when fixed).
  void pathBox(std::uint32_t i, const Vec3& c, const Vec3& g, Vec3& lo, Vec3& hi) const {
    lo = hi = c;
    if (!flying[i]) return;
    const double T = end[i] - start[i];
    for (int k = 0; k < 3; ++k) {
      const double u = velocity[i][k], a = g[k];
      auto at = [&](double tau) { return c[k] + u * tau + 0.5 * a * tau * tau; };
      double l = std::min(at(0.0), at(T)), h = std::max(at(0.0), at(T));
      if (a != 0.0 && -u / a > 0.0 && -u / a < T) l = std::min(l, at(-u / a)), h = std::max(h, at(-u / a));
      (&lo.x)[k] = l, (&hi.x)[k] = h;
    }
  }
};

// Smallest distance, over [t, t + T], between two points at relative position d and relative velocity w at t.
inline double closestApproach(const Vec3& d, const Vec3& w, double T) {
  const double w2 = norm2(w);
  double tau = w2 > 0.0 ? -dot(d, w) / w2 : 0.0;
  tau = std::fmin(std::fmax(tau, 0.0), std::fmax(T, 0.0));
  return norm(d + w * tau);
}

}  // namespace gd
