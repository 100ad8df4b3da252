// Random numbers for fills, rain-in and anything else a seed must reproduce.
#pragma once

#include <cstdint>

namespace gd {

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
