// The contact kernels' building blocks against direct computation: the gather of the pairs' relative
// kinematics (kernel_detail::gatherPairs, whose vector path, in groups of eight pairs with AVX-512 and of
// four with AVX2, and scalar loop must agree with the plain differences to the bit).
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
  // 45 pairs: groups of eight (or four) and a remainder, with the arrays' last grain among them.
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

TEST_CASE(
    "the vectorised laws agree with the scalar ones, and leave a sharply turned spring to the scalar path",
    "[kernels][friction]") {
  // Steady contacts (in touch now and at the last step, no cohesion): lawLane must give scalarLaws' force,
  // lever and carried spring to rounding, except for a normal that turned by more than kSeriesTurn in the
  // step, which it marks for the scalar path with its state untouched.
  using Law = ContactLaw<TangentialSpringCoulomb, NoCohesion>;
  InteractionParameters ip;
  const Law law{{ip.normalStiffness, ip.normalDamping()},
                {ip.tangentialStiffness, ip.tangentialDamping(), ip.friction},
                {}};
  const double dt = 2e-7, m = 2500.0 * sphereVolume(100e-6);
  const PairCoefficients k =
      PairCoefficients::of(0.5 * m, law.normal.dampingScale, law.tangential.dampingScale, dt);
  const kernel_detail::LaneLaw c = kernel_detail::LaneLaw::of(law, dt);
  std::mt19937_64 rng(11);
  std::uniform_real_distribution<double> u(-1.0, 1.0), logTurn(-7.0, -0.5), logSpring(-10.0, -6.5);
  auto unit = [&] {
    const Vec3 a{u(rng), u(rng), u(rng)};
    return a * (1.0 / norm(a));
  };
  int sent = 0, kept = 0;
  for (int trial = 0; trial < 400; ++trial) {
    const Vec3 n = unit();
    // The last step's normal, turned from n by `turn` about an axis perpendicular to n; the stored spring
    // lies in its tangent plane.
    const double turn = std::pow(10.0, logTurn(rng));
    const Vec3 across = cross(n, unit());
    const Vec3 axis = across * (1.0 / norm(across));
    const Vec3 side = cross(axis, n);
    const Vec3 nOld = n * std::cos(turn) + side * std::sin(turn);
    Vec3 inPlane = cross(nOld, unit());
    inPlane = inPlane * (std::pow(10.0, logSpring(rng)) / norm(inPlane));
    const double overlap = 1e-7 * (1.0 + u(rng)) + 1e-9, previous = overlap * (1.0 + 0.01 * u(rng));
    const Vec3 v = Vec3{u(rng), u(rng), u(rng)} * 1e-2, o = Vec3{u(rng), u(rng), u(rng)} * 1e-2;
    ContactState st;
    st.overlapPrev = previous, st.forcePrev = ip.normalStiffness * previous;
    double op = st.overlapPrev, fp = st.forcePrev, ex = inPlane.x, ey = inPlane.y, ez = inPlane.z;
    std::uint32_t fl = 0, special = 0;
    double fx, fy, fz, wx, wy, wz;
    kernel_detail::lawLane<Law, true, true>(c, k, overlap, n.x, n.y, n.z, v.x, v.y, v.z, o.x, o.y, o.z, 0.0,
                                            op, fp, fl, ex, ey, ez, special, fx, fy, fz, wx, wy, wz);
    // How far the spring leaves the new tangent plane: q = (xi.n)^2 / |xi|^2 (sin^2 of the turn at most).
    const double q = dot(inPlane, n) * dot(inPlane, n) / norm2(inPlane);
    if (q > TangentialSpringCoulomb::kSeriesLimit * 1.001) {
      INFO("turn " << turn << " rad, q " << q);
      CHECK(special != 0);
      CHECK((op == st.overlapPrev && fp == st.forcePrev && ex == inPlane.x && ey == inPlane.y &&
             ez == inPlane.z));
      ++sent;
      continue;
    }
    if (q > TangentialSpringCoulomb::kSeriesLimit * 0.999) continue;  // the limit itself, to rounding
    Vec3 spring = inPlane, force, lever;
    Vec3 impulse, impulseLever;
    kernel_detail::scalarLaws<Law, true, true>(law, st, spring, overlap, n, v, o, 0.0, dt, k, force, lever,
                                               impulse, impulseLever);
    const double fScale = norm(force), sScale = norm(spring);
    INFO("turn " << turn << " rad, q " << q << ", spring " << norm(inPlane) << " m");
    CHECK(special == 0);
    CHECK(norm(Vec3{fx, fy, fz} - force) <= 1e-13 * fScale);
    CHECK(norm(Vec3{wx, wy, wz} - lever) <= 1e-13 * fScale);
    CHECK(norm(Vec3{ex, ey, ez} - spring) <= 1e-13 * sScale);
    CHECK(op == st.overlapPrev);
    CHECK(std::abs(fp - st.forcePrev) <= 1e-13 * std::abs(st.forcePrev));
    ++kept;
  }
  CHECK(sent > 20);  // both kinds were met
  CHECK(kept > 200);
}
