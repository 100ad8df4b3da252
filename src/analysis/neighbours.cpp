#include "analysis/neighbours.hpp"

#include <BulletCollision/BroadphaseCollision/btDbvt.h>

#include <algorithm>

namespace gd {

namespace {

struct PairCollector : btDbvt::ICollide {
  std::vector<NeighbourPair>* out;
  const std::vector<Vec3>* position;
  const std::vector<double>* radius;
  double beyond, absolute2;
  void Process(const btDbvtNode* a, const btDbvtNode* b) override {
    auto i = std::uint32_t(reinterpret_cast<std::uintptr_t>(a->data)), j = std::uint32_t(reinterpret_cast<std::uintptr_t>(b->data));
    if (i == j) return;
    if (i > j) std::swap(i, j);
    const double d2 = norm2((*position)[i] - (*position)[j]);
    double limit2 = absolute2;
    if (limit2 <= 0.0) {
      const double reach = (*radius)[i] + (*radius)[j] + beyond;
      limit2 = reach * reach;
    }
    if (d2 < limit2) out->push_back({i, j});
  }
};

}  // namespace

std::vector<NeighbourPair> neighbourPairs(const std::vector<Vec3>& position, const std::vector<double>& radius,
                                          double beyondContact, double absolute) {
  btDbvt tree;
  for (std::size_t i = 0; i < position.size(); ++i) {
    const double h = absolute > 0.0 ? 0.5 * absolute : radius[i] + 0.5 * beyondContact;
    const btVector3 c(position[i].x, position[i].y, position[i].z), e(h, h, h);
    tree.insert(btDbvtVolume::FromMM(c - e, c + e), reinterpret_cast<void*>(std::uintptr_t(i)));
  }
  std::vector<NeighbourPair> pairs;
  PairCollector collect;
  collect.out = &pairs;
  collect.position = &position;
  collect.radius = &radius;
  collect.beyond = beyondContact;
  collect.absolute2 = absolute > 0.0 ? absolute * absolute : 0.0;
  if (tree.m_root) tree.collideTTpersistentStack(tree.m_root, tree.m_root, collect);
  std::sort(pairs.begin(), pairs.end(),
            [](const NeighbourPair& a, const NeighbourPair& b) { return a.i != b.i ? a.i < b.i : a.j < b.j; });
  pairs.erase(std::unique(pairs.begin(), pairs.end(),
                          [](const NeighbourPair& a, const NeighbourPair& b) { return a.i == b.i && a.j == b.j; }),
              pairs.end());
  return pairs;
}

}  // namespace gd
