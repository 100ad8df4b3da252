// Grain state as a structure of arrays. Every array has one entry per grain (N), SI units.
#pragma once

#include <cstddef>
#include <cstdint>
#include <vector>

#include "core/vec3.hpp"

namespace gd {

using GrainId = std::uint64_t;

struct Grains {
  // Hot state, read or written every step.
  std::vector<Vec3> position;           // (N x 3) m
  std::vector<Vec3> velocity;           // (N x 3) m/s
  std::vector<Vec3> angularVelocity;    // (N x 3) rad/s
  std::vector<Vec3> force;              // (N x 3) N, total force of the last evaluation (gravity included)
  std::vector<Vec3> torque;             // (N x 3) N m, about the grain centre
  std::vector<Vec3> predictedVelocity;  // (N x 3) m/s, velocity the contact laws see at t + dt
  std::vector<Vec3> predictedAngularVelocity;  // (N x 3) rad/s, likewise

  // Per-grain constants.
  std::vector<double> radius;          // (N) m
  std::vector<double> mass;            // (N) kg
  std::vector<double> inverseMass;     // (N) 1/kg
  std::vector<double> inverseInertia;  // (N) 1/(kg m^2), solid sphere I = (2/5) m r^2

  // Bookkeeping, cold.
  std::vector<GrainId> id;          // (N) unique over the whole run, never reused
  std::vector<Vec3> skinReference;  // (N x 3) m, centre when the grain's fattened AABB was last set

  std::size_t size() const { return position.size(); }

  // Calls f(array) for every per-grain array, so that resizing, permuting and compacting
  // can never forget one.
  template <class F>
  void forEachArray(F&& f) {
    f(position), f(velocity), f(angularVelocity), f(force), f(torque), f(predictedVelocity);
    f(predictedAngularVelocity), f(radius), f(mass), f(inverseMass), f(inverseInertia), f(id);
    f(skinReference);
  }

  template <class F>
  void forEachArray(F&& f) const {
    const_cast<Grains*>(this)->forEachArray([&f](const auto& a) { f(a); });
  }

  void resize(std::size_t n) {
    forEachArray([n](auto& a) { a.resize(n); });
    keepSpare();
  }

  // Gives every array storage for one more entry past the last grain, if it has none, so that a kernel may
  // load a grain's (x, y, z) as four doubles (KernelGrains::spare). resize calls it and permute keeps such
  // storage (compact only shrinks); whatever else sets an array's size must call it too, or the kernels take
  // their masked loads.
  void keepSpare() {
    forEachArray([](auto& a) {
      if (a.capacity() <= a.size()) a.reserve(a.size() + a.size() / 2 + 1);
    });
  }

  // Applies `order` (new index k takes old index order[k]) to every array.
  void permute(const std::vector<std::uint32_t>& order);
  // Keeps grains whose keep[i] is true, in their current order.
  void compact(const std::vector<char>& keep);
};

}  // namespace gd
