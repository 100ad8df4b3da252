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

// Calls body(begin, end) for the parts of [0, n), one per thread: at `split` (Stepping::split) or in equal
// parts when it is null or does not fit; the whole on one thread for at most
// `parallelGrains` grains (results do not depend on it: every grain is updated by itself). Returns the
// largest of the bodies' results.
template <class Body>
double forParts(long n, const std::vector<std::uint32_t>* split, int threads, std::size_t parallelGrains,
                Body&& body) {
  if (std::size_t(n) <= parallelGrains || threads <= 1) return body(0L, n);
  const bool fits =
      split && split->size() == std::size_t(threads) + 1 && split->front() == 0 && long(split->back()) == n;
  double worst = -1.0;
#pragma omp parallel num_threads(threads) reduction(max : worst)
  {
    const int t = omp_get_thread_num(), T = omp_get_num_threads();
    long begin = n * t / T, end = n * (t + 1) / T;
    if (fits && T == threads) begin = (*split)[std::size_t(t)], end = (*split)[std::size_t(t) + 1];
    worst = std::max(worst, body(begin, end));
  }
  return worst;
}

// A product as rounded to double, hidden from the optimiser so that no addition fuses with it (FMA): the
// kicks below then give the same bits whether a step's closing kick runs alone (correct) or fused with the
// next step's opening one (advance), whatever the compiler contracts. On x86 and ARM it emits no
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

// Calls f with std::true_type or std::false_type for b: a run-time flag as a template argument.
template <class F>
decltype(auto) branch(bool b, F&& f) {
  return b ? f(std::true_type{}) : f(std::false_type{});
}

// The arrays one pass reads and writes, as flat (N x 3) doubles, and the per-grain constants (null when the
// grains are alike: then invMass0 and invInertia0, the first grain's, serve every grain).
struct Arrays {
  double *v, *vp, *x, *w, *wp;
  const double *f, *t, *inverseMass, *inverseInertia, *ref, *trigger2;
  double invMass0, invInertia0;
  static Arrays of(Grains& g, const double* trigger2, bool uniform) {
    return {&g.velocity[0].x,
            &g.predictedVelocity[0].x,
            &g.position[0].x,
            &g.angularVelocity[0].x,
            &g.predictedAngularVelocity[0].x,
            &g.force[0].x,
            &g.torque[0].x,
            uniform ? nullptr : g.inverseMass.data(),
            uniform ? nullptr : g.inverseInertia.data(),
            &g.skinReference[0].x,
            trigger2,
            g.inverseMass[0],
            g.inverseInertia[0]};
  }
};

// The kick of one grain's 3-vector: rounded(q s), x and y as one two-lane value, z apart (GCC's
// vectorisation across grains spent its time de-interleaving the x, y, z of consecutive grains).
struct Kick {
  Lanes2 xy;
  double z;
  static Kick of(const double* __restrict q, double s) { return {rounded(load2(q) * s), rounded(q[2] * s)}; }
};

// One grain's half kicks of u by a = Kick::of(q, s): (Close: u += a, the last step's closing half kick)
// u += a, up = u + a (Ahead) or u. Returns the new u.
template <bool Close, bool Ahead>
inline Kick halfKicks(double* __restrict u, double* __restrict up, const double* __restrict q, double s) {
  const Kick a = Kick::of(q, s);
  Kick half{load2(u), u[2]};
  if constexpr (Close) half.xy = half.xy + a.xy, half.z = half.z + a.z;
  half.xy = half.xy + a.xy, half.z = half.z + a.z;
  store2(u, half.xy), u[2] = half.z;
  store2(up, Ahead ? half.xy + a.xy : half.xy), up[2] = Ahead ? half.z + a.z : half.z;
  return half;
}

// Per grain, with a = f / m h and alpha = t / I h: the half kicks of v and (Rotation) w, then x += v dt.
// Also returns max_i (|x_i - ref_i|^2 - trigger2_i): positive when some grain has left half its skin (read
// while x is in registers, rather than in a pass of its own). One pass over both sets of arrays.
template <bool Close, bool Ahead, bool Rotation, bool Uniform>
[[gnu::optimize("no-tree-vectorize")]] double kickDrift(const Arrays& A, long begin, long end, double h,
                                                        double dt) {
  double* __restrict x = A.x;
  const double* __restrict ref = A.ref;
  const double* __restrict trigger2 = A.trigger2;
  const double sm0 = h * A.invMass0, si0 = h * A.invInertia0;
  double worst = -1.0;
  for (long i = begin; i < end; ++i) {
    const long k = 3 * i;
    const Kick half =
        halfKicks<Close, Ahead>(A.v + k, A.vp + k, A.f + k, Uniform ? sm0 : h * A.inverseMass[i]);
    if constexpr (Rotation)
      halfKicks<Close, Ahead>(A.w + k, A.wp + k, A.t + k, Uniform ? si0 : h * A.inverseInertia[i]);
    const Lanes2 xy = load2(x + k) + half.xy * dt;
    const double z = x[k + 2] + half.z * dt;
    store2(x + k, xy), x[k + 2] = z;
    const Lanes2 e = xy - load2(ref + k);
    const double ez = z - ref[k + 2];
    worst = std::max(worst, e[0] * e[0] + e[1] * e[1] + ez * ez - trigger2[i]);
  }
  return worst;
}

// v += f s per grain (and w += t s, Rotation), s = h / m (h / I): halfKicks' closing kick alone.
template <bool Rotation, bool Uniform>
[[gnu::optimize("no-tree-vectorize")]] void kick(const Arrays& A, long begin, long end, double h) {
  const double sm0 = h * A.invMass0, si0 = h * A.invInertia0;
  auto add = [](double* __restrict u, const Kick& a) { store2(u, load2(u) + a.xy), u[2] += a.z; };
  for (long i = begin; i < end; ++i) {
    const long k = 3 * i;
    add(A.v + k, Kick::of(A.f + k, Uniform ? sm0 : h * A.inverseMass[i]));
    if constexpr (Rotation) add(A.w + k, Kick::of(A.t + k, Uniform ? si0 : h * A.inverseInertia[i]));
  }
}

}  // namespace

bool advance(const Stepping& s, Grains& g, const double* trigger2, bool closeLast) {
  const long n = long(g.size());
  if (n == 0) return false;
  const double h = 0.5 * s.dt, dt = s.dt;
  const Arrays A = Arrays::of(g, trigger2, s.uniform);
  // Without rotation (no friction) no kernel reads the predicted angular velocities: they are left as they
  // are, rather than copied at every step.
  const double worst = branch(closeLast, [&](auto close) {
    return branch(s.scheme == Integrator::Verlet, [&](auto ahead) {
      return branch(s.rotation, [&](auto rotation) {
        return branch(s.uniform, [&](auto uniform) {
          return forParts(n, s.split, s.threads, s.parallelGrains, [&](long begin, long end) {
            return kickDrift<close, ahead, rotation, uniform>(A, begin, end, h, dt);
          });
        });
      });
    });
  });
  return worst > 0.0;
}

void correct(const Stepping& s, Grains& g) {
  const long n = long(g.size());
  if (n == 0) return;
  const Arrays A = Arrays::of(g, nullptr, s.uniform);
  branch(s.rotation, [&](auto rotation) {
    branch(s.uniform, [&](auto uniform) {
      forParts(n, s.split, s.threads, s.parallelGrains, [&](long begin, long end) {
        kick<rotation, uniform>(A, begin, end, 0.5 * s.dt);
        return 0.0;
      });
    });
  });
}

}  // namespace gd
