// Push against pull for the pair kernel's scatter, on the dense bed's contact pattern (a microbenchmark).
//
//   g++ -O3 -march=native -o /tmp/scatter bench/scatter/scatter.cpp && /tmp/scatter [repeats] [rounds]
//
// 60,300 grains on the 30 x 30 x 67 simple cubic lattice of bench/dense_bed in the order of the engine's
// spatial sort (x fastest, then y, then z), each in contact with its +x, +y and +z neighbours: 176,280
// contacts sorted by their lower grain, as the engine's table. Each contact holds a force on its lower grain
// and a torque lever (6 doubles). Per pass, from those arrays:
// - push (the engine's scatter, kernels.hpp): the lower grain's sums held over its run of contacts, the
//   higher grain's force and torque read, changed and written at every contact;
// - pull: the lower grains' runs as in push, then each grain subtracts the contacts in which it is the
//   higher grain, read through an index (built once, as a pair update would).
// Both give each grain the same sums up to their order. Prints the median over the repeats of ns per grain
// per pass in each of `rounds` interleaved rounds, a checksum of the forces, and the median of the rounds'
// pull / push ratios. It leaves out everything else the kernel does between its passes
// (the gather, the laws, the history), whose cache traffic the engine's scatter competes with.
#include <algorithm>
#include <chrono>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <random>
#include <vector>

struct V {
  double x, y, z;
};

int main(int argc, char** argv) {
  const int repeats = argc > 1 ? std::atoi(argv[1]) : 200, rounds = argc > 2 ? std::atoi(argv[2]) : 7;
  const int nx = 30, ny = 30, nz = 67, n = nx * ny * nz;
  std::vector<std::uint32_t> lo, hi;
  for (int z = 0; z < nz; ++z)
    for (int y = 0; y < ny; ++y)
      for (int x = 0; x < nx; ++x) {
        const int i = x + nx * (y + ny * z);
        if (x + 1 < nx) lo.push_back(i), hi.push_back(i + 1);
        if (y + 1 < ny) lo.push_back(i), hi.push_back(i + nx);
        if (z + 1 < nz) lo.push_back(i), hi.push_back(i + nx * ny);
      }
  const std::size_t m = lo.size();
  std::mt19937_64 rng(1);
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  std::vector<V> f(m), w(m), force(n), torque(n);
  for (std::size_t c = 0; c < m; ++c)
    f[c] = {u(rng), u(rng), u(rng)}, w[c] = {u(rng), u(rng), u(rng)};
  // Pull's index: for each grain, the contacts where it is the higher grain, in contact order.
  std::vector<std::uint32_t> start(n + 1, 0), list(m);
  for (std::size_t c = 0; c < m; ++c)
    ++start[hi[c] + 1];
  for (int i = 0; i < n; ++i)
    start[i + 1] += start[i];
  {
    std::vector<std::uint32_t> fill(start.begin(), start.end() - 1);
    for (std::size_t c = 0; c < m; ++c)
      list[fill[hi[c]]++] = std::uint32_t(c);
  }
  const double r = 1e-4;
  auto clear = [&] {
    std::fill(force.begin(), force.end(), V{0, 0, -1e-7});
    std::fill(torque.begin(), torque.end(), V{0, 0, 0});
  };
  auto lowRuns = [&](bool alsoHigh) {
    std::uint32_t held = UINT32_MAX;
    V hf{0, 0, 0}, ht{0, 0, 0};
    for (std::size_t c = 0; c < m; ++c) {
      if (lo[c] != held) {
        if (held != UINT32_MAX) {
          force[held].x += hf.x, force[held].y += hf.y, force[held].z += hf.z;
          torque[held].x += ht.x, torque[held].y += ht.y, torque[held].z += ht.z;
        }
        held = lo[c], hf = {0, 0, 0}, ht = {0, 0, 0};
      }
      hf.x += f[c].x, hf.y += f[c].y, hf.z += f[c].z;
      ht.x -= w[c].x * r, ht.y -= w[c].y * r, ht.z -= w[c].z * r;
      if (alsoHigh) {
        V& F = force[hi[c]];
        V& T = torque[hi[c]];
        F.x -= f[c].x, F.y -= f[c].y, F.z -= f[c].z;
        T.x -= w[c].x * r, T.y -= w[c].y * r, T.z -= w[c].z * r;
      }
    }
    force[held].x += hf.x, force[held].y += hf.y, force[held].z += hf.z;
    torque[held].x += ht.x, torque[held].y += ht.y, torque[held].z += ht.z;
  };
  auto push = [&] { lowRuns(true); };
  auto pull = [&] {
    lowRuns(false);
    for (int i = 0; i < n; ++i) {
      V sf{0, 0, 0}, st{0, 0, 0};
      for (std::uint32_t k = start[i]; k < start[i + 1]; ++k) {
        const std::uint32_t c = list[k];
        sf.x += f[c].x, sf.y += f[c].y, sf.z += f[c].z;
        st.x += w[c].x, st.y += w[c].y, st.z += w[c].z;
      }
      force[i].x -= sf.x, force[i].y -= sf.y, force[i].z -= sf.z;
      torque[i].x -= st.x * r, torque[i].y -= st.y * r, torque[i].z -= st.z * r;
    }
  };
  auto time = [&](auto&& pass) {
    std::vector<double> ns;
    double check = 0.0;
    for (int k = 0; k < repeats; ++k) {
      clear();
      const auto t0 = std::chrono::steady_clock::now();
      pass();
      ns.push_back(std::chrono::duration<double, std::nano>(std::chrono::steady_clock::now() - t0).count() /
                   n);
      check = 0.0;
      for (int i = 0; i < n; ++i)
        check += force[i].x + 2 * force[i].y + 3 * force[i].z + torque[i].z;
    }
    std::nth_element(ns.begin(), ns.begin() + ns.size() / 2, ns.end());
    return std::make_pair(ns[ns.size() / 2], check);
  };
  std::vector<double> ratios;
  for (int round = 0; round < rounds; ++round) {  // interleaved
    const auto a = time(push), b = time(pull);
    ratios.push_back(b.first / a.first);
    std::printf(
        "round %d: push %.2f ns per grain (checksum %.9e), pull %.2f ns per grain (checksum %.9e), "
        "pull / push %.3f\n",
        round + 1, a.first, a.second, b.first, b.second, b.first / a.first);
  }
  std::sort(ratios.begin(), ratios.end());
  std::printf("%zu grains, %zu contacts; pull / push, median of the rounds: %.3f\n", std::size_t(n), m,
              ratios[ratios.size() / 2]);
}
