// Minimal 3-vector of doubles for the hot loops (SI units everywhere).
#pragma once

#include <algorithm>
#include <cmath>
#include <cstring>

namespace gd {

struct Vec3 {
  double x = 0.0, y = 0.0, z = 0.0;

  constexpr Vec3() = default;
  constexpr Vec3(double x_, double y_, double z_) : x(x_), y(y_), z(z_) {}

  constexpr Vec3& operator+=(const Vec3& o) {
    x += o.x;
    y += o.y;
    z += o.z;
    return *this;
  }
  constexpr Vec3& operator-=(const Vec3& o) {
    x -= o.x;
    y -= o.y;
    z -= o.z;
    return *this;
  }
  constexpr Vec3& operator*=(double s) {
    x *= s;
    y *= s;
    z *= s;
    return *this;
  }
  constexpr double operator[](int k) const { return k == 0 ? x : (k == 1 ? y : z); }
  constexpr bool operator==(const Vec3& o) const { return x == o.x && y == o.y && z == o.z; }
  constexpr bool operator!=(const Vec3& o) const { return !(*this == o); }
};

constexpr Vec3 operator+(Vec3 a, const Vec3& b) {
  return a += b;
}
constexpr Vec3 operator-(Vec3 a, const Vec3& b) {
  return a -= b;
}
constexpr Vec3 operator-(const Vec3& a) {
  return {-a.x, -a.y, -a.z};
}
constexpr Vec3 operator*(Vec3 a, double s) {
  return a *= s;
}
constexpr Vec3 operator*(double s, Vec3 a) {
  return a *= s;
}
constexpr double dot(const Vec3& a, const Vec3& b) {
  return a.x * b.x + a.y * b.y + a.z * b.z;
}
constexpr Vec3 cross(const Vec3& a, const Vec3& b) {
  return {a.y * b.z - a.z * b.y, a.z * b.x - a.x * b.z, a.x * b.y - a.y * b.x};
}
constexpr double norm2(const Vec3& a) {
  return dot(a, a);
}
inline double norm(const Vec3& a) {
  return std::sqrt(dot(a, a));
}
// Component-wise bounds (boxes).
inline Vec3 min(const Vec3& a, const Vec3& b) {
  return {std::min(a.x, b.x), std::min(a.y, b.y), std::min(a.z, b.z)};
}
inline Vec3 max(const Vec3& a, const Vec3& b) {
  return {std::max(a.x, b.x), std::max(a.y, b.y), std::max(a.z, b.z)};
}
// Whether boxes aLo..aHi and bLo..bHi share a point (touching counts), m.
inline bool boxesOverlap(const Vec3& aLo, const Vec3& aHi, const Vec3& bLo, const Vec3& bHi) {
  return !(aHi.x < bLo.x || bHi.x < aLo.x || aHi.y < bLo.y || bHi.y < aLo.y || aHi.z < bLo.z ||
           bHi.z < aLo.z);
}

// Two consecutive doubles (a vector's x and y) as one two-lane value (GCC vector extension): one load, one
// operation and one store for both, the same arithmetic as on the components, to the bit. The per-grain
// loops over x, y, z use it where vectorising across grains would spend its time de-interleaving them.
using Lanes2 = double __attribute__((vector_size(16)));
inline Lanes2 load2(const double* p) {
  Lanes2 r;
  std::memcpy(&r, p, sizeof r);
  return r;
}
inline void store2(double* p, Lanes2 v) {
  std::memcpy(p, &v, sizeof v);
}
inline Lanes2 xyOf(const Vec3& v) {
  return load2(&v.x);
}

}  // namespace gd
