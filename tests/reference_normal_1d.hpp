// Independent reference for the normal contact of the paper's model in one dimension: the exact solution
// of the damped oscillator with a constant pull during the overlap,
//   m_eff delta'' = -k delta - gamma m_eff delta' + F_coh,  delta(0) = 0, delta'(0) = v_in,
// whose end (delta = 0 again) is found by bisection on the closed form, followed by the constant pull across
// the shell of width l_c: v_final^2 = v_exit^2 - 2 F_coh l_c / m_eff. Nothing here uses the engine.
#pragma once

#include <cmath>
#include <optional>

namespace gd::test {

struct NormalContact1D {
  double stiffness, effectiveMass, restitution, cohesionForce, cohesionRange;

  double gamma() const {
    if (restitution >= 1.0) return 0.0;
    const double l = std::log(restitution), w0 = std::sqrt(stiffness / effectiveMass);
    return 2.0 * w0 * (-l) / std::sqrt(M_PI * M_PI + l * l);
  }

  // Separation speed at the end of the overlap, or nothing if the overlap never ends.
  std::optional<double> exitSpeed(double impactSpeed) const {
    const double g = gamma(), w0 = std::sqrt(stiffness / effectiveMass);
    const double wd = std::sqrt(w0 * w0 - 0.25 * g * g);
    const double eq = cohesionForce / stiffness;
    const double A = -eq, B = (impactSpeed + 0.5 * g * A) / wd;
    auto delta = [&](double t) { return eq + std::exp(-0.5 * g * t) * (A * std::cos(wd * t) + B * std::sin(wd * t)); };
    auto rate = [&](double t) {
      const double c = std::cos(wd * t), s = std::sin(wd * t);
      return std::exp(-0.5 * g * t) * (-0.5 * g * (A * c + B * s) + wd * (-A * s + B * c));
    };
    const double period = 2.0 * M_PI / wd, step = period / 4000.0;
    for (double t = step; t < 3.0 * period; t += step) {
      if (delta(t) >= 0.0) continue;
      double lo = t - step, hi = t;
      for (int k = 0; k < 200; ++k) {
        const double mid = 0.5 * (lo + hi);
        (delta(mid) < 0.0 ? hi : lo) = mid;
      }
      return -rate(hi);
    }
    return std::nullopt;
  }

  // Final separation speed once out of the shell, or nothing when the pair is captured.
  std::optional<double> reboundSpeed(double impactSpeed) const {
    const auto u = exitSpeed(impactSpeed);
    if (!u) return std::nullopt;
    const double v2 = (*u) * (*u) - 2.0 * cohesionForce * cohesionRange / effectiveMass;
    if (v2 <= 0.0) return std::nullopt;
    return std::sqrt(v2);
  }

  // The smallest impact speed that separates, by bisection on reboundSpeed.
  double captureSpeed() const {
    double lo = 1e-6, hi = 10.0;
    for (int k = 0; k < 200; ++k) {
      const double mid = std::sqrt(lo * hi);
      (reboundSpeed(mid) ? hi : lo) = mid;
    }
    return hi;
  }
};

}  // namespace gd::test
