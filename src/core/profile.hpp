// Wall-clock time per pipeline stage, accumulated over a run.
#pragma once

#include <chrono>
#include <cstdint>

namespace gd {

struct StageProfile {
  double pairs = 0.0;              // s, skin check, broadphase, candidate filtering and contact-table merge
  double forces = 0.0;             // s, contact kernels
  double integration = 0.0;        // s, predict and correct
  double output = 0.0;             // s, writing results (filled by the caller that writes them)
  double setup = 0.0;              // s, the world's one-off set-up: Bullet's world, first pairs and forces
  std::uint64_t pairUpdates = 0;   // broadphase consultations
  std::uint64_t spatialSorts = 0;  // grain re-orderings for locality
  std::uint64_t relayouts = 0;     // contact tables laid out again between pair updates (busy pairs first)
};

// Adds the lifetime of the object to `slot`.
class StageTimer {
 public:
  explicit StageTimer(double& slot) : slot_(slot), start_(std::chrono::steady_clock::now()) {}
  ~StageTimer() { slot_ += std::chrono::duration<double>(std::chrono::steady_clock::now() - start_).count(); }
  StageTimer(const StageTimer&) = delete;
  StageTimer& operator=(const StageTimer&) = delete;

 private:
  double& slot_;
  std::chrono::steady_clock::time_point start_;
};

}  // namespace gd
