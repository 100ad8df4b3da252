// The offscreen renderer and the per-grain observables it colours by.
#include <sys/wait.h>

#include <catch2/catch.hpp>
#include <cmath>
#include <cstdlib>
#include <filesystem>
#include <fstream>

#include "analysis/observables.hpp"
#include "render/colormap.hpp"
#include "render/png.hpp"
#include "render/renderer.hpp"
#include "render/views.hpp"
#include "support.hpp"

using namespace gd;

namespace {

// Shading at the centre of a sphere facing the camera (spheres.frag): 0.35 + 0.65 (n . l), n toward the eye.
double centreShade() {
  const double l = 1.0 / std::sqrt(0.35 * 0.35 + 0.55 * 0.55 + 1.0);
  return 0.35 + 0.65 * l;
}

bool near(Rgba got, Rgba want, double shade, int tolerance = 3) {
  for (int c = 0; c < 3; ++c)
    if (std::abs(int(got[c]) - int(std::lround(want[c] * shade))) > tolerance) return false;
  return true;
}

}  // namespace

TEST_CASE("grains render in their colours at their projected centres, nearest first, at the requested size",
          "[render]") {
  // Four grains of 100 um at z = -0.2 m (positions of tenths of a metre): A and B touch (C = 1), D is
  // isolated (C = 0, pink), H hides directly behind A along the line of sight (+y).
  const double r = 100e-6;
  const Vec3 base{0.01, 0.0, -0.2};
  Snapshot s;
  s.position = {base, base + Vec3{2 * r - 10e-9, 0, 0}, base + Vec3{-0.8e-3, 0, 0.5e-3},
                base + Vec3{0, 0.5e-3, 0}};
  s.velocity.assign(4, Vec3{});
  s.radius.assign(4, r);
  s.id = {0, 1, 2, 3};
  ObservableSettings settings;
  const GrainObservables o = grainObservables(s.position, s.velocity, s.radius, settings);
  REQUIRE(o.contactNumber == std::vector<int>{1, 1, 0, 0});
  RenderDesc view;
  view.color = ColorMode::ContactNumber;
  double lo, hi;
  std::vector<Rgba> colors = grainColors(view, s, o, lo, hi);
  colors[3] = {0, 255, 0, 255};  // the hidden grain in pure green: any leak would show
  Camera cam;
  cam.target = base + Vec3{0.1e-3, 0, 0.2e-3};
  cam.direction = {0, 1, 0};
  cam.width = 2.4e-3;
  cam.height = 1.8e-3;
  SphereRenderer renderer(320, 240);
  const Image img = renderer.draw(s.position, s.radius, colors, cam);
  writePng("render_test.png", img);
  const Image back = readPng("render_test.png");
  CHECK(back.width == 320);
  CHECK(back.height == 240);
  CHECK(back.pixels == img.pixels);
  for (int k : {0, 1, 2}) {
    const Vec3 p = renderer.project(s.position[k], cam);
    const Rgba got = back.at(int(std::lround(p.x)), int(std::lround(p.y)));
    INFO("grain " << k << " at pixel (" << p.x << ", " << p.y << "): " << int(got[0]) << " " << int(got[1])
                  << " " << int(got[2]));
    CHECK(near(got, colors[k], centreShade(), 6));
  }
  CHECK(near(back.at(int(std::lround(renderer.project(s.position[2], cam).x)),
                     int(std::lround(renderer.project(s.position[2], cam).y))),
             kIsolatedPink, centreShade(), 6));
  // Nothing of the hidden grain shows: no green pixel anywhere, and A's disc is A's colour.
  bool green = false;
  for (int y = 0; y < back.height; ++y)
    for (int x = 0; x < back.width; ++x)
      green |= back.at(x, y)[1] > 200 && back.at(x, y)[0] < 50;
  CHECK_FALSE(green);
  // Silhouettes are discs: a pixel just inside the radius is lit, one at the corner of its square is not.
  const Vec3 pd = renderer.project(s.position[2], cam);
  const double rpx = r * renderer.pixelsPerMetre(cam);
  CHECK(back.at(int(pd.x + 0.8 * rpx), int(pd.y))[0] > 50);
  CHECK(back.at(int(pd.x + 0.85 * rpx), int(pd.y + 0.85 * rpx))[0] == 0);
}

TEST_CASE("contact numbers and velocity deviations match a brute-force count", "[render][observables]") {
  // A jittered lattice whose spacing straddles d + l_c, so that some neighbours are inside, some outside.
  const double d = 200e-6, lc = 100e-9;
  std::vector<Vec3> p, v;
  std::vector<double> rad;
  std::uint64_t state = 17;
  auto u = [&] {
    state = state * 6364136223846793005ull + 1442695040888963407ull;
    return double(state >> 11) / 9007199254740992.0;
  };
  for (int x = 0; x < 8; ++x)
    for (int y = 0; y < 8; ++y)
      for (int z = 0; z < 8; ++z) {
        p.push_back(Vec3{double(x), double(y), double(z)} * (d + 0.5 * lc) +
                    Vec3{u(), u(), u()} * (0.6 * lc) + Vec3{0, 0, -0.1});
        v.push_back(Vec3{u() - 0.5, u() - 0.5, u() - 0.5} * 0.01);
        rad.push_back(0.5 * d);
      }
  ObservableSettings settings;
  settings.contactRange = lc;
  const GrainObservables o = grainObservables(p, v, rad, settings);
  int mismatches = 0, contacts = 0, deviationMismatches = 0;
  for (std::size_t i = 0; i < p.size(); ++i) {
    int c = 0, n = 0;
    double sum = 0.0;
    for (std::size_t j = 0; j < p.size(); ++j) {
      if (i == j) continue;
      const double dist = norm(p[i] - p[j]);
      c += dist < rad[i] + rad[j] + lc;
      if (dist < 1.5 * d) {
        ++n;
        sum += norm2(v[j] - v[i]);
      }
    }
    contacts += c;
    mismatches += c != o.contactNumber[i];
    const double expected = n >= 3 ? std::sqrt(sum / n) : std::nan("");
    deviationMismatches += n >= 3 ? std::fabs(o.velocityDeviation[i] - expected) > 1e-12 * expected
                                  : !std::isnan(o.velocityDeviation[i]);
  }
  INFO(contacts << " contacts in total");
  CHECK(contacts > 500);
  CHECK(contacts < 6 * 512);  // not every neighbour: the test discriminates
  CHECK(mismatches == 0);
  CHECK(deviationMismatches == 0);
}

TEST_CASE("a rigidly moving cluster has no velocity deviation", "[observables]") {
  std::vector<Vec3> p, v;
  std::vector<double> rad;
  for (int x = 0; x < 4; ++x)
    for (int y = 0; y < 4; ++y)
      for (int z = 0; z < 4; ++z) {
        p.push_back(Vec3{double(x), double(y), double(z)} * 200e-6);
        v.push_back(Vec3{0.1, -0.2, -1.5});
        rad.push_back(100e-6);
      }
  const GrainObservables o = grainObservables(p, v, rad, ObservableSettings{});
  for (double dv : o.velocityDeviation)
    if (!std::isnan(dv)) CHECK(dv == 0.0);
}

TEST_CASE("the co-moving camera follows a slab falling from the aperture at v_z0", "[render]") {
  const double g = 9.81, vz0 = 0.1, t0 = 0.05;
  RenderDesc desc;
  desc.comoving = true;
  desc.comovingVz0 = vz0;
  desc.camera.target = {0, 0, -1e-3};
  desc.width = desc.height = 64;
  RenderView view(desc, "comoving_frames", 100e-9, g);
  for (double t : {0.0, 0.05, 0.06, 0.1, 0.2}) {
    const double tau = std::max(0.0, t - t0);
    const Camera c = view.cameraAt(t, t0);
    CHECK(c.target.z == Approx(-1e-3 - (vz0 * tau + 0.5 * g * tau * tau)).epsilon(1e-12));
  }
  // The paper's Fig. 1 frames: the slab at 0.7, 1.9 and 3.6 cm.
  for (double depth : {0.007, 0.019, 0.036})
    CHECK(comovingDepth(comovingTime(depth, t0, vz0, g), t0, vz0, g) == Approx(depth).epsilon(1e-12));
}

TEST_CASE("a view's frames fall on the multiples of its every counted from t = 0", "[render]") {
  // States every 20 us and frames every 30 us: the first state on or after 0, 30, 60, 90 us, then the last.
  // Counted from the last frame instead, the intervals would add up (0, 40, 80 us).
  RenderDesc desc;
  desc.every = 3e-5;
  desc.width = desc.height = 16;
  auto drawnTimes = [&](const std::vector<double>& times, const std::string& dir) {
    RenderView view(desc, dir, 100e-9, 9.81);
    std::vector<double> drawn;
    for (std::size_t k = 0; k < times.size(); ++k)
      if (view.due(times[k], std::nan(""), k + 1 == times.size())) {
        Snapshot s;
        s.time = times[k];
        view.render(s, std::nan(""));
        drawn.push_back(times[k]);
      }
    view.finish();
    return drawn;
  };
  const std::vector<double> t = {0.0, 2e-5, 4e-5, 6e-5, 8e-5, 1e-4, 1.2e-4};
  CHECK(drawnTimes(t, "grid_frames") == std::vector<double>{0.0, 4e-5, 6e-5, 1e-4, 1.2e-4});
  // Resumed at 60 us: its first state, then the same grid as the run straight through.
  CHECK(drawnTimes({6e-5, 8e-5, 1e-4, 1.2e-4}, "grid_frames_resumed") ==
        std::vector<double>{6e-5, 1e-4, 1.2e-4});
}

TEST_CASE("occlusion culling leaves the image unchanged and draws only what shows", "[render]") {
  // A dense random packing seen from the side: most grains are hidden behind the front ones.
  Snapshot s;
  std::uint64_t state = 3;
  auto u = [&] {
    state = state * 6364136223846793005ull + 1442695040888963407ull;
    return double(state >> 11) / 9007199254740992.0;
  };
  for (int k = 0; k < 3000; ++k) {
    const int x = k % 15, y = (k / 15) % 15, z = k / 225;
    s.position.push_back(Vec3{x * 200.5e-6, y * 200.5e-6, z * 200.5e-6 - 0.2} + Vec3{u(), u(), u()} * 20e-6);
    s.velocity.push_back(Vec3{u(), u(), u()} * 0.01);
    s.radius.push_back(100e-6);
    s.id.push_back(std::uint64_t(k));
  }
  RenderDesc desc;
  desc.width = 300, desc.height = 300;
  desc.colorbar = desc.scalebar = false;
  desc.camera.target = {1.5e-3, 1.5e-3, -0.2 + 1.4e-3};
  desc.camera.width = desc.camera.height = 3.6e-3;
  RenderDesc plain = desc;
  plain.cull = false;
  RenderView culled(desc, "cull_on", 100e-9, 9.81), full(plain, "cull_off", 100e-9, 9.81);
  const Image a = culled.renderNow(s, 0.0, "cull_on/frame.png"),
              b = full.renderNow(s, 0.0, "cull_off/frame.png");
  std::size_t differ = 0;
  for (std::size_t k = 0; k < a.pixels.size(); k += 4)
    differ += a.pixels[k] != b.pixels[k] || a.pixels[k + 1] != b.pixels[k + 1] ||
              a.pixels[k + 2] != b.pixels[k + 2];
  INFO(culled.lastDrawnGrains() << " of 3000 grains drawn after culling; " << differ << " pixels differ");
  CHECK(culled.lastDrawnGrains() < 2000);
  CHECK(differ == 0);
}

TEST_CASE("graindrop movie encodes frames with ffmpeg and says clearly when ffmpeg is missing",
          "[render][cli]") {
  std::filesystem::create_directories("movie_frames");
  for (int k = 0; k < 3; ++k) {
    char name[64];
    std::snprintf(name, sizeof name, "movie_frames/frame_%06d.png", k);
    writePng(name, Image(64, 48, Rgba{std::uint8_t(80 * k), 40, 200, 255}));
  }
  const std::string movie = std::string(GRAINDROP_BINARY) + " movie movie_frames --fps 5";
  const int missing = std::system(("env PATH=/nonexistent " + movie + " 2> movie_missing.err").c_str());
  CHECK(WEXITSTATUS(missing) == 1);
  std::ifstream err("movie_missing.err");
  const std::string text((std::istreambuf_iterator<char>(err)), std::istreambuf_iterator<char>());
  CHECK(text.find("ffmpeg program is not installed") != std::string::npos);
  if (std::system("command -v ffmpeg > /dev/null") == 0) {
    REQUIRE(std::system((movie + " 2> /dev/null").c_str()) == 0);
    CHECK(std::filesystem::file_size("movie_frames.mp4") > 100);
  }
}

TEST_CASE("graindrop render draws a view's frames from a trajectory, and names a bad row's file and line",
          "[render][cli]") {
  std::ofstream("render_cli.toml") << R"([simulation]
duration = 1e-4
dt = 2e-7
[material]
diameter = 200e-6
[[grains]]
position = [0.0, 0.0, 0.0]
[[grains]]
position = [0.0, 0.0, 3e-4]
velocity = [0.0, 0.0, -1.0]
[output]
every = 2e-5
trajectory = true
[[render]]
name = "v"
size = [64, 64]
every = 2e-5
)";
  REQUIRE(gd::test::graindrop("run render_cli.toml --quiet --out render_cli_run") == 0);
  std::filesystem::remove_all("render_cli_frames");
  REQUIRE(gd::test::graindrop("render render_cli.toml --from render_cli_run/trajectory.csv --out "
                              "render_cli_frames 2> /dev/null") == 0);
  // The trajectory's six frames (t = 0, 20, ..., 100 us), one image each.
  std::size_t images = 0;
  for (const auto& f : std::filesystem::directory_iterator("render_cli_frames/v"))
    images += f.path().extension() == ".png" ? 1 : 0;
  CHECK(images == 6);
  // A view the scene does not have, a negative opening time, a file that is no checkpoint: usage errors and
  // bad input, each said.
  CHECK(gd::test::graindrop("render render_cli.toml --from render_cli_run/trajectory.csv --view w --out "
                            "render_cli_frames 2> render_cli.err") == 2);
  CHECK(gd::test::slurpFile("render_cli.err").find("has no [[render]] view named 'w' (its views: v)") !=
        std::string::npos);
  CHECK(gd::test::graindrop("render render_cli.toml --from render_cli_run/trajectory.csv --opened -1 --out "
                            "render_cli_frames 2> render_cli.err") == 2);
  CHECK(
      gd::test::graindrop("render render_cli.toml --from render_cli_run/summary.json --out render_cli_frames "
                          "2> render_cli.err") == 1);
  CHECK(gd::test::slurpFile("render_cli.err").find("summary.json: not a graindrop checkpoint") !=
        std::string::npos);
  // Cut off in its sixth line: the error names the file and that line.
  const std::string text = gd::test::slurpFile("render_cli_run/trajectory.csv");
  std::size_t cut = 0;
  for (int k = 0; k < 5; ++k)
    cut = text.find('\n', cut) + 1;
  std::ofstream("render_cli_cut.csv") << text.substr(0, cut + 20);
  CHECK(gd::test::graindrop("render render_cli.toml --from render_cli_cut.csv --out render_cli_frames 2> "
                            "render_cli.err") == 1);
  const std::string err = gd::test::slurpFile("render_cli.err");
  INFO(err);
  CHECK(err.find("render_cli_cut.csv:6: expected a finite number in column") != std::string::npos);
}

TEST_CASE("graindrop render draws a default view, fitted to the grains, for a scene without [[render]]",
          "[render][cli]") {
  // Two grains of 200 um, 1 mm apart across and 2 mm apart in height, seen along +y: their box is 1.2 x 2.2
  // mm with the grains' own extent, in a square window 1.1 x 2 mm + 4 r = 2.6 mm wide on 1024 pixels.
  std::ofstream("render_default.toml") << R"([simulation]
duration = 1e-4
dt = 2e-7
gravity = [0.0, 0.0, 0.0]
[material]
diameter = 200e-6
[[grains]]
position = [0.0, 0.0, 0.0]
[[grains]]
position = [1e-3, 0.0, 2e-3]
[output]
every = 2e-5
trajectory = true
)";
  REQUIRE(gd::test::graindrop("run render_default.toml --quiet --out render_default_run") == 0);
  std::filesystem::remove_all("render_default_frames");
  REQUIRE(gd::test::graindrop("render render_default.toml --from render_default_run/trajectory.csv --out "
                              "render_default_frames 2> render_default.err") == 0);
  CHECK(gd::test::slurpFile("render_default.err").find("drawing the default one, 'view'") !=
        std::string::npos);
  std::size_t images = 0;  // every frame of the trajectory: t = 0, 20, ..., 100 us
  for (const auto& f : std::filesystem::directory_iterator("render_default_frames/view"))
    images += f.path().extension() == ".png" ? 1 : 0;
  CHECK(images == 6);
  // The grains' pixels (away from the overlays: time at the top, scale bar at the bottom, colour bar on the
  // right) span the box of the two grains, centred in the image.
  const gd::Image im = gd::readPng("render_default_frames/view/frame_000000.png");
  REQUIRE(im.width == 1024);
  int x0 = im.width, x1 = -1, y0 = im.height, y1 = -1;
  for (int y = 40; y < 950; ++y)
    for (int x = 0; x < 850; ++x) {
      const gd::Rgba c = im.at(x, y);
      if (std::max({c[0], c[1], c[2]}) <= 30) continue;
      x0 = std::min(x0, x), x1 = std::max(x1, x), y0 = std::min(y0, y), y1 = std::max(y1, y);
    }
  const double pixel = 2.6e-3 / 1024.0;  // m
  CHECK(0.5 * (x0 + x1 + 1) == Approx(512.0).margin(3.0));
  CHECK(0.5 * (y0 + y1 + 1) == Approx(512.0).margin(3.0));
  CHECK((x1 - x0 + 1) * pixel == Approx(1.2e-3).margin(3.0 * pixel));
  CHECK((y1 - y0 + 1) * pixel == Approx(2.2e-3).margin(3.0 * pixel));
}
