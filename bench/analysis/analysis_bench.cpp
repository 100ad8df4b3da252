// Cost of analysing one snapshot of 50,000 grains, as `graindrop analyze` does it: read the frame from an
// H5MD file, then the stream observables (neighbour grid, contact numbers, union-find networks, velocity
// deviations, droplet search). The snapshot is stream-like: a dense column in and just below the aperture
// (touching neighbours, one large network), thinning downstream into separate clusters, with the free-fall
// velocity profile v_z(z) = -(v0^2 + 2 g z)^(1/2) plus a thermal part. Prints one JSON line. Run by
// bench/analysis/run.sh.
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <string>

#include "analysis/stream.hpp"
#include "io/h5md.hpp"

using namespace gd;
using Clock = std::chrono::steady_clock;

int main(int argc, char** argv) {
  const std::size_t grains = argc > 1 ? std::size_t(std::atol(argv[1])) : 50000;
  const int frames = argc > 2 ? std::atoi(argv[2]) : 10;
  const double d = 200e-6, lc = 100e-9, g = 9.81, v0 = 0.1;
  std::uint64_t state = 7;
  auto u = [&] {
    state = state * 6364136223846793005ull + 1442695040888963407ull;
    return double(state >> 11) / 9007199254740992.0;
  };
  Grains s;
  // Slabs of a 15 x 15 square lattice (a 3 mm column); the spacing along z grows with depth as the stream
  // stretches (continuity: spacing ~ v_z(z)), from touching (d + l_c / 2) at the aperture.
  const int side = 15;
  double z = 0.01;  // start 1 cm inside the hopper
  std::size_t k = 0;
  while (k < grains) {
    const double depth = std::max(0.0, -z);
    const double vz = -std::sqrt(v0 * v0 + 2.0 * g * depth);
    const double stretch = -vz / v0;
    for (int a = 0; a < side && k < grains; ++a)
      for (int b = 0; b < side && k < grains; ++b, ++k) {
        s.position.push_back(Vec3{(a - side / 2) * (d + 0.5 * lc), (b - side / 2) * (d + 0.5 * lc), z});
        s.velocity.push_back(Vec3{u() - 0.5, u() - 0.5, u() - 0.5} * 0.01 + Vec3{0, 0, vz});
        s.radius.push_back(0.5 * d);
        s.id.push_back(k);
      }
    z -= (d + 0.5 * lc) * stretch;
  }
  const std::string path = "analysis_bench.h5";
  {
    H5mdWriter w(path, {{"diameter", d}});
    for (int f = 0; f < frames; ++f)
      w.append(std::uint64_t(f), 2e-4 * f, s);
    w.close();
  }
  StreamSettings settings;
  settings.diameter = d, settings.cohesionRange = lc, settings.apertureVelocity = v0;
  StreamAnalysis analysis(settings);
  H5mdReader reader(path);
  double read = 0.0, analyse = 0.0, slowest = 0.0;
  for (std::size_t f = 0; f < reader.frames(); ++f) {
    auto t0 = Clock::now();
    const H5mdFrame h = reader.frame(f);
    auto t1 = Clock::now();
    Frame frame;
    frame.time = h.time, frame.position = &h.position, frame.velocity = &h.velocity, frame.radius = &h.radius;
    frame.id = &h.id;
    analysis.add(frame);
    auto t2 = Clock::now();
    read += std::chrono::duration<double>(t1 - t0).count();
    analyse += std::chrono::duration<double>(t2 - t1).count();
    slowest = std::max(slowest, std::chrono::duration<double>(t2 - t0).count());
  }
  std::filesystem::remove(path);
  const double n = double(reader.frames());
  std::printf(
      "{\"grains\": %zu, \"frames\": %d, \"stream_length_m\": %.4f, \"read_ms\": %.2f, \"analyse_ms\": %.2f, "
      "\"total_ms\": %.2f, \"slowest_ms\": %.2f, \"C0\": %.3f}\n",
      grains, frames, 0.01 - z, 1e3 * read / n, 1e3 * analyse / n, 1e3 * (read + analyse) / n, 1e3 * slowest,
      analysis.contactZero());
  return 0;
}
