#include "solver/world.hpp"

#include <omp.h>

#include <algorithm>
#include <cmath>
#include <numeric>
#include <sstream>
#include <stdexcept>

#include "core/binary_io.hpp"

namespace gd {

WallGeometry planeWall(const Vec3& point, const Vec3& normal) {
  WallGeometry w;
  w.kind = WallKind::Plane;
  w.point = point;
  w.axis = normal * (1.0 / norm(normal));
  return w;
}

WallGeometry cylinderWall(const Vec3& baseCentre, const Vec3& axis, double radius, double length) {
  WallGeometry w;
  w.kind = WallKind::Cylinder;
  w.point = baseCentre;
  w.axis = axis * (1.0 / norm(axis));
  w.radius = radius;
  w.length = length;
  return w;
}

WallGeometry plateWall(const Vec3& centre, const Vec3& normal, double holeRadius, double outerRadius,
                       double thickness) {
  WallGeometry w;
  w.kind = WallKind::Plate;
  w.point = centre;
  w.axis = normal * (1.0 / norm(normal));
  w.radius = holeRadius;
  w.outerRadius = outerRadius;
  w.thickness = thickness;
  return w;
}

WallGeometry meshWall(std::shared_ptr<const TriangleMesh> mesh) {
  WallGeometry w;
  w.kind = WallKind::Mesh;
  w.mesh = std::move(mesh);
  return w;
}

World::World(const WorldSettings& settings) : settings_(settings) {
  if (!(settings_.dt > 0.0)) throw std::invalid_argument("time step dt must be positive");
  if (settings_.threads < 1) settings_.threads = 1;
}

World::~World() = default;

GrainId World::addGrain(const Vec3& position, double radius, const Vec3& velocity,
                        const Vec3& angularVelocity) {
  if (!(radius > 0.0)) throw std::invalid_argument("grain radius must be positive");
  const std::size_t i = grains_.size();
  const double mass = settings_.density * sphereVolume(2.0 * radius);
  // Once stepping, the first grain (a world that started empty), the second (the first pair) or one lighter
  // than all before it sets a new t_c: the step must still be within its limit (createBullet checked the
  // grains it started with). Nothing is added where it is not.
  const bool likeAll = i > 0 && uniformGrains_ && radius == grains_.radius[0];  // no O(N) search for a rain
  if (initialised_ && (i <= 1 || !likeAll)) {
    const double before = i == 0 ? mass : lightestMass();  // kg; one scan, and only for an unlike grain
    if (i <= 1 || mass < before) {
      std::ostringstream what;
      what.precision(4);
      what << "a grain of radius " << radius << " m: ";
      const double lightest = std::min(mass, before);
      checkStep(
          shortestContact(settings_.grainContacts, settings_.wallContacts, lightest, i + 1 >= 2, anyWall())
              .time,
          what.str(), " with it");
    }
  }
  closeKick();
  grains_.resize(i + 1);
  grains_.position[i] = position;
  grains_.velocity[i] = velocity;
  grains_.angularVelocity[i] = angularVelocity;
  grains_.predictedVelocity[i] = velocity;
  grains_.predictedAngularVelocity[i] = angularVelocity;
  grains_.force[i] = settings_.gravity * mass;
  grains_.torque[i] = Vec3{};
  grains_.radius[i] = radius;
  grains_.mass[i] = mass;
  grains_.inverseMass[i] = 1.0 / mass;
  grains_.inverseInertia[i] = 1.0 / (0.4 * mass * radius * radius);  // solid sphere
  grains_.id[i] = nextId_++;
  grains_.skinReference[i] = position;
  layout_ = BlockLayout::forGrains(grains_.size(), minimumBlock_);
  uniformGrains_ = (i == 0) || (uniformGrains_ && radius == grains_.radius[0]);
  if (initialised_) bullet_->addGrains(grains_, i);
  needsPairUpdate_ = true;
  return grains_.id[i];
}

std::uint32_t World::addWall(const WallGeometry& geometry, const WallMotion& motion) {
  Wall w;
  w.geometry = std::make_unique<WallGeometry>(geometry);
  w.motion = motion;
  walls_.push_back(std::move(w));
  const std::uint32_t index = std::uint32_t(walls_.size() - 1);
  if (initialised_) walls_.back().bulletIndex = bullet_->addWall(walls_.back().geometry.get());
  kernelWalls_.push_back({walls_.back().geometry.get(), Vec3{}});
  needsPairUpdate_ = true;
  return index;
}

void World::removeWall(std::uint32_t wall) {
  Wall& w = walls_.at(wall);
  if (!w.active) return;
  w.active = false;
  if (initialised_) {
    bullet_->removeWall(w.bulletIndex);
    dropWall(wallContacts_, wall, layout_);
  }
}

void World::reshapeWall(std::uint32_t wall, const WallGeometry& geometry) {
  Wall& w = walls_.at(wall);
  if (geometry.kind != w.geometry->kind)
    throw std::invalid_argument("reshapeWall: a wall cannot change its kind");
  const Vec3 offset = w.geometry->offset;
  *w.geometry = geometry;
  w.geometry->offset = offset;
  w.fresh = true;  // its candidates are found again
  needsPairUpdate_ = true;
}

std::size_t World::removeGrains(const std::vector<char>& remove) {
  closeKick();
  std::vector<char> keep(grains_.size());
  std::vector<std::uint32_t> newIndex(grains_.size(), UINT32_MAX);
  std::uint32_t next = 0;
  for (std::size_t i = 0; i < grains_.size(); ++i) {
    keep[i] = !remove[i];
    if (keep[i]) newIndex[i] = next++;
  }
  const std::size_t removed = grains_.size() - next;
  if (removed == 0) return 0;
  grains_.compact(keep);
  layout_ = BlockLayout::forGrains(grains_.size(), minimumBlock_);
  if (initialised_) bullet_->compactGrains(newIndex);
  remapPairs(pairs_, newIndex, layout_);
  remapWalls(wallContacts_, newIndex, layout_);
  return removed;
}

std::uint32_t World::indexOf(GrainId id) const {
  for (std::uint32_t i = 0; i < grains_.size(); ++i)
    if (grains_.id[i] == id) return i;
  return UINT32_MAX;
}

std::vector<std::uint32_t> World::indexById() const {
  std::vector<std::uint32_t> index(nextId_, UINT32_MAX);
  for (std::uint32_t i = 0; i < grains_.size(); ++i)
    index[grains_.id[i]] = i;
  return index;
}

double World::lightestMass() const {
  double smallest = 0.0;
  for (std::size_t i = 0; i < grains_.size(); ++i)
    smallest = (i == 0) ? grains_.mass[i] : std::min(smallest, grains_.mass[i]);
  return smallest;
}

bool World::anyWall() const {
  return std::any_of(walls_.begin(), walls_.end(), [](const Wall& w) { return w.active; });
}

double World::contactTime() const {
  if (grains_.size() == 0) return std::numeric_limits<double>::infinity();
  return shortestContact(settings_.grainContacts, settings_.wallContacts, lightestMass(), grains_.size() >= 2,
                         anyWall())
      .time;
}

void World::checkStep(double tc, const std::string& before, const std::string& after) const {
  if (settings_.dt <= settings_.maxDtOverTc * tc * (1.0 + 1e-12)) return;
  std::ostringstream m;
  m.precision(4);
  m << before << "dt = " << settings_.dt << " s is above the limit " << settings_.maxDtOverTc
    << " t_c = " << settings_.maxDtOverTc * tc << " s (contact time t_c = " << tc << " s" << after << ")";
  throw std::invalid_argument(m.str());
}

TangentialBound World::tangentialLimit() const {
  return tangentialBound(settings_.grainContacts, settings_.wallContacts, lightestMass(), grains_.size() >= 2,
                         anyWall(), settings_.integrator == Integrator::VerletHalfStep,
                         settings_.maxDtOverTc * contactTime());
}

void World::reorderGrains(const std::vector<std::uint32_t>& order) {
  if (order.size() != grains_.size()) throw std::invalid_argument("reorderGrains: order has the wrong size");
  closeKick();
  std::vector<std::uint32_t> newIndex(order.size());
  for (std::uint32_t k = 0; k < order.size(); ++k)
    newIndex[order[k]] = k;
  grains_.permute(order);
  if (initialised_) bullet_->permuteGrains(order);
  remapPairs(pairs_, newIndex, layout_);
  remapWalls(wallContacts_, newIndex, layout_);
}

void World::sortGrainsSpatially() {
  const std::size_t n = grains_.size();
  if (n < 2) return;
  Vec3 lo = grains_.position[0], hi = lo;
  double rmax = 0.0;
  for (std::size_t i = 0; i < n; ++i) {
    const Vec3& p = grains_.position[i];
    lo = min(lo, p), hi = max(hi, p);
    rmax = std::max(rmax, grains_.radius[i]);
  }
  // Slabs across the longest extent (a hopper's and a stream's z), then rows, then cells, each as thick as
  // the reach of a contact: a grain's contacts lie in its own slab or the next ones.
  const Vec3 extent = hi - lo;
  const int a = extent.z >= extent.x && extent.z >= extent.y ? 2 : (extent.y >= extent.x ? 1 : 0);
  const int b = (a + 1) % 3, c = (a + 2) % 3;
  auto axis = [](const Vec3& v, int k) { return k == 0 ? v.x : (k == 1 ? v.y : v.z); };
  const double cell = 2.0 * rmax + neighbourReach();
  auto count = [&](double e) { return std::uint64_t(std::min(1e6, std::floor(e / cell))) + 1; };
  const std::uint64_t na = count(axis(extent, a)), nb = count(axis(extent, b)), nc = count(axis(extent, c));
  auto index = [&](double v, std::uint64_t m) {
    return std::min<std::uint64_t>(m - 1, std::uint64_t(v / cell));
  };
  std::vector<std::uint64_t> key(n);
  std::vector<std::uint32_t> slab(na, 0);
  for (std::size_t i = 0; i < n; ++i) {
    const Vec3 p = grains_.position[i] - lo;
    const std::uint64_t s = index(axis(p, a), na);
    ++slab[s];
    key[i] = (s * nb + index(axis(p, b), nb)) * nc + index(axis(p, c), nc);
  }
  // Blocks of at least two slabs' worth of grains: contacts between neighbouring slabs then join neighbouring
  // blocks (the parallel sweeps), hardly ever blocks further apart (the serial rest).
  const std::uint32_t fullest = *std::max_element(slab.begin(), slab.end());
  std::vector<std::uint32_t> order(n);
  std::iota(order.begin(), order.end(), 0u);
  std::stable_sort(order.begin(), order.end(),
                   [&](std::uint32_t x, std::uint32_t y) { return key[x] < key[y]; });
  bool identity = true;
  for (std::uint32_t k = 0; k < n && identity; ++k)
    identity = order[k] == k;
  const std::uint32_t minimumBlock = std::max<std::uint32_t>(256, 2 * fullest);
  if (identity && minimumBlock == minimumBlock_) return;
  minimumBlock_ = minimumBlock;
  layout_ = BlockLayout::forGrains(n, minimumBlock_);
  reorderGrains(order);  // also re-segments the contact tables for the new layout
  ++profile_.spatialSorts;
}

void World::createBullet() {
  if (settings_.skin <= 0.0) {
    double rmax = 0.0;
    for (double r : grains_.radius)
      rmax = std::max(rmax, r);
    settings_.skin =
        rmax > 0.0 ? 0.4 * rmax : 1e-6;  // 0.2 d: among the fastest on stream_200um (bench/stream)
  }
  const double tc = contactTime();
  checkStep(tc);
  if (settings_.skinMax < 0.0) settings_.skinMax = 5.0 * settings_.skin;
  if (settings_.skinTime < 0.0) settings_.skinTime = 10.0 * tc;
  if (settings_.flightTime < 0.0) settings_.flightTime = 100.0 * tc;
  bullet_ = std::make_unique<BulletWorld>(
      PairFinderSettings{settings_.skin, grainShell(), wallShell(), settings_.skinMax, settings_.skinTime,
                         settings_.flightTime, settings_.gravity, settings_.threads});
  for (auto& w : walls_)
    if (w.active) w.bulletIndex = bullet_->addWall(w.geometry.get());
  bullet_->addGrains(grains_, 0);
  rotation_ = modelsFriction();
  forcePass_ = chooseForcePass();
  initialised_ = true;
}

void World::initialise() {
  createBullet();
  updateWalls(0.0);
  updatePairs(true, time());
  grains_.predictedVelocity = grains_.velocity;
  grains_.predictedAngularVelocity = grains_.angularVelocity;
  grains_.keepSpare();
  computeForces();
  for (auto& e : events_)
    e.clear();
  // Impulses count from the first step's force pass on.
  std::fill(wallImpulseSum_.begin(), wallImpulseSum_.end(), Vec3{});
}

void World::updateWalls(double t) {
  for (std::uint32_t w = 0; w < walls_.size(); ++w) {
    Wall& wall = walls_[w];
    if (!wall.active) continue;
    const WallMotion& m = wall.motion;
    if (t >= m.removeAt) {
      removeWall(w);
      continue;
    }
    const double moving = std::clamp(t - m.moveStart, 0.0, m.moveStop - m.moveStart);
    const Vec3 offset = m.velocity * (std::isfinite(moving) ? moving : 0.0);
    kernelWalls_[w].velocity = (t > m.moveStart && t <= m.moveStop) ? m.velocity : Vec3{};
    if (offset != wall.geometry->offset) {
      wall.geometry->offset = offset;
      bullet_->moveWall(wall.bulletIndex);
      if (norm2(offset - wall.offsetAtUpdate) > 0.25 * settings_.skin * settings_.skin)
        needsPairUpdate_ = true;
    }
  }
}

void World::updatePairs(bool all, double t) {
  ++profile_.pairUpdates;
  if (settings_.sortInterval > 0 && (updatesSinceSort_ == 0 || updatesSinceSort_ >= settings_.sortInterval)) {
    sortGrainsSpatially();
    updatesSinceSort_ = 0;
  }
  ++updatesSinceSort_;
  std::vector<PairCandidate>& pairCandidates = pairCandidates_;
  std::vector<WallCandidate> wallCandidates;
  std::vector<char> wallMoved(walls_.size(), 0);
  for (std::size_t w = 0; w < walls_.size(); ++w)
    wallMoved[w] =
        walls_[w].active && (walls_[w].fresh || norm2(walls_[w].geometry->offset - walls_[w].offsetAtUpdate) >
                                                    0.25 * settings_.skin * settings_.skin);
  bullet_->findCandidates(grains_, all, t, wallMoved, pairs_, wallContacts_, pairCandidates, wallCandidates);
  const double kn = settings_.grainContacts.normalStiffness, knWall = settings_.wallContacts.normalStiffness;
  // A pair found already overlapping (an initial packing) counts as touching since the last step. The touched
  // flag only means something to a cohesive law (the others never read or clear it); without cohesion it
  // stays clear, so that the layout's busy contacts are the kernel's (table_detail::layoutPairs).
  const bool cohesivePairs = modelsCohesion();
  auto start = [](ContactState& st, double overlap, double stiffness, bool touches) {
    st.overlapPrev = overlap;
    st.forcePrev = overlap > 0.0 ? stiffness * overlap : 0.0;
    st.flags = overlap > 0.0 && touches ? ContactState::kTouched : 0u;
  };
  mergePairs(pairs_, pairCandidates, layout_, [&](const PairCandidate& c, ContactState& st) {
    const double overlap =
        grains_.radius[c.i] + grains_.radius[c.j] - norm(grains_.position[c.i] - grains_.position[c.j]);
    start(st, overlap, kn, cohesivePairs);
  });
  mergeWalls(wallContacts_, wallCandidates, layout_, [&](const WallCandidate& c, ContactState& st) {
    const WallGeometry& g = *walls_[c.key.wall].geometry;
    const Vec3& x = grains_.position[c.key.grain];
    st.side = sideOf(g, x, c.key.feature);
    start(st, grains_.radius[c.key.grain] - closestPoint(g, x, c.key.feature, st.side).distance, knWall,
          true);
    if (g.kind == WallKind::Mesh) st.flags |= ContactState::kShadowed;  // may take over a neighbour's history
  });
  for (std::size_t w = 0; w < walls_.size(); ++w)
    if (wallMoved[w] || walls_[w].fresh) {
      walls_[w].offsetAtUpdate = walls_[w].geometry->offset;
      walls_[w].fresh = false;
    }
  forceAllAabbs_ = false;
  needsPairUpdate_ = false;
}

void World::splitBlocks(int threads, bool sameBlocks) {
  // Work of a block: its measured time in the last passes (blockSeconds_), or, for new blocks, an estimate
  // in arbitrary units scaled to the measured ones: its pairs, its wall contacts and its grains.
  const std::uint32_t B = layout_.blocks;
  if (!sameBlocks || blockSeconds_.size() != B) blockSeconds_.assign(B, 0.0);
  std::vector<double> work(B);
  double total = 0.0, measured = 0.0, estimated = 0.0;
  for (std::uint32_t b = 0; b < B; ++b) {
    work[b] = double(pairs_.internal[b].size()) + 2.0 * double(wallContacts_.perBlock[b].size()) +
              double(layout_.end(b) - layout_.begin(b));
    if (blockSeconds_[b] > 0.0) measured += blockSeconds_[b], estimated += work[b];
  }
  const double unit = measured > 0.0 ? measured / estimated : 1.0;
  for (std::uint32_t b = 0; b < B; ++b) {
    work[b] = blockSeconds_[b] > 0.0 ? blockSeconds_[b] : unit * work[b];
    total += work[b];
  }
  // Contiguous runs of blocks of about equal work, one per thread.
  blockSplit_.assign(std::size_t(threads) + 1, B);
  blockSplit_[0] = 0;
  double sum = 0.0;
  std::uint32_t b = 0;
  for (int t = 1; t < threads; ++t) {
    const double target = total * t / threads;
    while (b < B && sum + 0.5 * work[b] < target)
      sum += work[b++];
    blockSplit_[std::size_t(t)] = b;
  }
  grainSplit_.resize(blockSplit_.size());
  for (std::size_t t = 0; t < blockSplit_.size(); ++t)
    grainSplit_[t] = blockSplit_[t] < B ? layout_.begin(blockSplit_[t]) : layout_.grains;
}

template <class PairLaw, class WallLaw, bool Events>
void World::forcesWith(const PairLaw& pairLaw, const WallLaw& wallLaw) {
  const std::uint32_t B = layout_.blocks;
  const std::size_t nEven = pairs_.evenCross.size(), nOdd = pairs_.oddCross.size();
  const std::size_t tasks = B + nEven + nOdd + 1;
  // Small systems: one thread, as fork and join would cost more than the work (results are the same).
  const int threads =
      pairs_.size() + wallContacts_.size() >= settings_.parallelContacts ? settings_.threads : 1;
  const bool sameBlocks = events_.size() == tasks;
  if (!sameBlocks) {
    events_.assign(tasks, {});
    tallies_.assign(tasks, {});
  }
  splitBlocks(threads, sameBlocks);
  for (std::size_t k = 0; k < tasks; ++k) {
    events_[k].clear();
    tallies_[k] = KernelTally{};
  }
  const double dt = settings_.dt;
  const Vec3 gravity = settings_.gravity;
  // All grains alike (the paper's streams): the pair coefficients, radius and weight are constants of the
  // pass.
  const bool uniform = uniformGrains_;
  const double m = grains_.size() ? grains_.mass[0] : 1.0;
  const auto spareStorage = [](const std::vector<Vec3>& a) { return a.capacity() > a.size(); };
  const KernelGrains g{grains_.position.data(),
                       grains_.predictedVelocity.data(),
                       grains_.predictedAngularVelocity.data(),
                       grains_.radius.data(),
                       grains_.inverseMass.data(),
                       grains_.force.data(),
                       grains_.torque.data(),
                       uniform && grains_.size() ? grains_.radius[0] : 0.0,
                       spareStorage(grains_.position) && spareStorage(grains_.predictedVelocity) &&
                           spareStorage(grains_.predictedAngularVelocity)};
  const PairCoefficients pairK =
      PairCoefficients::of(0.5 * m, pairLaw.normal.dampingScale, tangentialScale(pairLaw), dt);
  const PairCoefficients wallK =
      PairCoefficients::of(m, wallLaw.normal.dampingScale, tangentialScale(wallLaw), dt);
  auto pairs = [&](Segment seg, std::vector<EventImpulse>& events, KernelTally& tally) {
    if (uniform)
      pairForces<PairLaw, Events, true>(pairLaw, g, pairs_, seg, dt, pairK, events, tally);
    else
      pairForces<PairLaw, Events, false>(pairLaw, g, pairs_, seg, dt, pairK, events, tally);
  };
  // Mesh walls need their contacts grouped per grain (wallForces); without them the vectorised path.
  const bool meshes = std::any_of(walls_.begin(), walls_.end(), [](const Wall& w) {
    return w.active && w.geometry->kind == WallKind::Mesh;
  });
  // Each block's sums of the forces on the walls, N, in its contacts' order (added in block order below).
  const std::size_t W = walls_.size();
  wallForceBlocks_.resize(std::size_t(B) * W);
  auto walls = [&](std::uint32_t b, std::vector<EventImpulse>& events, KernelTally& tally) {
    Vec3* onWalls = wallForceBlocks_.data() + std::size_t(b) * W;
    std::fill(onWalls, onWalls + W, Vec3{});
    const Segment seg = wallContacts_.perBlock[b];
    if (uniform)
      wallForces<WallLaw, Events, true>(wallLaw, g, kernelWalls_.data(), wallContacts_, seg, dt, wallK,
                                        events, tally, meshes, onWalls);
    else
      wallForces<WallLaw, Events, false>(wallLaw, g, kernelWalls_.data(), wallContacts_, seg, dt, wallK,
                                         events, tally, meshes, onWalls);
  };
  // Each thread takes its own run of blocks (splitBlocks), whose grains it also integrates: per block,
  // gravity, then its internal contacts, then its grains' wall contacts. Then the contacts across the even
  // boundaries (blocks 2k and 2k+1: disjoint pairs of blocks), then the odd ones, each boundary by the thread
  // of its lower block. Each block's time, with its boundary's, feeds the next split.
  std::vector<double>& seconds = passSeconds_;
  seconds.assign(B, 0.0);
  auto timed = [&](std::uint32_t b, auto&& work) {
    const double start = omp_get_wtime();
    work();
    seconds[b] += omp_get_wtime() - start;
  };
#pragma omp parallel num_threads(threads)
  {
    const int first = omp_get_thread_num(), stride = omp_get_num_threads();
    for (int part = first; part < threads; part += stride)
      for (std::uint32_t b = blockSplit_[std::size_t(part)]; b < blockSplit_[std::size_t(part) + 1]; ++b)
        timed(b, [&] {
          auto start = [&](auto weightOf) {
            for (std::uint32_t i = layout_.begin(b); i < layout_.end(b); ++i) {
              g.force[i] = weightOf(i);
              g.torque[i] = Vec3{};
            }
          };
          if (uniform)  // the mass array is not read
            start([&](std::uint32_t) { return gravity * m; });
          else
            start([&](std::uint32_t i) { return gravity * grains_.mass[i]; });
          pairs(pairs_.internal[b], events_[b], tallies_[b]);
          walls(b, events_[b], tallies_[b]);
        });
    auto boundaries = [&](const std::vector<Segment>& cross, std::size_t task0, std::uint32_t lowerOf0) {
      for (int part = first; part < threads; part += stride)
        for (std::size_t k = 0; k < cross.size(); ++k) {
          const std::uint32_t b = lowerOf0 + 2 * std::uint32_t(k);
          if (b < blockSplit_[std::size_t(part)] || b >= blockSplit_[std::size_t(part) + 1]) continue;
          timed(b, [&] { pairs(cross[k], events_[task0 + k], tallies_[task0 + k]); });
        }
    };
#pragma omp barrier
    boundaries(pairs_.evenCross, B, 0);
#pragma omp barrier
    boundaries(pairs_.oddCross, B + nEven, 1);
  }
  // A moving average: one disturbed pass (this VM, another process) shifts the split only a little.
  for (std::uint32_t b = 0; b < B; ++b)
    blockSeconds_[b] = blockSeconds_[b] > 0.0 ? 0.8 * blockSeconds_[b] + 0.2 * seconds[b] : seconds[b];
  pairs(pairs_.farCross, events_.back(), tallies_.back());

  KernelTally total;
  for (const auto& t : tallies_)
    total.merge(t);
  tally_.maxOverlapRatio = std::max(tally_.maxOverlapRatio, total.maxOverlapRatio);
  maxOverlapRatioHere_ = std::max(maxOverlapRatioHere_, total.maxOverlapRatio);
  tally_.wallCrossings += total.wallCrossings;
  tally_.activeContacts = total.activeContacts;
  tally_.eventContacts += total.eventContacts;
  misplacedPairs_ = total.misplacedPairs;
  // The walls' forces of this pass, and their sum over the passes times dt (wallImpulse).
  wallForce_.assign(W, Vec3{});
  wallImpulseSum_.resize(W);
  for (std::uint32_t b = 0; b < B; ++b)
    for (std::size_t w = 0; w < W; ++w)
      wallForce_[w] += wallForceBlocks_[std::size_t(b) * W + w];
  for (std::size_t w = 0; w < W; ++w)
    wallImpulseSum_[w] += wallForce_[w] * dt;
}

namespace {

template <class Law>
Law makeLaw(const InteractionParameters& p) {
  Law law{};
  law.normal = {p.normalStiffness, p.normalDamping()};
  if constexpr (Law::kFriction) law.tangential = {p.tangentialStiffness, p.tangentialDamping(), p.friction};
  if constexpr (Law::kCohesion) law.cohesion = {p.cohesionForce, p.cohesionRange};
  return law;
}

}  // namespace

template <class PairLaw, class WallLaw, bool Events>
void World::forcePass(World& w) {
  // The laws are rebuilt from the settings each step: a handful of flops, and settings stay the truth.
  w.forcesWith<PairLaw, WallLaw, Events>(makeLaw<PairLaw>(w.settings_.grainContacts),
                                         makeLaw<WallLaw>(w.settings_.wallContacts));
}

World::ForcePass World::chooseForcePass() const {
  // Compile-time specialisation chosen once: friction (any, grain or wall), grain cohesion, wall cohesion,
  // event correction.
  using F = TangentialSpringCoulomb;
  using N = NoTangential;
  using C = HystereticCohesion;
  using X = NoCohesion;
  const bool f = modelsFriction(), c = modelsCohesion(), cw = modelsWallCohesion();
  const bool e = correctsEvents(settings_.integrator);
  const int key = (f << 3) | (c << 2) | (cw << 1) | int(e);
  switch (key) {
#define GD_PASS(K, T, GC, WC, E) \
  case K:                        \
    return &World::forcePass<ContactLaw<T, GC>, ContactLaw<T, WC>, E>;
    GD_PASS(0, N, X, X, false)
    GD_PASS(1, N, X, X, true)
    GD_PASS(2, N, X, C, false)
    GD_PASS(3, N, X, C, true)
    GD_PASS(4, N, C, X, false)
    GD_PASS(5, N, C, X, true)
    GD_PASS(6, N, C, C, false)
    GD_PASS(7, N, C, C, true)
    GD_PASS(8, F, X, X, false)
    GD_PASS(9, F, X, X, true)
    GD_PASS(10, F, X, C, false)
    GD_PASS(11, F, X, C, true)
    GD_PASS(12, F, C, X, false)
    GD_PASS(13, F, C, X, true)
    GD_PASS(14, F, C, C, false)
    GD_PASS(15, F, C, C, true)
#undef GD_PASS
  }
  return nullptr;
}

void World::computeForces() {
  forcePass_(*this);
}

void World::applyEvents() {
  for (const auto& list : events_)
    for (const EventImpulse& e : list) {
      grains_.velocity[e.i] += e.impulse * grains_.inverseMass[e.i];
      grains_.angularVelocity[e.i] -= e.lever * (grains_.radius[e.i] * grains_.inverseInertia[e.i]);
      if (e.j != kNoGrain) {
        grains_.velocity[e.j] -= e.impulse * grains_.inverseMass[e.j];
        grains_.angularVelocity[e.j] -= e.lever * (grains_.radius[e.j] * grains_.inverseInertia[e.j]);
      }
      if (e.wall != kNoGrain) wallImpulseSum_[e.wall] -= e.impulse;
    }
}

Vec3 World::wallImpulse(std::uint32_t wall) const {
  return wall < wallImpulseSum_.size() ? wallImpulseSum_[wall] : Vec3{};
}

Stepping World::stepping() const {
  Stepping s;
  s.scheme = settings_.integrator, s.dt = settings_.dt, s.rotation = rotation_, s.uniform = uniformGrains_;
  s.threads = settings_.threads, s.split = &grainSplit_, s.parallelGrains = settings_.parallelGrains;
  return s;
}

void World::closeKick() const {
  if (!kickPending_) return;
  // Logically const (see the declaration); a World is never defined const.
  World& self = const_cast<World&>(*this);
  StageTimer t(self.profile_.integration);
  correct(stepping(), self.grains_);
  kickPending_ = false;
}

void World::step() {
  if (!initialised_) {
    StageTimer t(profile_.setup);
    initialise();
  }
  const double tNext = double(steps_ + 1) * settings_.dt;
  bool moved;
  {
    StageTimer t(profile_.integration);
    moved = advance(stepping(), grains_, bullet_->paths().trigger2.data(), kickPending_);
    kickPending_ = false;
  }
  {
    StageTimer t(profile_.pairs);
    updateWalls(tNext);
    if (moved || needsPairUpdate_ || forceAllAabbs_ || bullet_->leftFlightPaths(grains_, tNext))
      updatePairs(forceAllAabbs_, tNext);
  }
  {
    StageTimer t(profile_.forces);
    computeForces();
  }
  // Pairs that opened or closed since the layout sit in chunks of the other kind, where they cost a full
  // evaluation (idle) or the scalar path (busy). Past one in ten, lay the table out again: it costs a few
  // steps' worth of such waste, and decided from this step's state alone it needs nothing in checkpoints.
  if (10 * misplacedPairs_ > pairs_.size()) {
    StageTimer t(profile_.pairs);
    relayoutPairs(pairs_, settings_.threads);
    ++profile_.relayouts;
  }
  // The kernels' event impulses, then the closing half kick, deferred (closeKick).
  {
    StageTimer t(profile_.integration);
    applyEvents();
  }
  kickPending_ = true;
  ++steps_;
}

namespace {

void putHistory(BinaryWriter& out, const ContactHistory& h) {
  out.putVector(h.overlapPrev);
  out.putVector(h.forcePrev);
  out.putVector(h.flags);
  out.putVector(h.side);
  out.putVector(h.springX);
  out.putVector(h.springY);
  out.putVector(h.springZ);
}

void getHistory(BinaryReader& in, ContactHistory& h) {
  in.getVector(h.overlapPrev);
  in.getVector(h.forcePrev);
  in.getVector(h.flags);
  in.getVector(h.side);
  in.getVector(h.springX);
  in.getVector(h.springY);
  in.getVector(h.springZ);
}

}  // namespace

void World::save(BinaryWriter& out) const {
  if (!initialised_) throw std::logic_error("World::save: no step has been taken yet");
  closeKick();
  out.tag("world");
  out.put(steps_);
  out.put(stepOrigin_);
  out.put(timeOrigin_);
  out.put(settings_.dt);
  out.put(settings_.skin);
  out.put(grainShell());
  out.put(wallShell());
  out.put(nextId_);
  out.put(updatesSinceSort_);
  out.put(needsPairUpdate_);
  out.put(forceAllAabbs_);
  out.put(uniformGrains_);
  out.put(tally_);
  out.put(profile_.pairUpdates);
  out.put(profile_.spatialSorts);
  out.tag("grains");
  grains_.forEachArray([&out](const auto& a) { out.putVector(a); });
  out.putVector(bullet_->freshFlags());
  out.tag("walls");
  out.put<std::uint64_t>(walls_.size());
  for (const Wall& w : walls_) {
    const WallGeometry& g = *w.geometry;
    out.put(g.kind);
    out.put(w.active);
    out.put(w.fresh);
    out.put(w.offsetAtUpdate);
    out.put(g.point), out.put(g.axis), out.put(g.radius), out.put(g.outerRadius), out.put(g.length);
    out.put(g.thickness), out.put(g.offset);
  }
  out.tag("pairs");
  out.putVector(pairs_.pair);
  putHistory(out, pairs_.history);
  out.putVector(pairs_.keyOrder);
  out.putVector(pairs_.internal);
  out.putVector(pairs_.evenCross);
  out.putVector(pairs_.oddCross);
  out.put(pairs_.farCross);
  out.tag("wall contacts");
  out.putVector(wallContacts_.key);
  putHistory(out, wallContacts_.history);
  out.putVector(wallContacts_.perBlock);
  out.tag("layout");
  out.put(minimumBlock_);
  out.tag("skin paths");
  bullet_->paths().forEachDefining([&out](const auto& a) { out.putVector(a); });
  out.tag("wall impulses");
  out.putVector(wallImpulseSum_);
  out.tag("end of world");
}

namespace {

// What save() writes before the walls: the clock, the pair finder's settings and bookkeeping, the grains.
struct SavedHead {
  std::uint64_t steps = 0, stepOrigin = 0;
  double timeOrigin = 0.0, dt = 0.0, skin = 0.0, shell = 0.0, wallShell = 0.0;
  GrainId nextId = 0;
  std::uint64_t updatesSinceSort = 0;
  bool needsPairUpdate = false, forceAllAabbs = false, uniformGrains = false;
  RunTally tally;
  std::uint64_t pairUpdates = 0, spatialSorts = 0;
};

SavedHead readHead(BinaryReader& in, Grains& grains) {
  SavedHead h;
  in.expect("world");
  h.steps = in.get<std::uint64_t>();
  h.stepOrigin = in.get<std::uint64_t>();
  h.timeOrigin = in.get<double>();
  h.dt = in.get<double>(), h.skin = in.get<double>(), h.shell = in.get<double>();
  h.wallShell = in.get<double>();
  h.nextId = in.get<GrainId>();
  h.updatesSinceSort = in.get<std::uint64_t>();
  h.needsPairUpdate = in.get<bool>();
  h.forceAllAabbs = in.get<bool>();
  h.uniformGrains = in.get<bool>();
  h.tally = in.get<RunTally>();
  h.pairUpdates = in.get<std::uint64_t>();
  h.spatialSorts = in.get<std::uint64_t>();
  in.expect("grains");
  grains.forEachArray([&in](auto& a) { in.getVector(a); });
  return h;
}

// The walls' section of save() (after the grains' fresh flags): each wall's kind, whether it is still
// there, and the geometry that motion and reshaping change.
std::vector<World::SavedWall> readWalls(BinaryReader& in) {
  in.expect("walls");
  std::vector<World::SavedWall> walls(in.get<std::uint64_t>());
  for (World::SavedWall& w : walls) {
    WallGeometry& g = w.geometry;
    g.kind = in.get<WallKind>();
    w.active = in.get<bool>();
    w.fresh = in.get<bool>();
    w.offsetAtUpdate = in.get<Vec3>();
    g.point = in.get<Vec3>(), g.axis = in.get<Vec3>(), g.radius = in.get<double>(),
    g.outerRadius = in.get<double>();
    g.length = in.get<double>(), g.thickness = in.get<double>(), g.offset = in.get<Vec3>();
  }
  return walls;
}

// What save() writes before the contact tables: readHead's, the grains' fresh flags and the walls' states.
SavedHead readStartOf(BinaryReader& in, Grains& grains, std::vector<char>& fresh,
                      std::vector<World::SavedWall>& walls) {
  const SavedHead h = readHead(in, grains);
  in.getVector(fresh);
  walls = readWalls(in);
  return h;
}

}  // namespace

std::string World::wallsMismatch(const std::vector<SavedWall>& saved, const std::vector<WallKind>& kinds) {
  if (saved.size() != kinds.size()) return "the scene has another number of walls than the checkpoint";
  for (std::size_t k = 0; k < kinds.size(); ++k)
    if (saved[k].geometry.kind != kinds[k])
      return "a wall of the scene is of another kind than in the checkpoint";
  return "";
}

World::SavedStart World::readStart(BinaryReader& in) {
  SavedStart start;
  std::vector<char> fresh;
  readStartOf(in, start.grains, fresh, start.walls);
  return start;
}

void World::load(BinaryReader& in) {
  if (initialised_ || grains_.size() != 0)
    throw std::logic_error("World::load: the world must be new and empty");
  std::vector<char> fresh;
  std::vector<SavedWall> saved;
  const SavedHead h = readStartOf(in, grains_, fresh, saved);
  steps_ = h.steps, stepOrigin_ = h.stepOrigin, timeOrigin_ = h.timeOrigin;
  nextId_ = h.nextId;
  updatesSinceSort_ = h.updatesSinceSort;
  needsPairUpdate_ = h.needsPairUpdate, forceAllAabbs_ = h.forceAllAabbs, uniformGrains_ = h.uniformGrains;
  tally_ = h.tally;
  profile_.pairUpdates = h.pairUpdates, profile_.spatialSorts = h.spatialSorts;
  grains_.keepSpare();
  std::vector<WallKind> kinds;
  for (const Wall& w : walls_)
    kinds.push_back(w.geometry->kind);
  if (const std::string why = wallsMismatch(saved, kinds); !why.empty()) in.fail(why);
  for (std::size_t k = 0; k < walls_.size(); ++k) {
    // The walls' state (moved, reshaped, removed) comes from the checkpoint; meshes keep the scene's file.
    Wall& w = walls_[k];
    w.active = saved[k].active, w.fresh = saved[k].fresh, w.offsetAtUpdate = saved[k].offsetAtUpdate;
    *w.geometry = saved[k].on(*w.geometry);
  }
  in.expect("pairs");
  in.getVector(pairs_.pair);
  getHistory(in, pairs_.history);
  in.getVector(pairs_.keyOrder);
  in.getVector(pairs_.internal);
  in.getVector(pairs_.evenCross);
  in.getVector(pairs_.oddCross);
  pairs_.farCross = in.get<Segment>();
  if (!modelsCohesion())  // a checkpoint of a cohesive run, resumed without cohesion (see updatePairs)
    for (auto& f : pairs_.history.flags)
      f &= ~ContactState::kTouched;
  in.expect("wall contacts");
  in.getVector(wallContacts_.key);
  getHistory(in, wallContacts_.history);
  in.getVector(wallContacts_.perBlock);
  // Sections later versions added; older checkpoints end before them (every grain then has the one skin).
  minimumBlock_ = 256;
  SkinPaths paths;
  std::string tag = in.getString();
  if (tag == "layout") {
    minimumBlock_ = in.get<std::uint32_t>();
    tag = in.getString();
  }
  if (tag == "skin paths") {
    paths.forEachDefining([&in](auto& a) { in.getVector(a); });
    paths.deriveTriggers();
    if (paths.size() != grains_.size())
      in.fail("the checkpoint has another number of skin paths than grains");
    tag = in.getString();
  }
  wallImpulseSum_.assign(walls_.size(), Vec3{});  // older checkpoints: the sums start at the checkpoint
  if (tag == "wall impulses") {
    std::vector<Vec3> sums;
    in.getVector(sums);
    if (!sums.empty() && sums.size() != walls_.size())
      in.fail("the checkpoint has another number of wall impulses than walls");
    if (!sums.empty()) wallImpulseSum_ = sums;
    tag = in.getString();
  }
  if (tag != "end of world")
    in.fail("expected section 'layout', 'skin paths', 'wall impulses' or 'end of world', found '" + tag +
            "'");

  layout_ = BlockLayout::forGrains(grains_.size(), minimumBlock_);
  // A different dt continues the clock from the checkpoint's time.
  if (h.dt != settings_.dt) {
    timeOrigin_ = timeOrigin_ + double(steps_ - stepOrigin_) * h.dt;
    stepOrigin_ = steps_;
  }
  const bool sameCutoff = (settings_.skin <= 0.0 || settings_.skin == h.skin) && h.shell == grainShell() &&
                          h.wallShell == wallShell();
  if (settings_.skin <= 0.0) settings_.skin = h.skin;
  StageTimer t(profile_.setup);
  createBullet();
  bullet_->setFreshFlags(fresh);
  if (paths.size() != 0 && sameCutoff) bullet_->setPaths(grains_, paths);
  if (!sameCutoff) forceAllAabbs_ = true;
}

}  // namespace gd
