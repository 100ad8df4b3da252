// Neighbour pairs of a snapshot, with a uniform grid of cells as large as the cutoff: each grain is compared
// with the grains of its own and the 26 adjacent cells only, O(N), never all pairs. (During a run the engine
// finds its contact pairs with Bullet's broadphase; snapshot analysis, from a run or from a trajectory file,
// needs larger neighbourhoods (1.5 d) and no engine, and a grid is the fastest way to them: 50,000 grains in
// a few tens of milliseconds.)
#pragma once

#include <cstdint>
#include <utility>
#include <vector>

#include "core/vec3.hpp"

namespace gd {

struct NeighbourPair {
  std::uint32_t i, j;  // i < j
  double distance;     // centre distance, m
};

// Pairs whose centres are closer than r_i + r_j + beyondContact, or than `absolute` when it is larger.
// Sorted by (i, j) if `sorted`, else in the search's order (the same for the same input).
std::vector<NeighbourPair> neighbourPairs(const std::vector<Vec3>& position,
                                          const std::vector<double>& radius, double beyondContact,
                                          double absolute = 0.0, bool sorted = true);

}  // namespace gd
