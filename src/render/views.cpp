#include "render/views.hpp"

#include <spawn.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <cstdio>
#include <filesystem>
#include <sstream>
#include <stdexcept>

#include "render/colormap.hpp"

extern char** environ;

namespace gd {

namespace {

std::string formatNumber(double v) {
  char buf[32];
  std::snprintf(buf, sizeof buf, "%.3g", v);
  return buf;
}

// 1, 2 or 5 times a power of ten, close to `target`.
double niceLength(double target) {
  const double p = std::pow(10.0, std::floor(std::log10(target)));
  for (double m : {5.0, 2.0, 1.0})
    if (m * p <= target) return m * p;
  return p;
}

const char* colorTitle(ColorMode m) {
  switch (m) {
    case ColorMode::ContactNumber:
      return "C";
    case ColorMode::VelocityDeviation:
      return "dv m/s";
    case ColorMode::Speed:
      return "v m/s";
    case ColorMode::Id:
      return "id";
  }
  return "";
}

void drawColorbar(Image& img, const RenderDesc& view, double lo, double hi) {
  const int scale = img.height >= 512 ? 2 : 1;
  const int barW = 14 * scale, barH = img.height * 6 / 10, x0 = img.width - barW - 50 * scale,
            y0 = (img.height - barH) / 2;
  const Rgba white{255, 255, 255, 255};
  drawText(img, x0, y0 - 12 * scale, colorTitle(view.color), white, scale);
  if (view.color == ColorMode::ContactNumber) {
    const int box = barH / 7;
    for (int c = 0; c <= 6; ++c) {
      const int y = y0 + (6 - c) * box;
      img.fillRect(x0, y, barW, box - scale, contactNumberColor(c));
      drawText(img, x0 + barW + 4 * scale, y + box / 2 - 4 * scale, c == 6 ? ">=6" : std::to_string(c), white,
               scale);
    }
    return;
  }
  if (view.color == ColorMode::Id) return;
  for (int y = 0; y < barH; ++y)
    img.fillRect(x0, y0 + y, barW, 1, viridis(1.0 - double(y) / (barH - 1)));
  for (int k = 0; k <= 2; ++k) {
    const double u = k / 2.0;
    const double v = view.logScale ? lo * std::pow(hi / lo, u) : lo + u * (hi - lo);
    const int y = y0 + int((1.0 - u) * (barH - 1));
    img.fillRect(x0 + barW, y, 3 * scale, scale, white);
    drawText(img, x0 + barW + 5 * scale, y - 3 * scale, formatNumber(v), white, scale);
  }
}

void drawScalebar(Image& img, double pixelsPerMetre) {
  const int scale = img.height >= 512 ? 2 : 1;
  const double targetM = 0.2 * img.width / pixelsPerMetre;
  const double length = niceLength(targetM);
  const int px = std::max(1, int(std::lround(length * pixelsPerMetre)));
  const int x0 = 16 * scale, y0 = img.height - 20 * scale;
  const Rgba white{255, 255, 255, 255};
  img.fillRect(x0, y0, px, 3 * scale, white);
  drawText(img, x0, y0 - 11 * scale, formatNumber(length * 1e3) + " mm", white, scale);
}

// Occlusion culling with a depth-only pass over pixel centres (where the rasteriser samples): each pixel
// keeps the smallest centre depth of the discs that contain it, an upper bound of the nearest surface there.
// A grain whose every pixel holds a depth smaller than its own nearest point (centre depth - r) cannot show:
// it is not drawn. Conservative, so the image is the same; a dense bed seen from outside draws only its
// outer layer. `projected`: pixel x, y and view depth (m).
std::vector<char> unoccluded(const std::vector<Vec3>& projected, const std::vector<double>& radiusPx,
                             const std::vector<double>& radius, int width, int height) {
  const std::size_t n = projected.size();
  std::vector<char> keep(n, 1);
  std::vector<float> nearest(std::size_t(width) * height, std::numeric_limits<float>::infinity());
  // Pixel rows [y0, y1] and, per row, columns [x0, x1] whose centres lie in the disc.
  auto forPixels = [&](const Vec3& p, double r, auto&& f) {
    const int y0 = std::max(0, int(std::ceil(p.y - r - 0.5))),
              y1 = std::min(height - 1, int(std::floor(p.y + r - 0.5)));
    for (int y = y0; y <= y1; ++y) {
      const double dy = y + 0.5 - p.y, h2 = r * r - dy * dy;
      if (h2 < 0) continue;
      const double h = std::sqrt(h2);
      const int x0 = std::max(0, int(std::ceil(p.x - h - 0.5))),
                x1 = std::min(width - 1, int(std::floor(p.x + h - 0.5)));
      if (!f(y, x0, x1)) return false;
    }
    return true;
  };
  for (std::size_t i = 0; i < n; ++i) {
    const float z = float(projected[i].z);
    forPixels(projected[i], radiusPx[i], [&](int y, int x0, int x1) {
      float* row = nearest.data() + std::size_t(y) * width;
      for (int x = x0; x <= x1; ++x)
        row[x] = std::min(row[x], z);
      return true;
    });
  }
  for (std::size_t i = 0; i < n; ++i) {
    if (radiusPx[i] < 1.0) continue;  // too small to be sure of its pixels: draw it
    // In float, rounded down: never hide what might show.
    const float front =
        std::nextafter(float(projected[i].z - radius[i]), -std::numeric_limits<float>::infinity());
    const bool hidden = forPixels(projected[i], radiusPx[i], [&](int y, int x0, int x1) {
      const float* row = nearest.data() + std::size_t(y) * width;
      for (int x = x0; x <= x1; ++x)
        if (!(row[x] < front)) return false;
      return true;
    });
    keep[i] = !hidden;
  }
  return keep;
}

}  // namespace

Snapshot Snapshot::of(const Grains& g, double time) {
  Snapshot s;
  s.time = time;
  s.position = g.position;
  s.velocity = g.velocity;
  s.radius = g.radius;
  s.id = g.id;
  return s;
}

std::vector<Rgba> grainColors(const RenderDesc& view, const Snapshot& s, const GrainObservables& o,
                              double& lo, double& hi) {
  const std::size_t n = s.position.size();
  std::vector<Rgba> colors(n);
  if (view.color == ColorMode::ContactNumber) {
    for (std::size_t i = 0; i < n; ++i)
      colors[i] = contactNumberColor(o.contactNumber[i]);
    lo = 0, hi = 6;
    return colors;
  }
  if (view.color == ColorMode::Id) {
    for (std::size_t i = 0; i < n; ++i) {
      std::uint64_t h = s.id[i] * 0x9E3779B97F4A7C15ull;
      h ^= h >> 29;
      colors[i] = {std::uint8_t(80 + (h & 0x7F)), std::uint8_t(80 + ((h >> 8) & 0x7F)),
                   std::uint8_t(80 + ((h >> 16) & 0x7F)), 255};
    }
    lo = hi = 0;
    return colors;
  }
  const std::vector<double>& value = view.color == ColorMode::Speed ? o.speed : o.velocityDeviation;
  lo = view.rangeMin, hi = view.rangeMax;
  if (!(hi > lo)) {
    lo = std::numeric_limits<double>::infinity(), hi = 0.0;
    for (double v : value)
      if (std::isfinite(v) && (!view.logScale || v > 0.0)) lo = std::min(lo, v), hi = std::max(hi, v);
    if (!view.logScale) lo = 0.0;
    if (!(hi > lo)) hi = lo + (lo > 0 ? lo : 1e-6);
  }
  for (std::size_t i = 0; i < n; ++i) {
    if (o.contactNumber[i] == 0 && view.color == ColorMode::VelocityDeviation)
      colors[i] = kIsolatedPink;  // isolated grains are pink, as in the paper's figures
    else if (!std::isfinite(value[i]))
      colors[i] = kExcludedGrey;  // fewer than 3 neighbours within 1.5 d: excluded
    else
      colors[i] = viridis(scalePosition(value[i], lo, hi, view.logScale));
  }
  return colors;
}

RenderView::RenderView(const RenderDesc& desc, std::string directory, double contactRange, double gravity)
    : desc_(desc), directory_(std::move(directory)), contactRange_(contactRange), gravity_(gravity) {
  std::filesystem::create_directories(directory_);
  renderer_ = std::make_unique<SphereRenderer>(desc_.width, desc_.height);
}

RenderView::~RenderView() {
  try {
    png_.flush();
  } catch (...) {
  }
}

double RenderView::pngSeconds() const {
  return png_.encodeSeconds();
}

Camera RenderView::cameraAt(double t, double apertureOpened) const {
  Camera c = desc_.camera;
  if (desc_.comoving) {
    const double t0 = std::isnan(desc_.comovingStart) ? apertureOpened : desc_.comovingStart;
    if (!std::isnan(t0)) c.target.z -= comovingDepth(t, t0, desc_.comovingVz0, gravity_);
  }
  return c;
}

Image RenderView::compose(const Snapshot& s, double apertureOpened) {
  const auto start = std::chrono::steady_clock::now();
  const Camera cam = cameraAt(s.time, apertureOpened);
  // Grains in view, with a margin of a few diameters so that contact numbers at the edges are right.
  double rmax = 0.0;
  for (double r : s.radius)
    rmax = std::max(rmax, r);
  const double margin = 4.0 * rmax;
  const double ppm = renderer_->pixelsPerMetre(cam);
  Snapshot view;
  view.time = s.time;
  std::vector<Vec3> screen;  // pixel x, y and depth of the grains in view
  const std::vector<Vec3> projected = renderer_->project(s.position, cam);
  auto pixelsPerMetreAt = [&](double depth) {
    return cam.perspective ? ppm * cam.distance / std::max(depth, 1e-12) : ppm;
  };
  for (std::size_t i = 0; i < s.position.size(); ++i) {
    const Vec3& p = projected[i];
    const double m = margin * pixelsPerMetreAt(p.z);
    if (p.x < -m || p.y < -m || p.x > desc_.width + m || p.y > desc_.height + m ||
        (cam.perspective && p.z <= 0))
      continue;
    view.position.push_back(s.position[i]);
    view.velocity.push_back(s.velocity[i]);
    view.radius.push_back(s.radius[i]);
    view.id.push_back(s.id[i]);
    screen.push_back(p);
  }
  ObservableSettings settings;
  settings.contactRange = contactRange_;
  const GrainObservables o = grainObservables(view.position, view.velocity, view.radius, settings);
  double lo, hi;
  const std::vector<Rgba> colors = grainColors(desc_, view, o, lo, hi);
  // Draw only what can show.
  std::vector<double> radiusPx(screen.size());
  for (std::size_t i = 0; i < screen.size(); ++i)
    radiusPx[i] = view.radius[i] * pixelsPerMetreAt(screen[i].z);
  const std::vector<char> keep = desc_.cull
                                     ? unoccluded(screen, radiusPx, view.radius, desc_.width, desc_.height)
                                     : std::vector<char>(screen.size(), 1);
  std::vector<Vec3> drawPosition;
  std::vector<double> drawRadius;
  std::vector<Rgba> drawColor;
  for (std::size_t i = 0; i < keep.size(); ++i)
    if (keep[i]) {
      drawPosition.push_back(view.position[i]);
      drawRadius.push_back(view.radius[i]);
      drawColor.push_back(colors[i]);
    }
  drawn_ = drawPosition.size();
  Image img = renderer_->draw(drawPosition, drawRadius, drawColor, cam);
  if (desc_.colorbar) drawColorbar(img, desc_, lo, hi);
  if (desc_.scalebar) drawScalebar(img, ppm);
  drawText(img, 16, 16, "t = " + formatNumber(s.time * 1e3) + " ms", {255, 255, 255, 255},
           desc_.height >= 512 ? 2 : 1);
  drawSeconds_ += std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  return img;
}

Image RenderView::renderNow(const Snapshot& s, double apertureOpened, const std::string& path) {
  Image img = compose(s, apertureOpened);
  writePng(path, img);
  return img;
}

bool RenderView::due(double t, double apertureOpened, bool last) const {
  if (desc_.comoving && !desc_.depths.empty()) {
    const double t0 = std::isnan(desc_.comovingStart) ? apertureOpened : desc_.comovingStart;
    return !std::isnan(t0) && nextDepth_ < desc_.depths.size() &&
           t >= comovingTime(desc_.depths[nextDepth_], t0, desc_.comovingVz0, gravity_);
  }
  if (last || frame_ == 0) return true;
  if (!(desc_.every > 0.0)) return false;
  // Frames at the first time on or after each multiple of `every` counted from t = 0, as the outputs: no
  // drift when every is not a whole number of steps (or of a trajectory's rows), and a resumed run's frames
  // where a run straight through has them. The tolerances absorb the rounding of t = steps dt.
  const double next = (std::floor(lastTime_ / desc_.every + 1e-6) + 1.0) * desc_.every;
  return t >= next * (1.0 - 1e-9);
}

void RenderView::render(const Snapshot& s, double apertureOpened) {
  if (desc_.comoving && !desc_.depths.empty()) ++nextDepth_;
  lastTime_ = s.time;
  char name[32];
  std::snprintf(name, sizeof name, "frame_%06zu.png", frame_++);
  png_.write(directory_ + "/" + name, compose(s, apertureOpened));
}

void RenderView::finish() {
  png_.flush();
  if (desc_.movie && frame_ > 1) encodeMovie(directory_, directory_ + ".mp4", desc_.fps);
}

void encodeMovie(const std::string& directory, const std::string& output, double fps) {
  // Find the program on PATH first, for a clear error.
  std::string program;
  if (const char* path = std::getenv("PATH")) {
    std::stringstream dirs(path);
    for (std::string d; std::getline(dirs, d, ':');)
      if (!d.empty() && access((d + "/ffmpeg").c_str(), X_OK) == 0) {
        program = d + "/ffmpeg";
        break;
      }
  }
  if (program.empty())
    throw std::runtime_error("cannot encode " + output +
                             ": the ffmpeg program is not installed (Debian package ffmpeg)");
  if (!std::filesystem::exists(directory + "/frame_000000.png"))
    throw std::runtime_error("cannot encode " + output + ": no frames (frame_000000.png ...) in " +
                             directory);
  const std::string tmp = output + ".tmp.mp4", rate = formatNumber(fps),
                    pattern = directory + "/frame_%06d.png";
  std::vector<std::string> args = {program,      "-y",
                                   "-loglevel",  "error",
                                   "-framerate", rate,
                                   "-i",         pattern,
                                   "-c:v",       "libx264",
                                   "-pix_fmt",   "yuv420p",
                                   "-vf",        "pad=ceil(iw/2)*2:ceil(ih/2)*2",
                                   "-movflags",  "+faststart",
                                   tmp};
  std::vector<char*> argv;
  for (auto& a : args)
    argv.push_back(a.data());
  argv.push_back(nullptr);
  pid_t pid;
  if (posix_spawn(&pid, program.c_str(), nullptr, nullptr, argv.data(), environ) != 0)
    throw std::runtime_error("cannot start " + program);
  int status = 0;
  waitpid(pid, &status, 0);
  if (!WIFEXITED(status) || WEXITSTATUS(status) != 0) {
    std::remove(tmp.c_str());
    throw std::runtime_error("ffmpeg failed to encode " + output + " (exit status " +
                             std::to_string(WIFEXITED(status) ? WEXITSTATUS(status) : -1) + ")");
  }
  std::filesystem::rename(tmp, output);
}

}  // namespace gd
