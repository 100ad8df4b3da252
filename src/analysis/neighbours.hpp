// Neighbour pairs of a snapshot from Bullet's dynamic AABB tree (btDbvt): one self-collision traversal of
// the tree of the grains' AABBs, then the exact distance filter. No all-pairs pass.
#pragma once

#include <cstdint>
#include <utility>
#include <vector>

#include "core/vec3.hpp"

namespace gd {

struct NeighbourPair {
  std::uint32_t i, j;  // i < j
};

// Pairs whose centres are closer than r_i + r_j + beyondContact (with `absolute` <= 0), or closer than
// `absolute` (> 0). Sorted by (i, j).
std::vector<NeighbourPair> neighbourPairs(const std::vector<Vec3>& position, const std::vector<double>& radius,
                                          double beyondContact, double absolute = 0.0);

}  // namespace gd
