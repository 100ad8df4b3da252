// Accuracy of the tangential contact against dt: a sphere's oblique impact on a plane (no gravity, no
// cohesion, k_n = k_t = 500 N/m, mu = 0.5, d = 200 um, v_n = 0.1 m/s), engine against the independent
// fourth-order Runge-Kutta reference of tests/reference_oblique.hpp (t_c/100000), for several restitutions
// e and tangential speeds v_t/v_n, each at four onset phases within the step (the largest error is kept).
// Errors are of the rebound's v_x and r w_y, over the incoming v_t (the spin's own value can be near zero).
//
//   cmake --build build --target graindrop_oblique_bench && build/graindrop_oblique_bench >
//   bench/oblique/results.md
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <vector>

#include "../../tests/reference_oblique.hpp"
#include "../../tests/support.hpp"
#include "solver/world.hpp"

namespace {

using gd::Vec3;

using Errors = gd::test::PhasedErrors;  // |engine - reference| / v_t, for v_x and r w_y

// e_t < 0: gamma_t = gamma_n (the paper's choice); else gamma_t from e_t (scenes' tangential_restitution).
Errors impact(double e, double tangent, int divisions, double et = -1.0) {
  const double d = 200e-6, r = 0.5 * d, m = 2500.0 * gd::kPi / 6.0 * d * d * d, vn = 0.1, vt = tangent * vn;
  gd::WorldSettings s;
  s.grainContacts.normalStiffness = s.grainContacts.tangentialStiffness = 500.0;
  s.grainContacts.restitution = e;
  s.grainContacts.friction = 0.5;
  s.grainContacts.cohesionForce = 0.0;
  s.grainContacts.tangentialRestitution = et;
  s.wallContacts = s.grainContacts;
  s.density = 2500.0;
  s.gravity = {0, 0, 0};
  s.threads = 1;
  const double tc = s.wallContacts.contactTime(m);
  s.dt = tc / divisions;
  gd::test::ObliqueImpact reference{500.0, 500.0, m, r, e, 0.5};
  // c_t / c_n = zeta(e_t) / zeta(e) with k_t = k_n, from the definition (tests/support.hpp) rather than the
  // engine's (at e = 1 there is no c_n: only gamma_t = gamma_n = 0 is run).
  if (et >= 0.0) reference.tangentialDampingRatio = gd::test::dampingRatio(et) / gd::test::dampingRatio(e);
  const auto expected = reference.rebound(vt, -vn);
  return gd::test::phasedPlaneErrors(s, r, vt, vn, expected.vx, expected.wy, tc);
}

}  // namespace

// One table row pair (v_x, r w_y) for `label`: the largest errors over v_t/v_n at each dt, and the order.
void rows(const char* label, double e, double et, const std::vector<double>& tangents,
          const std::vector<int>& divisions) {
  std::vector<Errors> worst(divisions.size());
  for (std::size_t k = 0; k < divisions.size(); ++k)
    for (const double t : tangents) {
      const Errors x = impact(e, t, divisions[k], et);
      worst[k].vx = std::max(worst[k].vx, x.vx);
      worst[k].spin = std::max(worst[k].spin, x.spin);
    }
  for (int which = 0; which < 2; ++which) {
    std::printf("| %s | %s |", label, which == 0 ? "v_x" : "r w_y");
    for (const Errors& x : worst)
      std::printf(" %.2e |", which == 0 ? x.vx : x.spin);
    const std::size_t n = worst.size();
    const double a = which == 0 ? worst[n - 2].vx : worst[n - 2].spin,
                 b = which == 0 ? worst[n - 1].vx : worst[n - 1].spin;
    std::printf(" %.2f |\n", std::log2(a / b));
  }
}

int main() {
  const std::vector<double> restitutions{0.04, 0.1, 0.2, 0.4, 0.61, 0.88, 1.0};
  const std::vector<double> tangents{0.1, 0.5, 1.0, 3.0, 10.0};
  const std::vector<int> divisions{25, 50, 100, 200};
  std::printf("# Oblique impacts on a plane: the tangential contact's error against dt\n\n");
  std::printf(
      "By `build/graindrop_oblique_bench` (bench/oblique/oblique_bench.cpp): a sphere (d = 200 um, "
      "k_n = k_t = 500 N/m, mu = 0.5, gamma_t = gamma_n) meets a plane at v_n = 0.1 m/s and v_t = "
      "0.1 to 10 v_n without spin, at four onset phases within the step; the engine's rebound against "
      "the fourth-order Runge-Kutta reference of tests/reference_oblique.hpp (t_c/100000). Each cell "
      "is the largest error over v_t/v_n and the phases, of v_x and of r w_y, over the incoming "
      "v_t.\n\n");
  std::printf("| e | error | t_c/25 | t_c/50 | t_c/100 | t_c/200 | order (t_c/100 to t_c/200) |\n");
  std::printf("|---:|---|---:|---:|---:|---:|---:|\n");
  char label[32];
  for (const double e : restitutions) {
    std::snprintf(label, sizeof label, "%.2f", e);
    rows(label, e, -1.0, tangents, divisions);
  }
  std::printf("\nAt t_c/50, by v_t/v_n (the larger of the two errors):\n\n| e |");
  for (const double t : tangents)
    std::printf(" %.1f |", t);
  std::printf("\n|---:|");
  for (std::size_t k = 0; k < tangents.size(); ++k)
    std::printf("---:|");
  std::printf("\n");
  for (const double e : restitutions) {
    std::printf("| %.2f |", e);
    for (const double t : tangents) {
      const Errors x = impact(e, t, 50);
      std::printf(" %.2e |", std::max(x.vx, x.spin));
    }
    std::printf("\n");
  }
  std::printf(
      "\nThe same with a weaker tangential dashpot (gamma_t from e_t, the scenes' "
      "`tangential_restitution`; the reference with the same c_t): e = 0.04 and 0.1 as above, "
      "largest errors over v_t/v_n:\n\n");
  std::printf("| e, e_t | error | t_c/25 | t_c/50 | t_c/100 | t_c/200 | order (t_c/100 to t_c/200) |\n");
  std::printf("|---|---|---:|---:|---:|---:|---:|\n");
  for (const double e : {0.04, 0.1})
    for (const double et : {0.61, 1.0}) {
      std::snprintf(label, sizeof label, "%.2f, %.2f", e, et);
      rows(label, e, et, tangents, divisions);
    }
  return 0;
}
