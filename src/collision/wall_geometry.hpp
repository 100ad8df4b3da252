// Exact sphere-versus-wall geometry in double precision: the closest point of a wall surface to a grain
// centre. Used by the Bullet collision algorithms that graindrop registers (collision/bullet_world.cpp)
// and by the per-step wall kernel, so both always agree. Overlaps are exact far below l_c = 100 nm.
//
// Two-sided surfaces (cylinder, plate, mesh faces) remember on which side a grain first met them
// (`side`, +1 or -1, kept in the contact history): a grain driven through the mid-surface by a hard impact
// is still pushed back to the side it came from, so a thin wall cannot be tunnelled while the contact lasts.
#pragma once

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdint>
#include <limits>
#include <memory>
#include <string>
#include <vector>

#include "core/vec3.hpp"

namespace gd {

enum class WallKind : std::uint8_t { Plane, Cylinder, Plate, Mesh };
// The kind's name, as a scene's walls[k].type gives it.
inline const char* wallKindName(WallKind k) {
  static const char* const names[] = {"plane", "cylinder", "plate", "mesh"};
  return names[int(k)];
}

struct TriangleMesh {
  std::vector<Vec3> vertices;                           // (V x 3) m
  std::vector<std::array<std::uint32_t, 3>> triangles;  // (T x 3) vertex indices
  std::vector<Vec3> normals;                            // (T x 3) unit, from the vertex winding
  void computeNormals();
};

// The static geometry of one wall, in world coordinates at its rest position; `offset` is its current
// translation (moving walls).
struct WallGeometry {
  WallKind kind = WallKind::Plane;
  Vec3 point;           // plane: on the plane; cylinder: centre of its bottom rim; plate: hole centre (m)
  Vec3 axis{0, 0, 1};   // plane: unit normal (free side); cylinder: unit axis; plate: unit normal
  double radius = 0.0;  // cylinder radius, or plate hole radius (m)
  double outerRadius = std::numeric_limits<double>::infinity();  // plate outer radius (m)
  double length = std::numeric_limits<double>::infinity();       // cylinder length along its axis (m)
  double thickness = 0.0;                                        // plate thickness (m)
  std::shared_ptr<const TriangleMesh> mesh;                      // mesh walls
  Vec3 offset;                                                   // current translation (m)
};

// Where a grain centre sees the wall: distance from the surface (negative once the centre has passed it)
// and the unit normal from the surface towards the centre.
struct SurfacePoint {
  double distance = std::numeric_limits<double>::infinity();
  Vec3 normal{0, 0, 1};
  bool onFace = true;  // false for rims, edges and vertices
  Vec3 point;          // closest surface point (m)
};

namespace detail {

// Unit vector of the radial part of d (perpendicular to unit axis a), its length in rho.
inline Vec3 radialUnit(const Vec3& d, const Vec3& a, double& rho) {
  Vec3 r = d - a * dot(d, a);
  rho = norm(r);
  if (rho > 0.0) return r * (1.0 / rho);
  // On the axis every direction is as close: pick one perpendicular to a.
  Vec3 t = std::fabs(a.x) < 0.9 ? Vec3{1, 0, 0} : Vec3{0, 1, 0};
  t -= a * dot(t, a);
  return t * (1.0 / norm(t));
}

inline SurfacePoint fromPoint(const Vec3& centre, const Vec3& q, const Vec3& fallbackNormal) {
  SurfacePoint s;
  const Vec3 d = centre - q;
  s.distance = norm(d);
  s.normal = s.distance > 0.0 ? d * (1.0 / s.distance) : fallbackNormal;
  s.onFace = false;
  s.point = q;
  return s;
}

// Closest point on triangle (a, b, c) to p (Ericson, Real-Time Collision Detection, 5.1.5); `face` says
// whether it lies inside the triangle rather than on an edge or vertex.
inline Vec3 closestOnTriangle(const Vec3& p, const Vec3& a, const Vec3& b, const Vec3& c, bool& face) {
  face = false;
  const Vec3 ab = b - a, ac = c - a, ap = p - a;
  const double d1 = dot(ab, ap), d2 = dot(ac, ap);
  if (d1 <= 0.0 && d2 <= 0.0) return a;
  const Vec3 bp = p - b;
  const double d3 = dot(ab, bp), d4 = dot(ac, bp);
  if (d3 >= 0.0 && d4 <= d3) return b;
  const double vc = d1 * d4 - d3 * d2;
  if (vc <= 0.0 && d1 >= 0.0 && d3 <= 0.0) return a + ab * (d1 / (d1 - d3));
  const Vec3 cp = p - c;
  const double d5 = dot(ab, cp), d6 = dot(ac, cp);
  if (d6 >= 0.0 && d5 <= d6) return c;
  const double vb = d5 * d2 - d1 * d6;
  if (vb <= 0.0 && d2 >= 0.0 && d6 <= 0.0) return a + ac * (d2 / (d2 - d6));
  const double va = d3 * d6 - d5 * d4;
  if (va <= 0.0 && (d4 - d3) >= 0.0 && (d5 - d6) >= 0.0)
    return b + (c - b) * ((d4 - d3) / ((d4 - d3) + (d5 - d6)));
  face = true;
  const double denom = 1.0 / (va + vb + vc);
  return a + ab * (vb * denom) + ac * (vc * denom);
}

}  // namespace detail

// The side of a two-sided surface (or of a mesh triangle `feature`) on which `centre` lies: +1 or -1.
inline int sideOf(const WallGeometry& w, const Vec3& centre, std::uint32_t feature) {
  const Vec3 d = centre - (w.point + w.offset);
  switch (w.kind) {
    case WallKind::Plane:
      return 1;
    case WallKind::Cylinder: {
      double rho;
      detail::radialUnit(d, w.axis, rho);
      return rho <= w.radius ? 1 : -1;
    }
    case WallKind::Plate:
      return dot(d, w.axis) >= 0.0 ? 1 : -1;
    case WallKind::Mesh: {
      const auto& t = w.mesh->triangles[feature];
      return dot(centre - (w.mesh->vertices[t[0]] + w.offset), w.mesh->normals[feature]) >= 0.0 ? 1 : -1;
    }
  }
  return 1;
}

// The curved and faceted walls of closestPoint (every kind but the plane).
inline SurfacePoint closestCurvedPoint(const WallGeometry& w, const Vec3& centre, std::uint32_t feature,
                                       int side) {
  const Vec3 origin = w.point + w.offset;
  const Vec3 d = centre - origin;
  const double sgn = side >= 0 ? 1.0 : -1.0;
  switch (w.kind) {
    case WallKind::Plane:  // closestPoint's own, inline
      break;
    case WallKind::Cylinder: {
      const double h = dot(d, w.axis);
      double rho;
      const Vec3 e = detail::radialUnit(d, w.axis, rho);
      if (h >= 0.0 && h <= w.length) {
        SurfacePoint s;
        s.distance = sgn * (w.radius - rho);
        s.normal = e * (-sgn);
        s.point = origin + w.axis * h + e * w.radius;
        return s;
      }
      const double hc = std::clamp(h, 0.0, w.length);
      return detail::fromPoint(centre, origin + w.axis * hc + e * w.radius, e * (-sgn));
    }
    case WallKind::Plate: {
      const double h = dot(d, w.axis);
      double rho;
      const Vec3 e = detail::radialUnit(d, w.axis, rho);
      const double half = 0.5 * w.thickness;
      if (rho >= w.radius && rho <= w.outerRadius) {
        SurfacePoint s;
        s.distance = sgn * h - half;
        s.normal = w.axis * sgn;
        s.point = centre - w.axis * (h - sgn * half);
        return s;
      }
      const double rim = rho < w.radius ? w.radius : w.outerRadius;
      const double hc = std::clamp(h, -half, half);
      return detail::fromPoint(centre, origin + w.axis * hc + e * rim, w.axis * sgn);
    }
    case WallKind::Mesh: {
      const auto& t = w.mesh->triangles[feature];
      const Vec3 a = w.mesh->vertices[t[0]] + w.offset, b = w.mesh->vertices[t[1]] + w.offset,
                 c = w.mesh->vertices[t[2]] + w.offset;
      const Vec3& n = w.mesh->normals[feature];
      bool face;
      const Vec3 q = detail::closestOnTriangle(centre, a, b, c, face);
      if (face) {
        SurfacePoint s;
        s.distance = sgn * dot(centre - a, n);
        s.normal = n * sgn;
        s.point = q;
        return s;
      }
      return detail::fromPoint(centre, q, n * sgn);
    }
  }
  return {};
}

// Closest point of the wall (of triangle `feature` for meshes) to `centre`, seen from `side`. The plane, the
// most common wall, inline: in the wall kernel's loop the call cost more than the dot product.
[[gnu::always_inline]] inline SurfacePoint closestPoint(const WallGeometry& w, const Vec3& centre,
                                                        std::uint32_t feature, int side) {
  if (w.kind != WallKind::Plane) return closestCurvedPoint(w, centre, feature, side);
  // Half-space: the solid lies behind the plane, so the distance is signed.
  SurfacePoint s;
  s.distance = dot(centre - (w.point + w.offset), w.axis);
  s.normal = w.axis;
  s.point = centre - w.axis * s.distance;
  return s;
}

// How far a sphere (centre, radius r, m) presses into the wall (a mesh: into its triangle `feature`) at its
// current offset, m, seen from the side its centre is on: r minus the centre's distance from the surface (0
// or less: clear of it). For scene checks (a mesh's nearest triangle is found by the caller).
inline double pressingOverlap(const WallGeometry& w, const Vec3& centre, double r,
                              std::uint32_t feature = 0) {
  return r - closestPoint(w, centre, feature, sideOf(w, centre, feature)).distance;
}

}  // namespace gd
