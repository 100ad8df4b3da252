// Contact laws of the paper's Appendix (Silbert et al. 2001 linear spring-dashpot, Coulomb friction) and its
// hysteretic cohesion, as small value types composed from slots. Each slot is a pure function of the pair's
// geometry and state; the kernel (contact/kernels.hpp) composes them, chosen once per scene.
#pragma once

#include <algorithm>
#include <cmath>
#include <limits>
#include <type_traits>

#include "core/vec3.hpp"

namespace gd {

constexpr double kPi = 3.14159265358979323846;

// Volume of a sphere of diameter d, m^3.
inline double sphereVolume(double d) {
  return kPi / 6.0 * d * d * d;
}

// What one class of interaction (grain-grain, or grain-wall) is made of, in the scene's physical terms.
struct InteractionParameters {
  double normalStiffness = 500.0;       // k_n, N/m
  double tangentialStiffness = 500.0;   // k_t, N/m
  double restitution = 0.61;            // e in (0, 1], sets gamma_n
  double tangentialRestitution = -1.0;  // e_t in (0, 1]; < 0: gamma_t = gamma_n (the paper's choice)
  double friction = 0.5;                // mu, Coulomb coefficient
  double cohesionForce = 0.0;           // F_coh, N
  double cohesionRange = 0.0;           // l_c, m

  bool hasFriction() const {
    return friction > 0.0 && (tangentialStiffness > 0.0 || tangentialDamping() > 0.0);
  }
  bool hasCohesion() const { return cohesionForce > 0.0 && cohesionRange > 0.0; }

  // zeta(e) = -ln e / sqrt(pi^2 + ln^2 e), so that e = exp(-pi gamma / sqrt(4 k/m - gamma^2)) with
  // gamma = 2 zeta sqrt(k/m) (paper Appendix).
  static double dampingRatio(double e) {
    const double l = std::log(e);
    return -l / std::sqrt(kPi * kPi + l * l);
  }
  // Normal dashpot coefficient per sqrt(mass): c_n = gamma_n m_eff = normalDamping() * sqrt(m_eff), in
  // sqrt(N/m).
  double normalDamping() const { return 2.0 * dampingRatio(restitution) * std::sqrt(normalStiffness); }
  // Tangential dashpot coefficient per sqrt(mass): gamma_t = gamma_n unless e_t is given.
  double tangentialDamping() const {
    if (tangentialRestitution < 0.0) return normalDamping();
    return 2.0 * dampingRatio(tangentialRestitution) * std::sqrt(tangentialStiffness);
  }
  // gamma_n = c_n / m_eff, 1/s.
  double normalDampingRate(double effectiveMass) const { return normalDamping() / std::sqrt(effectiveMass); }
  // Contact duration t_c = pi / sqrt(k_n/m_eff - gamma_n^2/4), s.
  double contactTime(double effectiveMass) const {
    const double w0 = std::sqrt(normalStiffness / effectiveMass);
    const double z = dampingRatio(restitution);
    return kPi / (w0 * std::sqrt(1.0 - z * z));
  }
  // The paper's closed forms (eqs. 4-5, after Brilliantov et al. 2007): capture speed and effective
  // restitution. They neglect the cohesive pull during the overlap.
  double paperCaptureSpeed(double effectiveMass) const {
    return std::sqrt(2.0 * cohesionRange * cohesionForce / (effectiveMass * restitution * restitution));
  }
  double paperEffectiveRestitution(double effectiveMass, double impactSpeed) const {
    const double r = paperCaptureSpeed(effectiveMass) / impactSpeed;
    return r >= 1.0 ? 0.0 : restitution * std::sqrt(1.0 - r * r);
  }
};

// The shortest contact of grains of mass m (kg, the lightest): two of them (m_eff = m/2, the grains'
// parameters) where there can be two, or, where there are walls, one against a wall (m_eff = m, the walls'
// parameters; the shorter only for walls stiffer than about twice the grains' k_n). A lone grain with walls
// has only its wall contact; one with neither keeps the pair's t_c, so that dt_over_tc still means
// something. The time step is bounded by its t_c.
struct ShortestContact {
  double time;           // t_c, s
  double effectiveMass;  // kg
  bool againstWall;
  const InteractionParameters* parameters;
};
inline ShortestContact shortestContact(const InteractionParameters& grains,
                                       const InteractionParameters& walls, double mass, bool hasPairs,
                                       bool hasWalls) {
  const ShortestContact pair{grains.contactTime(0.5 * mass), 0.5 * mass, false, &grains};
  if (!hasWalls) return pair;
  const ShortestContact wall{walls.contactTime(mass), mass, true, &walls};
  return !hasPairs || wall.time < pair.time ? wall : pair;
}

// The tangential contact's bound on the time step. A sticking contact's tangential force is a spring-dashpot
// on the contact point's slip, and a tangential impulse J changes the slip velocity by J (1/m_i + 1/m_j +
// r_i^2/I_i + r_j^2/I_j) = kContactPointCompliance J / m_eff for solid spheres. With a = 3.5 c_t dt / m_eff
// and b = 3.5 k_t dt^2 / m_eff a step maps (slip velocity, force, stored spring) linearly; its spectral
// radius is the step's growth factor (stickingGrowth). verlet's dashpot is explicit, seeing the predicted
// velocity, which holds the contact's own last force, and its spring advances by the trapezoid of
// predicted velocities: the map grows beyond a = 1 (strong damping), for stiff springs, and slowly for weak
// damping (2.4e-5 per step at e = 1, t_c/50). verlet_halfstep's LAMMPS update (dashpot and increment at the
// half-step velocity) grows beyond a + b/2 = 2. A bed's contacts also feed each other (a bed chatters from
// about 0.7 of the single contact's a on, docs/model.md): the bound is the largest dt at which the map
// with a and b doubled grows by at most kStickingGrowth per step.
constexpr double kContactPointCompliance = 3.5;  // 1 + m r^2 / I, solid spheres
constexpr double kStickingGrowth = 1e-4;         // per step, of the map with twice the feedback

// Spectral radius of one step's map of a sticking contact (units dt = 1, m_eff / 3.5 = 1), as
// lim |M^n|^(1/n), n = 2^40 by squaring.
inline double stickingGrowth(double a, double b, bool halfStep) {
  double m[3][3];
  for (int k = 0; k < 3; ++k) {
    const double u = k == 0, f = k == 1, spring = k == 2;  // slip velocity, force, stored spring
    const double half = u + 0.5 * f;                       // after the closing half kick
    double force, stored;
    if (halfStep) {
      const double xi = spring + half;
      force = -b * xi - a * half, stored = xi;
    } else {
      const double predicted = half + 0.5 * f, xi = spring + 0.5 * predicted;
      force = -b * xi - a * predicted, stored = xi + 0.5 * predicted;
    }
    m[0][k] = half + 0.5 * force, m[1][k] = force, m[2][k] = stored;
  }
  double logScale = 0.0;  // M^(2^s) = exp(logScale) m
  for (int s = 0; s < 40; ++s) {
    double q[3][3] = {}, largest = 0.0;
    for (int r = 0; r < 3; ++r)
      for (int c = 0; c < 3; ++c) {
        for (int k = 0; k < 3; ++k)
          q[r][c] += m[r][k] * m[k][c];
        largest = std::max(largest, std::fabs(q[r][c]));
      }
    if (largest == 0.0) return 0.0;
    for (int r = 0; r < 3; ++r)
      for (int c = 0; c < 3; ++c)
        m[r][c] = q[r][c] / largest;
    logScale = 2.0 * logScale + std::log(largest);
  }
  return std::exp(logScale / 1099511627776.0);  // 2^40
}

struct TangentialBound {
  double dt = std::numeric_limits<double>::infinity();  // s
  double effectiveMass = 0.0;                           // kg
  bool againstWall = false;
  const InteractionParameters* parameters = nullptr;
  double dampingRate = 0.0;  // a / dt = 3.5 c_t / m_eff, 1/s
  double springRate = 0.0;   // b / dt^2 = 3.5 k_t / m_eff, 1/s^2
};
// The largest dt up to dtMax (s) for two of the lightest grains (m/2, the grains' parameters) where there
// can be two and, where there are walls, one against a wall (m, the walls'); infinite without friction,
// without grains (m = 0, or dtMax infinite), without a contact (a lone grain, no wall), or where dtMax
// itself is within.
inline TangentialBound tangentialBound(const InteractionParameters& grains,
                                       const InteractionParameters& walls, double mass, bool hasPairs,
                                       bool hasWalls, bool halfStep, double dtMax) {
  auto of = [&](const InteractionParameters& p, double effectiveMass, bool againstWall) {
    TangentialBound bound{std::numeric_limits<double>::infinity(), effectiveMass, againstWall, &p, 0.0, 0.0};
    if (!p.hasFriction() || !(effectiveMass > 0.0) || !std::isfinite(dtMax)) return bound;  // no grain yet
    bound.dampingRate = kContactPointCompliance * p.tangentialDamping() / std::sqrt(effectiveMass);
    bound.springRate = kContactPointCompliance * p.tangentialStiffness / effectiveMass;
    auto within = [&](double dt) {
      return stickingGrowth(2.0 * bound.dampingRate * dt, 2.0 * bound.springRate * dt * dt, halfStep) <=
             1.0 + kStickingGrowth;
    };
    if (within(dtMax)) return bound;
    double lo = 0.0, hi = dtMax;
    for (int s = 0; s < 60; ++s) {
      const double mid = 0.5 * (lo + hi);
      (within(mid) ? lo : hi) = mid;
    }
    bound.dt = lo;
    return bound;
  };
  const TangentialBound pair = hasPairs ? of(grains, 0.5 * mass, false) : TangentialBound{};
  if (!hasWalls) return pair;
  const TangentialBound wall = of(walls, mass, true);
  return wall.dt < pair.dt ? wall : pair;
}

// ---- Slots ---------------------------------------------------------------------------------------------

// The mass-dependent coefficients of one contact. Computed per contact when grains differ, once per force
// pass when all grains are alike (the paper's monodisperse streams), so that the common case costs no
// division or square root for them.
struct PairCoefficients {
  double effectiveMass = 0.0;      // m_eff, kg
  double normalDamping = 0.0;      // c_n = gamma_n m_eff, kg/s
  double tangentialDamping = 0.0;  // c_t, kg/s
  double halfStepPerMass = 0.0;    // dt / (2 m_eff), s/kg
  double implicitScale = 1.0;      // 1 / (1 + c_n dt / (2 m_eff))

  static PairCoefficients of(double effectiveMass, double normalDampingScale, double tangentialDampingScale,
                             double dt) {
    PairCoefficients k;
    const double s = std::sqrt(effectiveMass);
    k.effectiveMass = effectiveMass;
    k.normalDamping = normalDampingScale * s;
    k.tangentialDamping = tangentialDampingScale * s;
    k.halfStepPerMass = 0.5 * dt / effectiveMass;
    k.implicitScale = 1.0 / (1.0 + k.halfStepPerMass * k.normalDamping);
    return k;
  }
};

// Normal slot: F_n = k_n delta - c_n u, u = (v_i - v_j).n the separation speed (u = -d delta/dt).
struct NormalSpringDashpot {
  double stiffness;     // k_n, N/m
  double dampingScale;  // c_n / sqrt(m_eff), sqrt(N/m)

  double force(double overlap, double u, double damping) const { return stiffness * overlap - damping * u; }

  // The same force with the dashpot taken implicitly for this pair: the separation speed at t+dt is the
  // predicted one corrected by this contact's own change of force over the half kick,
  // u' = u_pred + dt/2 (F' - F_prev)/m_eff, F' = k delta - c u' - pull. Exact for a binary collision;
  // second order in dt where the dashpot is large (e -> 0) while the plain predictor loses accuracy.
  double implicitForce(double overlap, double uPredicted, double previousTotal, double pull,
                       const PairCoefficients& k) const {
    const double spring = stiffness * overlap;
    const double u = (uPredicted + k.halfStepPerMass * (spring - pull - previousTotal)) * k.implicitScale;
    return spring - k.normalDamping * u;
  }

  // Contact onset within the step, at a fraction `before` of it still apart. The trapezoid of the
  // velocity-Verlet kick counts F' dt/2 for this step; the force really acts over (1 - before) dt and
  // starts at the dashpot's c_n |u| (the spring is zero there): the difference is this impulse (N s,
  // along n on grain i).
  static double onsetImpulse(double before, double forceNow, double uAtOnset, double damping, double dt) {
    const double forceAtOnset = -damping * uAtOnset;
    return 0.5 * dt * ((forceAtOnset + forceNow) * (1.0 - before) - forceNow);
  }

  // Contact end within the step, at a fraction `inside` of it still overlapping. The kick counted
  // F_prev dt/2; the force acts over `inside` dt and ends at the dashpot's -c_n u_exit.
  static double exitImpulse(double inside, double previousForce, double uPredicted, double pullAcceleration,
                            const PairCoefficients& k, double dt) {
    const double h = k.halfStepPerMass;
    const double uExit =
        (uPredicted - h * (2.0 - inside) * previousForce + dt * pullAcceleration * (inside - 1.0)) /
        (1.0 + h * k.normalDamping * inside);
    const double forceAtExit = -k.normalDamping * uExit;
    return 0.5 * dt * ((previousForce + forceAtExit) * inside - previousForce);
  }
};

// Tangential slot: spring-dashpot on the elastic tangential displacement xi (history), truncated at
// |F_t| <= mu F_n with F_n the repulsive spring-dashpot force (cohesion not subtracted), Silbert 2001.
struct TangentialSpringCoulomb {
  double stiffness;     // k_t, N/m
  double dampingScale;  // c_t / sqrt(m_eff), sqrt(N/m)
  double friction;      // mu

  // How far in time, s, the stored spring runs ahead of xi: it holds xi + v_t lead. With event correction
  // (scheme "verlet", predicted velocities at t + dt) lead = dt/2, so that xi advances by the trapezoid rule,
  // xi(t + dt) = stored + v_t(t + dt) dt/2; without (LAMMPS's scheme, half-step velocities) lead = 0 and the
  // slip is v_t dt.
  template <bool Events>
  static constexpr double lead(double dt) {
    return Events ? 0.5 * dt : 0.0;
  }

  // Rotates the stored displacement into the tangent plane of n, then adds this step's slip. Projecting out
  // p = xi.n shortens xi by sqrt(1 - q), q = p^2/|xi|^2, which is restored (a rigidly rotating pair keeps
  // its spring). Up to q = kSeriesLimit (a normal turned by up to kSeriesTurn in the step, far beyond the
  // ~1e-4 rad of a sliding contact's step) by the series of 1/sqrt(1 - q), which is exact there to rounding
  // and which the vectorised pass (kernel_detail::lawLane) shares; beyond it by the square root. A spring
  // along n to rounding (|xi|^2 - p^2 <= 0) has nothing left to restore.
  static constexpr double kSeriesLimit = 1e-4;  // q; the series' first term left out, 35 q^4 / 128 < 3e-17
  static constexpr double kSeriesTurn = 1e-2;   // rad, sqrt(kSeriesLimit)
  static constexpr double restoreSeries(double q) { return 1.0 + q * (0.5 + q * (0.375 + q * 0.3125)); }
  static Vec3 carry(Vec3 xi, const Vec3& n, const Vec3& slip) {
    const double before = norm2(xi);
    const double p = dot(xi, n);
    const double q = before > 0.0 ? p * p / before : 0.0;
    xi -= n * p;
    if (q <= kSeriesLimit)
      xi *= restoreSeries(q);
    else if (const double after = before - p * p; after > 0.0)
      xi *= std::sqrt(before / after);
    return xi + slip;
  }

  // Returns F_t on grain i and updates xi so that the spring stays consistent when the force slides.
  Vec3 force(Vec3& xi, const Vec3& tangentialVelocity, double damping, double normalForce) const {
    Vec3 f = -stiffness * xi - damping * tangentialVelocity;
    const double limit = friction * std::max(normalForce, 0.0);
    const double f2 = norm2(f);
    if (f2 > limit * limit) {
      f *= limit / std::sqrt(f2);
      if (stiffness > 0.0) xi = -(1.0 / stiffness) * (f + damping * tangentialVelocity);
    }
    return f;
  }

  // The step in which a contact begins, at a fraction `before` of it still apart: the part in contact,
  // sigma = (1 - before) dt, taken as one implicit trapezoid step of this contact alone. The force starts at
  // the dashpot's -c_t v_t cut at mu times the normal force at the onset, N, with the spring set to match
  // where it slides; the slip velocity ends at v_t' = v_t + 3.5 sigma / (2 m_eff) (F_onset + F') (the
  // contact's own impulse, kContactPointCompliance) and the spring at xi + sigma (v_t + v_t') / 2, or where
  // F' slides, at the cut force's. halfStepPerMass: dt / (2 m_eff), s/kg; vt: the predicted slip
  // velocity, which holds none of this contact's force yet. Returns F' (on grain i), the stored spring
  // (lead ahead) and the impulse on i that the kick's trapezoid (F' dt/2 for the step) misses, N s. With
  // the predicted v_t in the spring and the dashpot instead, the error was first order in dt where the
  // tangential dashpot is strong (docs/model.md, "Strong damping"). (At the end of a contact there is
  // nothing to add: the normal force, and with it the Coulomb limit, is down to zero before the overlap is.)
  struct Onset {
    Vec3 force, spring, impulse;
  };
  Onset onsetStep(Vec3 xi, const Vec3& vt, double damping, double normalAtOnset, double normalNow,
                  double before, double dt, double halfStepPerMass, double lead) const {
    const double inside = 1.0 - before, sigma = inside * dt;
    const double compliance = kContactPointCompliance * halfStepPerMass * inside;  // s/kg, over sigma
    const Vec3 atOnset = force(xi, vt, damping, normalAtOnset);
    const double series = 0.5 * stiffness * sigma + damping;  // N s/m: F' = -k_t xi' - c_t v_t'
    Vec3 f = (-stiffness * (xi + vt * (0.5 * sigma)) - series * (vt + atOnset * compliance)) *
             (1.0 / (1.0 + series * compliance));
    const double limit = friction * std::max(normalNow, 0.0);
    const double f2 = norm2(f);
    const bool slides = f2 > limit * limit;
    if (slides) f *= limit / std::sqrt(f2);
    const Vec3 slip = vt + (atOnset + f) * compliance;
    xi = slides && stiffness > 0.0 ? -(1.0 / stiffness) * (f + damping * slip)
                                   : xi + (vt + slip) * (0.5 * sigma);
    return {f, xi + slip * lead, ((atOnset + f) * inside - f) * (0.5 * dt)};
  }
};
struct NoTangential {};

// Cohesion slot: a constant pull F_coh that switches on the first time the surfaces touch and off once the
// gap exceeds l_c (paper Appendix; W_coh = F_coh l_c). The "touched" flag lives in the contact history.
struct HystereticCohesion {
  double force;  // F_coh, N
  double range;  // l_c, m
};
struct NoCohesion {};

// A contact law is the composition of the slots; the kernel specialises on the types, so a scene without
// friction or cohesion never computes them.
template <class Tangential, class Cohesion>
struct ContactLaw {
  NormalSpringDashpot normal;
  Tangential tangential;
  Cohesion cohesion;
  static constexpr bool kFriction = !std::is_same_v<Tangential, NoTangential>;
  static constexpr bool kCohesion = !std::is_same_v<Cohesion, NoCohesion>;
};

}  // namespace gd
