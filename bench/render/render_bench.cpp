// Frame cost of the offscreen renderer: 50,000 grains at 1024 x 1024, drawing (observables, colours, OSMesa
// draw, read back, overlays) and PNG encoding, each timed, and a frame every step of a sequence with the
// PNG written on the background thread (what a run pays). Run by bench/render/run.sh.
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <string>

#include "render/png.hpp"
#include "render/views.hpp"

using namespace gd;
using Clock = std::chrono::steady_clock;

static double seconds(Clock::time_point a) {
  return std::chrono::duration<double>(Clock::now() - a).count();
}

int main(int argc, char** argv) {
  const int grains = argc > 1 ? std::atoi(argv[1]) : 50000, size = argc > 2 ? std::atoi(argv[2]) : 1024;
  const int frames = argc > 3 ? std::atoi(argv[3]) : 10;
  // A dense column of 200 um grains (a hopper's worth) filling most of the window.
  Snapshot s;
  std::uint64_t state = 1;
  auto u = [&] {
    state = state * 6364136223846793005ull + 1442695040888963407ull;
    return double(state >> 11) / 9007199254740992.0;
  };
  const int side = 30;
  for (int k = 0; s.position.size() < std::size_t(grains); ++k) {
    const int x = k % side, y = (k / side) % side, z = k / (side * side);
    s.position.push_back(Vec3{(x - side / 2) * 201e-6, (y - side / 2) * 201e-6, z * 201e-6 - 0.02} +
                         Vec3{u(), u(), u()} * 1e-6);
    s.velocity.push_back(Vec3{u() - 0.5, u() - 0.5, -1.0 + 0.1 * u()} * 0.1);
    s.radius.push_back(100e-6);
    s.id.push_back(k);
  }
  RenderDesc desc;
  desc.color = ColorMode::VelocityDeviation;
  desc.logScale = true;
  desc.rangeMin = 1e-3, desc.rangeMax = 0.1;
  desc.width = desc.height = size;
  const double height = (grains / (side * side) + 1) * 201e-6;
  desc.camera.target = {0, 0, -0.02 + 0.5 * height};
  desc.camera.width = desc.camera.height = 1.05 * height;
  RenderView view(desc, "frames", 100e-9, 9.81);
  // Warm up (context, shader compilation).
  Image img = view.renderNow(s, 0.0, "frames/warmup.png");
  double draw = 0.0, png = 0.0;
  for (int k = 0; k < frames; ++k) {
    auto t0 = Clock::now();
    const double before = view.drawSeconds();
    img = view.renderNow(s, 0.0, "frames/timed.png");
    const double total = seconds(t0), d = view.drawSeconds() - before;
    draw += d;
    png += total - d;
  }
  // A sequence as a run writes it: PNG on the background thread, overlapping the next draw.
  auto t0 = Clock::now();
  for (int k = 0; k < frames; ++k)
    view.render(s, 0.0);
  view.finish();
  const double sequence = seconds(t0) / frames;
  std::printf(
      "{\"grains\": %d, \"drawn_after_culling\": %zu, \"size\": %d, \"frames\": %d, \"draw_ms\": %.1f, "
      "\"png_ms\": %.1f, "
      "\"draw_plus_png_ms\": %.1f, \"sequence_ms_per_frame\": %.1f}\n",
      grains, view.lastDrawnGrains(), size, frames, 1e3 * draw / frames, 1e3 * png / frames,
      1e3 * (draw + png) / frames, 1e3 * sequence);
  return 0;
}
