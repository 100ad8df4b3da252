// Contact geometry through Bullet's own pipeline (btCollisionWorld::contactPairTest dispatching to the
// exact algorithms graindrop registers): nanometre overlaps on positions of tenths of a metre, for every
// wall kind; the broadphase's candidates against a brute-force search; thin walls that a hard impact would
// tunnel through.
#include <btBulletCollisionCommon.h>

#include <BulletCollision/BroadphaseCollision/btDbvt.h>

#include <algorithm>
#include <array>
#include <catch2/catch.hpp>
#include <cmath>
#include <cstdint>
#include <fstream>
#include <limits>
#include <set>
#include <utility>
#include <vector>

#include "collision/bullet_world.hpp"
#include "collision/node_pool.hpp"
#include "collision/stl.hpp"
#include "support.hpp"

using namespace gd;
using namespace gd::test;

namespace {

// A 2 mm square of two triangles in the plane z = c.z around c, sharing the diagonal from c + (-1, -1) mm to
// c + (1, 1) mm.
std::shared_ptr<TriangleMesh> squareMesh(const Vec3& c = {0, 0, 0}) {
  auto mesh = std::make_shared<TriangleMesh>();
  mesh->vertices = {c + Vec3{-1e-3, -1e-3, 0}, c + Vec3{1e-3, -1e-3, 0}, c + Vec3{1e-3, 1e-3, 0},
                    c + Vec3{-1e-3, 1e-3, 0}};
  mesh->triangles = {{0, 1, 2}, {0, 2, 3}};
  mesh->computeNormals();
  return mesh;
}

Grains someGrains(const std::vector<Vec3>& positions, double r) {
  Grains g;
  g.resize(positions.size());
  for (std::size_t i = 0; i < positions.size(); ++i) {
    g.position[i] = g.skinReference[i] = positions[i];
    g.radius[i] = r;
    g.id[i] = i;
  }
  return g;
}

struct Deepest : btCollisionWorld::ContactResultCallback {
  double distance = 1.0;
  int hits = 0;
  btScalar addSingleResult(btManifoldPoint& cp, const btCollisionObjectWrapper*, int, int,
                           const btCollisionObjectWrapper*, int, int) override {
    distance = std::min(distance, double(cp.getDistance()));
    ++hits;
    return 0;
  }
};

// Distance Bullet reports between grain 0 and wall `w` (negative: overlap).
double bulletDistance(BulletWorld& bw, std::uint32_t w) {
  Deepest cb;
  bw.collisionWorld().contactPairTest(bw.grainObject(0), bw.wallObject(w), cb);
  REQUIRE(cb.hits > 0);
  return cb.distance;
}

}  // namespace

TEST_CASE("Bullet's pipeline reports exact nanometre overlaps against every wall kind",
          "[geometry][bullet]") {
  const double r = 100e-6, overlap = 10e-9;
  const Vec3 far{0.0, 0.0, -0.2};  // positions of tenths of a metre
  const WallGeometry plane = planeWall(far, {0, 0, 1});
  const WallGeometry cylinder = cylinderWall(far + Vec3{0, 0, -0.01}, {0, 0, 1}, 2.5e-3, 0.02);
  const WallGeometry plate = plateWall(far, {0, 0, 1}, 1.5e-3);
  const WallGeometry meshed = meshWall(squareMesh(far));

  struct Case {
    const char* what;
    const WallGeometry* wall;
    Vec3 centre;
  };
  const double h = r - overlap;
  const Case cases[] = {
      {"plane", &plane, far + Vec3{0.3e-3, 0.1e-3, h}},
      {"inside of a cylinder", &cylinder, far + Vec3{(2.5e-3 - h) * 0.6, (2.5e-3 - h) * 0.8, 0.0}},
      {"plate face", &plate, far + Vec3{2.0e-3, 0.0, h}},
      {"plate face from below", &plate, far + Vec3{0.0, -2.0e-3, -h}},
      {"plate hole rim", &plate, far + Vec3{1.5e-3 - h, 0.0, 0.0}},
      {"mesh face", &meshed, far + Vec3{0.2e-3, -0.5e-3, h}},
      {"mesh shared edge", &meshed, far + Vec3{0.3e-3, 0.3e-3, h}},
      {"mesh outer edge", &meshed, far + Vec3{1e-3 + h * std::sqrt(0.5), 0.0, h * std::sqrt(0.5)}},
  };
  for (const Case& c : cases) {
    BulletWorld bw(PairFinderSettings{2e-5, 0.0, 0.0});
    Grains g = someGrains({c.centre}, r);
    bw.addGrains(g, 0);
    const std::uint32_t w = bw.addWall(c.wall);
    const double d = bulletDistance(bw, w);
    INFO(c.what << ": Bullet distance " << d << " m, expected " << -overlap << " m");
    CHECK(std::fabs(d + overlap) < 1e-15);  // 1e-7 of the overlap, 1e-15 of the position
  }
}

namespace {

struct CandidateCheck {
  std::size_t within = 0;      // pairs closer than r_i + r_j + shell at the checked times
  std::size_t candidates = 0;  // pairs the broadphase found before
  std::size_t missing = 0;     // pairs within reach that are not candidates
  std::size_t widened = 0;     // grains whose skin grew beyond `skin`
  std::size_t flying = 0;      // grains whose reference is a free-fall path
};

// 3,000 grains of two sizes in a 3 mm box at tenths of a metre, with velocities up to `speed` (downwards, or
// in any direction with `anyDirection`) and the force of gravity; candidates found at t = 0, then at each
// of `times` every grain put within just under half its own skin of its expected position (its reference,
// or its free-fall path), in a random direction, and the pairs within reach counted by brute force.
// With `sorted`, the grains are numbered cell by cell (as World's spatial sort does), so that the pair finder
// queries the Dbvt for groups of neighbouring grains at once.
CandidateCheck checkCandidates(const PairFinderSettings& settings, double speed, bool anyDirection = false,
                               std::vector<double> times = {0.0}, bool sorted = false) {
  std::uint64_t s = 99;
  auto uniform = [&] {
    s = s * 6364136223846793005ull + 1442695040888963407ull;
    return double(s >> 11) / 9007199254740992.0;
  };
  std::vector<Vec3> p;
  for (int k = 0; k < 3000; ++k)
    p.push_back(Vec3{uniform(), uniform(), uniform()} * 3e-3 + Vec3{0, 0, -0.2});
  if (sorted) {
    auto cell = [](const Vec3& x) {
      auto c = [](double v, double o) { return long(std::floor((v - o) / 250e-6)); };
      return std::array<long, 3>{c(x.z, -0.2), c(x.y, 0.0), c(x.x, 0.0)};
    };
    std::stable_sort(p.begin(), p.end(), [&](const Vec3& a, const Vec3& b) { return cell(a) < cell(b); });
  }
  Grains g = someGrains(p, 100e-6);
  for (std::size_t i = 0; i < g.size(); ++i) {
    if (i % 2 == 0) g.radius[i] = 60e-6;
    const Vec3 dir = anyDirection ? Vec3{uniform() - 0.5, uniform() - 0.5, uniform() - 0.5} : Vec3{0, 0, -1};
    g.velocity[i] = dir * (speed * uniform() * uniform() / norm(dir));
    g.inverseMass[i] = 1.0 / (2500.0 * 4.0 / 3.0 * kPi * std::pow(g.radius[i], 3));
    g.force[i] = settings.gravity * (1.0 / g.inverseMass[i]);
  }
  BulletWorld bw(settings);
  bw.addGrains(g, 0);
  std::vector<PairCandidate> pairs;
  std::vector<WallCandidate> walls;
  bw.findCandidates(g, true, 0.0, {}, PairContacts{}, WallContacts{}, pairs, walls);
  CandidateCheck c;
  const SkinPaths& paths = bw.paths();
  for (std::size_t i = 0; i < g.size(); ++i) {
    if (paths.skin[i] > settings.skin) ++c.widened;
    if (paths.flying[i]) ++c.flying;
  }
  std::set<std::pair<std::uint32_t, std::uint32_t>> found;
  for (const auto& pc : pairs)
    found.insert(std::minmax(pc.i, pc.j));
  c.candidates = pairs.size();
  const std::vector<Vec3> reference = g.position;
  for (const double t : times) {
    for (std::uint32_t i = 0; i < g.size(); ++i) {
      const Vec3 d{uniform() - 0.5, uniform() - 0.5, uniform() - 0.5};
      g.position[i] = paths.expected(i, reference[i], settings.gravity, t) +
                      d * (0.99 * paths.skin[i] / norm(d) * 0.5 * uniform());  // less than s_i/2 off
    }
    for (std::uint32_t i = 0; i < g.size(); ++i)
      for (std::uint32_t j = i + 1; j < g.size(); ++j) {
        const double reach = g.radius[i] + g.radius[j] + settings.grainShell;
        if (norm2(g.position[i] - g.position[j]) >= reach * reach) continue;
        ++c.within;
        if (!found.count({i, j})) ++c.missing;
      }
  }
  return c;
}

// Skins growing with speed: s_i = |v_i| 1e-4 s within [20 um, 60 um]; cohesion range 100 nm.
PairFinderSettings speedSkins() {
  PairFinderSettings settings{20e-6, 100e-9, 0.0};
  settings.skinMax = 60e-6;
  settings.skinTime = 1e-4;
  return settings;
}

}  // namespace

TEST_CASE("broadphase candidates contain every pair within reach, found by brute force",
          "[geometry][broadphase]") {
  // Every pair closer than r_i + r_j + shell after moves of less than half the skin must be a candidate.
  const double skin = 20e-6, shell = 100e-9;
  const CandidateCheck c = checkCandidates(PairFinderSettings{skin, shell, 0.0}, 1.0);
  INFO(c.within << " pairs within reach, " << c.candidates << " candidates, " << c.missing << " missing");
  CHECK(c.within > 1000);
  CHECK(c.missing == 0);
  CHECK(c.widened == 0);
  // The filter keeps only pairs within reach + skin of the reference positions: no AABB-only pairs.
  CHECK(c.candidates < 2 * c.within);
}

TEST_CASE("grouped Dbvt queries of spatially sorted grains miss no pair within reach",
          "[geometry][broadphase]") {
  // Neighbouring grains in consecutive indices: the pair finder walks the tree once per group of them and
  // gives each grain the union's hits that overlap its own box.
  const double skin = 20e-6, shell = 100e-9;
  const CandidateCheck c = checkCandidates(PairFinderSettings{skin, shell, 0.0}, 1.0, false, {0.0}, true);
  INFO(c.within << " pairs within reach, " << c.candidates << " candidates, " << c.missing << " missing");
  CHECK(c.within > 1000);
  CHECK(c.missing == 0);
  CHECK(c.candidates < 2 * c.within);
  // Free-fall paths (long boxes) in all directions, sorted likewise.
  PairFinderSettings flight = speedSkins();
  flight.flightTime = 1e-4;
  flight.gravity = {0, 0, -9.81};
  const CandidateCheck f = checkCandidates(flight, 2.0, true, {0.0, 5e-5, 9.9e-5}, true);
  INFO(f.within << " pairs within reach over 3 times, " << f.missing << " missing, " << f.flying
                << " in flight");
  CHECK(f.flying > 1000);
  CHECK(f.missing == 0);
}

TEST_CASE("speed-dependent skins: fast grains get wider boxes and no pair within reach is missed",
          "[geometry][broadphase]") {
  // s_i = |v_i| skinTime within [skin, skinMax]: up to 1 m/s x 1e-4 s = 100 um, capped at 60 um.
  const CandidateCheck c = checkCandidates(speedSkins(), 1.0);
  INFO(c.within << " pairs within reach, " << c.candidates << " candidates, " << c.missing << " missing, "
                << c.widened << " grains with a wider skin");
  CHECK(c.widened > 1000);  // |v| > 0.2 m/s: about half the grains
  CHECK(c.within > 1000);
  CHECK(c.missing == 0);
  CHECK(c.candidates < 3 * c.within);
}

TEST_CASE("free-fall paths: grains in flight keep every pair within reach over their whole window",
          "[geometry][broadphase]") {
  // Velocities up to 2 m/s in all directions under gravity, free-fall paths of 1e-4 s: the grains cross up
  // to 10 skins during the window, and at each checked time every pair within reach must be a candidate.
  PairFinderSettings settings = speedSkins();
  settings.flightTime = 1e-4;
  settings.gravity = {0, 0, -9.81};
  const CandidateCheck c = checkCandidates(settings, 2.0, true, {0.0, 2.5e-5, 5e-5, 9.9e-5});
  INFO(c.within << " pairs within reach over 4 times, " << c.candidates << " candidates, " << c.missing
                << " missing, " << c.flying << " grains in flight");
  CHECK(c.flying > 1000);  // faster than skin/skinTime = 0.2 m/s
  CHECK(c.within > 4000);
  CHECK(c.missing == 0);
}

TEST_CASE("Bullet's tree nodes come from the node pool, and every other block frees as before",
          "[geometry][broadphase]") {
  installDbvtNodePool();
  auto aligned = [](const void* p, std::size_t a) { return std::uintptr_t(p) % a == 0; };
  void* a = btAlignedAlloc(sizeof(btDbvtNode), 16);
  void* b = btAlignedAlloc(sizeof(btDbvtNode), 16);
  REQUIRE((a && b && a != b));
  CHECK((inDbvtNodePool(a) && inDbvtNodePool(b)));
  CHECK((aligned(a, 16) && aligned(b, 16)));
  btAlignedFree(b);
  void* c = btAlignedAlloc(sizeof(btDbvtNode), 16);
  CHECK(c == b);  // a freed slot is the next one given
  // Blocks of other sizes and alignments: from malloc, aligned, writable, freed without fault (a sanitizer
  // build checks the frees).
  for (const auto& [size, alignment] : std::vector<std::pair<std::size_t, int>>{
           {1, 16}, {sizeof(btDbvtNode), 64}, {1000, 16}, {std::size_t(1) << 20, 16}}) {
    auto* p = static_cast<unsigned char*>(btAlignedAlloc(int(size), alignment));
    REQUIRE(p);
    CHECK(!inDbvtNodePool(p));
    CHECK(aligned(p, std::size_t(alignment)));
    std::fill(p, p + size, 0xab);
    btAlignedFree(p);
  }
  btAlignedFree(a);
  btAlignedFree(c);
}

TEST_CASE("a grain and a wall closing in on each other are found before they touch",
          "[geometry][broadphase]") {
  // Both move at 0.1 m/s toward each other from a gap of 0.6 skin, each less than skin/2 before an update is
  // due: the pair must be a candidate from the start (the wall's box is fattened by skin/2), so the collision
  // is resolved from first touch and its peak overlap is that of the analytic contact, about
  // v_rel sqrt(m/k_n) (below it with damping), never the skin-sized overlap of a late discovery.
  WorldSettings s = collisionSettings(0.9);
  const double r = 100e-6, v = 0.1, skin = 40e-6;
  s.skin = skin;
  s.skinMax = 0.0;  // the base skin for every grain
  s.dt = s.grainContacts.contactTime(grainMass()) / 50.0;
  World w(s);
  WallMotion up;
  up.velocity = {0, 0, v};
  w.addWall(planeWall({0, 0, -0.2}, {0, 0, 1}), up);
  w.addGrain({0, 0, -0.2 + r + 0.6 * skin}, r, {0, 0, -v});
  double deepest = 0.0;
  for (int k = 0; k < 4000; ++k) {
    w.step();
    const double wallZ = -0.2 + v * double(k + 1) * s.dt;
    deepest = std::max(deepest, wallZ + r - w.grains().position[0].z);
  }
  const double bound = 2.0 * v * std::sqrt(grainMass() / s.grainContacts.normalStiffness);
  INFO("peak overlap " << deepest << " m, undamped analytic " << bound << " m, skin " << skin << " m");
  CHECK(deepest > 0.3 * bound);
  CHECK(deepest < bound);
  CHECK(w.grains().velocity[0].z > v);  // it rebounded off the rising wall
}

TEST_CASE("a hard impact on a thin plate is held back and reported, never tunnelled",
          "[geometry][stability]") {
  // At 40 m/s the peak overlap k delta^2 = m v^2 exceeds the radius: the centre passes the zero-thickness
  // plate's mid-plane. The side the grain came from is remembered, so it is pushed back, and the crossing
  // is counted.
  WorldSettings s = collisionSettings(0.61);
  s.gravity = {0, 0, -9.81};
  const double r = 100e-6, v = 40.0;
  s.dt = s.grainContacts.contactTime(0.5 * grainMass()) / 50.0;
  World w(s);
  w.addWall(plateWall({0, 0, 0}, {0, 0, 1}, 1.5e-3, 5e-3, 0.0));
  w.addGrain({2.5e-3, 0, r + 20 * v * s.dt}, r, {0, 0, -v});
  double lowest = 1.0;
  for (int k = 0; k < 2000; ++k) {
    w.step();
    lowest = std::min(lowest, w.grains().position[0].z);
  }
  INFO("lowest centre " << lowest << " m, final z " << w.grains().position[0].z << " m, vz "
                        << w.grains().velocity[0].z << " m/s");
  const std::string name = "40 m/s onto the thin base plate (centre passes its mid-plane)";
  CHECK(lowest < 0.0);  // the centre did pass the mid-plane
  // It came back up (no tunnelling) and the crossing was reported.
  CHECK(
      withinLimit(name, "grains that ended below the plate", w.grains().position[0].z > r ? 0.0 : 1.0, 0.0));
  CHECK(w.grains().velocity[0].z > 0.0);
  CHECK(withinLimit(name, "crossings not reported", w.tally().wallCrossings > 0 ? 0.0 : 1.0, 0.0));
}

namespace {

// An ASCII STL file of the given facets.
void writeStl(const std::string& path, const std::string& facets) {
  std::ofstream stl(path);
  stl << "solid test\n" << facets << "endsolid test\n";
}

// The square (-1 mm, 1 mm)^2 at z = 0 as two ASCII STL facets (in mm), then the facets `extra`.
void writeSquareStl(const std::string& path, const std::string& extra = "") {
  writeStl(
      path,
      "facet normal 0 0 1\nouter loop\nvertex -1 -1 0\nvertex 1 -1 0\nvertex 1 1 0\nendloop\nendfacet\n"
      "facet normal 0 0 1\nouter loop\nvertex -1 -1 0\nvertex 1 1 0\nvertex -1 1 0\nendloop\nendfacet\n" +
          extra);
}

// A grain of radius r left at `at` on the mesh under gravity for 20,000 steps of t_c/50: where it rests.
Vec3 restOnMesh(const std::shared_ptr<TriangleMesh>& mesh, const Vec3& at, double r) {
  WorldSettings s = collisionSettings(0.61);
  s.gravity = {0, 0, -9.81};
  s.dt = s.grainContacts.contactTime(0.5 * grainMass()) / 50.0;
  World w(s);
  w.addWall(meshWall(mesh));
  w.addGrain(at, r);
  for (int k = 0; k < 20000; ++k)
    w.step();
  return w.grains().position[0];
}

}  // namespace

TEST_CASE("a grain resting on an edge shared by two mesh triangles feels one contact", "[geometry][mesh]") {
  const std::string path = "square.stl";
  writeSquareStl(path);
  auto mesh = loadStl(path, 1e-3);
  REQUIRE(mesh->triangles.size() == 2);
  REQUIRE(mesh->vertices.size() == 4);
  const double r = 100e-6, m = grainMass();
  // Exactly over the shared diagonal, just beside it, and over the shared corner vertex.
  for (Vec3 at : {Vec3{0.2e-3, 0.2e-3, r}, Vec3{0.2e-3, 0.2e-3 + 1e-6, r}, Vec3{-1e-3, -1e-3, r}}) {
    const double overlap = r - restOnMesh(mesh, at, r).z;
    INFO("at (" << at.x << ", " << at.y << "): resting overlap " << overlap
                << " m, one contact gives m g / k = " << m * 9.81 / 500.0 << " m");
    CHECK(std::fabs(overlap / (m * 9.81 / 500.0) - 1.0) < 1e-3);
  }
}

TEST_CASE("facets of no area in an STL file add no surface", "[geometry][mesh]") {
  // The square, plus a facet with three collinear corners standing up from its centre and one with a
  // repeated corner: exported files carry such slivers, and their normal would be arbitrary.
  const std::string path = "square_with_slivers.stl";
  const std::string standing =
      "facet normal 1 0 0\nouter loop\nvertex 0 0 0\nvertex 0 0 1\nvertex 0 0 2\nendloop\nendfacet\n";
  writeSquareStl(path,
                 standing +
                     "facet normal 0 0 1\nouter loop\nvertex 1 -1 0\nvertex 1 -1 0\nvertex 1 1 0\nendloop\n"
                     "endfacet\n");
  auto mesh = loadStl(path, 1e-3);
  CHECK(mesh->triangles.size() == 2);
  // A grain resting 50 um beside the standing sliver (closer than its radius) rests on the square alone:
  // overlap m g / k_n, as on a plane.
  const double r = 100e-6, m = grainMass();
  const Vec3 p = restOnMesh(mesh, {50e-6, 0.0, r}, r);
  INFO("grain at (" << p.x << ", " << p.y << ", " << p.z << ") m");
  CHECK(std::fabs(p.x - 50e-6) < 1e-9);
  CHECK(std::fabs((r - p.z) / (m * 9.81 / 500.0) - 1.0) < 1e-3);
  // A file of slivers only has no surface at all.
  writeStl(path, standing);
  CHECK_THROWS_WITH(loadStl(path), Catch::Contains(path) && Catch::Contains("no triangles"));
}

TEST_CASE("a binary STL facet with a corner that is not a finite number is an error naming the facet",
          "[geometry][mesh]") {
  // Two facets, the second with a nan corner (binary STL: 80-byte header, count, 50 bytes a facet).
  const std::string path = "nan_corner.stl";
  {
    std::ofstream out(path, std::ios::binary);
    const std::string header(80, ' ');
    out.write(header.data(), 80);
    const std::uint32_t count = 2;
    out.write(reinterpret_cast<const char*>(&count), 4);
    const float nan = std::numeric_limits<float>::quiet_NaN();
    const float facets[2][12] = {{0, 0, 1, 0, 0, 0, 1, 0, 0, 0, 1, 0},
                                 {0, 0, 1, 0, 0, 0, 1, 0, 0, nan, 1, 0}};
    for (const auto& f : facets) {
      out.write(reinterpret_cast<const char*>(f), 48);
      const std::uint16_t attributes = 0;
      out.write(reinterpret_cast<const char*>(&attributes), 2);
    }
  }
  CHECK_THROWS_WITH(loadStl(path), Catch::Contains(path) && Catch::Contains("facet 2") &&
                                       Catch::Contains("not a finite number"));
}

TEST_CASE("an ASCII STL vertex that is not three finite numbers is an error naming the line and facet",
          "[geometry][mesh]") {
  // The square's two facets (lines 2-15), then a third whose second vertex (line 19) is bad.
  const std::string path = "bad_ascii_corner.stl";
  auto third = [](const std::string& corner) {
    return "facet normal 0 0 1\nouter loop\nvertex 0 0 0\nvertex " + corner +
           "\nvertex 0 1 0\nendloop\nendfacet\n";
  };
  writeSquareStl(path, third("1 nan 0"));
  CHECK_THROWS_WITH(loadStl(path), Catch::Contains(path) && Catch::Contains("facet 3") &&
                                       Catch::Contains("not a finite number"));
  writeSquareStl(path, third("1 -inf 0"));
  CHECK_THROWS_WITH(loadStl(path), Catch::Contains("facet 3") && Catch::Contains("not a finite number"));
  writeSquareStl(path, third("1 0,5 0"));
  CHECK_THROWS_WITH(loadStl(path), Catch::Contains(path + ":19: facet 3") && Catch::Contains("'0,5'") &&
                                       Catch::Contains("not a number"));
  writeSquareStl(path, third("1 0"));  // the third coordinate's place holds the next line's "vertex"
  CHECK_THROWS_WITH(loadStl(path), Catch::Contains(path + ":20: facet 3") && Catch::Contains("'vertex'"));
  // The same file with a good corner loads.
  writeSquareStl(path, third("1 0 0"));
  CHECK(loadStl(path)->triangles.size() == 3);
}

TEST_CASE(
    "a grain bouncing on a triangle mesh: restitution and contact time analytic, on a face and on a "
    "shared edge",
    "[geometry][mesh][collision][analytic]") {
  // Mesh contacts are event-corrected like the analytic walls: the same 0.5 % at dt = t_c/50 as a plane.
  const WallGeometry floor = meshWall(squareMesh());
  const double e = GENERATE(0.04, 0.4, 0.61, 0.88, 1.0);
  for (const Vec3 at : {Vec3{0.5e-3, -0.2e-3, 0}, Vec3{0.3e-3, 0.3e-3, 0}})
    for (double phase : {0.13, 0.5, 0.87}) {
      HeadOnSetup setup;
      setup.settings = collisionSettings(e);
      setup.againstWall = true;
      setup.wall = floor;
      setup.origin = at;
      setup.direction = {0, 0, 1};
      setup.phase = phase;
      const double tc = setup.settings.wallContacts.contactTime(grainMass());
      setup.settings.dt = tc / 50.0;
      const HeadOn h = headOn(setup);
      INFO("e = " << e << " at (" << at.x << ", " << at.y << ") m, phase " << phase << ": measured e = "
                  << h.restitution << ", t_c = " << h.contactTime << " s (analytic " << tc << " s)");
      CHECK(std::fabs(h.restitution / e - 1.0) < 0.005);
      CHECK(std::fabs(h.contactTime / tc - 1.0) < 0.005);
      // The mesh's share, through the grouped mesh path: the opposite of the grain's momentum change.
      CHECK(-h.wallImpulseAlong == Approx(h.grainMomentumGained).epsilon(1e-12));
    }
}

TEST_CASE("a grain rolling across the edge shared by two mesh triangles keeps its contact history",
          "[geometry][mesh][friction]") {
  // Down a 20 degree slope (gravity tilted), rolling without slipping, across the diagonal of the square:
  // on the mesh it must follow its path on a plane, the contact's normal force and tangential spring
  // handed from one triangle to the next. Dropping the history at the edge shifts the path by 6e-12 m and
  // the spin by 5e-11 rad/s.
  const double r = 100e-6, theta = 20.0 * kPi / 180.0, v0 = 0.05;
  WorldSettings s = collisionSettings(0.61);
  s.grainContacts.friction = s.wallContacts.friction = 0.5;
  s.gravity = {9.81 * std::sin(theta), 0.0, -9.81 * std::cos(theta)};
  s.dt = s.wallContacts.contactTime(grainMass()) / 50.0;
  auto roll = [&](const WallGeometry& floor) {
    World w(s);
    w.addWall(floor);
    w.addGrain({-0.5e-3, 0.0, r * (1.0 - 2e-6)}, r, {v0, 0.0, 0.0}, {0.0, v0 / r, 0.0});
    while (w.grains().position[0].x < 0.25e-3)
      w.step();
    return w.grains();
  };
  const Grains onMesh = roll(meshWall(squareMesh())), onPlane = roll(planeWall({0, 0, 0}, {0, 0, 1}));
  REQUIRE(onMesh.size() == 1);
  INFO("mesh - plane: x " << onMesh.position[0].x - onPlane.position[0].x << " m, spin "
                          << onMesh.angularVelocity[0].y - onPlane.angularVelocity[0].y << " rad/s");
  CHECK(std::fabs(onMesh.position[0].x - onPlane.position[0].x) < 1e-13);
  CHECK(std::fabs(onMesh.velocity[0].x - onPlane.velocity[0].x) < 1e-15);
  CHECK(std::fabs(onMesh.angularVelocity[0].y - onPlane.angularVelocity[0].y) < 1e-11);
}
