#include "solver/integrator.hpp"

#include <algorithm>

#include <omp.h>

namespace gd {

const char* integratorName(Integrator s) {
  switch (s) {
    case Integrator::Verlet:
      return "verlet";
    case Integrator::VerletHalfStep:
      return "verlet_halfstep";
  }
  return "?";
}

std::vector<std::string> integratorNames() {
  return {"verlet", "verlet_halfstep"};
}

bool parseIntegrator(const std::string& name, Integrator& out) {
  for (Integrator s : {Integrator::Verlet, Integrator::VerletHalfStep})
    if (name == integratorName(s)) {
      out = s;
      return true;
    }
  return false;
}

namespace {

// Calls body(begin, end) for the parts of [0, n), one per thread: at `split` (threads + 1 grain indices from
// 0 to n, the grains each thread's blocks of the last force pass hold, so that each thread finds its grains
// in its own cache) or in equal parts when `split` does not fit; the whole on one thread for at most
// `parallelGrains` grains (results do not depend on it: every grain is updated by itself). Returns the
// largest of the bodies' results.
template <class Body>
double forParts(long n, const std::vector<std::uint32_t>& split, int threads, std::size_t parallelGrains,
                Body&& body) {
  if (std::size_t(n) <= parallelGrains || threads <= 1) return body(0L, n);
  const bool fits = split.size() == std::size_t(threads) + 1 && split.front() == 0 && long(split.back()) == n;
  double worst = -1.0;
#pragma omp parallel num_threads(threads) reduction(max : worst)
  {
    const int t = omp_get_thread_num(), T = omp_get_num_threads();
    long begin = n * t / T, end = n * (t + 1) / T;
    if (fits && T == threads) begin = split[std::size_t(t)], end = split[std::size_t(t) + 1];
    worst = std::max(worst, body(begin, end));
  }
  return worst;
}

// A product as rounded to double, hidden from the optimiser so that no addition fuses with it (FMA): the
// kicks below then give the same bits whether a step's closing kick runs alone (correct) or fused with the
// next step's opening one (closeAndPredict), whatever the compiler contracts. On x86 and ARM it emits no
// instruction.
template <class T>
inline T rounded(T v) {
#if defined(__x86_64__) || defined(__i386__)
  asm("" : "+x"(v));  // v stays in its SSE register
#elif defined(__aarch64__)
  asm("" : "+w"(v));
#else
  volatile T stored = v;  // elsewhere a store and a load
  v = stored;
#endif
  return v;
}

// Per grain, with a = f / m h: (Close: v += a, the last step's closing half kick) v += a (half kick),
// vp = v + a (or v), x += v dt. With the drift, also returns max_i (|x_i - ref_i|^2 - trigger2_i): positive
// when some grain has left half its skin (read while x is in registers, rather than in a pass of its own).
// Per grain, x and y as one two-lane value and z apart (GCC's vectorisation across grains spent its time
// de-interleaving the x, y, z of consecutive grains).
template <bool Close, bool Drift, bool Ahead>
[[gnu::optimize("no-tree-vectorize")]] double kickDrift(double* __restrict v, double* __restrict vp,
                                                        double* __restrict x, const double* __restrict f,
                                                        const double* __restrict inverse,
                                                        const double* __restrict ref,
                                                        const double* __restrict trigger2, long begin,
                                                        long end, double h, double dt) {
  double worst = -1.0;
  for (long i = begin; i < end; ++i) {
    const double s = h * inverse[i];
    const long k = 3 * i;
    const Lanes2 a = rounded(load2(f + k) * s);
    const double az = rounded(f[k + 2] * s);
    Lanes2 start = load2(v + k);
    double startZ = v[k + 2];
    if constexpr (Close) start = start + a, startZ = startZ + az;
    const Lanes2 half = start + a;
    const double halfZ = startZ + az;
    store2(v + k, half), v[k + 2] = halfZ;
    store2(vp + k, Ahead ? half + a : half), vp[k + 2] = Ahead ? halfZ + az : halfZ;
    if constexpr (Drift) {
      const Lanes2 xy = load2(x + k) + half * dt;
      const double z = x[k + 2] + halfZ * dt;
      store2(x + k, xy), x[k + 2] = z;
      const Lanes2 e = xy - load2(ref + k);
      const double ez = z - ref[k + 2];
      worst = std::max(worst, e[0] * e[0] + e[1] * e[1] + ez * ez - trigger2[i]);
    }
  }
  return worst;
}

template <bool Drift>
double kickDrift(bool close, bool ahead, double* v, double* vp, double* x, const double* f,
                 const double* inverse, const double* ref, const double* trigger2, long begin, long end,
                 double h, double dt) {
  if (close) {
    if (ahead) return kickDrift<true, Drift, true>(v, vp, x, f, inverse, ref, trigger2, begin, end, h, dt);
    return kickDrift<true, Drift, false>(v, vp, x, f, inverse, ref, trigger2, begin, end, h, dt);
  }
  if (ahead) return kickDrift<false, Drift, true>(v, vp, x, f, inverse, ref, trigger2, begin, end, h, dt);
  return kickDrift<false, Drift, false>(v, vp, x, f, inverse, ref, trigger2, begin, end, h, dt);
}

// predict, after the closing kick of the last step (close) or not.
bool kickAndDrift(bool close, Integrator s, Grains& g, double dt, const double* trigger2, bool rotation,
                  int threads, const std::vector<std::uint32_t>& split, std::size_t parallelGrains) {
  const long n = long(g.size());
  if (n == 0) return false;
  const double h = 0.5 * dt;
  const bool ahead = s == Integrator::Verlet;
  const double worst = forParts(n, split, threads, parallelGrains, [&](long begin, long end) {
    return kickDrift<true>(close, ahead, &g.velocity[0].x, &g.predictedVelocity[0].x, &g.position[0].x,
                           &g.force[0].x, g.inverseMass.data(), &g.skinReference[0].x, trigger2, begin, end,
                           h, dt);
  });
  if (rotation)
    forParts(n, split, threads, parallelGrains, [&](long begin, long end) {
      return kickDrift<false>(close, ahead, &g.angularVelocity[0].x, &g.predictedAngularVelocity[0].x,
                              nullptr, &g.torque[0].x, g.inverseInertia.data(), nullptr, nullptr, begin, end,
                              h, dt);
    });
  // Without rotation (no friction) no kernel reads the predicted angular velocities: they are left as they
  // are, rather than copied at every step.
  return worst > 0.0;
}

}  // namespace

bool predict(Integrator s, Grains& g, double dt, const double* trigger2, bool rotation, int threads,
             const std::vector<std::uint32_t>& split, std::size_t parallelGrains) {
  return kickAndDrift(false, s, g, dt, trigger2, rotation, threads, split, parallelGrains);
}

bool closeAndPredict(Integrator s, Grains& g, double dt, const double* trigger2, bool rotation, int threads,
                     const std::vector<std::uint32_t>& split, std::size_t parallelGrains) {
  return kickAndDrift(true, s, g, dt, trigger2, rotation, threads, split, parallelGrains);
}

namespace {

// v += f s per grain, s = h / m (or h / I): x and y as one two-lane value, z apart (as kickDrift), the
// product rounded as there.
[[gnu::optimize("no-tree-vectorize")]] void kick(double* __restrict v, const double* __restrict f,
                                                 const double* __restrict inverse, long begin, long end,
                                                 double h) {
  for (long i = begin; i < end; ++i) {
    const double s = h * inverse[i];
    const long k = 3 * i;
    store2(v + k, load2(v + k) + rounded(load2(f + k) * s));
    v[k + 2] += rounded(f[k + 2] * s);
  }
}

}  // namespace

void correct(Integrator, Grains& g, double dt, bool rotation, int threads,
             const std::vector<std::uint32_t>& split, std::size_t parallelGrains) {
  const long n = long(g.size());
  if (n == 0) return;
  const double h = 0.5 * dt;
  forParts(n, split, threads, parallelGrains, [&](long begin, long end) {
    kick(&g.velocity[0].x, &g.force[0].x, g.inverseMass.data(), begin, end, h);
    if (rotation) kick(&g.angularVelocity[0].x, &g.torque[0].x, g.inverseInertia.data(), begin, end, h);
    return 0.0;
  });
}

}  // namespace gd
