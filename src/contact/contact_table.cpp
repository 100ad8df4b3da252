#include "contact/contact_table.hpp"

#include <algorithm>
#include <numeric>

#include "core/permute.hpp"

namespace gd {

BlockLayout BlockLayout::forGrains(std::size_t n, std::uint32_t minimumBlock) {
  // At most 64 blocks, at least minimumBlock (>= 256) grains each: enough tasks for a many-core machine, few
  // enough that almost every contact is internal to a block, or between neighbours, once grains are sorted.
  BlockLayout L;
  L.grains = static_cast<std::uint32_t>(n);
  L.blockSize = std::max<std::uint32_t>(std::max<std::uint32_t>(256, minimumBlock),
                                        static_cast<std::uint32_t>((n + 63) / 64));
  L.blocks = std::max<std::uint32_t>(1, static_cast<std::uint32_t>((n + L.blockSize - 1) / L.blockSize));
  return L;
}

void remapPairs(PairContacts& table, const std::vector<std::uint32_t>& newIndex, const BlockLayout& layout) {
  constexpr std::uint32_t kGone = UINT32_MAX;
  // The survivors in the old key order. Removing grains renumbers the others monotonically, so they stay in
  // key order (the hopper's sink and rain, every few steps); only a permutation (a spatial sort) needs a
  // sort.
  std::vector<PairCandidate>& sorted = table.scratch.candidates;
  std::vector<ContactState>& state = table.scratch.state;
  std::vector<Vec3>& spring = table.scratch.spring;
  sorted.clear(), state.clear(), spring.clear();
  bool inOrder = true;
  for (const std::uint32_t s : table.keyOrder) {
    const std::uint32_t i = newIndex[table.pair[s][0]], j = newIndex[table.pair[s][1]];
    if (i == kGone || j == kGone) continue;
    if (!sorted.empty()) {
      const PairCandidate& last = sorted.back();
      inOrder = inOrder && table_detail::pairKey(last.i, last.j) < table_detail::pairKey(i, j);
    }
    sorted.push_back({i, j});  // ids, hence the orientation, are unchanged
    state.push_back(table.history.state(s));
    spring.push_back(table.history.spring(s));
  }
  if (!inOrder) {
    std::vector<std::uint32_t> order(sorted.size());
    std::iota(order.begin(), order.end(), 0u);
    std::sort(order.begin(), order.end(), [&](std::uint32_t a, std::uint32_t b) {
      return table_detail::pairKey(sorted[a].i, sorted[a].j) <
             table_detail::pairKey(sorted[b].i, sorted[b].j);
    });
    sorted = permuted(sorted, order), state = permuted(state, order), spring = permuted(spring, order);
  }
  table_detail::layoutPairs(table, sorted, state, spring, layout);
}

void relayoutPairs(PairContacts& table, int threads) {
  const std::size_t n = table.size();
  PairContacts::MergeScratch& spare = table.scratch;
  std::vector<std::uint32_t>& to = spare.slot;  // new index of each contact
  to.resize(n);
  spare.pair.resize(n);
  spare.history.resize(n);
  const std::vector<Segment> segments = table.segments();
  const ContactHistory& h = table.history;
  auto busy = [&](std::uint32_t c) { return ContactState::busy(h.overlapPrev[c], h.flags[c]); };
#pragma omp parallel for schedule(dynamic, 1) num_threads(threads) if (n > 65536)
  for (long k = 0; k < long(segments.size()); ++k) {
    const Segment seg = segments[std::size_t(k)];
    std::uint32_t nBusy = 0;
    for (std::uint32_t c = seg.begin; c < seg.end; ++c)
      nBusy += busy(c) ? 1u : 0u;
    std::uint32_t nextBusy = seg.begin, nextIdle = seg.begin + nBusy;
    for (std::uint32_t c = seg.begin; c < seg.end; ++c) {
      const std::uint32_t s = busy(c) ? nextBusy++ : nextIdle++;
      to[c] = s;
      spare.pair[s] = table.pair[c];
      spare.history.setState(s, h.state(c));
      spare.history.setSpring(s, h.spring(c));
    }
  }
  std::swap(table.pair, spare.pair);
  std::swap(table.history, spare.history);
#pragma omp parallel for schedule(static) num_threads(threads) if (n > 65536)
  for (long k = 0; k < long(n); ++k)
    table.keyOrder[std::size_t(k)] = to[table.keyOrder[std::size_t(k)]];
}

namespace {

void relayoutWalls(WallContacts& table, const std::vector<std::uint32_t>& keep, const BlockLayout& layout) {
  std::vector<std::uint32_t> order = keep;
  std::sort(order.begin(), order.end(), [&](std::uint32_t a, std::uint32_t b) {
    return table_detail::wallKeyTuple(table.key[a]) < table_detail::wallKeyTuple(table.key[b]);
  });
  std::vector<WallCandidate> sorted(order.size());
  std::vector<ContactState> state(order.size());
  std::vector<Vec3> spring(order.size());
  for (std::size_t k = 0; k < order.size(); ++k) {
    sorted[k].key = table.key[order[k]];
    state[k] = table.history.state(order[k]);
    spring[k] = table.history.spring(order[k]);
  }
  table_detail::layoutWalls(table, sorted, state, spring, layout);
}

}  // namespace

void remapWalls(WallContacts& table, const std::vector<std::uint32_t>& newIndex, const BlockLayout& layout) {
  std::vector<std::uint32_t> keep;
  keep.reserve(table.size());
  for (std::uint32_t s = 0; s < table.size(); ++s) {
    const std::uint32_t g = newIndex[table.key[s].grain];
    if (g == UINT32_MAX) continue;
    table.key[s].grain = g;
    keep.push_back(s);
  }
  relayoutWalls(table, keep, layout);
}

void dropWall(WallContacts& table, std::uint32_t wall, const BlockLayout& layout) {
  std::vector<std::uint32_t> keep;
  for (std::uint32_t s = 0; s < table.size(); ++s) {
    if (table.key[s].wall == wall) continue;
    keep.push_back(s);
  }
  relayoutWalls(table, keep, layout);
}

}  // namespace gd
