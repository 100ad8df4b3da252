#include "collision/bullet_world.hpp"

#include <btBulletCollisionCommon.h>

#include <BulletCollision/BroadphaseCollision/btDbvtBroadphase.h>
#include <BulletCollision/CollisionDispatch/btCollisionObjectWrapper.h>
#include <BulletCollision/CollisionShapes/btTriangleCallback.h>
#include <algorithm>
#include <array>
#include <cmath>
#include <new>
#include <stdexcept>

#include "collision/node_pool.hpp"
#include "core/permute.hpp"

namespace gd {

namespace {

static_assert(sizeof(btScalar) == sizeof(double),
              "graindrop needs Bullet's double-precision build (bullet-float64)");

constexpr int kGrainGroup = btBroadphaseProxy::DefaultFilter;
constexpr int kWallGroup = btBroadphaseProxy::StaticFilter;
constexpr double kLarge = 1e30;  // m, extent of unbounded walls

btVector3 toBt(const Vec3& v) {
  return {v.x, v.y, v.z};
}
Vec3 fromBt(const btVector3& v) {
  return {v.x(), v.y(), v.z()};
}

// Bullet shape for the analytic two-sided walls (inside of a cylinder, plate with a hole): a custom concave
// shape whose contacts come only from graindrop's exact algorithm.
class AnalyticWallShape : public btConcaveShape {
 public:
  explicit AnalyticWallShape(const WallGeometry* g) : geometry_(g) {
    m_shapeType = CUSTOM_CONCAVE_SHAPE_TYPE;
  }
  void getAabb(const btTransform& t, btVector3& aabbMin, btVector3& aabbMax) const override {
    const WallGeometry& g = *geometry_;
    const Vec3 a = g.axis;
    Vec3 lo, hi;
    auto extentOfDisc = [&](double radius, double halfThickness, int k) {
      const double ak = a[k];
      const double r = std::isfinite(radius) ? radius * std::sqrt(std::max(0.0, 1.0 - ak * ak)) : kLarge;
      return r + std::fabs(ak) * halfThickness;
    };
    const Vec3 base = fromBt(t.getOrigin()) + g.point;
    if (g.kind == WallKind::Cylinder) {
      const Vec3 top = std::isfinite(g.length) ? base + a * g.length : base + a * kLarge;
      for (int k = 0; k < 3; ++k) {
        const double e = extentOfDisc(g.radius, 0.0, k);
        (&lo.x)[k] = std::min(base[k], top[k]) - e;
        (&hi.x)[k] = std::max(base[k], top[k]) + e;
      }
    } else {
      for (int k = 0; k < 3; ++k) {
        const double e = extentOfDisc(g.outerRadius, 0.5 * g.thickness, k);
        (&lo.x)[k] = base[k] - e;
        (&hi.x)[k] = base[k] + e;
      }
    }
    aabbMin = toBt(lo);
    aabbMax = toBt(hi);
  }
  void processAllTriangles(btTriangleCallback*, const btVector3&, const btVector3&) const override {}
  void calculateLocalInertia(btScalar, btVector3& inertia) const override { inertia.setZero(); }
  void setLocalScaling(const btVector3& s) override { scaling_ = s; }
  const btVector3& getLocalScaling() const override { return scaling_; }
  const char* getName() const override { return "graindrop analytic wall"; }

 private:
  const WallGeometry* geometry_;
  btVector3 scaling_{1, 1, 1};
};

// Bullet's infinite plane, with an AABB clipped to the half-space behind it when its normal is along an
// axis: only grains near the plane (or behind it) are then its broadphase neighbours, not every grain.
class GrainScalePlaneShape : public btStaticPlaneShape {
 public:
  GrainScalePlaneShape(const Vec3& normal, double constant) : btStaticPlaneShape(toBt(normal), constant) {}
  void getAabb(const btTransform& t, btVector3& aabbMin, btVector3& aabbMax) const override {
    aabbMin = btVector3(-kLarge, -kLarge, -kLarge);
    aabbMax = btVector3(kLarge, kLarge, kLarge);
    const btVector3& n = getPlaneNormal();
    for (int k = 0; k < 3; ++k) {
      if (std::fabs(n[k]) != 1.0) continue;
      const double surface =
          n[k] * getPlaneConstant() + t.getOrigin()[k];  // coordinate of the plane on axis k
      if (n[k] > 0)
        aabbMax[k] = surface;
      else
        aabbMin[k] = surface;
    }
  }
};

// Proxies a Dbvt query returns. Queries walk both of the broadphase's trees with one reused stack
// (btDbvt::collideTVNoStackAlloc): btDbvtBroadphase::aabbTest allocates a stack per call.
struct ProxyHits : btDbvt::ICollide {
  std::vector<const btBroadphaseProxy*> hits;
  // With `keepVolumes`, each hit's leaf volume as well (lo x, y, z, then hi x, y, z; m), for GroupHits.
  std::vector<double> volumes[6];
  bool keepVolumes = false;
  btNodeStack stack;
  void Process(const btDbvtNode* leaf) override {
    hits.push_back(static_cast<const btBroadphaseProxy*>(leaf->data));
    if (!keepVolumes) return;
    const btVector3 &lo = leaf->volume.Mins(), &hi = leaf->volume.Maxs();
    for (int a = 0; a < 3; ++a)
      volumes[a].push_back(lo[a]), volumes[3 + a].push_back(hi[a]);
  }
  void query(btDbvtBroadphase& bp, const btVector3& lo, const btVector3& hi) {
    hits.clear();
    for (auto& v : volumes)
      v.clear();
    const btDbvtVolume volume = btDbvtVolume::FromMM(lo, hi);
    for (btDbvt& tree : bp.m_sets)
      if (tree.m_root) tree.collideTVNoStackAlloc(tree.m_root, volume, stack, *this);
  }
};

// The Dbvt's answers for a group of nearby boxes from one query of their union: the tree is walked once
// instead of once per box (its nodes are scattered in memory, and a dense packing's neighbouring boxes share
// most of the path and the leaves), then each box takes the union's hits that its own query would have
// returned, by the same test (btDbvtAabbMm Intersect, bounds included), in the same order.
struct GroupHits {
  ProxyHits all;
  std::vector<std::uint32_t> mine;  // indices into all.hits of one box's hits
  GroupHits() { all.keepVolumes = true; }
  void query(btDbvtBroadphase& bp, const Vec3& lo, const Vec3& hi) { all.query(bp, toBt(lo), toBt(hi)); }
  // Hits of the box lo..hi (inside the union queried) into `mine`.
  void select(const Vec3& lo, const Vec3& hi) {
    mine.clear();
    const auto& v = all.volumes;
    for (std::uint32_t h = 0; h < all.hits.size(); ++h)
      if (boxesOverlap(lo, hi, {v[0][h], v[1][h], v[2][h]}, {v[3][h], v[4][h], v[5][h]})) mine.push_back(h);
  }
};

// Triangles of a mesh near a sphere, from Bullet's BVH.
struct TriangleIndices : btTriangleCallback {
  std::vector<std::uint32_t> found;
  void processTriangle(btVector3*, int, int triangleIndex) override {
    found.push_back(std::uint32_t(triangleIndex));
  }
};

class FeatureCollector;

// Exact sphere-versus-wall contact for every wall kind: reports each feature whose distance to the sphere
// surface is below the query's threshold, with the feature (triangle) as shape index. graindrop's own pair
// updates collect the features directly; Bullet's pipeline (contactPairTest, dispatchAllCollisionPairs)
// gets a persistent manifold, created on first use so that the many grain-wall pairs of a run cost none.
class SphereWallAlgorithm : public btCollisionAlgorithm {
 public:
  SphereWallAlgorithm(const btCollisionAlgorithmConstructionInfo& ci, bool swapped)
      : btCollisionAlgorithm(ci), swapped_(swapped) {}
  ~SphereWallAlgorithm() override {
    if (manifold_) m_dispatcher->releaseManifold(manifold_);
  }

  void processCollision(const btCollisionObjectWrapper* body0, const btCollisionObjectWrapper* body1,
                        const btDispatcherInfo&, btManifoldResult* out) override {
    const bool direct = isCollector(out);
    if (!direct) {
      if (!manifold_)
        manifold_ = m_dispatcher->getNewManifold(body0->getCollisionObject(), body1->getCollisionObject());
      manifold_->clearManifold();
      out->setPersistentManifold(manifold_);
    }
    const btCollisionObjectWrapper* sphere = swapped_ ? body1 : body0;
    const btCollisionObjectWrapper* wall = swapped_ ? body0 : body1;
    const auto* geometry = static_cast<const WallGeometry*>(wall->getCollisionObject()->getUserPointer());
    if (!geometry) return;
    const double r = static_cast<const btSphereShape*>(sphere->getCollisionShape())->getRadius();
    const Vec3 centre = fromBt(sphere->getWorldTransform().getOrigin());
    double threshold = out->m_closestPointDistanceThreshold;
    if (out->getPersistentManifold())
      threshold = std::max(threshold, double(out->getPersistentManifold()->getContactBreakingThreshold()));

    auto report = [&](std::uint32_t feature) {
      const SurfacePoint s = closestPoint(*geometry, centre, feature, sideOf(*geometry, centre, feature));
      const double depth = s.distance - r;
      if (depth >= threshold) return;
      if (!swapped_) {
        out->setShapeIdentifiersB(0, int(feature));
        out->addContactPoint(toBt(s.normal), toBt(s.point), depth);
      } else {
        out->setShapeIdentifiersA(0, int(feature));
        out->addContactPoint(toBt(-s.normal), toBt(centre - s.normal * r), depth);
      }
    };
    if (geometry->kind != WallKind::Mesh) {
      report(0);
    } else {
      reportTriangles(wall, centre, r, threshold, report);
    }
    if (!direct) out->refreshContactPoints();
  }

  template <class Report>
  static void reportTriangles(const btCollisionObjectWrapper* wall, const Vec3& centre, double r,
                              double threshold, Report&& report) {
    const auto* geometry = static_cast<const WallGeometry*>(wall->getCollisionObject()->getUserPointer());
    const auto* shape = static_cast<const btBvhTriangleMeshShape*>(wall->getCollisionShape());
    const Vec3 local = centre - geometry->offset;
    const double reach = r + std::max(threshold, 0.0);
    TriangleIndices near;
    shape->processAllTriangles(&near, toBt(local - Vec3{reach, reach, reach}),
                               toBt(local + Vec3{reach, reach, reach}));
    std::sort(near.found.begin(), near.found.end());
    near.found.erase(std::unique(near.found.begin(), near.found.end()), near.found.end());
    for (std::uint32_t t : near.found)
      report(t);
  }

  btScalar calculateTimeOfImpact(btCollisionObject*, btCollisionObject*, const btDispatcherInfo&,
                                 btManifoldResult*) override {
    return 1.0;
  }
  void getAllContactManifolds(btManifoldArray& manifolds) override {
    if (manifold_) manifolds.push_back(manifold_);
  }

  struct CreateFunc : btCollisionAlgorithmCreateFunc {
    btCollisionAlgorithm* CreateCollisionAlgorithm(btCollisionAlgorithmConstructionInfo& ci,
                                                   const btCollisionObjectWrapper*,
                                                   const btCollisionObjectWrapper*) override {
      void* mem = ci.m_dispatcher1->allocateCollisionAlgorithm(sizeof(SphereWallAlgorithm));
      return new (mem) SphereWallAlgorithm(ci, m_swapped);
    }
  };

 private:
  static bool isCollector(btManifoldResult* out);
  bool swapped_;
  btPersistentManifold* manifold_ = nullptr;
};

SphereWallAlgorithm::CreateFunc gDirect, gSwapped;

// Collects the features an algorithm reports (no persistent manifold, no 4-point cache).
class FeatureCollector : public btManifoldResult {
 public:
  explicit FeatureCollector(double threshold) {
    setPersistentManifold(nullptr);
    m_closestPointDistanceThreshold = threshold;
  }
  void setShapeIdentifiersA(int, int index) override { feature_ = index; }
  void setShapeIdentifiersB(int, int index) override { feature_ = index; }
  void addContactPoint(const btVector3&, const btVector3&, btScalar depth) override {
    if (depth < m_closestPointDistanceThreshold) features.push_back(std::uint32_t(std::max(feature_, 0)));
  }
  std::vector<std::uint32_t> features;

 private:
  int feature_ = 0;
};

bool SphereWallAlgorithm::isCollector(btManifoldResult* out) {
  return dynamic_cast<FeatureCollector*>(out) != nullptr;
}

}  // namespace

void registerExactWallAlgorithms(btCollisionDispatcher& dispatcher) {
  gSwapped.m_swapped = true;
  for (int wallType :
       {int(STATIC_PLANE_PROXYTYPE), int(CUSTOM_CONCAVE_SHAPE_TYPE), int(TRIANGLE_MESH_SHAPE_PROXYTYPE)}) {
    dispatcher.registerCollisionCreateFunc(SPHERE_SHAPE_PROXYTYPE, wallType, &gDirect);
    dispatcher.registerCollisionCreateFunc(wallType, SPHERE_SHAPE_PROXYTYPE, &gSwapped);
    dispatcher.registerClosestPointsCreateFunc(SPHERE_SHAPE_PROXYTYPE, wallType, &gDirect);
    dispatcher.registerClosestPointsCreateFunc(wallType, SPHERE_SHAPE_PROXYTYPE, &gSwapped);
  }
}

struct BulletWorld::Impl {
  btDefaultCollisionConfiguration configuration;
  btCollisionDispatcher dispatcher{&configuration};
  btNullPairCache noPairs;
  btDbvtBroadphase broadphase{&noPairs};
  btCollisionWorld world{&dispatcher, &broadphase, &configuration};
  Impl() { broadphase.m_deferedcollide = true; }  // the tree is only updated and queried
};

BulletWorld::BulletWorld(const PairFinderSettings& settings) : settings_(settings) {
  // Bullet's defaults are for metre-sized bodies: a 0.02 m contact threshold and a 0.05 m Dbvt leaf margin
  // would make every 100 um grain overlap every other. Grain scale: the skin is our margin.
  gContactBreakingThreshold = settings.grainShell + settings.skin;
  gDbvtMargin = 0.05 * settings.skin;
  installDbvtNodePool();
  impl_ = std::make_unique<Impl>();
  registerExactWallAlgorithms(impl_->dispatcher);
}

BulletWorld::~BulletWorld() {
  for (auto& w : walls_)
    if (w.algorithm) {
      w.algorithm->~btCollisionAlgorithm();
      impl_->dispatcher.freeCollisionAlgorithm(w.algorithm);
    }
  for (auto& o : grainObjects_)
    if (o) impl_->world.removeCollisionObject(o.get());
  for (auto& w : walls_)
    if (w.active) impl_->world.removeCollisionObject(w.object.get());
}

btCollisionWorld& BulletWorld::collisionWorld() {
  return impl_->world;
}

btSphereShape* BulletWorld::sphereShape(double radius) {
  for (auto& s : sphereShapes_)
    if (s.first == radius) return s.second.get();
  sphereShapes_.emplace_back(radius, std::make_unique<btSphereShape>(radius));
  return sphereShapes_.back().second.get();
}

void BulletWorld::setGrainAabb(Grains& grains, std::uint32_t i, double time) {
  grains.skinReference[i] = grains.position[i];
  const Vec3& v = grains.velocity[i];
  const double speed = norm(v), s0 = settings_.skin;
  // In free fall: fast, and accelerated by gravity alone within what would move it s0/4 off its path over
  // the window (a contact's push is orders of magnitude more).
  const double T = settings_.flightTime;
  const Vec3 pushed = grains.force[i] * grains.inverseMass[i] - settings_.gravity;
  if (T > 0.0 && speed * settings_.skinTime > s0 && norm(pushed) * T * T < 0.5 * s0)
    paths_.setFlying(i, s0, v, time, time + T);
  else if (settings_.skinMax > s0)
    paths_.setFixed(i, std::clamp(speed * settings_.skinTime, s0, settings_.skinMax));
  else
    paths_.setFixed(i, s0);
  placeAabb(grains, i);
  ++stats_.aabbUpdates;
}

void BulletWorld::placeAabb(const Grains& grains, std::uint32_t i) {
  // The box of the reference's path (a point when fixed), fattened by r + (shell + s_i)/2; the object sits
  // at its centre (wallFeatures).
  btCollisionObject* o = grainObjects_[i].get();
  Vec3 lo, hi;
  paths_.pathBox(i, grains.skinReference[i], settings_.gravity, lo, hi);
  btTransform t;
  t.setIdentity();
  t.setOrigin(toBt((lo + hi) * 0.5));
  o->setWorldTransform(t);
  const double h = grains.radius[i] + 0.5 * (settings_.grainShell + paths_.skin[i]);
  const Vec3 e{h, h, h}, boxLo = lo - e, boxHi = hi + e;
  // A leaf that moves out of its volume is re-inserted. Searched for from the root, it costs a walk down the
  // whole tree; from two levels above its old place, a few nodes (dense bed, two threads: pair stage 0.71 to
  // 0.91 of before, bench/ab/run.py, 3 runs). That place is only right for a box near where the leaf was last
  // placed from the root (its anchor): a grain creeping or falling away from it gets placed from the root
  // again, so that the tree keeps its shape. The candidates do not depend on the tree's shape.
  btBroadphaseProxy* proxy = o->getBroadphaseHandle();
  const bool near = boxesOverlap(boxLo, boxHi, anchors_[i].lo, anchors_[i].hi);
  for (btDbvt& tree : impl_->broadphase.m_sets)
    tree.m_lkhd = near ? 2 : -1;
  if (!near) anchors_[i] = {boxLo, boxHi};
  impl_->broadphase.setAabb(proxy, toBt(boxLo), toBt(boxHi), &impl_->dispatcher);
  for (btDbvt& tree : impl_->broadphase.m_sets)
    tree.m_lkhd = -1;  // Bullet's default, for every other update
}

void BulletWorld::addGrains(const Grains& grains, std::size_t first) {
  grainObjects_.resize(grains.size());
  fresh_.resize(grains.size(), 1);
  anchors_.resize(grains.size());  // empty boxes: the first placement is from the root
  paths_.resize(grains.size(), settings_.skin);
  for (std::size_t i = first; i < grains.size(); ++i) {
    auto o = std::make_unique<btCollisionObject>();
    o->setCollisionShape(sphereShape(grains.radius[i]));
    o->setUserIndex(int(i));
    btTransform t;
    t.setIdentity();
    t.setOrigin(toBt(grains.skinReference[i]));
    o->setWorldTransform(t);
    impl_->world.addCollisionObject(o.get(), kGrainGroup, btBroadphaseProxy::AllFilter);
    const std::size_t uid = std::size_t(o->getBroadphaseHandle()->m_uniqueId);
    if (grainOfProxy_.size() <= uid) grainOfProxy_.resize(2 * uid + 16, UINT32_MAX);
    grainOfProxy_[uid] = std::uint32_t(i);
    grainObjects_[i] = std::move(o);
    placeAabb(grains, std::uint32_t(i));
  }
}

void BulletWorld::compactGrains(const std::vector<std::uint32_t>& newIndex) {
  std::vector<std::unique_ptr<btCollisionObject>> kept;
  std::vector<std::uint32_t> keptOld;
  for (std::size_t old = 0; old < grainObjects_.size(); ++old) {
    if (newIndex[old] == UINT32_MAX) {
      impl_->world.removeCollisionObject(grainObjects_[old].get());  // O(1): no pair cache to clean
      continue;
    }
    grainObjects_[old]->setUserIndex(int(newIndex[old]));
    grainOfProxy_[std::size_t(grainObjects_[old]->getBroadphaseHandle()->m_uniqueId)] = newIndex[old];
    kept.push_back(std::move(grainObjects_[old]));
    keptOld.push_back(std::uint32_t(old));
  }
  grainObjects_ = std::move(kept);
  permuteGrainArrays(keptOld);
}

void BulletWorld::permuteGrains(const std::vector<std::uint32_t>& order) {
  std::vector<std::unique_ptr<btCollisionObject>> moved(order.size());
  for (std::size_t k = 0; k < order.size(); ++k) {
    moved[k] = std::move(grainObjects_[order[k]]);
    moved[k]->setUserIndex(int(k));
    grainOfProxy_[std::size_t(moved[k]->getBroadphaseHandle()->m_uniqueId)] = std::uint32_t(k);
  }
  grainObjects_ = std::move(moved);
  permuteGrainArrays(order);
}

void BulletWorld::permuteGrainArrays(const std::vector<std::uint32_t>& order) {
  fresh_ = permuted(fresh_, order);
  anchors_ = permuted(anchors_, order);
  paths_.forEachArray([&order](auto& a) { a = permuted(a, order); });
  listFlying();
}

void BulletWorld::listFlying() {
  flying_.clear();
  for (std::uint32_t i = 0; i < std::uint32_t(paths_.size()); ++i)
    if (paths_.flying[i]) flying_.push_back(i);
}

void BulletWorld::setPaths(const Grains& grains, const SkinPaths& p) {
  if (p.size() != paths_.size()) throw std::invalid_argument("BulletWorld::setPaths: one path per grain");
  paths_ = p;
  listFlying();
  for (std::uint32_t i = 0; i < p.size(); ++i)
    placeAabb(grains, i);
}

bool BulletWorld::leftFlightPaths(const Grains& grains, double time) const {
  // Only the grains in flight (none in a bed at rest or a hopper without stream: no scan), without a branch
  // per grain, and split between the threads for a long stream: it runs every step, while the other threads
  // wait.
  const long n = long(flying_.size());
  if (n == 0) return false;
  const int threads = settings_.threads;
  const bool split = threads > 1 && n >= 4096;
  unsigned left = 0;
#pragma omp parallel for num_threads(threads) if (split) reduction(| : left) schedule(static)
  for (long k = 0; k < n; ++k) {
    const std::uint32_t i = flying_[std::size_t(k)];
    left |=
        unsigned(paths_.leftFlight(i, grains.position[i], grains.skinReference[i], settings_.gravity, time));
  }
  return left != 0;
}

std::uint32_t BulletWorld::addWall(const WallGeometry* geometry) {
  Wall w;
  w.geometry = geometry;
  if (geometry->kind == WallKind::Plane) {
    w.shape = std::make_unique<GrainScalePlaneShape>(geometry->axis, dot(geometry->axis, geometry->point));
  } else if (geometry->kind == WallKind::Mesh) {
    auto mesh = std::make_shared<btTriangleMesh>(true, false);
    const TriangleMesh& m = *geometry->mesh;
    for (const auto& t : m.triangles)
      mesh->addTriangle(toBt(m.vertices[t[0]]), toBt(m.vertices[t[1]]), toBt(m.vertices[t[2]]), false);
    w.shape = std::make_unique<btBvhTriangleMeshShape>(mesh.get(), true);
    w.meshData = mesh;
  } else {
    w.shape = std::make_unique<AnalyticWallShape>(geometry);
  }
  w.object = std::make_unique<btCollisionObject>();
  w.object->setCollisionShape(w.shape.get());
  w.object->setCollisionFlags(btCollisionObject::CF_STATIC_OBJECT);
  w.object->setUserPointer(const_cast<WallGeometry*>(geometry));
  w.object->setUserIndex(int(walls_.size()));
  btTransform t;
  t.setIdentity();
  t.setOrigin(toBt(geometry->offset));
  w.object->setWorldTransform(t);
  impl_->world.addCollisionObject(w.object.get(), kWallGroup, kGrainGroup);
  w.active = true;
  walls_.push_back(std::move(w));
  fattenWallAabb(std::uint32_t(walls_.size() - 1));
  return std::uint32_t(walls_.size() - 1);
}

void BulletWorld::fattenWallAabb(std::uint32_t wall) {
  // A grain is a wall's candidate when its reference is within wallShell + (s_i + skin)/2 of the wall; its
  // own box reaches (grainShell + s_i)/2 beyond its sphere, the wall's box the rest.
  Wall& w = walls_[wall];
  btVector3 lo, hi;
  w.shape->getAabb(w.object->getWorldTransform(), lo, hi);
  const double f = settings_.wallShell + 0.5 * settings_.skin;
  impl_->broadphase.setAabb(w.object->getBroadphaseHandle(), lo - btVector3(f, f, f), hi + btVector3(f, f, f),
                            &impl_->dispatcher);
}

void BulletWorld::removeWall(std::uint32_t wall) {
  Wall& w = walls_.at(wall);
  if (!w.active) return;
  impl_->world.removeCollisionObject(w.object.get());
  w.active = false;
  if (w.algorithm) {
    w.algorithm->~btCollisionAlgorithm();
    impl_->dispatcher.freeCollisionAlgorithm(w.algorithm);
    w.algorithm = nullptr;
  }
}

void BulletWorld::moveWall(std::uint32_t wall) {
  Wall& w = walls_.at(wall);
  if (!w.active) return;
  btTransform t;
  t.setIdentity();
  t.setOrigin(toBt(w.geometry->offset));
  w.object->setWorldTransform(t);
  fattenWallAabb(wall);
}

void BulletWorld::wallFeatures(const Grains& grains, std::uint32_t grain, std::uint32_t wall,
                               std::vector<WallCandidate>& out) {
  // Bullet's dispatcher runs the registered exact algorithm at the grain's reference position.
  Wall& w = walls_[wall];
  btCollisionObject* g = grainObjects_[grain].get();
  btCollisionObjectWrapper gw(nullptr, g->getCollisionShape(), g, g->getWorldTransform(), -1, -1);
  btCollisionObjectWrapper ww(nullptr, w.shape.get(), w.object.get(), w.object->getWorldTransform(), -1, -1);
  if (!w.algorithm)
    w.algorithm = impl_->dispatcher.findAlgorithm(&gw, &ww, nullptr, BT_CONTACT_POINT_ALGORITHMS);
  if (!w.algorithm) return;
  thread_local FeatureCollector collector(0.0);
  // From the centre of the grain's path box: the path lies within its half-diagonal.
  double reach = settings_.wallShell + 0.5 * (paths_.skin[grain] + settings_.skin);
  if (paths_.flying[grain]) {
    Vec3 lo, hi;
    paths_.pathBox(grain, grains.skinReference[grain], settings_.gravity, lo, hi);
    reach += 0.5 * norm(hi - lo);
  }
  collector.m_closestPointDistanceThreshold = reach;
  collector.features.clear();
  btDispatcherInfo info;
  w.algorithm->processCollision(&gw, &ww, info, &collector);
  for (std::uint32_t f : collector.features)
    out.push_back({{grain, wall, f}});
}

void BulletWorld::findCandidates(Grains& grains, bool all, double time, const std::vector<char>& wallMoved,
                                 const PairContacts& previousPairs, const WallContacts& previousWalls,
                                 std::vector<PairCandidate>& pairs,
                                 std::vector<WallCandidate>& wallCandidates) {
  ++stats_.updates;
  const std::size_t n = grains.size();
  fresh_.resize(n, 1);
  // An update happens when some grain has moved beyond s_i/2 from its reference (or its flight window is
  // over). Every grain beyond s_i/4 (or past half its window, or new) gets a new reference and AABB: the
  // next update is then at least half a skin-crossing time away, where refreshing only those beyond s_i/2
  // would trigger again as soon as the next grain got there (the per-update cost of merging the contact
  // tables is O(contacts)).
  paths_.resize(n, settings_.skin);
  const Vec3 g = settings_.gravity;
  auto due = [&](std::uint32_t i) {
    const double s = paths_.skin[i];
    const bool late = paths_.flying[i] && time > 0.5 * (paths_.start[i] + paths_.end[i]);
    return late ||
           norm2(grains.position[i] - paths_.expected(i, grains.skinReference[i], g, time)) > 0.0625 * s * s;
  };
  std::vector<char> refreshed(n, 0);
  std::vector<std::uint32_t> moved;
  for (std::uint32_t i = 0; i < n; ++i)
    if (all || fresh_[i] || due(i)) {
      refreshed[i] = 1;
      moved.push_back(i);
      setGrainAabb(grains, i, time);
      fresh_[i] = 0;
    }
  // Paths change only in the loop above and in setPaths; re-ordering or removing grains lists them again
  // (permuteGrainArrays).
  listFlying();
  auto wallGone = [&](std::uint32_t w) {
    return !walls_[w].active || (w < wallMoved.size() && wallMoved[w]);
  };

  // Candidates that nothing moved for are still candidates; taken in key order, they are a sorted prefix
  // that mergePairs need not sort again.
  pairs.clear();
  wallCandidates.clear();
  for (const std::uint32_t s : previousPairs.keyOrder) {
    const auto& p = previousPairs.pair[s];
    if (!refreshed[p[0]] && !refreshed[p[1]]) pairs.push_back({p[0], p[1]});
  }
  for (const WallKey& k : previousWalls.key)
    if (!refreshed[k.grain] && !wallGone(k.wall)) wallCandidates.push_back({k});

  // Ask the Dbvt about each moved grain: read-only queries, in parallel over fixed chunks of the moved
  // grains; the wall hits are resolved serially after (Bullet's dispatcher is not thread-safe). Whatever the
  // thread count, the candidates are the same set, and mergePairs and mergeWalls sort them.
  // Whether moved grain r (box rLo..rHi) and grain k (box kLo..kHi) may come within reach before the next
  // update.
  auto mayMeet = [&](std::uint32_t r, std::uint32_t k, const Vec3& rLo, const Vec3& rHi, const Vec3& kLo,
                     const Vec3& kHi) {
    const bool rFlies = paths_.flying[r], kFlies = paths_.flying[k];
    if (!rFlies && !kFlies) {
      // Two fixed references, the boxes' centres (half extent of k's: r_k + (shell + s_k)/2).
      const double reach =
          grains.radius[r] + 0.5 * (kHi.x - kLo.x) + 0.5 * (settings_.grainShell + paths_.skin[r]);
      return norm2(grains.skinReference[r] - (kLo + kHi) * 0.5) < reach * reach;
    }
    if (rFlies && kFlies) {
      // Both in flight: their relative motion is a straight line over the common window.
      const double reach = grains.radius[r] + grains.radius[k] + settings_.grainShell +
                           0.5 * (paths_.skin[r] + paths_.skin[k]);
      const Vec3 d = paths_.expected(r, grains.skinReference[r], g, time) -
                     paths_.expected(k, grains.skinReference[k], g, time);
      const Vec3 w = paths_.expectedVelocity(r, g, time) - paths_.expectedVelocity(k, g, time);
      return closestApproach(d, w, std::min(paths_.end[r], paths_.end[k]) - time) < reach;
    }
    // One in flight: the boxes (each holds its grain's path fattened by r + (shell + s)/2).
    return boxesOverlap(rLo, rHi, kLo, kHi);
  };
  // One moved grain's hits (from its group's query): its grain neighbours into `found`, the walls it may
  // touch into `walls`.
  auto takeHits = [&](std::uint32_t r, const Vec3& ownLo, const Vec3& ownHi, const GroupHits& query,
                      std::vector<PairCandidate>& found, std::vector<std::array<std::uint32_t, 2>>& walls) {
    for (const std::uint32_t h : query.mine) {
      const btBroadphaseProxy* p = query.all.hits[h];
      if (p->m_collisionFilterGroup != kGrainGroup) {
        const std::uint32_t w =
            std::uint32_t(static_cast<const btCollisionObject*>(p->m_clientObject)->getUserIndex());
        if (walls_[w].active) walls.push_back({r, w});
        continue;
      }
      std::uint32_t k = grainOfProxy_[std::size_t(p->m_uniqueId)];
      if (k == r || (refreshed[k] && k < r))
        continue;  // a pair of moved grains is found from its higher index
      if (!mayMeet(r, k, ownLo, ownHi, fromBt(p->m_aabbMin), fromBt(p->m_aabbMax))) continue;
      std::uint32_t i = r;
      if (grains.id[i] > grains.id[k]) std::swap(i, k);  // oriented by id (contact/contact_table.hpp)
      found.push_back({i, k});
    }
    return query.mine.size();
  };
  // Moved grains are grouped in index order (spatially sorted) while their boxes' union stays within
  // kGroupReach box widths on every axis: beyond that the union's extra hits would cost more than the walk
  // they save.
  constexpr std::size_t kChunk = 256, kGroupMax = 128;
  constexpr double kGroupReach = 8.0;
  const std::size_t chunks = (moved.size() + kChunk - 1) / kChunk;
  std::vector<std::vector<PairCandidate>> found(chunks);
  std::vector<std::vector<std::array<std::uint32_t, 2>>> wallHits(chunks);  // (grain, wall)
  std::uint64_t hits = 0;
  const int threads = moved.size() >= 4 * kChunk ? settings_.threads : 1;
#pragma omp parallel num_threads(threads) reduction(+ : hits)
  {
    GroupHits query;
    std::vector<Box> box;  // the chunk's grains' boxes, as the broadphase holds them
#pragma omp for schedule(dynamic, 1)
    for (std::size_t c = 0; c < chunks; ++c) {
      const std::size_t first = c * kChunk, end = std::min(moved.size(), first + kChunk);
      box.resize(end - first);
      for (std::size_t m = first; m < end; ++m) {
        const btBroadphaseProxy* own = grainObjects_[moved[m]]->getBroadphaseHandle();
        box[m - first] = {fromBt(own->m_aabbMin), fromBt(own->m_aabbMax)};
      }
      for (std::size_t m = first; m < end;) {
        Vec3 lo = box[m - first].lo, hi = box[m - first].hi;
        const Vec3 width = hi - lo;
        std::size_t e = m + 1;
        for (; e < end && e - m < kGroupMax; ++e) {
          const Vec3 ulo = min(lo, box[e - first].lo), uhi = max(hi, box[e - first].hi), u = uhi - ulo;
          if (u.x > kGroupReach * width.x || u.y > kGroupReach * width.y || u.z > kGroupReach * width.z)
            break;
          lo = ulo, hi = uhi;
        }
        query.query(impl_->broadphase, lo, hi);
        for (; m < e; ++m) {
          const Box& own = box[m - first];
          query.select(own.lo, own.hi);
          hits += takeHits(moved[m], own.lo, own.hi, query, found[c], wallHits[c]);
        }
      }
    }
  }
  stats_.broadphaseHits += hits;
  for (std::size_t c = 0; c < chunks; ++c) {
    pairs.insert(pairs.end(), found[c].begin(), found[c].end());
    for (const auto& [r, w] : wallHits[c])
      wallFeatures(grains, r, w, wallCandidates);
  }
  ProxyHits query;
  // Walls that moved: all grains near them, except the moved grains just handled.
  for (std::uint32_t w = 0; w < walls_.size(); ++w) {
    if (!walls_[w].active || w >= wallMoved.size() || !wallMoved[w]) continue;
    const btBroadphaseProxy* box = walls_[w].object->getBroadphaseHandle();  // fattened (fattenWallAabb)
    query.query(impl_->broadphase, box->m_aabbMin, box->m_aabbMax);
    for (const btBroadphaseProxy* p : query.hits) {
      if (p->m_collisionFilterGroup != kGrainGroup) continue;
      const std::uint32_t k = grainOfProxy_[std::size_t(p->m_uniqueId)];
      if (!refreshed[k]) wallFeatures(grains, k, w, wallCandidates);
    }
  }
}

}  // namespace gd
