// The persistent contact table: a captured cohesive pair, sheared so that its tangential spring is loaded,
// bounces inside the cohesive shell; forcing broadphase updates and re-ordering the grains (with bystanders
// far away) every few steps must change nothing at all: same trajectory, bit for bit, and still bound.
#include <algorithm>
#include <catch2/catch.hpp>
#include <numeric>

#include "support.hpp"

using namespace gd;
using namespace gd::test;

namespace {

struct Snapshot {
  std::vector<Vec3> position, velocity, spin;  // by grain id
};

Snapshot byId(const World& w) {
  const Grains& g = w.grains();
  Snapshot s;
  s.position.resize(g.size());
  s.velocity.resize(g.size());
  s.spin.resize(g.size());
  for (std::size_t i = 0; i < g.size(); ++i) {
    s.position[g.id[i]] = g.position[i];
    s.velocity[g.id[i]] = g.velocity[i];
    s.spin[g.id[i]] = g.angularVelocity[i];
  }
  return s;
}

std::vector<Snapshot> run(bool disturb, double& maxGapAfterCapture) {
  WorldSettings s = collisionSettings(0.61);
  s.grainContacts.friction = 0.5;
  s.grainContacts.cohesionForce = 100e-9;
  s.grainContacts.cohesionRange = 100e-9;
  const double m = grainMass(), r = 0.5 * kDiameter;
  s.dt = s.grainContacts.contactTime(0.5 * m) / 50.0;
  World w(s);
  // Bystanders first, so that the pair's indices move when grains are re-ordered.
  for (int k = 0; k < 10; ++k)
    w.addGrain({0.01 + 0.001 * k, 0.01, 0.0}, r);
  // Head-on at half the capture speed (~3.3 mm/s), with a sliding and spinning component.
  const double v = 1.6e-3;
  w.addGrain({0, 0, 0}, r, {0.5 * v, 0.2 * v, 0}, {0, 0, 30.0});
  w.addGrain({2 * r + 20 * v * s.dt, 0, 0}, r, {-0.5 * v, -0.2 * v, 0});
  std::vector<Snapshot> out;
  std::uint64_t state = 7;
  maxGapAfterCapture = 0.0;
  for (int step = 0; step < 6000; ++step) {
    if (disturb && step % 7 == 3) w.forcePairUpdate();
    if (disturb && step % 11 == 5) {
      std::vector<std::uint32_t> order(w.grains().size());
      std::iota(order.begin(), order.end(), 0u);
      for (std::size_t k = order.size() - 1; k > 0; --k) {  // a reproducible shuffle
        state = state * 6364136223846793005ull + 1442695040888963407ull;
        std::swap(order[k], order[(state >> 33) % (k + 1)]);
      }
      w.reorderGrains(order);
    }
    w.step();
    const Snapshot snap = byId(w);
    if (step > 1000)
      maxGapAfterCapture = std::max(maxGapAfterCapture, norm(snap.position[11] - snap.position[10]) - 2 * r);
    out.push_back(snap);
  }
  return out;
}

}  // namespace

TEST_CASE("contact history survives broadphase updates and grain re-ordering", "[history]") {
  double gapQuiet, gapDisturbed;
  const auto quiet = run(false, gapQuiet);
  const auto disturbed = run(true, gapDisturbed);
  INFO("largest gap after capture: " << gapQuiet << " m (l_c = 1e-7 m)");
  CHECK(gapQuiet < 100e-9);  // captured: the pair never leaves the shell
  bool identical = true;
  for (std::size_t k = 0; k < quiet.size() && identical; ++k)
    for (std::size_t id = 0; id < quiet[k].position.size(); ++id)
      identical = identical && quiet[k].position[id] == disturbed[k].position[id] &&
                  quiet[k].velocity[id] == disturbed[k].velocity[id] &&
                  quiet[k].spin[id] == disturbed[k].spin[id];
  CHECK(identical);
  CHECK(gapDisturbed == gapQuiet);
}

TEST_CASE("a merge starts new pairs from rest, whatever earlier merges left in its working arrays",
          "[history]") {
  const BlockLayout layout = BlockLayout::forGrains(8);
  PairContacts t;
  auto fresh = [](const PairCandidate&, ContactState& st) { st.overlapPrev = -1e-9; };
  // Two pairs, loaded (a spring and the touched flag), then carried through a merge that keeps both: the
  // merge's working arrays now hold their state.
  std::vector<PairCandidate> c{{0, 1}, {2, 3}};
  mergePairs(t, c, layout, fresh);
  for (std::size_t k = 0; k < t.size(); ++k) {
    t.history.setSpring(k, {1e-9, 2e-9, 3e-9});
    ContactState st = t.history.state(k);
    st.flags = ContactState::kTouched, st.side = -1, st.forcePrev = 1e-7;
    t.history.setState(k, st);
  }
  c = {{0, 1}, {2, 3}};
  mergePairs(t, c, layout, fresh);
  for (std::size_t k = 0; k < t.size(); ++k)
    CHECK(t.history.spring(k).x == 1e-9);  // kept
  // Two new pairs in their place: nothing of the old ones may leak into them.
  c = {{4, 5}, {6, 7}};
  mergePairs(t, c, layout, fresh);
  REQUIRE(t.size() == 2);
  for (std::size_t k = 0; k < t.size(); ++k) {
    const Vec3 spring = t.history.spring(k);
    const ContactState st = t.history.state(k);
    CHECK(spring.x == 0.0);
    CHECK(spring.y == 0.0);
    CHECK(spring.z == 0.0);
    CHECK(st.flags == 0u);
    CHECK(st.side == 1);
    CHECK(st.forcePrev == 0.0);
    CHECK(st.overlapPrev == -1e-9);
  }
}

TEST_CASE("a relayout puts each segment's busy pairs first and keeps every pair's history", "[history]") {
  // 3000 grains in blocks, pairs within blocks, between neighbours and far apart; all idle at the merge.
  const BlockLayout layout = BlockLayout::forGrains(3000);
  REQUIRE(layout.blocks > 4);
  std::vector<PairCandidate> c;
  for (std::uint32_t i = 0; i + 7 < 3000; i += 3)
    c.push_back({i, i + 1}), c.push_back({i, i + 7});
  for (std::uint32_t i = 0; i + 2000 < 3000; i += 97)
    c.push_back({i, i + 2000});
  auto idle = [](const PairCandidate&, ContactState& st) { st.overlapPrev = -1e-9; };
  auto tag = [](const std::array<std::uint32_t, 2>& p) {
    return 1e-12 * double(p[0]) + 1e-15 * double(p[1]);
  };
  for (int threads : {1, 2}) {
    PairContacts t;
    std::vector<PairCandidate> cand = c;
    mergePairs(t, cand, layout, idle);
    const std::size_t n = t.size();
    // Contacts open: every third one touches now, carrying a spring that names its pair.
    for (std::size_t k = 0; k < n; ++k) {
      t.history.setSpring(k, {tag(t.pair[k]), 0.0, 0.0});
      if (k % 3 == 0) t.history.overlapPrev[k] = 1e-9;
    }
    const std::vector<Segment> internal = t.internal;
    relayoutPairs(t, threads);
    REQUIRE(t.size() == n);
    REQUIRE(t.internal.size() == internal.size());
    const std::vector<Segment> all = t.segments();
    std::size_t busyPairs = 0;
    for (const Segment& s : all) {
      bool idleSeen = false;
      for (std::uint32_t k = s.begin; k < s.end; ++k) {
        const bool busy = t.history.overlapPrev[k] > 0.0;
        busyPairs += busy;
        if (busy) CHECK_FALSE(idleSeen);
        idleSeen = idleSeen || !busy;
        CHECK(table_detail::pairSegment(t.pair[k][0], t.pair[k][1], layout) == std::size_t(&s - all.data()));
      }
    }
    CHECK(busyPairs == (n + 2) / 3);
    for (std::size_t k = 0; k < n; ++k)
      CHECK(t.history.spring(k).x == tag(t.pair[k]));
    // The key order is still right: a merge with the same candidates finds every pair's history.
    cand = c;
    mergePairs(t, cand, layout, idle);
    REQUIRE(t.size() == n);
    for (std::size_t k = 0; k < n; ++k)
      CHECK(t.history.spring(k).x == tag(t.pair[k]));
  }
}
