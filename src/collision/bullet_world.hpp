// The Bullet adapter: Bullet's Dbvt broadphase finds candidate pairs and Bullet's dispatcher runs the exact
// sphere-versus-wall algorithms graindrop registers. Bullet's constraint solver and its per-pair
// sphere-sphere narrowphase are never used: grain-grain candidates are filtered by centre distance into the
// flat tables the kernels walk every step (measured: ~43 ms per step for 50,000 grains through Bullet's
// narrowphase against ~2 ms for the flat loop, shared/reference/bullet-at-grain-scale.md).
//
// Skin. Grain i's AABB is its sphere fattened by (shell + s_i)/2, centred on its skin reference (its centre
// when the AABB was last set). Its skin s_i grows with its speed, s_i = clamp(|v_i| skinTime, skin, skinMax),
// set when the AABB is: a fast grain gets a wider box and needs a new one as seldom as a slow one. The
// broadphase is consulted only when some grain has moved more than s_i/2 from its reference, and only for
// grains that moved (more than s_i/4, see findCandidates) or were just added: their AABBs are updated in
// Bullet's Dbvt and the tree is queried with them; pairs of grains that did not move keep their candidacy.
// A pair is a candidate when its references are closer than r_i + r_j + shell + (s_i + s_j)/2, so every
// pair closer than r_i + r_j + shell is one until the next update. Wall AABBs are fattened by
// wallShell + skin/2 (a wall moves at most skin/2 between updates).
//
// Flight. A grain faster than skin/skinTime whose acceleration is that of free fall (no contact force worth
// speaking of) gets a moving reference instead, its free-fall path over the next flightTime
// (collision/skin_paths.hpp), with the smallest skin; its AABB holds the whole path. It needs a new AABB
// only when it leaves its path by s_i/2 (contacts) or the path's window ends. Candidates: two grains in
// flight whose relative motion brings them within r_i + r_j + shell + (s_i + s_j)/2 during their common
// window; a grain in flight and a fixed one whose boxes overlap. Bullet's own pair cache is replaced by a
// btNullPairCache: the Dbvt answers queries and never maintains pairs we do not read (measured: the
// hashed pair cache cost ~10 us per updated grain on the dense-bed benchmark).
#pragma once

#include <cstdint>
#include <memory>
#include <vector>

#include "collision/skin_paths.hpp"
#include "collision/wall_geometry.hpp"
#include "contact/contact_table.hpp"
#include "core/grains.hpp"

class btCollisionObject;
class btCollisionWorld;
class btCollisionShape;
class btSphereShape;
class btCollisionDispatcher;
class btCollisionAlgorithm;

namespace gd {

struct PairFinderSettings {
  double skin = 0.0;        // m, the smallest skin (of grains at rest)
  double grainShell = 0.0;  // m, cohesion range between grains (0 without cohesion)
  double wallShell = 0.0;   // m, cohesion range against walls
  double skinMax = 0.0;     // m, the largest skin (<= skin: every grain has `skin`)
  double skinTime = 0.0;    // s, a grain's skin is |v| skinTime within [skin, skinMax]
  double flightTime = 0.0;  // s, window of a free-fall path (0: no grain flies)
  Vec3 gravity{};           // m/s^2, of the free-fall paths
  int threads = 1;          // for the broadphase queries of moved grains (the results do not depend on it)
};

struct PairFinderStats {
  std::uint64_t updates = 0;         // broadphase consultations
  std::uint64_t aabbUpdates = 0;     // grain AABBs set and queried
  std::uint64_t broadphaseHits = 0;  // proxies the Dbvt returned to queries, over the run
};

class BulletWorld {
 public:
  explicit BulletWorld(const PairFinderSettings& settings);
  ~BulletWorld();
  BulletWorld(const BulletWorld&) = delete;
  BulletWorld& operator=(const BulletWorld&) = delete;

  // Creates collision objects for grains [first, N), with AABBs around their skin references.
  void addGrains(const Grains& grains, std::size_t first);
  // After Grains::compact: newIndex[old] is the new index or UINT32_MAX for a removed grain.
  void compactGrains(const std::vector<std::uint32_t>& newIndex);
  // After Grains::permute: new index k held old index order[k].
  void permuteGrains(const std::vector<std::uint32_t>& order);

  // `geometry` must outlive the wall. Returns the wall index (never reused).
  std::uint32_t addWall(const WallGeometry* geometry);
  void removeWall(std::uint32_t wall);
  // Tells Bullet a wall's offset changed.
  void moveWall(std::uint32_t wall);

  // Refreshes the AABBs of grains that left their skin or are new (all if `all`), queries the broadphase with
  // them and with the walls in `wallMoved`, and fills the candidates: grain pairs (oriented by id) closer
  // than r_i + r_j + grainShell + (s_i + s_j)/2 (reference positions), and grain-wall features closer than
  // wallShell + (s_i + skin)/2, from the registered exact algorithms. Candidates of `previousPairs` and
  // `previousWalls` whose grains and walls did not move are kept as they are.
  // `time`: of the grains' positions (s).
  void findCandidates(Grains& grains, bool all, double time, const std::vector<char>& wallMoved,
                      const PairContacts& previousPairs, const WallContacts& previousWalls,
                      std::vector<PairCandidate>& pairs, std::vector<WallCandidate>& walls);

  const PairFinderStats& stats() const { return stats_; }
  // Grains added since the last update (checkpoints save and restore them).
  const std::vector<char>& freshFlags() const { return fresh_; }
  void setFreshFlags(const std::vector<char>& f) { fresh_ = f; }
  // Each grain's skin and reference path, set with its AABB; checkpoints save and restore them.
  const SkinPaths& paths() const { return paths_; }
  void setPaths(const Grains& grains, const SkinPaths& p);  // and re-places the AABBs
  // Whether some grain in flight has left its path (or its window is over) at `time`; the fixed ones are
  // checked against paths().trigger2 while they drift (predict).
  bool leftFlightPaths(const Grains& grains, double time) const;
  double skin() const { return settings_.skin; }

  // Direct access for queries through Bullet's own pipeline (tests, tools).
  btCollisionWorld& collisionWorld();
  btCollisionObject* grainObject(std::uint32_t i) { return grainObjects_[i].get(); }
  btCollisionObject* wallObject(std::uint32_t w) { return walls_[w].object.get(); }

 private:
  struct Impl;
  struct Wall {
    const WallGeometry* geometry = nullptr;
    std::unique_ptr<btCollisionShape> shape;
    std::unique_ptr<btCollisionObject> object;
    std::shared_ptr<void> meshData;             // Bullet's copy of a mesh
    btCollisionAlgorithm* algorithm = nullptr;  // the dispatcher's sphere-versus-this-wall algorithm
    bool active = false;
  };
  // reference := position, skin from speed, in flight or not, then placeAabb
  void setGrainAabb(Grains& grains, std::uint32_t i, double time);
  void fattenWallAabb(std::uint32_t wall);
  void placeAabb(const Grains& grains, std::uint32_t i);
  void wallFeatures(const Grains& grains, std::uint32_t grain, std::uint32_t wall,
                    std::vector<WallCandidate>& out);
  // fresh_, anchors_ and paths_ (the per-grain arrays beside the Bullet objects): new k takes old order[k]
  void permuteGrainArrays(const std::vector<std::uint32_t>& order);
  // flying_ from paths_.flying: wherever paths are set or grains re-ordered or removed.
  void listFlying();
  btSphereShape* sphereShape(double radius);

  PairFinderSettings settings_;
  std::unique_ptr<Impl> impl_;
  std::vector<std::unique_ptr<btCollisionObject>> grainObjects_;
  std::vector<char> fresh_;  // (N) added since the last update: pairs not yet found
  struct Box {
    Vec3 lo{1.0, 1.0, 1.0}, hi{-1.0, -1.0, -1.0};  // empty by default
  };
  std::vector<Box> anchors_;  // (N) m, each grain's box when its leaf was last placed from the root
  SkinPaths paths_;           // (N) each grain's skin and reference path
  // The grains whose reference is a free-fall path, ascending (listFlying).
  std::vector<std::uint32_t> flying_;
  std::vector<std::uint32_t> grainOfProxy_;  // grain index by Bullet proxy id (UINT32_MAX: not a grain)
  std::vector<std::pair<double, std::unique_ptr<btSphereShape>>> sphereShapes_;
  std::vector<Wall> walls_;
  PairFinderStats stats_;
};

// Registers graindrop's exact sphere-versus-plane, -analytic-wall and -triangle-mesh algorithms (contact
// and closest-point queries, both orders) with a Bullet dispatcher. Called by BulletWorld; public for tests.
void registerExactWallAlgorithms(btCollisionDispatcher& dispatcher);

}  // namespace gd
