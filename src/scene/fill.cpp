#include "scene/fill.hpp"

#include <unistd.h>

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <iomanip>
#include <limits>
#include <sstream>

namespace gd {

namespace {

// A dense grid over a box, for the overlap checks and random insertion: cells at least `reach` wide (at most
// 2^22 of them), each cell's grains a linked list (head per cell, next per grain). Grains outside the grid
// are not inserted: a centre within the box, the one anyNear is asked about, lies more than a cell from them.
class BoxGrid {
 public:
  BoxGrid(const Vec3& lo, const Vec3& hi, double reach) {
    const Vec3 extent = hi - lo;
    // The box's cells and two layers around it: the neighbours of a centre on a face, and one more against
    // rounding there (a centre at lo itself can fall in the cell below lo's).
    auto cells = [&](double c) {
      double total = 1.0;
      for (int a = 0; a < 3; ++a)
        total *= std::floor((&extent.x)[a] / c) + 5.0;
      return total;
    };
    for (cell_ = reach; cells(cell_) > double(1 << 22);)
      cell_ *= 1.25;
    origin_ = lo - Vec3{2.0 * cell_, 2.0 * cell_, 2.0 * cell_};
    for (int a = 0; a < 3; ++a)
      n_[a] = long(std::floor((&extent.x)[a] / cell_)) + 5;
    head_.assign(std::size_t(n_[0] * n_[1] * n_[2]), kEnd);
  }
  void insert(const Vec3& p, std::size_t index) {
    if (next_.size() <= index) next_.resize(index + 1, kEnd);
    const long c = cellIndex(p);
    if (c < 0) return;
    next_[index] = head_[std::size_t(c)];
    head_[std::size_t(c)] = std::uint32_t(index);
  }
  // f(j) for the grains of the 27 cells around p (p within the box), until one returns true.
  template <class F>
  bool anyNear(const Vec3& p, F&& f) const {
    long c[3];
    for (int a = 0; a < 3; ++a)
      c[a] = long(std::floor(((&p.x)[a] - (&origin_.x)[a]) / cell_));
    for (long x = c[0] - 1; x <= c[0] + 1; ++x)
      for (long y = c[1] - 1; y <= c[1] + 1; ++y)
        for (long z = c[2] - 1; z <= c[2] + 1; ++z)
          for (std::uint32_t j = head_[std::size_t((x * n_[1] + y) * n_[2] + z)]; j != kEnd; j = next_[j])
            if (f(std::size_t(j))) return true;
    return false;
  }

 private:
  static constexpr std::uint32_t kEnd = 0xFFFFFFFFu;
  // The cell of p, or -1 outside the grid's cells (the box and one cell around it).
  long cellIndex(const Vec3& p) const {
    long c[3];
    for (int a = 0; a < 3; ++a) {
      const double u = std::floor(((&p.x)[a] - (&origin_.x)[a]) / cell_);
      if (!(u >= 0.0 && u < double(n_[a]))) return -1;
      c[a] = long(u);
    }
    return (c[0] * n_[1] + c[1]) * n_[2] + c[2];
  }
  double cell_;
  Vec3 origin_;
  long n_[3];
  std::vector<std::uint32_t> head_, next_;
};

double largestDiameter(const std::vector<GrainDesc>& grains, double extra) {
  double d = extra;
  for (const auto& g : grains)
    d = std::max(d, g.diameter);
  return d;
}

bool overlaps(const GrainDesc& a, const GrainDesc& b) {
  const double reach = 0.5 * (a.diameter + b.diameter);
  return norm2(a.position - b.position) < reach * reach * (1.0 - 1e-12);
}

}  // namespace

bool findOverlap(const std::vector<GrainDesc>& grains, std::size_t firstNew, std::size_t& a, std::size_t& b,
                 bool amongNew) {
  if (grains.empty()) return false;
  Vec3 lo = grains[0].position, hi = lo;  // the centres' box
  for (const GrainDesc& g : grains)
    lo = min(lo, g.position), hi = max(hi, g.position);
  BoxGrid grid(lo, hi, largestDiameter(grains, 0.0));
  for (std::size_t i = 0; i < grains.size(); ++i) {
    std::size_t hit = 0;
    if (i >= firstNew && grid.anyNear(grains[i].position, [&](std::size_t j) {
          hit = j;
          return overlaps(grains[i], grains[j]);
        })) {
      a = hit;
      b = i;
      return true;
    }
    if (i < firstNew || amongNew) grid.insert(grains[i].position, i);
  }
  return false;
}

std::string grainLimit(double total) {
  const double indices = double(std::numeric_limits<std::uint32_t>::max()) - 1.0;  // kNoGrain is the last
  const double memory = double(sysconf(_SC_PHYS_PAGES)) * double(sysconf(_SC_PAGESIZE));
  std::ostringstream m;
  if (total < 1e15)
    m << std::uint64_t(total);
  else
    m << std::setprecision(4) << total;
  m << " grains ";
  if (total > indices)
    m << "are more than the engine's " << std::uint64_t(indices) << " (its grain indices are 32-bit)";
  else if (memory > 0.0 && total * 1024.0 > memory)
    m << "need more memory than this machine's " << std::setprecision(3) << memory / double(1ull << 30)
      << " GiB (about 1.8 KiB a grain in a packing)";
  else
    return "";
  return m.str();
}

WallClearance::WallClearance(const std::vector<WallDesc>& walls) : walls_(walls) {
  for (std::size_t w = 0; w < walls.size(); ++w) {
    const WallGeometry& g = walls[w].geometry;
    if (g.kind != WallKind::Mesh || !(walls[w].motion.removeAt > 0.0)) continue;
    const TriangleMesh& m = *g.mesh;
    if (m.triangles.empty()) continue;
    MeshGrid grid;
    grid.wall = w;
    // Cells as large as the mean triangle's box (so that a triangle spans few), and at most ~2^20 of them.
    Vec3 lo = m.vertices[0], hi = lo;
    double side = 0.0;
    for (const auto& t : m.triangles) {
      const Vec3 a = m.vertices[t[0]], b = m.vertices[t[1]], c = m.vertices[t[2]];
      const Vec3 e = max(max(a, b), c) - min(min(a, b), c);
      side += std::max({e.x, e.y, e.z});
      lo = min(lo, min(min(a, b), c)), hi = max(hi, max(max(a, b), c));
    }
    const Vec3 extent = hi - lo;
    grid.cell = std::max({side / double(m.triangles.size()), 1e-3 * std::max({extent.x, extent.y, extent.z}),
                          std::numeric_limits<double>::min()});
    auto cells = [&] {
      double total = 1.0;
      for (int a = 0; a < 3; ++a)
        total *= std::floor((&extent.x)[a] / grid.cell) + 1.0;
      return total;
    };
    while (cells() > double(1 << 20))
      grid.cell *= 1.25;
    grid.lo = lo + g.offset;
    for (int a = 0; a < 3; ++a)
      grid.n[a] = long(std::floor((&extent.x)[a] / grid.cell)) + 1;
    // The cells each triangle's box touches, f(cell) for each; then a counting sort of (cell, triangle).
    auto forCells = [&](std::uint32_t t, auto&& f) {
      const Vec3 a = m.vertices[m.triangles[t][0]] + g.offset, b = m.vertices[m.triangles[t][1]] + g.offset,
                 c = m.vertices[m.triangles[t][2]] + g.offset;
      const Vec3 from = min(min(a, b), c), to = max(max(a, b), c);
      long c0[3], c1[3];
      for (int k = 0; k < 3; ++k) {
        const double o = (&grid.lo.x)[k];
        c0[k] = std::clamp(long(std::floor(((&from.x)[k] - o) / grid.cell)), 0L, grid.n[k] - 1);
        c1[k] = std::clamp(long(std::floor(((&to.x)[k] - o) / grid.cell)), 0L, grid.n[k] - 1);
      }
      for (long x = c0[0]; x <= c1[0]; ++x)
        for (long y = c0[1]; y <= c1[1]; ++y)
          for (long z = c0[2]; z <= c1[2]; ++z)
            f(std::size_t((x * grid.n[1] + y) * grid.n[2] + z));
    };
    grid.start.assign(std::size_t(grid.n[0] * grid.n[1] * grid.n[2]) + 1, 0);
    for (std::uint32_t t = 0; t < m.triangles.size(); ++t)
      forCells(t, [&](std::size_t k) { ++grid.start[k + 1]; });
    for (std::size_t k = 1; k < grid.start.size(); ++k)
      grid.start[k] += grid.start[k - 1];
    grid.triangles.resize(grid.start.back());
    std::vector<std::uint32_t> next(grid.start.begin(), grid.start.end() - 1);
    for (std::uint32_t t = 0; t < m.triangles.size(); ++t)
      forCells(t, [&](std::size_t k) { grid.triangles[next[k]++] = t; });
    meshes_.push_back(std::move(grid));
  }
}

double WallClearance::overlap(const Vec3& centre, double r, std::size_t& which) const {
  double most = -std::numeric_limits<double>::infinity();
  which = 0;
  auto keep = [&](double o, std::size_t w) {
    if (o > most) most = o, which = w;
  };
  for (std::size_t w = 0; w < walls_.size(); ++w)
    if (walls_[w].geometry.kind != WallKind::Mesh && walls_[w].motion.removeAt > 0.0)
      keep(pressingOverlap(walls_[w].geometry, centre, r), w);
  for (const MeshGrid& grid : meshes_) {
    // The cells the sphere's box touches; none if it lies outside the grid (then no triangle is near).
    long c0[3], c1[3];
    bool outside = false;
    for (int a = 0; a < 3; ++a) {
      const double u0 = std::floor(((&centre.x)[a] - r - (&grid.lo.x)[a]) / grid.cell);
      const double u1 = std::floor(((&centre.x)[a] + r - (&grid.lo.x)[a]) / grid.cell);
      outside = outside || u1 < 0.0 || u0 >= double(grid.n[a]);
      c0[a] = long(std::max(u0, 0.0)), c1[a] = long(std::min(u1, double(grid.n[a] - 1)));
    }
    if (outside) continue;
    const WallGeometry& g = walls_[grid.wall].geometry;
    for (long x = c0[0]; x <= c1[0]; ++x)
      for (long y = c0[1]; y <= c1[1]; ++y)
        for (long z = c0[2]; z <= c1[2]; ++z) {
          const std::size_t k = std::size_t((x * grid.n[1] + y) * grid.n[2] + z);
          for (std::uint32_t e = grid.start[k]; e < grid.start[k + 1]; ++e)
            keep(pressingOverlap(g, centre, r, grid.triangles[e]), grid.wall);
        }
  }
  return most;
}

bool expandFill(const FillDesc& fill, std::uint64_t seed, int fillIndex, const WallClearance& walls,
                std::vector<GrainDesc>& grains, std::string& why) {
  // With clearOfWalls, whether a grain would touch a wall (beyond rounding).
  auto touchesWall = [&](const GrainDesc& g) {
    if (!fill.clearOfWalls) return false;
    const double r = 0.5 * g.diameter;
    std::size_t which;
    return walls.overlap(g.position, r, which) > kWallTouchTolerance * r;
  };
  // A lattice's sites keep its largest grains inside the region; a random grain's centre keeps its own
  // radius from the region's faces.
  const double largest = fill.largestDiameter(), r = 0.5 * largest;
  const Vec3 lo = fill.min + Vec3{r, r, r}, hi = fill.max - Vec3{r, r, r};
  if (!(hi.x >= lo.x && hi.y >= lo.y && hi.z >= lo.z)) {
    why = "the region is smaller than one grain";
    return false;
  }
  // Sites per axis of a lattice (counted in doubles first: a fine spacing in a large region overflows).
  const double tol = 1e-9 * fill.spacing;
  auto sites = [&](double extent) { return std::floor((extent + tol) / fill.spacing) + 1.0; };
  const double count = fill.kind == FillDesc::Kind::Lattice
                           ? sites(hi.x - lo.x) * sites(hi.y - lo.y) * sites(hi.z - lo.z)
                           : double(fill.count);
  why = grainLimit(double(grains.size()) + count);
  if (!why.empty()) {
    why = "with this fill, the scene's " + why;
    return false;
  }
  SplitMix64 rng(seed * 0x100000001B3ull + std::uint64_t(fillIndex) + 1);
  // A grain's diameter: uniform in [d (1 - spread), d (1 + spread)], drawn only when spread > 0 (so that
  // fills of one size take the same random numbers as before the option existed).
  auto diameter = [&] {
    return fill.spread > 0.0 ? fill.diameter * rng.uniform(1.0 - fill.spread, 1.0 + fill.spread)
                             : fill.diameter;
  };
  if (fill.kind == FillDesc::Kind::Lattice) {
    const std::size_t before = grains.size();
    const double s = fill.spacing;
    const long nx = long(sites(hi.x - lo.x)), ny = long(sites(hi.y - lo.y)), nz = long(sites(hi.z - lo.z));
    for (long kz = 0; kz < nz; ++kz)
      for (long ky = 0; ky < ny; ++ky)
        for (long kx = 0; kx < nx; ++kx) {
          GrainDesc g;
          g.position = lo + Vec3{double(kx) * s, double(ky) * s, double(kz) * s};
          if (fill.jitter > 0.0)
            g.position += Vec3{rng.uniform(-1, 1), rng.uniform(-1, 1), rng.uniform(-1, 1)} * fill.jitter;
          g.velocity = fill.velocity;
          g.diameter = diameter();
          if (!touchesWall(g)) grains.push_back(g);
        }
    if (grains.size() == before) {
      why = "every site of the lattice touches a wall (clear_of_walls)";
      return false;
    }
    return true;
  }
  // Random sequential insertion against everything already placed. It saturates at a packing fraction of
  // 0.384130 for equal spheres (Torquato, Uche and Stillinger, PRE 74, 061308, 2006), and walls and earlier
  // grains only lower it: a count beyond it can never be placed, which is said at once rather than after
  // 1000 attempts per grain.
  // The mean volume of the drawn spheres: <d^3> = d^3 (1 + spread^2) for d uniform in d (1 +- spread).
  const Vec3 box = fill.max - fill.min;
  const double fraction = double(fill.count) * sphereVolume(fill.diameter) *
                          (1.0 + fill.spread * fill.spread) / (box.x * box.y * box.z);
  if (fraction > 0.384130) {
    std::ostringstream s;
    s << fill.count << " grains of " << fill.diameter << " m";
    if (fill.spread > 0.0) s << " (+- " << 100.0 * fill.spread << " %)";
    s << " fill " << fraction
      << " of the region's volume, beyond the 0.384 at which random insertion of spheres jams: enlarge the "
         "region, lower the count or use a lattice fill";
    why = s.str();
    return false;
  }
  // Over the box of every candidate centre (the smallest grains'): a candidate overlaps a grain within the
  // largest diameter of it.
  const double rs = 0.5 * fill.diameter * (1.0 - fill.spread);
  BoxGrid grid(fill.min + Vec3{rs, rs, rs}, fill.max - Vec3{rs, rs, rs}, largestDiameter(grains, largest));
  for (std::size_t j = 0; j < grains.size(); ++j)
    grid.insert(grains[j].position, j);
  const std::size_t maxAttempts = 1000 * std::max<std::size_t>(fill.count, 1);
  std::size_t placed = 0, attempts = 0;
  GrainDesc g;  // the next grain: its size drawn once, then positions until one is free
  g.velocity = fill.velocity;
  g.diameter = diameter();
  while (placed < fill.count && attempts < maxAttempts) {
    ++attempts;
    const double own = 0.5 * g.diameter;
    const Vec3 a = fill.min + Vec3{own, own, own}, b = fill.max - Vec3{own, own, own};
    g.position = {rng.uniform(a.x, b.x), rng.uniform(a.y, b.y), rng.uniform(a.z, b.z)};
    if (touchesWall(g) || grid.anyNear(g.position, [&](std::size_t j) { return overlaps(g, grains[j]); }))
      continue;
    grid.insert(g.position, grains.size());
    grains.push_back(g);
    ++placed;
    if (placed < fill.count) g.diameter = diameter();
  }
  if (placed < fill.count) {
    why = "placed only " + std::to_string(placed) + " of " + std::to_string(fill.count) + " grains in " +
          std::to_string(attempts) + " attempts: enlarge the region or lower the count";
    return false;
  }
  return true;
}

}  // namespace gd
