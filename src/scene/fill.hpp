// Block fills: lattices and random non-overlapping packings, reproducible from the scene's seed.
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include "scene/scene.hpp"

namespace gd {

// Appends the grains of `fill` to `grains`. Random fills avoid every grain already in `grains`. Returns
// false with `why` set when the fill cannot be done (nothing fits, or too few random grains could be placed).
bool expandFill(const FillDesc& fill, std::uint64_t seed, int fillIndex, std::vector<GrainDesc>& grains,
                std::string& why);

// Finds a pair of overlapping grains among grains[firstNew, N) and between those and grains[0, firstNew).
// Returns true and the pair (a < b) if one exists. Uses a hash grid: no all-pairs pass.
bool findOverlap(const std::vector<GrainDesc>& grains, std::size_t firstNew, std::size_t& a, std::size_t& b);

// A small deterministic generator (SplitMix64), identical on every platform.
class SplitMix64 {
 public:
  explicit SplitMix64(std::uint64_t seed) : state_(seed) {}
  std::uint64_t next() {
    std::uint64_t z = (state_ += 0x9E3779B97F4A7C15ull);
    z = (z ^ (z >> 30)) * 0xBF58476D1CE4E5B9ull;
    z = (z ^ (z >> 27)) * 0x94D049BB133111EBull;
    return z ^ (z >> 31);
  }
  double uniform() { return double(next() >> 11) * (1.0 / 9007199254740992.0); }  // [0, 1)
  double uniform(double lo, double hi) { return lo + (hi - lo) * uniform(); }
  std::uint64_t state() const { return state_; }
  void setState(std::uint64_t s) { state_ = s; }

 private:
  std::uint64_t state_;
};

}  // namespace gd
