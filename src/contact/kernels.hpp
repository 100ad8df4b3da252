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
#include <vector>

#include "collision/wall_geometry.hpp"
#include "contact/contact_table.hpp"
#include "contact/laws.hpp"
#include "core/vec3.hpp"

namespace gd {

constexpr std::uint32_t kNoGrain = UINT32_MAX;

// A velocity jump to apply after the kick: impulse on grain i (and its opposite on j), N s.
struct EventImpulse {
  std::uint32_t i, j;
  Vec3 impulse;
};

// Per-task results the run reports.
struct KernelTally {
  double maxOverlapRatio = 0.0;       // max delta / (r_i + r_j), or delta / (2 r) against walls
  std::uint64_t wallCrossings = 0;    // contact-steps with a grain centre past a wall's surface
  std::uint64_t activeContacts = 0;   // overlapping pairs at the last evaluation
  void merge(const KernelTally& o) {
    maxOverlapRatio = std::max(maxOverlapRatio, o.maxOverlapRatio);
    wallCrossings += o.wallCrossings;
    activeContacts += o.activeContacts;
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
};

// What one contact does this step.
struct Interaction {
  Vec3 force;       // on grain i, N
  Vec3 tangential;  // its tangential part, N (for torques)
  double impulse;   // event impulse on i along n, N s
};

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
                            const Vec3& n, double u, const Vec3& relative, double effectiveMass, double dt) {
  Interaction out{{0, 0, 0}, {0, 0, 0}, 0.0};
  const bool inContact = overlap > 0.0;
  const bool touchedPrev = st.touched();
  const double sqrtMass = std::sqrt(effectiveMass);
  const double cn = law.normal.dampingScale * sqrtMass;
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
      normal = law.normal.implicitForce(overlap, u, st.forcePrev - pullPrev, pull, cn, effectiveMass, dt);
      if (onset) out.impulse += NormalSpringDashpot::onsetImpulse(before, normal, u, cn, dt);
    } else {
      normal = law.normal.force(overlap, u, cn);
    }
    if constexpr (Law::kFriction) {
      const Vec3 vt = relative - n * dot(relative, n);
      const Vec3 slip = vt * (onset ? dt * (1.0 - before) : dt);
      Vec3 xi = TangentialSpringCoulomb::carry(*spring, n, slip);
      out.tangential = law.tangential.force(xi, vt, law.tangential.dampingScale * sqrtMass, normal);
      *spring = xi;
    }
  } else {
    if constexpr (Events) {
      if (st.overlapPrev > 0.0) {
        const double inside = st.overlapPrev / (st.overlapPrev - overlap);
        out.impulse += NormalSpringDashpot::exitImpulse(inside, st.forcePrev, u, -pull / effectiveMass, cn,
                                                        effectiveMass, dt);
      }
    }
    if constexpr (Law::kFriction) *spring = Vec3{};
  }
  if constexpr (Law::kCohesion && Events) {
    const double F = law.cohesion.force;
    if (touchedNow && !touchedPrev) out.impulse += -F * dt * (0.5 - before);
    if (touchedPrev && !touchedNow) {
      const double inside = std::clamp((st.overlapPrev + law.cohesion.range) / (st.overlapPrev - overlap), 0.0, 1.0);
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

// Grain-grain contacts of one segment; scatters forces and torques (each grain belongs to one task).
template <class Law, bool Events>
void pairForces(const Law& law, const KernelGrains& g, PairContacts& t,
                Segment seg, double dt, std::vector<EventImpulse>& events, KernelTally& tally) {
  for (std::uint32_t c = seg.begin; c < seg.end; ++c) {
    const std::uint32_t i = t.pair[c][0], j = t.pair[c][1];
    ContactState& st = t.state[c];
    const Vec3 dx = g.position[i] - g.position[j];
    const double dist = std::sqrt(norm2(dx));
    const double radii = g.radius[i] + g.radius[j];
    const double overlap = radii - dist;
    bool touchedNow;
    if (!kernel_detail::active<Law, Events>(law, st, overlap, touchedNow)) {
      st.overlapPrev = overlap;
      st.forcePrev = 0.0;
      if constexpr (Law::kFriction) t.spring[c] = Vec3{};
      continue;
    }
    const Vec3 n = dx * (1.0 / dist);
    const double effectiveMass = 1.0 / (g.inverseMass[i] + g.inverseMass[j]);
    const Vec3 v = g.velocity[i] - g.velocity[j];
    Vec3 relative = v;
    if constexpr (Law::kFriction)
      relative -= cross(g.angularVelocity[i] * g.radius[i] + g.angularVelocity[j] * g.radius[j], n);
    const Interaction out = kernel_detail::interact<Law, Events>(law, st, &t.spring[c], touchedNow, overlap, n,
                                                                 dot(v, n), relative, effectiveMass, dt);
    g.force[i] += out.force;
    g.force[j] -= out.force;
    if constexpr (Law::kFriction) {
      const Vec3 w = cross(n, out.tangential);
      g.torque[i] -= w * g.radius[i];
      g.torque[j] -= w * g.radius[j];
    }
    if (Events && out.impulse != 0.0) events.push_back({i, j, n * out.impulse});
    if (overlap > 0.0) {
      ++tally.activeContacts;
      tally.maxOverlapRatio = std::max(tally.maxOverlapRatio, overlap / radii);
    }
  }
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

// Grain-wall contacts of one segment. A grain's contacts with one mesh form a group: a rim, edge or vertex
// contact counts only if no face contact of the group covers its point, and coincident ones (an edge or
// vertex shared by several triangles) count once, for the lowest triangle index. Mesh history is kept per
// triangle and mesh contacts are integrated without event correction.
template <class Law, bool Events>
void wallForces(const Law& law, const KernelGrains& g, const KernelWall* walls,
                WallContacts& t, Segment seg, double dt, std::vector<EventImpulse>& events, KernelTally& tally) {
  constexpr std::uint32_t kGroupMax = 32;
  SurfacePoint point[kGroupMax];
  bool shadowed[kGroupMax];
  for (std::uint32_t c = seg.begin; c < seg.end;) {
    const std::uint32_t i = t.key[c].grain;
    const KernelWall& wall = walls[t.key[c].wall];
    const bool mesh = wall.geometry->kind == WallKind::Mesh;
    std::uint32_t e = c + 1;
    if (mesh)
      while (e < seg.end && e - c < kGroupMax && t.key[e].grain == i && t.key[e].wall == t.key[c].wall) ++e;
    const double r = g.radius[i];
    for (std::uint32_t k = c; k < e; ++k) {
      point[k - c] = closestPoint(*wall.geometry, g.position[i], t.key[k].feature, t.state[k].side);
      shadowed[k - c] = false;
    }
    if (mesh) meshShadows(*wall.geometry, t, c, e, point, shadowed);
    for (std::uint32_t k = c; k < e; ++k) {
      ContactState& st = t.state[k];
      const SurfacePoint& s = point[k - c];
      const double overlap = r - s.distance;
      bool touchedNow;
      if (shadowed[k - c] || !kernel_detail::active<Law, Events>(law, st, overlap, touchedNow)) {
        st.overlapPrev = shadowed[k - c] ? std::min(overlap, 0.0) : overlap;
        st.forcePrev = 0.0;
        if (shadowed[k - c]) st.flags &= ~ContactState::kTouched;
        if constexpr (Law::kFriction) t.spring[k] = Vec3{};
        continue;
      }
      if (s.distance < 0.0) ++tally.wallCrossings;
      const Vec3& n = s.normal;
      const double effectiveMass = 1.0 / g.inverseMass[i];
      const Vec3 v = g.velocity[i] - wall.velocity;
      Vec3 relative = v;
      if constexpr (Law::kFriction) relative -= cross(g.angularVelocity[i] * r, n);
      const Interaction out =
          mesh ? kernel_detail::interact<Law, false>(law, st, &t.spring[k], touchedNow, overlap, n, dot(v, n),
                                                    relative, effectiveMass, dt)
               : kernel_detail::interact<Law, Events>(law, st, &t.spring[k], touchedNow, overlap, n, dot(v, n),
                                                     relative, effectiveMass, dt);
      g.force[i] += out.force;
      if constexpr (Law::kFriction) g.torque[i] -= cross(n, out.tangential) * r;
      if (Events && out.impulse != 0.0) events.push_back({i, kNoGrain, n * out.impulse});
      if (overlap > 0.0) {
        ++tally.activeContacts;
        tally.maxOverlapRatio = std::max(tally.maxOverlapRatio, overlap / (2.0 * r));
      }
    }
    c = e;
  }
}

}  // namespace gd
