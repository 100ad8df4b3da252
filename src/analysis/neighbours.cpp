#include "analysis/neighbours.hpp"

#include <algorithm>
#include <cmath>
#include <numeric>
#include <unordered_map>

namespace gd {

std::vector<NeighbourPair> neighbourPairs(const std::vector<Vec3>& position,
                                          const std::vector<double>& radius, double beyondContact,
                                          double absolute, bool sorted) {
  const std::size_t n = position.size();
  std::vector<NeighbourPair> pairs;
  if (n < 2) return pairs;
  double rmax = 0.0;
  Vec3 lo = position[0], hi = position[0];
  for (std::size_t i = 0; i < n; ++i) {
    rmax = std::max(rmax, radius[i]);
    lo = min(lo, position[i]), hi = max(hi, position[i]);
  }
  const double cell = std::max(2.0 * rmax + beyondContact, absolute);
  auto coord = [&](double v, double origin) { return std::int64_t(std::floor((v - origin) / cell)); };
  const std::int64_t nx = coord(hi.x, lo.x) + 1, ny = coord(hi.y, lo.y) + 1, nz = coord(hi.z, lo.z) + 1;
  const double beyond = beyondContact, absolute2 = absolute * absolute;
  auto test = [&](std::uint32_t i, std::uint32_t j) {
    const double d2 = norm2(position[i] - position[j]);
    const double reach = radius[i] + radius[j] + beyond;
    if (d2 < reach * reach || d2 < absolute2) pairs.push_back({i, j, std::sqrt(d2)});
  };
  std::vector<std::int64_t> cellOf(n);
  for (std::size_t i = 0; i < n; ++i)
    cellOf[i] =
        (coord(position[i].z, lo.z) * ny + coord(position[i].y, lo.y)) * nx + coord(position[i].x, lo.x);
  if (double(nx) * double(ny) * double(nz) <= 16.0 * double(n) + 1024.0) {
    // Dense grid: grains bucketed by cell (counting sort, index order kept within a cell).
    const std::size_t cells = std::size_t(nx * ny * nz);
    std::vector<std::uint32_t> start(cells + 1, 0), order(n);
    for (std::size_t i = 0; i < n; ++i)
      ++start[std::size_t(cellOf[i]) + 1];
    for (std::size_t c = 0; c < cells; ++c)
      start[c + 1] += start[c];
    std::vector<std::uint32_t> fill(start.begin(), start.end() - 1);
    for (std::size_t i = 0; i < n; ++i)
      order[fill[std::size_t(cellOf[i])]++] = std::uint32_t(i);
    for (std::size_t i = 0; i < n; ++i) {
      const std::int64_t c = cellOf[i], cx = c % nx, cy = (c / nx) % ny, cz = c / (nx * ny);
      for (std::int64_t z = std::max<std::int64_t>(cz - 1, 0); z <= std::min(cz + 1, nz - 1); ++z)
        for (std::int64_t y = std::max<std::int64_t>(cy - 1, 0); y <= std::min(cy + 1, ny - 1); ++y) {
          const std::int64_t row = (z * ny + y) * nx;
          const std::size_t a = start[std::size_t(row + std::max<std::int64_t>(cx - 1, 0))];
          const std::size_t b = start[std::size_t(row + std::min(cx + 1, nx - 1)) + 1];
          for (std::size_t k = a; k < b; ++k)
            if (order[k] > i) test(std::uint32_t(i), order[k]);
        }
    }
  } else {
    // Sparse (a long, thin stream): grains sorted by cell, ranges found by binary search.
    std::vector<std::uint32_t> order(n);
    std::iota(order.begin(), order.end(), 0u);
    std::sort(order.begin(), order.end(), [&](std::uint32_t a, std::uint32_t b) {
      return cellOf[a] != cellOf[b] ? cellOf[a] < cellOf[b] : a < b;
    });
    std::vector<std::int64_t> sortedCells(n);
    for (std::size_t k = 0; k < n; ++k)
      sortedCells[k] = cellOf[order[k]];
    for (std::size_t i = 0; i < n; ++i) {
      const std::int64_t c = cellOf[i], cx = c % nx, cy = (c / nx) % ny, cz = c / (nx * ny);
      for (std::int64_t z = cz - 1; z <= cz + 1; ++z)
        for (std::int64_t y = std::max<std::int64_t>(cy - 1, 0); y <= std::min(cy + 1, ny - 1); ++y) {
          const std::int64_t row = (z * ny + y) * nx;
          const std::int64_t k0 = row + std::max<std::int64_t>(cx - 1, 0),
                             k1 = row + std::min(cx + 1, nx - 1);
          auto a = std::lower_bound(sortedCells.begin(), sortedCells.end(), k0);
          auto b = std::upper_bound(a, sortedCells.end(), k1);
          for (auto it = a; it != b; ++it) {
            const std::uint32_t j = order[std::size_t(it - sortedCells.begin())];
            if (j > i) test(std::uint32_t(i), j);
          }
        }
    }
  }
  if (sorted)
    std::sort(pairs.begin(), pairs.end(), [](const NeighbourPair& p, const NeighbourPair& q) {
      return p.i != q.i ? p.i < q.i : p.j < q.j;
    });
  return pairs;
}

}  // namespace gd
