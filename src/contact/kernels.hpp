// The per-step contact kernels: flat loops over the contact tables, specialised at compile time on the
// contact law (friction, cohesion) and on whether the integrator corrects contact events.
//
// Event correction (scheme "verlet"): velocity Verlet integrates forces with the trapezoid rule, which is
// only first order across a jump of the force, and the dashpot and the cohesion jump when a contact starts
// or ends (paper Appendix: the contact ends when delta returns to zero, the pull when the gap exceeds l_c).
// At such an event the kernel locates it within the step by linear interpolation of the overlap and adds
// the impulse the trapezoid missed (NormalSpringDashpot::onsetImpulse / exitImpulse, and F_coh dt (1/2 - f)
// for the pull). With the dashpot taken implicitly per pair this makes restitution, contact time and capture
// speed second order in dt (tests/test_collisions.cpp, bench/speed_vs_error).
#pragma once

#include <algorithm>
#include <cstdint>
#include <limits>
#include <vector>

#if defined(__AVX2__)
#include <immintrin.h>
#endif

#include "collision/wall_geometry.hpp"
#include "contact/contact_table.hpp"
#include "contact/laws.hpp"
#include "core/vec3.hpp"

namespace gd {

constexpr std::uint32_t kNoGrain = UINT32_MAX;

// A velocity jump to apply after the kick: impulse on grain i (and its opposite on j, or on wall `wall` for
// a grain-wall contact), N s, and, for its tangential part J_t, the lever n x J_t, N s: i's spin changes by
// -r_i (n x J_t) / I_i and j's by -r_j (n x J_t) / I_j, as the torques of the contact force do.
struct EventImpulse {
  std::uint32_t i, j;
  Vec3 impulse;
  std::uint32_t wall = kNoGrain;
  Vec3 lever{};
};

// Per-task results the run reports.
struct alignas(64) KernelTally {     // one cache line: tasks on different threads never share one
  double maxOverlapRatio = 0.0;      // max delta / (r_i + r_j), or delta / (2 r) against walls
  std::uint64_t wallCrossings = 0;   // contact-steps with a grain centre past a wall's surface
  std::uint64_t activeContacts = 0;  // overlapping pairs at the last evaluation
  std::uint64_t eventContacts = 0;   // contacts that started, ended or switched cohesion (scalar path)
  // Idle pairs in full chunks and busy ones in light chunks, beyond what a fresh layout would leave.
  std::uint64_t misplacedPairs = 0;
  void merge(const KernelTally& o) {
    maxOverlapRatio = std::max(maxOverlapRatio, o.maxOverlapRatio);
    wallCrossings += o.wallCrossings;
    activeContacts += o.activeContacts;
    eventContacts += o.eventContacts;
    misplacedPairs += o.misplacedPairs;
  }
};

// Grain arrays the kernels read and write.
struct KernelGrains {
  const Vec3* position;
  const Vec3* velocity;         // predicted velocity at t + dt (integrator's choice)
  const Vec3* angularVelocity;  // likewise
  const double* radius;
  const double* inverseMass;
  Vec3* force;
  Vec3* torque;
  // Every grain's radius, m, when all grains are alike (the kernels' `Uniform`): they then read no radius
  // array, whose lines the vectorised pass never brings into cache.
  double uniformRadius;
  // Whether position, velocity and angularVelocity each have storage for one more Vec3 past the last grain
  // (Grains::keepSpare): gatherGroup then loads a grain's (x, y, z) as four doubles, the fourth unused,
  // which measured faster than the masked three-lane load it takes otherwise.
  bool spare = false;
};

// What one contact does this step.
struct Interaction {
  Vec3 force;              // on grain i, N
  Vec3 tangential;         // its tangential part, N (for torques)
  double impulse;          // event impulse on i along n, N s
  Vec3 tangentialImpulse;  // event impulse on i in the tangent plane, N s
};

template <class Law>
inline double tangentialScale(const Law& law) {
  if constexpr (Law::kFriction) return law.tangential.dampingScale;
  return 0.0;
}

namespace kernel_detail {

// Hysteresis of the cohesion flag; returns whether the contact has anything to compute.
template <class Law, bool Events>
inline bool active(const Law& law, const ContactState& st, double overlap, bool& touchedNow) {
  touchedNow = Law::kCohesion && st.touched();
  if constexpr (Law::kCohesion) {
    if (overlap > 0.0)
      touchedNow = true;
    else if (touchedNow && -overlap > law.cohesion.range)
      touchedNow = false;
  }
  const bool wasInContact = Events && st.overlapPrev > 0.0;
  return overlap > 0.0 || wasInContact || touchedNow || (Law::kCohesion && Events && st.touched());
}

// The laws of one contact. `relative` is the velocity of i's surface point relative to the other body's at
// the contact, `u` the normal separation speed of the centres.
template <class Law, bool Events>
inline Interaction interact(const Law& law, ContactState& st, Vec3* spring, bool touchedNow, double overlap,
                            const Vec3& n, double u, const Vec3& relative, const PairCoefficients& k,
                            double dt) {
  Interaction out{{0, 0, 0}, {0, 0, 0}, 0.0, {0, 0, 0}};
  const bool inContact = overlap > 0.0;
  const bool touchedPrev = st.touched();
  const double cn = k.normalDamping;
  double pull = 0.0, pullPrev = 0.0;
  if constexpr (Law::kCohesion) {
    pull = touchedNow ? law.cohesion.force : 0.0;
    pullPrev = touchedPrev ? law.cohesion.force : 0.0;
  }
  double normal = 0.0;  // spring-dashpot normal force, N
  double before = 0.0;  // fraction of the step before the onset
  const bool onset = Events && inContact && st.overlapPrev <= 0.0;
  if (onset) before = -st.overlapPrev / (overlap - st.overlapPrev);
  if (inContact) {
    if constexpr (Events) {
      normal = law.normal.implicitForce(overlap, u, st.forcePrev - pullPrev, pull, k);
      if (onset) out.impulse += NormalSpringDashpot::onsetImpulse(before, normal, u, cn, dt);
    } else {
      normal = law.normal.force(overlap, u, cn);
    }
    if constexpr (Law::kFriction) {
      // The stored spring runs TangentialSpringCoulomb::lead ahead of xi.
      const double lead = TangentialSpringCoulomb::lead<Events>(dt);
      const Vec3 vt = relative - n * dot(relative, n);
      if (onset) {
        const auto step =
            law.tangential.onsetStep(TangentialSpringCoulomb::carry(*spring, n, {}), vt, k.tangentialDamping,
                                     -cn * u, normal, before, dt, k.halfStepPerMass, lead);
        out.tangential = step.force, *spring = step.spring, out.tangentialImpulse = step.impulse;
      } else {
        Vec3 xi = TangentialSpringCoulomb::carry(*spring, n, vt * (dt - lead));
        out.tangential = law.tangential.force(xi, vt, k.tangentialDamping, normal);
        *spring = Events ? xi + vt * lead : xi;
      }
    }
  } else {
    if constexpr (Events) {
      if (st.overlapPrev > 0.0) {
        const double inside = st.overlapPrev / (st.overlapPrev - overlap);
        out.impulse +=
            NormalSpringDashpot::exitImpulse(inside, st.forcePrev, u, -pull / k.effectiveMass, k, dt);
      }
    }
    if constexpr (Law::kFriction) *spring = Vec3{};
  }
  if constexpr (Law::kCohesion && Events) {
    const double F = law.cohesion.force;
    if (touchedNow && !touchedPrev) out.impulse += -F * dt * (0.5 - before);
    if (touchedPrev && !touchedNow) {
      const double inside =
          std::clamp((st.overlapPrev + law.cohesion.range) / (st.overlapPrev - overlap), 0.0, 1.0);
      out.impulse += F * dt * (0.5 - inside);
    }
  }
  out.force = n * (normal - pull) + out.tangential;
  st.overlapPrev = overlap;
  st.forcePrev = inContact ? normal : 0.0;
  st.flags = touchedNow ? (st.flags | ContactState::kTouched) : (st.flags & ~ContactState::kTouched);
  return out;
}

}  // namespace kernel_detail

namespace kernel_detail {

// The laws of one contact, every case (events, cohesion switching), scalar, grain-grain and grain-wall alike:
// from its state st and spring (in and out), the overlap, m, the unit normal n (from the other body to grain
// i), the velocity v of i relative to the other body's centre (or the wall), m/s, the spin term o (w_i r_i +
// w_j r_j, or w_i r_i), m/s, and 1/m_i + 1/m_j (or 1/m_i), 1/kg. Returns whether the contact acts (in
// touch, or cohesive, or ending a contact), and then the force on i, N, the torque lever n x F_t, N, the
// event impulse on i, N s, and its tangential part's lever n x J_t, N s (EventImpulse).
template <class Law, bool Events, bool Uniform>
inline bool scalarLaws(const Law& law, ContactState& st, Vec3& spring, double overlap, const Vec3& n,
                       const Vec3& v, [[maybe_unused]] const Vec3& o, double massSum, double dt,
                       const PairCoefficients& uniform, Vec3& force, Vec3& lever, Vec3& impulse,
                       Vec3& impulseLever) {
  force = lever = impulse = impulseLever = Vec3{};
  bool touchedNow;
  if (!active<Law, Events>(law, st, overlap, touchedNow)) {
    st.overlapPrev = overlap;
    st.forcePrev = 0.0;
    spring = Vec3{};
    return false;
  }
  const PairCoefficients k =
      Uniform ? uniform
              : PairCoefficients::of(1.0 / massSum, law.normal.dampingScale, tangentialScale(law), dt);
  Vec3 relative = v;
  if constexpr (Law::kFriction) relative -= cross(o, n);
  const Interaction out =
      interact<Law, Events>(law, st, &spring, touchedNow, overlap, n, dot(v, n), relative, k, dt);
  force = out.force;
  if constexpr (Law::kFriction) lever = cross(n, out.tangential);
  impulse = n * out.impulse;
  if constexpr (Law::kFriction && Events) {
    impulse += out.tangentialImpulse;
    impulseLever = cross(n, out.tangentialImpulse);
  }
  return true;
}

// One grain-grain contact through scalarLaws: the force on i and the torque lever n x F_t.
template <class Law, bool Events, bool Uniform>
inline void pairScalar(const Law& law, const KernelGrains& g, PairContacts& t, std::uint32_t c, double dt,
                       const PairCoefficients& uniform, std::vector<EventImpulse>& events, Vec3& force,
                       Vec3& lever) {
  const std::uint32_t i = t.pair[c][0], j = t.pair[c][1];
  const double ri = Uniform ? g.uniformRadius : g.radius[i], rj = Uniform ? g.uniformRadius : g.radius[j];
  ContactState st = t.history.pairState(c);
  Vec3 spring = Law::kFriction ? t.history.spring(c) : Vec3{};
  const Vec3 dx = g.position[i] - g.position[j];
  const double dist = std::sqrt(norm2(dx));
  const Vec3 n = dx * (1.0 / dist);
  Vec3 o{};
  if constexpr (Law::kFriction) o = g.angularVelocity[i] * ri + g.angularVelocity[j] * rj;
  Vec3 impulse, impulseLever;
  scalarLaws<Law, Events, Uniform>(law, st, spring, ri + rj - dist, n, g.velocity[i] - g.velocity[j], o,
                                   Uniform ? 0.0 : g.inverseMass[i] + g.inverseMass[j], dt, uniform, force,
                                   lever, impulse, impulseLever);
  t.history.setPairState(c, st);
  if constexpr (Law::kFriction) t.history.setSpring(c, spring);
  if (Events && impulse != Vec3{}) events.push_back({i, j, impulse, kNoGrain, impulseLever});
}

// Per-pass constants of lawLane: the laws' parameters (k_n, N/m; k_t, N/m; mu; c_t / sqrt(m_eff); F_coh, N;
// l_c, m) and dt, s.
struct LaneLaw {
  double kn = 0.0, kt = 0.0, invKt = 0.0, mu = 0.0, ctScale = 0.0, pullForce = 0.0, range = 0.0, dt = 0.0;
  double normalDampingScale = 0.0;  // c_n / sqrt(m_eff)
  template <class Law>
  static LaneLaw of(const Law& law, double dt) {
    LaneLaw c;
    c.kn = law.normal.stiffness;
    c.normalDampingScale = law.normal.dampingScale;
    if constexpr (Law::kCohesion) c.pullForce = law.cohesion.force, c.range = law.cohesion.range;
    if constexpr (Law::kFriction) {
      c.kt = law.tangential.stiffness;
      c.mu = law.tangential.friction;
      c.ctScale = law.tangential.dampingScale;
    }
    c.invKt = c.kt > 0.0 ? 1.0 / c.kt : 0.0;
    c.dt = dt;
    return c;
  }
};

// The laws of one contact in a vectorised pass, grain-grain and grain-wall alike, for the common case (a
// contact that stays in or out of contact, cohesion neither switching on nor off): from the overlap, m, the
// unit normal n (from the other body to grain i), the velocity v of i relative to the other body's centre
// (or the wall), m/s, the spin term o (w_i r_i + w_j r_j, or w_i r_i), m/s, and 1/m_i + 1/m_j (or 1/m_i),
// 1/kg. Sets `special` for the other cases and leaves their history (op ... ez0) as it was, for the scalar
// path; else updates it and returns the force on i (fx, fy, fz), N, and the torque lever n x F_t (wx, wy,
// wz), N. No control flow (select, flags as 0/1 integers): it must stay vectorisable where it is inlined.
template <class Law, bool Events, bool Uniform>
[[gnu::always_inline]] inline void lawLane(const LaneLaw& c, const PairCoefficients& uniform, double overlap,
                                           double nx, double ny, double nz, double vx, double vy, double vz,
                                           [[maybe_unused]] double ox, [[maybe_unused]] double oy,
                                           [[maybe_unused]] double oz, [[maybe_unused]] double massSum,
                                           double& op, double& fp, [[maybe_unused]] std::uint32_t& fl,
                                           [[maybe_unused]] double& ex0, [[maybe_unused]] double& ey0,
                                           [[maybe_unused]] double& ez0, std::uint32_t& special, double& fx,
                                           double& fy, double& fz, double& wx, double& wy, double& wz) {
  const double kn = c.kn, dt = c.dt;
  [[maybe_unused]] const double kt = c.kt, invKt = c.invKt, mu = c.mu, ctScale = c.ctScale;
  [[maybe_unused]] const double pullForce = c.pullForce, range = c.range;
  const bool inContact = overlap > 0.0;
  const double prevOverlap = op;
  // Flags as 0/1 integers combined bitwise: the vectoriser handles neither && and || (control flow)
  // nor arithmetic on bool.
  const std::uint32_t in = inContact ? 1u : 0u;
  std::uint32_t tp = 0u, tn = 0u;
  if constexpr (Law::kCohesion) {
    tp = fl & ContactState::kTouched;
    tn = in | (tp & (-overlap <= range ? 1u : 0u));
  }
  const std::uint32_t eventBits = Events ? ((prevOverlap > 0.0 ? 1u : 0u) ^ in) : 0u;
  // The stored spring's part along the new normal, p, and q = p^2 / |xi|^2 (TangentialSpringCoulomb::carry):
  // a spring that leaves the new tangent plane by more than TangentialSpringCoulomb::kSeriesTurn (the normal
  // turned that far towards it in the step) goes to the scalar path, so that this pass restores the spring's
  // length by the series alone.
  [[maybe_unused]] double oldX = 0.0, oldY = 0.0, oldZ = 0.0, p = 0.0, q = 0.0;
  std::uint32_t turned = 0u;
  if constexpr (Law::kFriction) {
    oldX = ex0, oldY = ey0, oldZ = ez0;
    const double before = oldX * oldX + oldY * oldY + oldZ * oldZ;
    p = oldX * nx + oldY * ny + oldZ * nz;
    q = p * p / (before > 0.0 ? before : 1.0);
    turned = q > TangentialSpringCoulomb::kSeriesLimit ? 1u : 0u;
  }
  special = eventBits | (tn ^ tp) | turned;
  const bool isSpecial = special != 0u;
  const bool touchedPrev = tp != 0u, touchedNow = tn != 0u;
  // Mass coefficients.
  double meff, cn, ct, h, scale;
  if constexpr (Uniform) {
    meff = uniform.effectiveMass, cn = uniform.normalDamping, ct = uniform.tangentialDamping;
    h = uniform.halfStepPerMass, scale = uniform.implicitScale;
  } else {
    meff = 1.0 / massSum;
    const double sm = std::sqrt(meff);
    cn = c.normalDampingScale * sm, ct = ctScale * sm;
    h = 0.5 * dt / meff, scale = 1.0 / (1.0 + h * cn);
  }
  (void)meff;
  const double u = vx * nx + vy * ny + vz * nz;
  const double pull = touchedNow ? pullForce : 0.0, pullPrev = touchedPrev ? pullForce : 0.0;
  const double spr = kn * overlap;
  double normal;
  if constexpr (Events)
    normal = spr - cn * ((u + h * (spr - pull - (fp - pullPrev))) * scale);
  else
    normal = spr - cn * u;
  normal = inContact ? normal : 0.0;
  double tx = 0.0, ty = 0.0, tz = 0.0, sx = 0.0, sy = 0.0, sz = 0.0;
  if constexpr (Law::kFriction) {
    // Relative velocity of the surfaces at the contact, its tangential part.
    const double rx = vx - (oy * nz - oz * ny), ry = vy - (oz * nx - ox * nz), rz = vz - (ox * ny - oy * nx);
    const double rn = rx * nx + ry * ny + rz * nz;
    const double vtx = rx - rn * nx, vty = ry - rn * ny, vtz = rz - rn * nz;
    // Carry the spring into the new tangent plane (TangentialSpringCoulomb::carry), add the slip.
    const double keep = TangentialSpringCoulomb::restoreSeries(q);
    // The stored spring runs TangentialSpringCoulomb::lead ahead of xi.
    const double lead = TangentialSpringCoulomb::lead<Events>(dt), slipTime = dt - lead;
    double ex = (oldX - p * nx) * keep + vtx * slipTime, ey = (oldY - p * ny) * keep + vty * slipTime,
           ez = (oldZ - p * nz) * keep + vtz * slipTime;
    // Spring-dashpot force, truncated at mu F_n (TangentialSpringCoulomb::force).
    double ftx = -kt * ex - ct * vtx, fty = -kt * ey - ct * vty, ftz = -kt * ez - ct * vtz;
    const double limit = mu * (normal > 0.0 ? normal : 0.0);
    const double f2 = ftx * ftx + fty * fty + ftz * ftz;
    const bool slides = f2 > limit * limit;
    const double cut = slides ? limit / std::sqrt(f2 > 0.0 ? f2 : 1.0) : 1.0;
    ftx *= cut, fty *= cut, ftz *= cut;
    const bool reset = slides && kt > 0.0;  // keep the spring consistent with the sliding force
    ex = reset ? -(ftx + ct * vtx) * invKt : ex;
    ey = reset ? -(fty + ct * vty) * invKt : ey;
    ez = reset ? -(ftz + ct * vtz) * invKt : ez;
    tx = inContact ? ftx : 0.0, ty = inContact ? fty : 0.0, tz = inContact ? ftz : 0.0;
    if constexpr (Events) ex += vtx * lead, ey += vty * lead, ez += vtz * lead;  // stored, lead ahead
    sx = inContact ? ex : 0.0, sy = inContact ? ey : 0.0, sz = inContact ? ez : 0.0;
    // Special contacts keep their state for the scalar path.
    ex0 = isSpecial ? oldX : sx;
    ey0 = isSpecial ? oldY : sy;
    ez0 = isSpecial ? oldZ : sz;
  }
  const double total = normal - pull;
  fx = nx * total + tx, fy = ny * total + ty, fz = nz * total + tz;
  wx = ny * tz - nz * ty, wy = nz * tx - nx * tz, wz = nx * ty - ny * tx;
  op = isSpecial ? prevOverlap : overlap;
  fp = isSpecial ? fp : normal;
  if constexpr (Law::kCohesion) fl = isSpecial ? fl : tn;
}

// Whether any of the n flags is set (a vectorised pass of its own: folding it into the laws' pass changes
// how GCC vectorises that pass).
inline bool anySet(const std::uint32_t* flags, std::size_t n) {
  std::uint32_t any = 0;
#pragma omp simd reduction(| : any)
  for (std::size_t q = 0; q < n; ++q)
    any |= flags[q];
  return any != 0;
}

// Adds n contacts' overlaps to the tally: ov holds delta / (r_i + r_j) (delta / 2 r_i against walls), or,
// Uniform, delta itself, m, divided once after the max by `uniformDivisor` (2 r): a division by a positive
// constant is monotonic and correctly rounded, so max(delta) / 2r is max(delta / 2r) to the bit.
template <bool Uniform>
inline void tallyOverlaps(const double* ov, std::size_t n, double uniformDivisor, KernelTally& tally) {
  double maxRatio = Uniform ? 0.0 : tally.maxOverlapRatio;
  std::uint64_t active = 0;
#pragma omp simd reduction(max : maxRatio) reduction(+ : active)
  for (std::size_t q = 0; q < n; ++q) {
    maxRatio = std::max(maxRatio, ov[q]);
    active += ov[q] > 0.0 ? 1 : 0;
  }
  tally.maxOverlapRatio = Uniform ? std::max(tally.maxOverlapRatio, maxRatio / uniformDivisor) : maxRatio;
  tally.activeContacts += active;
}

// Rows of a chunk's gathered pair data: x_i - x_j (0-2, m), v_i - v_j (3-5, m/s), w_i r_i + w_j r_j (6-8,
// m/s), r_i + r_j (9, m), 1/m_i + 1/m_j (10, 1/kg).
constexpr int kGathered = 11;

#if defined(__AVX2__)
#if defined(__AVX512F__) && defined(__AVX512VL__)
#pragma GCC diagnostic push
// GCC 12 reports its own _mm512_undefined_pd (inside the 256- to 512-bit widening) as maybe uninitialised
// where gatherGroup inlines transposeStore.
#pragma GCC diagnostic ignored "-Wmaybe-uninitialized"
// Pairs per group of gatherGroup: one 8-lane row store per 3-vector component.
constexpr std::size_t kGroup = 8;

// Eight 4-lane values (x, y, z, 0) as three 8-lane rows x, y, z, stored at rx, ry, rz (64-byte aligned).
[[gnu::always_inline]] inline void transposeStore(const __m256d (&a)[8], double* rx, double* ry, double* rz) {
  const __m512d a01 = _mm512_mask_broadcast_f64x4(_mm512_zextpd256_pd512(a[0]), 0xF0, a[1]);
  const __m512d a23 = _mm512_mask_broadcast_f64x4(_mm512_zextpd256_pd512(a[2]), 0xF0, a[3]);
  const __m512d a45 = _mm512_mask_broadcast_f64x4(_mm512_zextpd256_pd512(a[4]), 0xF0, a[5]);
  const __m512d a67 = _mm512_mask_broadcast_f64x4(_mm512_zextpd256_pd512(a[6]), 0xF0, a[7]);
  // Per 128-bit lane: [x0 x2 z0 z2 x1 x3 z1 z3] and [y0 y2 . . y1 y3 . .], likewise for 4-7.
  const __m512d lo0 = _mm512_unpacklo_pd(a01, a23), hi0 = _mm512_unpackhi_pd(a01, a23);
  const __m512d lo1 = _mm512_unpacklo_pd(a45, a67), hi1 = _mm512_unpackhi_pd(a45, a67);
  const __m512i first = _mm512_setr_epi64(0, 4, 1, 5, 8, 12, 9, 13);
  const __m512i second = _mm512_setr_epi64(2, 6, 3, 7, 10, 14, 11, 15);
  _mm512_store_pd(rx, _mm512_permutex2var_pd(lo0, first, lo1));
  _mm512_store_pd(ry, _mm512_permutex2var_pd(hi0, first, hi1));
  _mm512_store_pd(rz, _mm512_permutex2var_pd(lo0, second, lo1));
}
#else
constexpr std::size_t kGroup = 4;  // AVX2: one 4-lane row store per component

// Four 4-lane values (x, y, z, .) as three 4-lane rows x, y, z, stored at rx, ry, rz (32-byte aligned).
[[gnu::always_inline]] inline void transposeStore(const __m256d (&a)[4], double* rx, double* ry, double* rz) {
  // [x0 x1 z0 z1], [y0 y1 . .], [x2 x3 z2 z3], [y2 y3 . .], then the 128-bit halves recombined.
  const __m256d lo01 = _mm256_unpacklo_pd(a[0], a[1]), hi01 = _mm256_unpackhi_pd(a[0], a[1]);
  const __m256d lo23 = _mm256_unpacklo_pd(a[2], a[3]), hi23 = _mm256_unpackhi_pd(a[2], a[3]);
  _mm256_store_pd(rx, _mm256_permute2f128_pd(lo01, lo23, 0x20));
  _mm256_store_pd(ry, _mm256_permute2f128_pd(hi01, hi23, 0x20));
  _mm256_store_pd(rz, _mm256_permute2f128_pd(lo01, lo23, 0x31));
}
#endif

// A grain's (x, y, z) in lanes 0-2; lane 3 is never used: with Spare, whatever follows (the next grain's x,
// or the array's spare storage, KernelGrains::spare), else zero from a masked load.
template <bool Spare>
[[gnu::always_inline]] inline __m256d loadXyz(const Vec3& a) {
  if constexpr (Spare) return _mm256_loadu_pd(&a.x);
  return _mm256_maskload_pd(&a.x, _mm256_setr_epi64x(-1, -1, -1, 0));
}

// gatherPairs for kGroup pairs from q (a multiple of kGroup), all grains alike: per pair, each difference
// (or sum) of the two grains' 3-vectors as one 4-lane operation (the fourth lane unused), then the group
// transposed into the rows. The same operations, hence the same bits, as the scalar loop. Without Motion,
// the positions' rows alone (gatherSeparations).
template <bool Friction, bool Spare, std::size_t Chunk, bool Motion = true>
[[gnu::always_inline]] inline void gatherGroup(const KernelGrains& g, const std::uint32_t* pr, std::size_t q,
                                               double uniformRadius, double (&rows)[kGathered][Chunk]) {
  __m256d d[kGroup], v[kGroup], o[kGroup];
  const __m256d r = _mm256_set1_pd(uniformRadius);
  for (std::size_t k = 0; k < kGroup; ++k) {
    const std::uint32_t i = pr[2 * (q + k)], j = pr[2 * (q + k) + 1];
    d[k] = _mm256_sub_pd(loadXyz<Spare>(g.position[i]), loadXyz<Spare>(g.position[j]));
    if constexpr (!Motion) continue;
    v[k] = _mm256_sub_pd(loadXyz<Spare>(g.velocity[i]), loadXyz<Spare>(g.velocity[j]));
    if constexpr (Friction)
      o[k] = _mm256_mul_pd(
          _mm256_add_pd(loadXyz<Spare>(g.angularVelocity[i]), loadXyz<Spare>(g.angularVelocity[j])), r);
  }
  transposeStore(d, &rows[0][q], &rows[1][q], &rows[2][q]);
  if constexpr (!Motion) return;
  transposeStore(v, &rows[3][q], &rows[4][q], &rows[5][q]);
  if constexpr (Friction) transposeStore(o, &rows[6][q], &rows[7][q], &rows[8][q]);
}
#if defined(__AVX512F__) && defined(__AVX512VL__)
#pragma GCC diagnostic pop
#endif
#endif

// Fills the rows for the n pairs `pr`. A scalar loop on purpose (x and y in pairs): each grain's x, y, z are
// contiguous, and GCC's vectorisation of it assembles every lane from single loads (about three times the
// instructions). With AVX2 and all grains alike, kGroup pairs at a time (eight with AVX-512, else four) by
// gatherGroup (`rows` 64-byte aligned).
template <bool Friction, bool Uniform, std::size_t Chunk>
[[gnu::optimize("no-tree-vectorize")]] void gatherPairs(const KernelGrains& g, const std::uint32_t* pr,
                                                        std::size_t n, double uniformRadius,
                                                        double (&rows)[kGathered][Chunk]) {
  std::size_t q0 = 0;
#if defined(__AVX2__)
  if constexpr (Uniform) {
    if (g.spare)
      for (; q0 + kGroup <= n; q0 += kGroup)
        gatherGroup<Friction, true>(g, pr, q0, uniformRadius, rows);
    else
      for (; q0 + kGroup <= n; q0 += kGroup)
        gatherGroup<Friction, false>(g, pr, q0, uniformRadius, rows);
  }
#endif
  for (std::size_t q = q0; q < n; ++q) {
    const std::uint32_t i = pr[2 * q], j = pr[2 * q + 1];
    const Lanes2 d = xyOf(g.position[i]) - xyOf(g.position[j]);
    const Lanes2 v = xyOf(g.velocity[i]) - xyOf(g.velocity[j]);
    rows[0][q] = d[0], rows[1][q] = d[1], rows[2][q] = g.position[i].z - g.position[j].z;
    rows[3][q] = v[0], rows[4][q] = v[1], rows[5][q] = g.velocity[i].z - g.velocity[j].z;
    if constexpr (!Uniform) {
      rows[9][q] = g.radius[i] + g.radius[j];
      rows[10][q] = g.inverseMass[i] + g.inverseMass[j];
    }
    if constexpr (Friction) {
      const Vec3 &wi = g.angularVelocity[i], &wj = g.angularVelocity[j];
      if constexpr (Uniform) {
        const Lanes2 o = (xyOf(wi) + xyOf(wj)) * uniformRadius;
        rows[6][q] = o[0], rows[7][q] = o[1], rows[8][q] = (wi.z + wj.z) * uniformRadius;
      } else {
        const Vec3 o = wi * g.radius[i] + wj * g.radius[j];
        rows[6][q] = o.x, rows[7][q] = o.y, rows[8][q] = o.z;
      }
    }
  }
}

// Fills rows 0-2 with the n pairs `pr`'s x_i - x_j, m (the light pass's gaps). With AVX2, all grains
// alike and spare storage (KernelGrains::spare), kGroup pairs at a time by gatherGroup's positions alone:
// with AVX-512, force stage 0.907 and 0.908 of the vectoriser's hardware gathers on the stream_small window,
// 0.999 and 0.937 on the dense bed (4 and 6 runs); the same bits but for GCC's contraction
// (`-ffp-contract=off` builds agree).
template <bool Uniform, std::size_t Chunk>
[[gnu::always_inline]] inline void gatherSeparations(const KernelGrains& g,
                                                     const std::uint32_t* __restrict pr, std::size_t n,
                                                     double (&rows)[kGathered][Chunk]) {
  std::size_t q0 = 0;
#if defined(__AVX2__)
  if (Uniform && g.spare)
    for (; q0 + kGroup <= n; q0 += kGroup)
      gatherGroup<false, true, Chunk, false>(g, pr, q0, 0.0, rows);
#endif
  // The rest: positions as flat (N x 3) doubles, the form the vectoriser turns into gathers.
  const double* __restrict x = &g.position[0].x;
#pragma omp simd
  for (std::size_t q = q0; q < n; ++q) {
    const std::size_t a = 3 * std::size_t(pr[2 * q]), b = 3 * std::size_t(pr[2 * q + 1]);
    rows[0][q] = x[a] - x[b], rows[1][q] = x[a + 1] - x[b + 1], rows[2][q] = x[a + 2] - x[b + 2];
  }
}

}  // namespace kernel_detail

// Grain-grain contacts of one segment; scatters forces and torques (each grain belongs to one task).
// `Uniform`: all grains alike, `uniform` holds their pair coefficients.
//
// In chunks of kChunk contacts. The full path: a scalar gather of the pairs' relative kinematics, then a
// branch-free pass the compiler vectorises computes the common case (a contact that stays in or out of
// contact, cohesion neither switching on nor off) and marks the others, which the scalar path then computes
// from their untouched state. A chunk that was mostly idle at the last step first takes a light pass over
// the gaps alone, and only its busy or new contacts, compacted, take the full path. A last pass scatters the
// forces in contact order, so the sums are the same whatever the path or the thread count.
//
// Keep the first pass vectorisable (check with -fopt-info-vec): contiguous accesses through 64-bit offsets,
// structure-of-arrays history, no && / || and no bool arithmetic, selects instead of branches, no calls.
template <class Law, bool Events, bool Uniform>
void pairForces(const Law& law, const KernelGrains& g, PairContacts& t, Segment seg, double dt,
                const PairCoefficients& uniform, std::vector<EventImpulse>& events, KernelTally& tally) {
  constexpr std::uint32_t kChunk = 64;
  alignas(64) double fx[kChunk], fy[kChunk], fz[kChunk], wx[kChunk], wy[kChunk], wz[kChunk], ov[kChunk];
  alignas(64) std::uint32_t special[kChunk];
  // The full pass's gathered relative kinematics (kernel_detail::gatherPairs).
  alignas(64) double gathered[kernel_detail::kGathered][kChunk];
  double *dx = gathered[0], *dy = gathered[1], *dz = gathered[2], *dvx = gathered[3], *dvy = gathered[4],
         *dvz = gathered[5], *spx = gathered[6], *spy = gathered[7], *spz = gathered[8],
         *radiiOf = gathered[9], *massSum = gathered[10];
  const kernel_detail::LaneLaw c = kernel_detail::LaneLaw::of(law, dt);
  const double uniformRadii = Uniform ? g.uniformRadius * 2.0 : 0.0;
  const double* __restrict rad = g.radius;
  const std::uint32_t* __restrict pair = t.pair.empty() ? nullptr : t.pair[0].data();  // (P x 2)
  double* __restrict overlapPrev = t.history.overlapPrev.data();
  double* __restrict forcePrev = t.history.forcePrev.data();
  std::uint32_t* __restrict flags = t.history.flags.data();
  double* __restrict springX = t.history.springX.data();
  double* __restrict springY = t.history.springY.data();
  double* __restrict springZ = t.history.springZ.data();

  // The scatter sums the forces on the lower-index grain of consecutive pairs in registers: pairs are in key
  // order, so a grain's contacts with higher-index neighbours come in a run, and adding each to memory would
  // chain every add of the run through a store and a load.
  std::uint32_t held = kNoGrain;
  Vec3 heldForce{}, heldTorque{};
  auto flush = [&] {
    if (held == kNoGrain) return;
    g.force[held] += heldForce;
    if constexpr (Law::kFriction) g.torque[held] += heldTorque;
  };

  // The full path for the m contacts whose pairs are `prs` and whose history rows are op, fp, fl, ex0, ey0,
  // ez0 (a full chunk's own rows, or copies of a light chunk's busy ones): the gather, the laws' vectorised
  // pass (results in fx ... wz), the tally. It marks in `special` the contacts left to the scalar path and
  // leaves their rows as they were.
  auto fullPass = [&](const std::uint32_t* __restrict prs, std::size_t m, double* __restrict op,
                      double* __restrict fp, [[maybe_unused]] std::uint32_t* __restrict fl,
                      [[maybe_unused]] double* __restrict ex0, [[maybe_unused]] double* __restrict ey0,
                      [[maybe_unused]] double* __restrict ez0) __attribute__((always_inline)) {
    // Gather: the pairs' relative kinematics into the chunk's own unit-stride arrays, so that the laws'
    // pass below has no gathers and few base pointers.
    kernel_detail::gatherPairs<Law::kFriction, Uniform>(g, prs, m, 0.5 * uniformRadii, gathered);
#pragma omp simd
    for (std::size_t q = 0; q < m; ++q) {
      const double dxx = dx[q], dxy = dy[q], dxz = dz[q];
      const double dist = std::sqrt(dxx * dxx + dxy * dxy + dxz * dxz);
      const double inv = 1.0 / dist;
      const double radii = Uniform ? uniformRadii : radiiOf[q];
      const double overlap = radii - dist;
      const double nx = dxx * inv, ny = dxy * inv, nz = dxz * inv;
      kernel_detail::lawLane<Law, Events, Uniform>(
          c, uniform, overlap, nx, ny, nz, dvx[q], dvy[q], dvz[q], spx[q], spy[q], spz[q], massSum[q], op[q],
          fp[q], fl[q], ex0[q], ey0[q], ez0[q], special[q], fx[q], fy[q], fz[q], wx[q], wy[q], wz[q]);
      ov[q] = Uniform ? overlap : overlap / radii;  // uniform: divided once, after the max
    }
    kernel_detail::tallyOverlaps<Uniform>(ov, m, uniformRadii, tally);
  };
  // The scalar path for the contacts the full pass marked; contactOf(q) is the table index of the q-th.
  auto scalarPath = [&](std::size_t m, auto contactOf) {
    if (!kernel_detail::anySet(special, m)) return;  // most chunks have no event
    for (std::size_t q = 0; q < m; ++q) {
      if (!special[q]) continue;
      ++tally.eventContacts;
      Vec3 f, w;
      kernel_detail::pairScalar<Law, Events, Uniform>(law, g, t, contactOf(q), dt, uniform, events, f, w);
      fx[q] = f.x, fy[q] = f.y, fz[q] = f.z, wx[q] = w.x, wy[q] = w.y, wz[q] = w.z;
    }
  };
  // Adds the m contacts' forces and torques (fx ... wz) to their grains, in contact order.
  auto scatter = [&](const std::uint32_t* prs, std::size_t m) {
    for (std::size_t q = 0; q < m; ++q) {
      const std::uint32_t i = prs[2 * q], j = prs[2 * q + 1];
      const bool iLow = i < j;
      const std::uint32_t lo = iLow ? i : j, hi = iLow ? j : i;
      if (lo != held) {
        flush();
        held = lo, heldForce = Vec3{}, heldTorque = Vec3{};
      }
      const Vec3 f = iLow ? Vec3{fx[q], fy[q], fz[q]} : Vec3{-fx[q], -fy[q], -fz[q]};  // on grain lo
      heldForce += f;
      g.force[hi] -= f;
      if constexpr (Law::kFriction) {
        const Vec3 w{wx[q], wy[q], wz[q]};
        if constexpr (Uniform) {
          const Vec3 lever = w * (0.5 * uniformRadii);
          heldTorque -= lever;
          g.torque[hi] -= lever;
        } else {
          heldTorque -= w * rad[lo];
          g.torque[hi] -= w * rad[hi];
        }
      }
    }
  };

  // A light chunk's busy contacts, compacted: their chunk positions, pairs and history rows.
  alignas(64) std::uint32_t slot[kChunk], busyPair[2 * kChunk], busyFlags[kChunk];
  alignas(64) double busyOverlap[kChunk], busyForce[kChunk], busyX[kChunk], busyY[kChunk], busyZ[kChunk];
  std::uint32_t misplaced = 0, segmentBusy = 0;  // for KernelTally::misplacedPairs
  for (std::uint32_t c0 = seg.begin; c0 < seg.end; c0 += kChunk) {
    const std::size_t n = std::min(kChunk, seg.end - c0);
    // This chunk's rows (64-bit offsets: the vectoriser sees contiguous accesses).
    const std::uint32_t* __restrict pr = pair + 2 * std::size_t(c0);
    double* __restrict op = overlapPrev + c0;
    double* __restrict fp = forcePrev + c0;
    std::uint32_t* __restrict fl = flags + c0;
    double* __restrict ex0 = springX + c0;
    double* __restrict ey0 = springY + c0;
    double* __restrict ez0 = springZ + c0;
    // Idle contacts (apart at the last step and never touched: no force, nothing to carry) are most of a
    // dense packing's candidates (~70 % in a settled hopper). The layout puts them at the end of each segment
    // (table_detail::layoutPairs), and a chunk that was mostly idle at the last step takes the light pass.
    // The next chunk's overlaps and pairs, which the next count reads first, are fetched while this chunk
    // computes (measured: forces 0.98 of the time without, on the dense bed; its other rows gained nothing).
    for (std::size_t l = 0, next = std::size_t(c0) + kChunk; next + l < seg.end && l < kChunk; l += 8) {
      __builtin_prefetch(overlapPrev + next + l);
      __builtin_prefetch(pair + 2 * (next + l));  // 8 pairs, 8 overlaps: a line each
    }
    std::uint32_t busy = 0;
#pragma omp simd reduction(+ : busy)
    for (std::size_t q = 0; q < n; ++q) {
      std::uint32_t b = op[q] > 0.0 ? 1u : 0u;
      if constexpr (Law::kCohesion) b |= fl[q] & ContactState::kTouched;
      busy += b;
    }
    const bool light = 4 * busy <= n;
    misplaced += light ? busy : n - busy;
    segmentBusy += busy;
    if (!light) {
      fullPass(pr, n, op, fp, fl, ex0, ey0, ez0);
      scalarPath(n, [&](std::size_t q) { return c0 + std::uint32_t(q); });
      scatter(pr, n);
      continue;
    }
    // Light pass: the gaps, vectorised; the idle contacts record theirs, as the full pass would; the others
    // (in touch now or at the last step, or cohesive) are marked for the full path. An idle contact's normal
    // force and spring are zero already (every path that leaves a contact with overlapPrev <= 0 zeroes them,
    // and new candidates start so): they are not written, which halves the memory traffic of the idle
    // majority.
    kernel_detail::gatherSeparations<Uniform>(g, pr, n, gathered);
#pragma omp simd
    for (std::size_t q = 0; q < n; ++q) {
      const double dxx = dx[q], dxy = dy[q], dxz = dz[q];
      const double radii = Uniform ? uniformRadii : rad[pr[2 * q]] + rad[pr[2 * q + 1]];
      const double overlap = radii - std::sqrt(dxx * dxx + dxy * dxy + dxz * dxz);
      std::uint32_t need = (overlap > 0.0 ? 1u : 0u) | (op[q] > 0.0 ? 1u : 0u);
      if constexpr (Law::kCohesion) need |= fl[q] & ContactState::kTouched;
      special[q] = need;
      op[q] = need ? op[q] : overlap;
    }
    if (!kernel_detail::anySet(special, n)) continue;  // nothing in touch: nothing to add
    // The others through the full path, compacted; their rows come back before the scalar path runs (it
    // reads the table), which leaves the special ones' as they were.
    std::size_t m = 0;
    for (std::size_t q = 0; q < n; ++q) {
      if (!special[q]) continue;
      slot[m] = std::uint32_t(q), busyPair[2 * m] = pr[2 * q], busyPair[2 * m + 1] = pr[2 * q + 1];
      busyOverlap[m] = op[q], busyForce[m] = fp[q];
      if constexpr (Law::kCohesion) busyFlags[m] = fl[q];
      if constexpr (Law::kFriction) busyX[m] = ex0[q], busyY[m] = ey0[q], busyZ[m] = ez0[q];
      ++m;
    }
    fullPass(busyPair, m, busyOverlap, busyForce, busyFlags, busyX, busyY, busyZ);
    for (std::size_t k = 0; k < m; ++k) {
      const std::uint32_t q = slot[k];
      op[q] = busyOverlap[k], fp[q] = busyForce[k];
      if constexpr (Law::kCohesion) fl[q] = busyFlags[k];
      if constexpr (Law::kFriction) ex0[q] = busyX[k], ey0[q] = busyY[k], ez0[q] = busyZ[k];
    }
    scalarPath(m, [&](std::size_t k) { return c0 + slot[k]; });
    scatter(busyPair, m);
  }
  flush();
  // Less what the best layout (busy pairs first) would leave: the one chunk that holds both kinds.
  std::uint32_t unavoidable = 0;
  if (const std::uint32_t r = segmentBusy % kChunk) {
    const std::uint32_t mixed = std::min(kChunk, seg.size() - (segmentBusy - r));
    unavoidable = 4 * r <= mixed ? r : mixed - r;
  }
  tally.misplacedPairs += misplaced > unavoidable ? misplaced - unavoidable : 0;
}

// One wall as the kernel sees it: geometry and the velocity of its surface (translating walls), m/s.
struct KernelWall {
  const WallGeometry* geometry;
  Vec3 velocity;
};

// Marks the mesh contacts [c, e) of one grain that another contact of the group already accounts for: a
// contact whose point coincides with a lower triangle's (an edge or vertex shared by several triangles),
// and a rim, edge or vertex contact whose point lies on a triangle touched on its face.
inline void meshShadows(const WallGeometry& w, const WallContacts& t, std::uint32_t c, std::uint32_t e,
                        const SurfacePoint* point, bool* shadowed) {
  const double eps2 = 1e-24;  // (1 pm)^2: points computed from the same edge coincide to rounding
  for (std::uint32_t k = c; k < e; ++k) {
    const SurfacePoint& p = point[k - c];
    for (std::uint32_t m = c; m < e && !shadowed[k - c]; ++m) {
      if (m == k) continue;
      const SurfacePoint& q = point[m - c];
      if (m < k && norm2(q.point - p.point) < eps2) {
        shadowed[k - c] = true;
      } else if (!p.onFace && q.onFace) {
        const auto& tri = w.mesh->triangles[t.key[m].feature];
        bool face;
        const Vec3 onM = detail::closestOnTriangle(p.point, w.mesh->vertices[tri[0]] + w.offset,
                                                   w.mesh->vertices[tri[1]] + w.offset,
                                                   w.mesh->vertices[tri[2]] + w.offset, face);
        if (norm2(onM - p.point) < eps2) shadowed[k - c] = true;
      }
    }
  }
}

// A grain that moves from one triangle of a mesh onto the next keeps one contact. A contact of the group
// that counts now but was shadowed (or new) at the last evaluation takes over the history (overlap, normal
// force, touched flag, tangential spring) of one that counted then and is shadowed now, nearest pairs of
// points first. The closest surface point moves continuously across a shared edge or vertex, so the overlap
// and the spring carry on as on one surface, and the hand-over is no contact onset.
inline void meshHandOver(WallContacts& t, std::uint32_t c, std::uint32_t e, const SurfacePoint* point,
                         const bool* shadowed) {
  ContactHistory& h = t.history;
  auto wasShadowed = [&](std::uint32_t k) { return (h.flags[k] & ContactState::kShadowed) != 0; };
  for (;;) {
    std::uint32_t to = e, from = e;
    double nearest = std::numeric_limits<double>::infinity();
    for (std::uint32_t k = c; k < e; ++k) {
      if (shadowed[k - c] || !wasShadowed(k)) continue;
      for (std::uint32_t m = c; m < e; ++m) {
        if (!shadowed[m - c] || wasShadowed(m)) continue;
        const double d2 = norm2(point[m - c].point - point[k - c].point);
        if (d2 < nearest) nearest = d2, to = k, from = m;
      }
    }
    if (to == e) return;
    h.overlapPrev[to] = h.overlapPrev[from];
    h.forcePrev[to] = h.forcePrev[from];
    h.flags[to] = h.flags[from];  // without kShadowed: not a receiver again
    h.setSpring(to, h.spring(from));
    h.flags[from] |= ContactState::kShadowed;  // not a donor again
  }
}

namespace kernel_detail {

// One grain-wall contact through scalarLaws, at its closest point s (r: the grain's radius, m). Updates its
// history; returns whether it acts, and then the force on the grain, N, and the torque lever n x F_t, N. A
// shadowed mesh contact (another triangle of the mesh is nearer) is idle and keeps only its flag.
template <class Law, bool Events, bool Uniform>
inline bool wallScalar(const Law& law, const KernelGrains& g, const KernelWall& wall, std::uint32_t wallIndex,
                       ContactHistory& h, std::uint32_t q, std::uint32_t i, const SurfacePoint& s, double r,
                       bool mesh, bool shadowed, double dt, const PairCoefficients& uniform,
                       std::vector<EventImpulse>& events, Vec3& force, Vec3& lever) {
  ContactState st = h.state(q);
  const double overlap = r - s.distance;
  if (mesh) st.flags &= ~ContactState::kShadowed;
  if (shadowed) {
    st.overlapPrev = std::min(overlap, 0.0);
    st.forcePrev = 0.0;
    st.flags = ContactState::kShadowed;
    h.setState(q, st);
    if constexpr (Law::kFriction) h.setSpring(q, Vec3{});
    force = lever = Vec3{};
    return false;
  }
  Vec3 spring = Law::kFriction ? h.spring(q) : Vec3{};
  Vec3 o{};
  if constexpr (Law::kFriction) o = g.angularVelocity[i] * r;
  Vec3 impulse, impulseLever;
  const bool acts = scalarLaws<Law, Events, Uniform>(
      law, st, spring, overlap, s.normal, g.velocity[i] - wall.velocity, o, Uniform ? 0.0 : g.inverseMass[i],
      dt, uniform, force, lever, impulse, impulseLever);
  h.setState(q, st);
  if constexpr (Law::kFriction) h.setSpring(q, spring);
  if (Events && impulse != Vec3{}) events.push_back({i, kNoGrain, impulse, wallIndex, impulseLever});
  return acts;
}

}  // namespace kernel_detail

// wallForces without meshes: in chunks of kChunk contacts.
template <class Law, bool Events, bool Uniform>
void wallChunks(const Law& law, const KernelGrains& g, const KernelWall* walls, WallContacts& t, Segment seg,
                double dt, const PairCoefficients& uniform, std::vector<EventImpulse>& events,
                KernelTally& tally, Vec3* onWalls) {
  constexpr std::uint32_t kChunk = 128;
  // Rows: the closest point's distance (m) and normal (3), velocity relative to the wall (3, m/s), w_i r_i
  // (3, m/s), 1/m_i (1/kg), r_i (m); then the laws' results.
  alignas(64) double dist[kChunk], nx[kChunk], ny[kChunk], nz[kChunk], vx[kChunk], vy[kChunk], vz[kChunk],
      ox[kChunk], oy[kChunk], oz[kChunk], massOf[kChunk], radius[kChunk];
  alignas(64) double fx[kChunk], fy[kChunk], fz[kChunk], wx[kChunk], wy[kChunk], wz[kChunk], ov[kChunk];
  alignas(64) std::uint32_t special[kChunk];
  const kernel_detail::LaneLaw c = kernel_detail::LaneLaw::of(law, dt);
  const double uniformDiameter = 2.0 * g.uniformRadius;
  ContactHistory& h = t.history;
  // The radius by value, not through g: read through the captured reference, GCC 12 left the laws' pass
  // below scalar (check with -fopt-info-vec).
  const double ownRadius = g.uniformRadius;
  auto radiusOf = [ownRadius, &radius](std::size_t q) { return Uniform ? ownRadius : radius[q]; };
  for (std::uint32_t c0 = seg.begin; c0 < seg.end; c0 += kChunk) {
    const std::size_t n = std::min(kChunk, seg.end - c0);
    const WallKey* __restrict key = t.key.data() + c0;
    double* __restrict op = h.overlapPrev.data() + c0;
    double* __restrict fp = h.forcePrev.data() + c0;
    std::uint32_t* __restrict fl = h.flags.data() + c0;
    double* __restrict ex0 = h.springX.data() + c0;
    double* __restrict ey0 = h.springY.data() + c0;
    double* __restrict ez0 = h.springZ.data() + c0;
    // Closest points and the grains' kinematics.
    std::uint64_t crossings = 0;  // a local: the tally's field would be stored and loaded at every contact
    for (std::size_t q = 0; q < n; ++q) {
      const std::uint32_t i = key[q].grain;
      const KernelWall& wall = walls[key[q].wall];
      const double r = Uniform ? g.uniformRadius : g.radius[i];
      const SurfacePoint s = closestPoint(*wall.geometry, g.position[i], key[q].feature, h.side[c0 + q]);
      crossings += s.distance < 0.0 ? 1 : 0;  // then in touch: the contact acts
      dist[q] = s.distance;
      nx[q] = s.normal.x, ny[q] = s.normal.y, nz[q] = s.normal.z;
      const Vec3 v = g.velocity[i] - wall.velocity;
      vx[q] = v.x, vy[q] = v.y, vz[q] = v.z;
      if constexpr (Law::kFriction) {
        const Vec3 o = g.angularVelocity[i] * r;
        ox[q] = o.x, oy[q] = o.y, oz[q] = o.z;
      }
      if constexpr (!Uniform) massOf[q] = g.inverseMass[i], radius[q] = r;
    }
    tally.wallCrossings += crossings;
#pragma omp simd
    for (std::size_t q = 0; q < n; ++q) {
      const double overlap = radiusOf(q) - dist[q];
      kernel_detail::lawLane<Law, Events, Uniform>(
          c, uniform, overlap, nx[q], ny[q], nz[q], vx[q], vy[q], vz[q], ox[q], oy[q], oz[q], massOf[q],
          op[q], fp[q], fl[q], ex0[q], ey0[q], ez0[q], special[q], fx[q], fy[q], fz[q], wx[q], wy[q], wz[q]);
      ov[q] = Uniform ? overlap : overlap / (2.0 * radius[q]);  // uniform: divided once, after the max
    }
    kernel_detail::tallyOverlaps<Uniform>(ov, n, uniformDiameter, tally);
    // The events, scalar, from their untouched history.
    if (kernel_detail::anySet(special, n))
      for (std::size_t q = 0; q < n; ++q) {
        if (!special[q]) continue;
        ++tally.eventContacts;
        SurfacePoint s;  // the closest point as found above (wallScalar reads its distance and normal)
        s.distance = dist[q];
        s.normal = {nx[q], ny[q], nz[q]};
        Vec3 f, lever;
        kernel_detail::wallScalar<Law, Events, Uniform>(law, g, walls[key[q].wall], key[q].wall, h,
                                                        c0 + std::uint32_t(q), key[q].grain, s, radiusOf(q),
                                                        false, false, dt, uniform, events, f, lever);
        fx[q] = f.x, fy[q] = f.y, fz[q] = f.z, wx[q] = lever.x, wy[q] = lever.y, wz[q] = lever.z;
      }
    // The sums, in contact order; each wall takes the opposite of its contacts' forces (onWalls, N).
    for (std::size_t q = 0; q < n; ++q) {
      const std::uint32_t i = key[q].grain;
      const Vec3 f{fx[q], fy[q], fz[q]};
      g.force[i] += f;
      onWalls[key[q].wall] -= f;
      if constexpr (Law::kFriction) g.torque[i] -= Vec3{wx[q], wy[q], wz[q]} * radiusOf(q);
    }
  }
}

// Grain-wall contacts of one segment. A grain's contacts with one mesh form a group: a rim, edge or vertex
// contact counts only if no face contact of the group covers its point, and coincident ones (an edge or
// vertex shared by several triangles) count once, for the lowest triangle index. Mesh history is kept per
// triangle and handed over from triangle to triangle (meshHandOver). Without meshes (`meshes` false) the
// contacts go in chunks as pairForces' do: their closest points and the grains' kinematics, scalar, then the
// laws' vectorised pass (kernel_detail::lawLane), the scalar path for the events, and the sums in contact
// order.
template <class Law, bool Events, bool Uniform>
void wallForces(const Law& law, const KernelGrains& g, const KernelWall* walls, WallContacts& t, Segment seg,
                double dt, const PairCoefficients& uniform, std::vector<EventImpulse>& events,
                KernelTally& tally, bool meshes, Vec3* onWalls) {
  if (!meshes) {
    wallChunks<Law, Events, Uniform>(law, g, walls, t, seg, dt, uniform, events, tally, onWalls);
    return;
  }
  constexpr std::uint32_t kGroupMax = 32;
  SurfacePoint point[kGroupMax];
  bool shadowed[kGroupMax];
  for (std::uint32_t c = seg.begin; c < seg.end;) {
    const std::uint32_t i = t.key[c].grain;
    const KernelWall& wall = walls[t.key[c].wall];
    const bool mesh = wall.geometry->kind == WallKind::Mesh;
    std::uint32_t e = c + 1;
    if (mesh)
      while (e < seg.end && e - c < kGroupMax && t.key[e].grain == i && t.key[e].wall == t.key[c].wall)
        ++e;
    const double r = Uniform ? g.uniformRadius : g.radius[i];
    for (std::uint32_t q = c; q < e; ++q) {
      point[q - c] = closestPoint(*wall.geometry, g.position[i], t.key[q].feature, t.history.side[q]);
      shadowed[q - c] = false;
    }
    if (mesh) {
      meshShadows(*wall.geometry, t, c, e, point, shadowed);
      meshHandOver(t, c, e, point, shadowed);
    }
    for (std::uint32_t q = c; q < e; ++q) {
      const SurfacePoint& s = point[q - c];
      Vec3 f, lever;
      if (!kernel_detail::wallScalar<Law, Events, Uniform>(law, g, wall, t.key[c].wall, t.history, q, i, s, r,
                                                           mesh, shadowed[q - c], dt, uniform, events, f,
                                                           lever))
        continue;
      if (s.distance < 0.0) ++tally.wallCrossings;
      g.force[i] += f;
      onWalls[t.key[c].wall] -= f;
      if constexpr (Law::kFriction) g.torque[i] -= lever * r;
      const double overlap = r - s.distance;
      if (overlap > 0.0) {
        ++tally.activeContacts;
        tally.maxOverlapRatio = std::max(tally.maxOverlapRatio, overlap / (2.0 * r));
      }
    }
    c = e;
  }
}

}  // namespace gd
