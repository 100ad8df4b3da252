// The persistent contact tables: one entry per candidate pair (grain-grain) or grain-wall feature, holding
// the history the laws need (tangential spring, "has touched" flag, last overlap and force). Rebuilt from
// the broadphase's candidates at every pair update by a merge on the pair key, so no state is lost; the
// candidate cutoff covers d + l_c + skin, so a pair inside the cohesive shell is always a candidate.
//
// Processing layout. Grains are split into a fixed number of blocks (contiguous index ranges, chosen from
// N only, never from the thread count). Contacts are stored in segments:
//   [internal to block 0] ... [internal to block B-1]          one task per block (with its wall contacts)
//   [between blocks b, b+1 for even b] [... for odd b] [far]  two parallel sweeps, then a serial rest
// so every grain receives its forces in one fixed order whatever the number of threads: results are
// bit-identical for 1 and N threads.
#pragma once

#include <array>
#include <cstdint>
#include <vector>

#include "core/vec3.hpp"

namespace gd {

struct ContactState {
  double overlapPrev = 0.0;  // delta at the last evaluation, m (negative: a gap)
  double forcePrev = 0.0;    // spring-dashpot normal force at the last evaluation, N
  std::uint32_t flags = 0;   // kTouched | kShadowed
  std::int32_t side = 1;     // walls: side of a two-sided surface the grain met first (+1 / -1)

  static constexpr std::uint32_t kTouched = 1u;  // surfaces have touched: cohesion is on until gap > l_c
  // Mesh contacts: another contact of the grain with the same mesh stood for this one at the last
  // evaluation (kernels.hpp, meshShadows), or it is new. Its state is then not its own history.
  static constexpr std::uint32_t kShadowed = 2u;
  bool touched() const { return flags & kTouched; }
  // In touch at the last evaluation, or cohesive (the touched flag, which only cohesive runs set): the
  // contacts the kernel's full pass is for (pairForces tests the same, in the form it vectorises).
  static bool busy(double overlapPrev, std::uint32_t flags) {
    return overlapPrev > 0.0 || (flags & kTouched);
  }
};

// Per-contact history as a structure of arrays, so that the kernels vectorise over contacts. ContactState
// is the same record as a value, for the scalar paths.
struct ContactHistory {
  std::vector<double> overlapPrev;   // (P) m
  std::vector<double> forcePrev;     // (P) N
  std::vector<std::uint32_t> flags;  // (P)
  std::vector<std::int32_t> side;    // (P)
  // Tangential displacement of i relative to j (or the wall), m, one array per component.
  std::vector<double> springX, springY, springZ;  // (P) each

  std::size_t size() const { return overlapPrev.size(); }
  void resize(std::size_t n) {
    overlapPrev.resize(n);
    forcePrev.resize(n);
    flags.resize(n);
    side.resize(n);
    springX.resize(n);
    springY.resize(n);
    springZ.resize(n);
  }
  Vec3 spring(std::size_t k) const { return {springX[k], springY[k], springZ[k]}; }
  void setSpring(std::size_t k, const Vec3& s) {
    springX[k] = s.x;
    springY[k] = s.y;
    springZ[k] = s.z;
  }
  ContactState state(std::size_t k) const { return {overlapPrev[k], forcePrev[k], flags[k], side[k]}; }
  void setState(std::size_t k, const ContactState& s) {
    overlapPrev[k] = s.overlapPrev;
    forcePrev[k] = s.forcePrev;
    flags[k] = s.flags;
    side[k] = s.side;
  }
  // The same without `side`, which grain-grain contacts do not use (the kernel's scalar path: one array, and
  // a cache line per contact, fewer).
  ContactState pairState(std::size_t k) const { return {overlapPrev[k], forcePrev[k], flags[k]}; }
  void setPairState(std::size_t k, const ContactState& s) {
    overlapPrev[k] = s.overlapPrev;
    forcePrev[k] = s.forcePrev;
    flags[k] = s.flags;
  }
};

struct Segment {
  std::uint32_t begin = 0, end = 0;
  std::uint32_t size() const { return end - begin; }
};

// Fixed partition of grain indices into blocks.
struct BlockLayout {
  std::uint32_t grains = 0, blockSize = 1, blocks = 1;
  // minimumBlock: grains per block at least (the spatial sort asks for two slabs' worth, so that contacts
  // between neighbouring slabs stay between neighbouring blocks).
  static BlockLayout forGrains(std::size_t n, std::uint32_t minimumBlock = 256);
  bool operator==(const BlockLayout& o) const {
    return grains == o.grains && blockSize == o.blockSize && blocks == o.blocks;
  }
  std::uint32_t blockOf(std::uint32_t i) const { return i / blockSize; }
  std::uint32_t begin(std::uint32_t b) const { return std::min(grains, b * blockSize); }
  std::uint32_t end(std::uint32_t b) const { return std::min(grains, (b + 1) * blockSize); }
};

// A candidate pair (grain indices), oriented by id like the table.
struct PairCandidate {
  std::uint32_t i, j;
};

// A pair is oriented by grain id (id of i < id of j), never by index: the arithmetic of a contact is then
// the same whatever the order of the grains, so re-ordering them changes no bit of its force.
struct PairContacts {
  std::vector<std::array<std::uint32_t, 2>> pair;  // (P x 2) grain indices, id[i] < id[j]
  ContactHistory history;                          // (P)
  std::vector<std::uint32_t> keyOrder;             // (P) contact indices in (i, j) order, for the next merge

  std::vector<Segment> internal;             // (B) contacts with both grains in block b
  std::vector<Segment> evenCross, oddCross;  // between blocks b and b+1, b even / odd
  Segment farCross;                          // between blocks further apart

  // Working arrays of the merge, kept from one update to the next: fresh ones of this size (megabytes)
  // would come from the kernel as new pages, and faulting them in was three quarters of a merge's time.
  struct MergeScratch {
    std::vector<PairCandidate> candidates;  // remapPairs
    std::vector<ContactState> state;
    std::vector<Vec3> spring;
    std::vector<std::uint32_t> bucket, slot;
    std::vector<std::array<std::uint32_t, 2>> pair;  // relayoutPairs
    ContactHistory history;
  } scratch;

  std::size_t size() const { return pair.size(); }
  // Every segment, in table order: internal, even, odd, far (they tile [0, size())).
  std::vector<Segment> segments() const {
    std::vector<Segment> all = internal;
    all.insert(all.end(), evenCross.begin(), evenCross.end());
    all.insert(all.end(), oddCross.begin(), oddCross.end());
    all.push_back(farCross);
    return all;
  }
};

struct WallKey {
  std::uint32_t grain = 0;
  std::uint32_t wall = 0;
  std::uint32_t feature = 0;  // triangle index for meshes, 0 otherwise
};

struct WallContacts {
  std::vector<WallKey> key;       // (W) sorted by (grain, wall, feature)
  ContactHistory history;         // (W)
  std::vector<Segment> perBlock;  // (B) wall contacts of the grains of block b

  std::size_t size() const { return key.size(); }
};

// Carries history from `table` to a new candidate set. `initialise(candidate, state)` fills the state of a
// pair that is new. Candidates must be oriented by id like the table.
template <class Init>
void mergePairs(PairContacts& table, std::vector<PairCandidate>& candidates, const BlockLayout& layout,
                Init&& initialise);

struct WallCandidate {
  WallKey key;
};
template <class Init>
void mergeWalls(WallContacts& table, std::vector<WallCandidate>& candidates, const BlockLayout& layout,
                Init&& initialise);

// Lays each segment out again with its busy pairs (in touch at the last step, or cohesive) first, as a
// merge does (table_detail::layoutPairs), keeping the order within each kind: contacts open and close
// between pair updates, and the kernel's chunks of one kind become mixed. Segments run on `threads`.
void relayoutPairs(PairContacts& table, int threads);

// Rewrites grain indices after the grains were permuted (new index k held old index order[k]) or compacted
// (newIndex[old] = new index, or UINT32_MAX for a removed grain: its contacts are dropped).
void remapPairs(PairContacts& table, const std::vector<std::uint32_t>& newIndex, const BlockLayout& layout);
void remapWalls(WallContacts& table, const std::vector<std::uint32_t>& newIndex, const BlockLayout& layout);
// Drops the wall contacts of wall w (a removed wall; wall indices never change).
void dropWall(WallContacts& table, std::uint32_t wall, const BlockLayout& layout);

}  // namespace gd

#include "contact/contact_table_impl.hpp"
