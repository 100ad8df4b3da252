// Independent reference for a sphere's oblique impact on a plane in the paper's model (no gravity, no
// cohesion): the normal spring-dashpot m delta'' = -k_n delta - c_n delta' while delta > 0, the tangential
// spring xi' = u (u = v_x - r w_y, the contact point's slip) with F_t = -k_t xi - c_t u, cut at
// mu max(F_n, 0) and the spring then set to the cut force's (Silbert 2001), m v_x' = F_t, I w_y' = -r F_t.
// Fourth-order Runge-Kutta at t_c/100000 from first touch to the end of the overlap. Nothing here uses the
// engine.
#pragma once

#include <algorithm>
#include <cmath>

#include "reference_normal_1d.hpp"

namespace gd::test {

struct ObliqueImpact {
  double stiffness, tangentialStiffness, mass, radius, restitution, friction;
  double tangentialDampingRatio = -1.0;  // c_t / c_n; < 0: 1 (gamma_t = gamma_n, the paper's choice)

  struct Rebound {
    double vx, vz, wy;  // m/s, m/s, rad/s after the contact
  };

  // Damping coefficient c = gamma m for restitution e (gamma_t = gamma_n), kg/s.
  double damping() const { return mass * NormalContact1D{stiffness, mass, restitution, 0.0, 0.0}.gamma(); }

  // vz0 < 0: towards the plane; wy0, rad/s: the spin at first touch (u = v_x - r w_y the contact point's
  // slip).
  Rebound rebound(double vx0, double vz0, double wy0 = 0.0) const {
    const double c = damping(), ct = c * (tangentialDampingRatio < 0.0 ? 1.0 : tangentialDampingRatio),
                 inertia = 0.4 * mass * radius * radius;
    const double tc = M_PI / std::sqrt(stiffness / mass - 0.25 * (c / mass) * (c / mass));
    const double h = tc / 100000.0;
    struct S {
      double delta, vz, vx, wy, xi;
    };
    auto normal = [&](const S& s) { return stiffness * s.delta - c * s.vz; };  // delta' = -v_z
    auto tangential = [&](const S& s) {
      const double u = s.vx - radius * s.wy, limit = friction * std::max(normal(s), 0.0);
      return std::clamp(-tangentialStiffness * s.xi - ct * u, -limit, limit);
    };
    auto rate = [&](const S& s) {
      const double ft = tangential(s);
      return S{-s.vz, normal(s) / mass, ft / mass, -radius * ft / inertia, s.vx - radius * s.wy};
    };
    auto add = [](const S& a, const S& b, double f) {
      return S{a.delta + f * b.delta, a.vz + f * b.vz, a.vx + f * b.vx, a.wy + f * b.wy, a.xi + f * b.xi};
    };
    S s{0.0, vz0, vx0, wy0, 0.0};
    for (int k = 0; k < 10000000; ++k) {
      const S k1 = rate(s), k2 = rate(add(s, k1, 0.5 * h)), k3 = rate(add(s, k2, 0.5 * h)),
              k4 = rate(add(s, k3, h));
      S next = add(s, k1, h / 6.0);
      next = add(next, k2, h / 3.0);
      next = add(next, k3, h / 3.0);
      next = add(next, k4, h / 6.0);
      // A sliding contact's spring is the cut force's.
      const double u = next.vx - radius * next.wy, limit = friction * std::max(normal(next), 0.0);
      if (std::fabs(-tangentialStiffness * next.xi - ct * u) > limit && tangentialStiffness > 0.0)
        next.xi =
            -(std::copysign(limit, -tangentialStiffness * next.xi - ct * u) + ct * u) / tangentialStiffness;
      if (next.delta <= 0.0 && k > 0) return {next.vx, next.vz, next.wy};
      s = next;
    }
    return {s.vx, s.vz, s.wy};
  }
};

}  // namespace gd::test
