// Template parts of contact_table.hpp: the merges that carry history across pair updates.
#pragma once

#include <algorithm>
#include <tuple>

namespace gd {

namespace table_detail {

// Pairs are oriented by grain id (see PairContacts) but keyed and laid out by their index pair.
inline std::uint64_t pairKey(std::uint32_t i, std::uint32_t j) {
  return i < j ? (std::uint64_t(i) << 32) | j : (std::uint64_t(j) << 32) | i;
}
inline auto wallKeyTuple(const WallKey& k) {
  return std::make_tuple(k.grain, k.wall, k.feature);
}

// Segment of a pair in the processing layout (see contact_table.hpp).
inline std::uint32_t pairSegment(std::uint32_t i, std::uint32_t j, const BlockLayout& L) {
  const std::uint32_t bi = L.blockOf(std::min(i, j)), bj = L.blockOf(std::max(i, j)), B = L.blocks;
  if (bi == bj) return bi;
  const std::uint32_t nEven = B / 2, nOdd = (B - 1) / 2;
  if (bj == bi + 1) return bi % 2 == 0 ? B + bi / 2 : B + nEven + bi / 2;
  return B + nEven + nOdd;
}

// Stable counting sort of entries (given in key order) into segments: each entry's slot and the segment
// boundaries.
inline void slotsBySegment(const std::vector<std::uint32_t>& segment, std::uint32_t nSeg,
                           std::vector<Segment>& bounds, std::vector<std::uint32_t>& slot) {
  std::vector<std::uint32_t> start(nSeg + 1, 0);
  for (std::uint32_t s : segment)
    ++start[s + 1];
  for (std::uint32_t s = 0; s < nSeg; ++s)
    start[s + 1] += start[s];
  bounds.resize(nSeg);
  for (std::uint32_t s = 0; s < nSeg; ++s)
    bounds[s] = {start[s], start[s + 1]};
  slot.resize(segment.size());
  for (std::size_t k = 0; k < segment.size(); ++k)
    slot[k] = start[segment[k]]++;
}

// Places key-sorted pairs with their history into the table's segmented layout.
inline void layoutPairs(PairContacts& t, const std::vector<PairCandidate>& sorted,
                        std::vector<ContactState>& state, std::vector<Vec3>& spring, const BlockLayout& L) {
  const std::uint32_t B = L.blocks, nEven = B / 2, nOdd = (B - 1) / 2;
  const std::uint32_t nSeg = B + nEven + nOdd + 1;
  // Within each segment, the contacts in touch at the last step (or cohesive: the touched flag, which only
  // cohesive runs set) first, the idle ones after, each part in key order: the kernel's chunks then are
  // mostly one kind or the other (pairForces' light pass, which tests the same).
  std::vector<std::uint32_t>& bucket = t.scratch.bucket;
  bucket.resize(sorted.size());
  for (std::size_t k = 0; k < sorted.size(); ++k) {
    const bool idle = !ContactState::busy(state[k].overlapPrev, state[k].flags);
    bucket[k] = 2 * pairSegment(sorted[k].i, sorted[k].j, L) + (idle ? 1u : 0u);
  }
  std::vector<Segment> halves, bounds(nSeg);
  std::vector<std::uint32_t>& slot = t.scratch.slot;
  slotsBySegment(bucket, 2 * nSeg, halves, slot);
  for (std::uint32_t s = 0; s < nSeg; ++s)
    bounds[s] = {halves[2 * s].begin, halves[2 * s + 1].end};
  const std::size_t n = sorted.size();
  t.pair.resize(n);
  t.history.resize(n);
  t.keyOrder.resize(n);
  for (std::size_t k = 0; k < n; ++k) {
    const std::uint32_t s = slot[k];
    t.pair[s] = {sorted[k].i, sorted[k].j};
    t.history.setState(s, state[k]);
    t.history.setSpring(s, spring[k]);
    t.keyOrder[k] = s;
  }
  t.internal.assign(bounds.begin(), bounds.begin() + B);
  t.evenCross.assign(bounds.begin() + B, bounds.begin() + B + nEven);
  t.oddCross.assign(bounds.begin() + B + nEven, bounds.begin() + B + nEven + nOdd);
  t.farCross = bounds.back();
}

inline void layoutWalls(WallContacts& t, const std::vector<WallCandidate>& sorted,
                        std::vector<ContactState>& state, std::vector<Vec3>& spring, const BlockLayout& L) {
  const std::size_t n = sorted.size();
  t.key.resize(n);
  t.history.resize(n);
  for (std::size_t k = 0; k < n; ++k) {
    t.key[k] = sorted[k].key;
    t.history.setState(k, state[k]);
    t.history.setSpring(k, spring[k]);
  }
  t.perBlock.assign(L.blocks, Segment{});
  std::uint32_t k = 0;
  for (std::uint32_t b = 0; b < L.blocks; ++b) {
    t.perBlock[b].begin = k;
    while (k < n && L.blockOf(t.key[k].grain) == b)
      ++k;
    t.perBlock[b].end = k;
  }
}

}  // namespace table_detail

template <class Init>
void mergePairs(PairContacts& table, std::vector<PairCandidate>& candidates, const BlockLayout& layout,
                Init&& initialise) {
  using table_detail::pairKey;
  // The candidates that survive from the last update come first, in key order: sort only the rest, merge.
  auto less = [](const PairCandidate& a, const PairCandidate& b) {
    return pairKey(a.i, a.j) < pairKey(b.i, b.j);
  };
  const auto prefix = std::is_sorted_until(candidates.begin(), candidates.end(), less);
  std::sort(prefix, candidates.end(), less);
  std::inplace_merge(candidates.begin(), prefix, candidates.end(), less);
  candidates.erase(std::unique(candidates.begin(), candidates.end(),
                               [](const PairCandidate& a, const PairCandidate& b) {
                                 return pairKey(a.i, a.j) == pairKey(b.i, b.j);
                               }),
                   candidates.end());
  const std::size_t n = candidates.size();
  std::vector<ContactState>& state = table.scratch.state;
  std::vector<Vec3>& spring = table.scratch.spring;
  state.resize(n);
  spring.resize(n);
  std::size_t old = 0;
  const std::size_t nOld = table.keyOrder.size();
  for (std::size_t k = 0; k < n; ++k) {
    const std::uint64_t key = pairKey(candidates[k].i, candidates[k].j);
    while (old < nOld) {
      const auto& p = table.pair[table.keyOrder[old]];
      if (pairKey(p[0], p[1]) >= key) break;
      ++old;
    }
    if (old < nOld) {
      const std::uint32_t s = table.keyOrder[old];
      if (pairKey(table.pair[s][0], table.pair[s][1]) == key) {
        state[k] = table.history.state(s);
        spring[k] = table.history.spring(s);
        ++old;
        continue;
      }
    }
    state[k] = ContactState{};
    spring[k] = Vec3{};
    initialise(candidates[k], state[k]);
  }
  table_detail::layoutPairs(table, candidates, state, spring, layout);
}

template <class Init>
void mergeWalls(WallContacts& table, std::vector<WallCandidate>& candidates, const BlockLayout& layout,
                Init&& initialise) {
  using table_detail::wallKeyTuple;
  auto less = [](const WallCandidate& a, const WallCandidate& b) {
    return wallKeyTuple(a.key) < wallKeyTuple(b.key);
  };
  std::sort(candidates.begin(), candidates.end(), less);
  candidates.erase(std::unique(candidates.begin(), candidates.end(),
                               [](const WallCandidate& a, const WallCandidate& b) {
                                 return wallKeyTuple(a.key) == wallKeyTuple(b.key);
                               }),
                   candidates.end());
  const std::size_t n = candidates.size();
  std::vector<ContactState> state(n);
  std::vector<Vec3> spring(n);
  std::size_t old = 0;
  const std::size_t nOld = table.key.size();  // the wall table is kept in key order
  for (std::size_t k = 0; k < n; ++k) {
    const auto key = wallKeyTuple(candidates[k].key);
    while (old < nOld && wallKeyTuple(table.key[old]) < key)
      ++old;
    if (old < nOld && wallKeyTuple(table.key[old]) == key) {
      state[k] = table.history.state(old);
      spring[k] = table.history.spring(old);
      ++old;
      continue;
    }
    initialise(candidates[k], state[k]);
  }
  table_detail::layoutWalls(table, candidates, state, spring, layout);
}

}  // namespace gd
