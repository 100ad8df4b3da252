// The paper's hopper (Waitukaitis et al. 2011, Appendix): a cylinder of diameter D_H on a flat base with a
// central aperture D_0, closed by a plug while grains are rained in and settle, then opened; grains added at
// the top hold N_hop grains in the hopper, and a sink deletes grains that fell past a given depth, so that a
// run models only the length of stream it needs. The controller acts on the World between steps; it also
// measures the discharge: grains crossing the aperture, their mean axial velocity v_z,0, the grains in the
// hopper and in the stream.
#pragma once

#include <array>
#include <cstdint>
#include <limits>
#include <string>
#include <vector>

#include "core/binary_io.hpp"
#include "core/random.hpp"
#include "solver/world.hpp"

namespace gd {

struct HopperDesc {
  bool enabled = false;
  double diameter = 0.0;       // D_H, m
  double aperture = 0.0;       // D_0, m
  double height = 0.0;         // cylinder height above the base, m
  std::uint64_t grains = 0;    // N_hop
  double rainRate = 0.0;       // grains/s while filling; 0: as fast as the rain region takes them
  double rainSpeed = 0.3;      // m/s, downward speed of rained grains
  double openAt = -1.0;        // s; < 0: once settled
  double settledSpeed = 1e-3;  // m/s: settled when the rms speed of the hopper's grains falls below
  double sinkDepth = std::numeric_limits<double>::infinity();  // m below the aperture
  // Grains per replenishment and per sink sweep once open: each insertion or removal re-finds pairs or
  // re-indexes the contact tables (O(N) each), so they come in batches. 1: every action.
  std::uint64_t batch = 8;
  double measureEvery = 1e-3;  // s between rows of the discharge time series
  double transient = 0.0;      // s after opening excluded from the summary's averages
  double actEvery = 0.0;       // s between the controller's actions; 0: from the grain size (see hopper.cpp)
};

// The hopper's walls as they stand before it opens: the cylinder of diameter D_H and its height on the base
// plane z = 0, and the base, a plate whose hole is closed by the plug (outer radius D_H/2 + d, d: the grain
// diameter). HopperController::addWalls adds these; the scene checks its fills against them.
std::array<WallGeometry, 2> hopperWalls(const HopperDesc& d, double grainDiameter);

// Per-block times split between the grains above the aperture plane (z > 0: the hopper) and below it (the
// stream), each block's in proportion to its grains on either side. The stream's share also by depth below
// the plane, in the bins [kStreamDepths[k], kStreamDepths[k + 1]) m, each grain taking its block's mean.
constexpr std::size_t kStreamDepthBins = 6;
constexpr double kStreamDepths[kStreamDepthBins + 1] = {
    0.0, 5e-3, 1e-2, 2e-2, 4e-2, 8e-2, std::numeric_limits<double>::infinity()};
struct CostShare {
  double hopperSeconds = 0.0, streamSeconds = 0.0;
  std::uint64_t hopperGrains = 0, streamGrains = 0;
  std::array<double, kStreamDepthBins> streamSecondsAt{};
  std::array<std::uint64_t, kStreamDepthBins> streamGrainsAt{};
};
CostShare shareCost(const std::vector<double>& blockSeconds, const BlockLayout& blocks, const Grains& g);

class HopperController {
 public:
  HopperController(const HopperDesc& desc, double grainDiameter, std::uint64_t seed);

  // The hopper's walls: cylinder, base plate with the aperture, and the plug.
  void addWalls(World& world);
  // Before World::step(): rain, replenish, open, sink (every few steps). After it: measurements.
  void beforeStep(World& world);
  void afterStep(World& world);
  // Whether beforeStep acts at the world's current step (every few steps).
  bool acts(const World& world) const { return world.stepCount() % stepsPerAction(world) == 0; }

  enum class Phase : std::uint8_t { Filling, Settling, Open };
  Phase phase() const { return phase_; }
  const char* phaseName() const;
  double openedAt() const { return openedAt_; }

  struct Sample {
    double time;            // s
    std::uint64_t hopper;   // grains in the hopper
    std::uint64_t stream;   // grains below the aperture
    std::uint64_t crossed;  // grains that crossed the aperture so far
    double flowRate;        // kg/s through the aperture over the last interval
    double vz0;             // m/s, mean axial velocity of the grains that crossed in the interval (NaN: none)
  };
  const std::vector<Sample>& samples() const { return samples_; }
  std::uint64_t inserted() const { return inserted_; }
  std::uint64_t removed() const { return removed_; }
  std::uint64_t crossings() const { return crossings_; }
  // Averages over the open phase after the transient.
  double meanFlowRate() const;
  double meanApertureVelocity() const;  // crossing-weighted: the mean v_z of the grains as they cross
  // Number-weighted: the mean v_z of the grains whose centres lie in the aperture's disc within d/2 of the
  // plane, sampled every action (slow grains count for the time they spend there).
  double meanSlabVelocity() const;
  // Current counts.
  std::uint64_t grainsInHopper(const World& world) const;
  // Force-pass time per grain-step in the hopper and in the stream, s, measured within the run (every
  // kCostEvery-th step of the open phase after the transient, each block's time shared among its grains);
  // NaN before any sample.
  double hopperForceCost() const;
  double streamForceCost() const;
  // The stream's force-pass time per grain-step at each depth bin (kStreamDepths), s; NaN where no grain was.
  double streamForceCostAt(std::size_t bin) const;
  std::uint64_t streamGrainStepsAt(std::size_t bin) const { return grainStepsStreamAt_[bin]; }
  std::uint64_t costSamples() const { return costSamples_; }
  static constexpr std::uint64_t kCostEvery = 8;

  void save(BinaryWriter& out) const;
  void load(BinaryReader& in);

 private:
  void rain(World& world, std::uint64_t count);
  void countCrossings(const World& world);
  std::uint64_t stepsPerAction(const World& world) const;

  HopperDesc d_;
  double grainDiameter_;
  SplitMix64 rng_;
  Phase phase_ = Phase::Filling;
  std::uint32_t plugWall_ = 0;
  double openedAt_ = -1.0;
  std::uint64_t inserted_ = 0, removed_ = 0, crossings_ = 0;
  std::vector<char> above_;  // by grain id: the centre was above the aperture plane at the last look
  // Accumulators of the current measurement interval.
  std::uint64_t intervalCrossings_ = 0;
  double intervalVz_ = 0.0;
  double lastSample_ = 0.0;
  // Over the open phase after the transient.
  std::uint64_t statCrossings_ = 0;
  double statVz_ = 0.0, statTime_ = 0.0;
  std::uint64_t statSlabSamples_ = 0;
  double statSlabVz_ = 0.0;
  std::vector<Sample> samples_;
  double mass_ = 0.0;
  // Cost attribution (not checkpoint state: a diagnostic of this process's run).
  void attributeCost(const World& world);
  double costHopper_ = 0.0, costStream_ = 0.0;  // s of force pass
  std::uint64_t grainStepsHopper_ = 0, grainStepsStream_ = 0, costSamples_ = 0;
  std::array<double, kStreamDepthBins> costStreamAt_{};
  std::array<std::uint64_t, kStreamDepthBins> grainStepsStreamAt_{};
};

}  // namespace gd
