#include "scene/hopper.hpp"

#include <algorithm>
#include <cmath>
#include <unordered_map>

namespace gd {

namespace {

constexpr char kUnknown = 2;  // above_ entry of a grain not looked at yet

// The hopper holds the grains whose centres are above the base plate's plane (z = 0, the aperture's); the
// stream, those on it and below.
bool aboveAperture(const Vec3& x) {
  return x.z > 0.0;
}

}  // namespace

HopperController::HopperController(const HopperDesc& desc, double grainDiameter, std::uint64_t seed)
    : d_(desc), grainDiameter_(grainDiameter), rng_(seed * 0x9E3779B97F4A7C15ull + 0x486F70706572ull) {}

const char* HopperController::phaseName() const {
  switch (phase_) {
    case Phase::Filling:
      return "filling";
    case Phase::Settling:
      return "settling";
    case Phase::Open:
      return "open";
  }
  return "?";
}

std::array<WallGeometry, 2> hopperWalls(const HopperDesc& d, double grainDiameter) {
  const double R = 0.5 * d.diameter;
  return {cylinderWall({0, 0, 0}, {0, 0, 1}, R, d.height),
          plateWall({0, 0, 0}, {0, 0, 1}, 0.0, R + grainDiameter)};
}

void HopperController::addWalls(World& world) {
  const std::array<WallGeometry, 2> walls = hopperWalls(d_, grainDiameter_);
  world.addWall(walls[0]);
  // The base: a plate whose hole is closed (the plug) until the hopper opens; then the same wall gets its
  // aperture, so no grain ever sees two coincident surfaces.
  plugWall_ = world.addWall(walls[1]);
  mass_ = world.settings().density * sphereVolume(grainDiameter_);
}

std::uint64_t HopperController::stepsPerAction(const World& world) const {
  // Every few microseconds: rained grains are placed, sunk grains removed and crossings counted; nothing
  // moves far in that time (a grain at 1 m/s moves d/40 in 5 us for d = 200 um).
  const double every = d_.actEvery > 0.0 ? d_.actEvery : 0.025 * grainDiameter_ / 1.0;  // s (at 1 m/s)
  return std::max<std::uint64_t>(1, std::uint64_t(std::llround(every / world.dt())));
}

std::uint64_t HopperController::grainsInHopper(const World& world) const {
  const Grains& g = world.grains();
  std::uint64_t n = 0;
  for (std::size_t i = 0; i < g.size(); ++i)
    n += aboveAperture(g.position[i]) ? 1 : 0;
  return n;
}

void HopperController::rain(World& world, std::uint64_t count) {
  if (count == 0) return;
  const double r = 0.5 * grainDiameter_, R = 0.5 * d_.diameter - r - 0.02 * r;
  const double top = d_.height - r, bottom = d_.height - 4.0 * grainDiameter_;
  // Grains already in (or entering) the rain region.
  const Grains& g = world.grains();
  std::unordered_map<std::uint64_t, std::vector<Vec3>> cells;
  const double cell = grainDiameter_;
  auto key = [cell](const Vec3& p) {
    const auto c = [cell](double v) { return std::uint64_t(std::int64_t(std::floor(v / cell)) & 0x1FFFFF); };
    return (c(p.x) << 42) | (c(p.y) << 21) | c(p.z);
  };
  for (std::size_t i = 0; i < g.size(); ++i)
    if (g.position[i].z > bottom - grainDiameter_) cells[key(g.position[i])].push_back(g.position[i]);
  auto free = [&](const Vec3& p) {
    for (int dx = -1; dx <= 1; ++dx)
      for (int dy = -1; dy <= 1; ++dy)
        for (int dz = -1; dz <= 1; ++dz) {
          auto it = cells.find(key(p + Vec3{dx * cell, dy * cell, dz * cell}));
          if (it == cells.end()) continue;
          for (const Vec3& q : it->second)
            if (norm2(p - q) < grainDiameter_ * grainDiameter_) return false;
        }
    return true;
  };
  // Up to 20 tries per grain, and none once kFullAfter tries in a row have failed: the region is full for
  // this action (random sequential addition near its limit), and trying on would cost 20 tries for each grain
  // of the whole deficit at every action while the bed fills (84 % of stream_200um's first 2 ms, perf).
  constexpr std::uint64_t kFullAfter = 1000;
  const std::uint64_t attempts = 20 * count;
  std::uint64_t placed = 0, missed = 0;
  for (std::uint64_t a = 0; a < attempts && placed < count && missed < kFullAfter; ++a) {
    // Uniform in the disc and in height.
    const double rho = R * std::sqrt(rng_.uniform()), phi = 2.0 * kPi * rng_.uniform();
    const Vec3 p{rho * std::cos(phi), rho * std::sin(phi), rng_.uniform(bottom, top)};
    if (!free(p)) {
      ++missed;
      continue;
    }
    world.addGrain(p, r, {0, 0, -d_.rainSpeed});
    cells[key(p)].push_back(p);
    ++placed, missed = 0;
  }
  inserted_ += placed;
}

void HopperController::countCrossings(const World& world) {
  const Grains& g = world.grains();
  const double apertureRadius = 0.5 * d_.aperture;
  const bool measuring = phase_ == Phase::Open && world.time() >= openedAt_ + d_.transient;
  for (std::size_t i = 0; i < g.size(); ++i) {
    const GrainId id = g.id[i];
    if (id >= above_.size()) above_.resize(std::max<std::size_t>(2 * id + 16, above_.size()), kUnknown);
    const char now = aboveAperture(g.position[i]) ? 1 : 0;
    if (above_[id] == 1 && now == 0 &&
        std::hypot(g.position[i].x, g.position[i].y) < apertureRadius + 0.5 * grainDiameter_) {
      ++crossings_;
      ++intervalCrossings_;
      intervalVz_ += g.velocity[i].z;
      if (measuring) {
        ++statCrossings_;
        statVz_ += g.velocity[i].z;
      }
    }
    above_[id] = now;
    if (measuring && std::fabs(g.position[i].z) < 0.5 * grainDiameter_ &&
        std::hypot(g.position[i].x, g.position[i].y) < apertureRadius) {
      ++statSlabSamples_;
      statSlabVz_ += g.velocity[i].z;
    }
  }
}

void HopperController::beforeStep(World& world) {
  if (!acts(world)) return;
  const std::uint64_t every = stepsPerAction(world);
  const double t = world.time(), dtAction = double(every) * world.dt();

  countCrossings(world);
  // Sink: grains past its depth leave the simulation.
  if (std::isfinite(d_.sinkDepth)) {
    const Grains& g = world.grains();
    std::vector<char> gone(g.size(), 0);
    std::uint64_t past = 0;
    for (std::size_t i = 0; i < g.size(); ++i)
      if (g.position[i].z < -d_.sinkDepth) gone[i] = 1, ++past;
    if (past >= d_.batch) removed_ += world.removeGrains(gone);
  }

  const std::uint64_t inHopper = grainsInHopper(world);
  const std::uint64_t deficit = d_.grains > inHopper ? d_.grains - inHopper : 0;
  if (phase_ == Phase::Filling) {
    std::uint64_t quota = deficit;
    if (d_.rainRate > 0.0)
      quota = std::min<std::uint64_t>(deficit, std::uint64_t(std::ceil(d_.rainRate * dtAction)));
    rain(world, std::min<std::uint64_t>(quota, d_.grains - std::min(d_.grains, inserted_)));
    if (inserted_ >= d_.grains) phase_ = Phase::Settling;
  }
  bool open = false;
  if (phase_ != Phase::Open) {
    if (d_.openAt >= 0.0) {
      open = t >= d_.openAt;
    } else if (phase_ == Phase::Settling) {
      const Grains& g = world.grains();
      double kinetic = 0.0;
      std::uint64_t n = 0;
      for (std::size_t i = 0; i < g.size(); ++i)
        if (aboveAperture(g.position[i])) {
          kinetic += 0.5 * g.mass[i] * norm2(g.velocity[i]);
          ++n;
        }
      open = n > 0 && 2.0 * kinetic / (double(n) * mass_) < d_.settledSpeed * d_.settledSpeed;
    }
  }
  if (open) {
    WallGeometry base = world.wallGeometry(plugWall_);
    base.radius = 0.5 * d_.aperture;
    world.reshapeWall(plugWall_, base);
    phase_ = Phase::Open;
    openedAt_ = t;
  }
  if (phase_ == Phase::Open && deficit >= d_.batch) rain(world, deficit);
}

void HopperController::afterStep(World& world) {
  const double t = world.time();
  if (phase_ == Phase::Open && t >= openedAt_ + d_.transient) {
    statTime_ += world.dt();
    if (world.stepCount() % kCostEvery == 0) attributeCost(world);
  }
  if (t - lastSample_ + 1e-12 * world.dt() < d_.measureEvery) return;
  const double interval = t - lastSample_;
  lastSample_ = t;
  const std::uint64_t hopper = grainsInHopper(world);
  Sample s;
  s.time = t;
  s.hopper = hopper;
  s.stream = world.grains().size() - hopper;
  s.crossed = crossings_;
  s.flowRate = double(intervalCrossings_) * mass_ / interval;
  s.vz0 = intervalCrossings_ ? intervalVz_ / double(intervalCrossings_)
                             : std::numeric_limits<double>::quiet_NaN();
  samples_.push_back(s);
  intervalCrossings_ = 0;
  intervalVz_ = 0.0;
}

CostShare shareCost(const std::vector<double>& blockSeconds, const BlockLayout& blocks, const Grains& g) {
  CostShare c;
  if (blockSeconds.size() != blocks.blocks || blocks.grains != g.size()) return c;
  for (std::uint32_t b = 0; b < blocks.blocks; ++b) {
    const std::uint32_t begin = blocks.begin(b), end = blocks.end(b);
    if (end == begin) continue;
    std::uint64_t below = 0;
    std::array<std::uint64_t, kStreamDepthBins> at{};
    for (std::uint32_t i = begin; i < end; ++i) {
      if (aboveAperture(g.position[i])) continue;
      ++below;
      std::size_t k = 0;
      while (k + 1 < kStreamDepthBins && -g.position[i].z >= kStreamDepths[k + 1])
        ++k;
      ++at[k];
    }
    const double share = double(below) / double(end - begin),
                 perGrain = blockSeconds[b] / double(end - begin);
    for (std::size_t k = 0; k < kStreamDepthBins; ++k) {
      c.streamSecondsAt[k] += perGrain * double(at[k]);
      c.streamGrainsAt[k] += at[k];
    }
    c.streamSeconds += blockSeconds[b] * share;
    c.hopperSeconds += blockSeconds[b] * (1.0 - share);
    c.streamGrains += below;
    c.hopperGrains += (end - begin) - below;
  }
  return c;
}

void HopperController::attributeCost(const World& world) {
  // Blocks are slabs of the spatial sort, so only the few across the aperture plane are shared.
  const CostShare c = shareCost(world.blockForceSeconds(), world.blockLayout(), world.grains());
  if (c.hopperGrains + c.streamGrains == 0) return;
  costHopper_ += c.hopperSeconds, costStream_ += c.streamSeconds;
  grainStepsHopper_ += c.hopperGrains, grainStepsStream_ += c.streamGrains;
  for (std::size_t k = 0; k < kStreamDepthBins; ++k)
    costStreamAt_[k] += c.streamSecondsAt[k], grainStepsStreamAt_[k] += c.streamGrainsAt[k];
  ++costSamples_;
}

double HopperController::hopperForceCost() const {
  return grainStepsHopper_ ? costHopper_ / double(grainStepsHopper_)
                           : std::numeric_limits<double>::quiet_NaN();
}

double HopperController::streamForceCost() const {
  return grainStepsStream_ ? costStream_ / double(grainStepsStream_)
                           : std::numeric_limits<double>::quiet_NaN();
}

double HopperController::streamForceCostAt(std::size_t bin) const {
  return grainStepsStreamAt_[bin] ? costStreamAt_[bin] / double(grainStepsStreamAt_[bin])
                                  : std::numeric_limits<double>::quiet_NaN();
}

double HopperController::meanFlowRate() const {
  return statTime_ > 0.0 ? double(statCrossings_) * mass_ / statTime_
                         : std::numeric_limits<double>::quiet_NaN();
}

double HopperController::meanApertureVelocity() const {
  return statCrossings_ ? statVz_ / double(statCrossings_) : std::numeric_limits<double>::quiet_NaN();
}

double HopperController::meanSlabVelocity() const {
  return statSlabSamples_ ? statSlabVz_ / double(statSlabSamples_) : std::numeric_limits<double>::quiet_NaN();
}

void HopperController::save(BinaryWriter& out) const {
  out.tag("hopper");
  out.put(rng_.state());
  out.put(phase_);
  out.put(plugWall_);
  out.put(openedAt_);
  out.put(inserted_);
  out.put(removed_);
  out.put(crossings_);
  out.putVector(above_);
  out.put(intervalCrossings_);
  out.put(intervalVz_);
  out.put(lastSample_);
  out.put(statCrossings_);
  out.put(statVz_);
  out.put(statTime_);
  out.putVector(samples_);
  out.tag("hopper-aperture-slab");
  out.put(statSlabSamples_);
  out.put(statSlabVz_);
}

void HopperController::load(BinaryReader& in) {
  in.expect("hopper");
  rng_.setState(in.get<std::uint64_t>());
  phase_ = in.get<Phase>();
  plugWall_ = in.get<std::uint32_t>();
  openedAt_ = in.get<double>();
  inserted_ = in.get<std::uint64_t>();
  removed_ = in.get<std::uint64_t>();
  crossings_ = in.get<std::uint64_t>();
  in.getVector(above_);
  intervalCrossings_ = in.get<std::uint64_t>();
  intervalVz_ = in.get<double>();
  lastSample_ = in.get<double>();
  statCrossings_ = in.get<std::uint64_t>();
  statVz_ = in.get<double>();
  statTime_ = in.get<double>();
  in.getVector(samples_);
  statSlabSamples_ = 0, statSlabVz_ = 0.0;
  if (in.atEnd()) return;  // a checkpoint from before the slab measurement
  in.expect("hopper-aperture-slab");
  statSlabSamples_ = in.get<std::uint64_t>();
  statSlabVz_ = in.get<double>();
}

}  // namespace gd
