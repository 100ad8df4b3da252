// The contact kernels' building blocks against direct computation: the gather of the pairs' relative
// kinematics (kernel_detail::gatherPairs, whose eight-pair vector path and scalar loop must agree with the
// plain differences to the bit).
#include <catch2/catch.hpp>
#include <cmath>
#include <random>
#include <utility>

#include "contact/kernels.hpp"

using namespace gd;

TEST_CASE("the gathered pair rows are the pairs' differences and spin sums, exactly", "[kernels]") {
  constexpr std::size_t kChunk = 128, kGrains = 40;
  std::mt19937_64 rng(7);
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  auto vec = [&] { return Vec3{0.1 * u(rng), 0.1 * u(rng), 0.1 * u(rng)}; };
  std::vector<Vec3> x(kGrains), v(kGrains), w(kGrains), f(kGrains), t(kGrains);
  // Storage past the last grain, for the path that loads four doubles per grain (KernelGrains::spare): the
  // fourth double, the next grain's x or that storage, must not reach the rows.
  for (auto* a : {&x, &v, &w})
    a->reserve(kGrains + 1);
  std::vector<double> radius(kGrains), inverseMass(kGrains);
  for (std::size_t i = 0; i < kGrains; ++i) {
    x[i] = vec(), v[i] = vec(), w[i] = vec() * 1e3;
    radius[i] = 1e-4 * (1.0 + 0.5 * u(rng)), inverseMass[i] = 1e8 * (2.0 + u(rng));
  }
  // 45 pairs: five groups of eight and a remainder, with the arrays' last grain among them.
  std::vector<std::uint32_t> pairs;
  std::uniform_int_distribution<std::uint32_t> pick(0, kGrains - 1);
  for (int q = 0; q < 45; ++q) {
    const std::uint32_t i = q % 7 == 0 ? kGrains - 1 : pick(rng);
    std::uint32_t j = pick(rng);
    if (j == i) j = (i + 1) % kGrains;
    pairs.push_back(i), pairs.push_back(j);
  }
  const std::size_t n = pairs.size() / 2;
  for (const auto& [uniform, spare] :
       {std::pair{true, false}, std::pair{true, true}, std::pair{false, false}}) {
    const double r0 = radius[0];
    const KernelGrains g{x.data(), v.data(), w.data(),           radius.data(), inverseMass.data(),
                         f.data(), t.data(), uniform ? r0 : 0.0, spare};
    alignas(64) double rows[kernel_detail::kGathered][kChunk] = {};
    if (uniform)
      kernel_detail::gatherPairs<true, true, kChunk>(g, pairs.data(), n, r0, rows);
    else
      kernel_detail::gatherPairs<true, false, kChunk>(g, pairs.data(), n, r0, rows);
    bool exact = true;
    for (std::size_t q = 0; q < n; ++q) {
      const std::uint32_t i = pairs[2 * q], j = pairs[2 * q + 1];
      const double ri = uniform ? r0 : radius[i], rj = uniform ? r0 : radius[j];
      const double expected[9] = {x[i].x - x[j].x,
                                  x[i].y - x[j].y,
                                  x[i].z - x[j].z,
                                  v[i].x - v[j].x,
                                  v[i].y - v[j].y,
                                  v[i].z - v[j].z,
                                  uniform ? (w[i].x + w[j].x) * r0 : w[i].x * ri + w[j].x * rj,
                                  uniform ? (w[i].y + w[j].y) * r0 : w[i].y * ri + w[j].y * rj,
                                  uniform ? (w[i].z + w[j].z) * r0 : w[i].z * ri + w[j].z * rj};
      for (int k = 0; k < 9; ++k) {
        // The non-uniform spin sum w_i r_i + w_j r_j may be contracted into a fused multiply-add, in the
        // kernel or here: equal to rounding.
        const bool fusable = !uniform && k >= 6;
        const double rounding =
            fusable ? 1e-15 * (std::abs(w[i][k - 6]) * ri + std::abs(w[j][k - 6]) * rj) : 0.0;
        exact = exact && std::abs(rows[k][q] - expected[k]) <= rounding;
      }
      if (!uniform)
        exact =
            exact && rows[9][q] == radius[i] + radius[j] && rows[10][q] == inverseMass[i] + inverseMass[j];
    }
    INFO("uniform " << uniform << ", spare " << spare);
    CHECK(exact);
  }
}
