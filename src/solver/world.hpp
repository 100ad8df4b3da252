// The engine's public API: a world of grains and static geometry, stepped in time.
//
//   gd::WorldSettings s;  s.dt = 2e-7;  s.grainContacts.cohesionForce = 100e-9; ...
//   gd::World world(s);
//   world.addGrain({0, 0, 0}, 100e-6);
//   world.addWall(gd::planeWall({0, 0, -1e-4}, {0, 0, 1}));
//   for (int k = 0; k < 1000; ++k) world.step();
#pragma once

#include <algorithm>
#include <cstdint>
#include <deque>
#include <limits>
#include <memory>
#include <vector>

#include "collision/bullet_world.hpp"
#include "collision/wall_geometry.hpp"
#include "contact/contact_table.hpp"
#include "contact/kernels.hpp"
#include "contact/laws.hpp"
#include "core/grains.hpp"
#include "core/profile.hpp"
#include "solver/integrator.hpp"

namespace gd {

struct WorldSettings {
  InteractionParameters grainContacts;  // grain-grain
  InteractionParameters wallContacts;   // grain-wall (cohesion 0 unless given)
  double density = 2500.0;              // kg/m^3
  Vec3 gravity{0.0, 0.0, -9.81};        // m/s^2
  double dt = 0.0;                      // s
  Integrator integrator = Integrator::Verlet;
  double skin = 0.0;  // m, skin of grains at rest; <= 0: 0.2 times the largest grain diameter
  // A moving grain's skin is |v| skinTime within [skin, skinMax] (collision/bullet_world.hpp), so that fast
  // grains (a falling stream) need new AABBs as seldom as slow ones.
  double skinMax = -1.0;   // m; < 0: 5 skin (1 d); <= skin: every grain has `skin`
  double skinTime = -1.0;  // s; < 0: 10 t_c
  // A grain in free fall faster than skin/skinTime follows a free-fall path of this duration as its skin
  // reference (collision/skin_paths.hpp).
  double flightTime = -1.0;  // s; < 0: 100 t_c; 0: no grain flies
  double maxDtOverTc = 0.1;  // dt above this fraction of t_c is refused (raise only for dt studies)
  int threads = 1;
  // Below this many contacts a step runs its force pass on one thread (fork and join would cost more);
  // results do not depend on it. Measured (docs/model.md, "Determinism and threads"): a 900-grain bed
  // (about 3,000 contacts) gains nothing on two threads, 2,700 and 5,400 grains 1.37 and 1.49 times.
  std::size_t parallelContacts = 2000;
  std::size_t parallelGrains = kParallelGrains;  // likewise for the integration loops
  std::uint32_t sortInterval = 50;               // pair updates between spatial re-orderings (0: never)
};

// Time-dependent behaviour of a wall: translation at constant velocity over [moveStart, moveStop), and
// removal at removeAt (the hopper's plug).
struct WallMotion {
  Vec3 velocity;  // m/s
  double moveStart = 0.0;
  double moveStop = std::numeric_limits<double>::infinity();
  double removeAt = std::numeric_limits<double>::infinity();
};

WallGeometry planeWall(const Vec3& point, const Vec3& normal);
WallGeometry cylinderWall(const Vec3& baseCentre, const Vec3& axis, double radius,
                          double length = std::numeric_limits<double>::infinity());
WallGeometry plateWall(const Vec3& centre, const Vec3& normal, double holeRadius,
                       double outerRadius = std::numeric_limits<double>::infinity(), double thickness = 0.0);
WallGeometry meshWall(std::shared_ptr<const TriangleMesh> mesh);

// Run-wide results the kernels report.
struct RunTally {
  double maxOverlapRatio = 0.0;  // max over the run of delta / d (grain-grain: d = r_i + r_j)
  std::uint64_t wallCrossings =
      0;  // contact-steps with a centre past a wall surface (held back by side memory)
  std::uint64_t activeContacts = 0;  // overlapping contacts at the last step
  std::uint64_t eventContacts = 0;   // contact-steps with an event (onset, end, cohesion switching)
};

class World {
 public:
  explicit World(const WorldSettings& settings);
  ~World();
  World(const World&) = delete;
  World& operator=(const World&) = delete;

  // Adds a solid sphere of the world's density; returns its id (unique over the run). Grains may be added
  // between steps; the next step consults the broadphase. Once the world has stepped, a grain that would put
  // dt above its limit (the second grain, a first pair; a lighter one) throws std::invalid_argument and is
  // not added.
  GrainId addGrain(const Vec3& position, double radius, const Vec3& velocity = {},
                   const Vec3& angularVelocity = {});
  // Returns the wall index (stable: removed walls keep theirs).
  std::uint32_t addWall(const WallGeometry& geometry, const WallMotion& motion = {});
  void removeWall(std::uint32_t wall);
  // Replaces a wall's geometry by another of the same kind (e.g. opens a plate's hole); its contacts keep
  // their history and its neighbours are found again at the next step.
  void reshapeWall(std::uint32_t wall, const WallGeometry& geometry);
  bool wallActive(std::uint32_t wall) const { return walls_[wall].active; }
  // The grains' force on a wall at the last force pass, N, and their impulse on it over the steps since the
  // world started stepping (a world loaded from a checkpoint goes on from the checkpoint's sum), N s: each
  // step's force pass times dt (its two half kicks), plus the contact events' impulses. Over steps in which
  // a contact begins and ends, it is the opposite of the momentum the wall gave the grains; over (t_a, t_b],
  // its difference divided by t_b - t_a is the mean of the passes' forces.
  Vec3 wallForce(std::uint32_t wall) const { return wall < wallForce_.size() ? wallForce_[wall] : Vec3{}; }
  Vec3 wallImpulse(std::uint32_t wall) const;

  // Removes grains whose flag is set; returns how many.
  std::size_t removeGrains(const std::vector<char>& remove);

  void step();
  void run(std::uint64_t steps) {
    for (std::uint64_t k = 0; k < steps; ++k)
      step();
  }

  // The grains at the last step's end (completing its deferred closing kick, if still pending).
  const Grains& grains() const {
    closeKick();
    return grains_;
  }
  Grains& mutableGrains() {
    closeKick();
    return grains_;
  }
  std::uint64_t stepCount() const { return steps_; }
  // Simulated time: an integer number of steps times dt (from the time of the checkpoint, if resumed with
  // another dt).
  double time() const { return timeOrigin_ + double(steps_ - stepOrigin_) * settings_.dt; }
  // Steps of the current dt: since step 0, or since the checkpoint of a world resumed with another dt.
  std::uint64_t clockSteps() const { return steps_ - stepOrigin_; }
  double dt() const { return settings_.dt; }
  const WorldSettings& settings() const { return settings_; }
  const PairContacts& pairContacts() const { return pairs_; }
  // The grains' blocks and, per block, its time in the last force pass (s on one thread: gravity, its
  // internal and wall contacts, the boundary above it), to attribute the cost to regions within one run
  // (HopperController: hopper against stream).
  const BlockLayout& blockLayout() const { return layout_; }
  const std::vector<double>& blockForceSeconds() const { return passSeconds_; }
  const WallContacts& wallContacts() const { return wallContacts_; }
  const WallGeometry& wallGeometry(std::uint32_t w) const { return *walls_[w].geometry; }
  std::size_t wallCount() const { return walls_.size(); }
  StageProfile& profile() { return profile_; }
  const RunTally& tally() const { return tally_; }
  // The largest delta / d over this World's own force passes: for a run resumed from a checkpoint, since the
  // checkpoint (tally().maxOverlapRatio carries the earlier steps' over, as a straight run would report).
  double maxOverlapRatioHere() const { return maxOverlapRatioHere_; }
  const PairFinderStats& pairFinderStats() const { return bullet_->stats(); }
  // Grains whose skin reference is a free-fall path now (collision/skin_paths.hpp).
  std::size_t grainsInFlight() const {
    return bullet_
               ? std::size_t(std::count(bullet_->paths().flying.begin(), bullet_->paths().flying.end(), 1))
               : 0;
  }
  double skin() const { return settings_.skin; }
  // Shortest contact time t_c over the grains present and the walls (s): two of the lightest grains (where
  // there are two), or one against a wall.
  double contactTime() const;
  // The tangential contact's bound on dt for the grains present and the walls (contact/laws.hpp,
  // tangentialBound; infinite without friction or grains). A dt above it runs: only sticking contacts
  // suffer, and the scene warns of it.
  TangentialBound tangentialLimit() const;
  // What the chosen kernel computes.
  bool modelsFriction() const {
    return settings_.grainContacts.hasFriction() || settings_.wallContacts.hasFriction();
  }
  bool modelsCohesion() const { return settings_.grainContacts.hasCohesion(); }
  bool modelsWallCohesion() const { return settings_.wallContacts.hasCohesion(); }
  // Centre-distance cutoff of grain pairs beyond r_i + r_j: shell (l_c with cohesion, else 0) + skin.
  double neighbourReach() const { return grainShell() + settings_.skin; }

  // Index of a grain id, or UINT32_MAX.
  std::uint32_t indexOf(GrainId id) const;
  // Index of each grain id (ids from 0 to nextId - 1); UINT32_MAX for removed ones.
  std::vector<std::uint32_t> indexById() const;

  // Checkpoints: the whole state (grains, contact tables with their history, walls, time), so that a run
  // resumed from it continues bit for bit. load() goes into a world built with the same walls and no grains;
  // its settings may differ (restitution, cohesion, friction...): then the run continues with the new laws,
  // and if the pair cutoff changed (skin, cohesion range) every grain's neighbours are found again.
  void save(class BinaryWriter& out) const;
  void load(class BinaryReader& in);
  // A saved world's grains and its walls' states (save()'s output up to its contact tables), without
  // building a world: what a scene resumed from a checkpoint sizes its time step by, and checks the grains it
  // adds against (add_grains). Each wall as it stood (moved, reshaped, removed); a mesh keeps no triangles.
  struct SavedWall {
    WallGeometry geometry;
    bool active = true, fresh = false;
    Vec3 offsetAtUpdate;
    // Its state on the scene's wall: the saved geometry with the scene's mesh (a checkpoint keeps no
    // triangles).
    WallGeometry on(const WallGeometry& scene) const {
      WallGeometry g = geometry;
      g.mesh = scene.mesh;
      return g;
    }
  };
  struct SavedStart {
    Grains grains;
    std::vector<SavedWall> walls;
  };
  static SavedStart readStart(class BinaryReader& in);
  // Why a scene's walls, of these kinds in this order, cannot take a checkpoint's states ("" if they can).
  static std::string wallsMismatch(const std::vector<SavedWall>& saved, const std::vector<WallKind>& kinds);

  // Tools for tests and callers that manage grain order: the next step consults the broadphase for every
  // grain; re-order grains (new index k takes old index order[k]); sort them into spatial slabs.
  void forcePairUpdate() { forceAllAabbs_ = true; }
  void reorderGrains(const std::vector<std::uint32_t>& order);
  void sortGrainsSpatially();

 private:
  double lightestMass() const;  // kg, 0 without grains
  // Throws std::invalid_argument, the message framed by `before` and `after`, where dt is above
  // maxDtOverTc t_c for this t_c (s).
  void checkStep(double tc, const std::string& before = "", const std::string& after = "") const;
  bool anyWall() const;  // an active wall
  struct Wall {
    std::unique_ptr<WallGeometry> geometry;
    WallMotion motion;
    std::uint32_t bulletIndex = 0;
    bool active = true;
    bool fresh = true;    // added since the last pair update: its grains are not yet found
    Vec3 offsetAtUpdate;  // offset when its pair candidates were last found
  };
  template <class PairLaw, class WallLaw, bool Events>
  void forcesWith(const PairLaw& pairLaw, const WallLaw& wallLaw);
  using ForcePass = void (*)(World&);
  template <class PairLaw, class WallLaw, bool Events>
  static void forcePass(World& w);
  ForcePass chooseForcePass() const;

  void initialise();
  void createBullet();
  void updateWalls(double t);
  void updatePairs(bool all, double t);  // t: time of the grains' positions, s
  void computeForces();
  // blockSplit_ and grainSplit_ for `threads`, from the blocks' measured times (`sameBlocks`: the layout is
  // the last pass's) or their contact counts.
  void splitBlocks(int threads, bool sameBlocks);
  void applyEvents();
  // Each step defers its closing half kick (integrator's correct) to the next step's advance, which does both
  // in one pass over the grains; whatever reads or changes the grains between steps
  // completes it first, here. The same bits either way. Const: it completes the last step's state, which
  // every reader sees as already done.
  void closeKick() const;
  // The integrator's settings for this world (solver/integrator.hpp).
  Stepping stepping() const;
  double grainShell() const {
    return settings_.grainContacts.hasCohesion() ? settings_.grainContacts.cohesionRange : 0.0;
  }
  double wallShell() const {
    return settings_.wallContacts.hasCohesion() ? settings_.wallContacts.cohesionRange : 0.0;
  }

  WorldSettings settings_;
  Grains grains_;
  GrainId nextId_ = 0;
  std::deque<Wall> walls_;
  std::unique_ptr<BulletWorld> bullet_;
  PairContacts pairs_;
  WallContacts wallContacts_;
  std::vector<PairCandidate> pairCandidates_;  // a pair update's candidates, kept for their capacity
  BlockLayout layout_;
  std::uint32_t minimumBlock_ = 256;               // grains per block at least, from the last spatial sort
  std::vector<std::vector<EventImpulse>> events_;  // per task, in canonical order
  std::vector<KernelTally> tallies_;
  std::vector<KernelWall> kernelWalls_;
  std::vector<Vec3> wallForceBlocks_;  // per block and wall: the force pass's sums (blocks x walls), N
  std::vector<Vec3> wallForce_;        // per wall, at the last force pass, N
  std::vector<Vec3> wallImpulseSum_;   // per wall: the steps' passes' forces times dt, and events', N s
  ForcePass forcePass_ = nullptr;
  StageProfile profile_;
  RunTally tally_;
  double maxOverlapRatioHere_ = 0.0;  // not in checkpoints (maxOverlapRatioHere)
  std::uint64_t steps_ = 0;
  std::uint64_t stepOrigin_ = 0;  // step count at which time() == timeOrigin_
  double timeOrigin_ = 0.0;
  std::uint64_t updatesSinceSort_ = 0;
  std::uint64_t misplacedPairs_ = 0;  // at the last force pass (KernelTally::misplacedPairs)
  // Each thread's run of blocks in the force pass (threads + 1 block indices) and the grains they hold, which
  // the same thread integrates: its grains stay in its own cache. Scheduling only; results do not depend on
  // it.
  std::vector<std::uint32_t> blockSplit_, grainSplit_;
  std::vector<double> blockSeconds_;  // per block, a moving average of its time in the force pass, s
  std::vector<double> passSeconds_;   // per block, its time in this force pass (scratch), s
  bool initialised_ = false;
  mutable bool kickPending_ = false;  // the last step's closing kick is still to do (closeKick)
  bool needsPairUpdate_ = true;
  bool forceAllAabbs_ = true;
  bool rotation_ = false;
  bool uniformGrains_ = true;  // all grains have the same radius (hence mass)
};

}  // namespace gd
