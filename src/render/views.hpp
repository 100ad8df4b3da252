// Views of a run: the [[render]] sections of a scene. Each view colours grains by an observable (contact
// number, local velocity deviation, speed or id), frames them with a fixed or co-moving camera, draws a
// colour bar and a scale bar, and writes PNG frames (renders/<scene>/<view>/frame_NNNNNN.png) on a background
// thread.
#pragma once

#include <cmath>
#include <limits>
#include <memory>
#include <string>
#include <vector>

#include "analysis/observables.hpp"
#include "core/grains.hpp"
#include "render/png.hpp"
#include "render/renderer.hpp"

namespace gd {

enum class ColorMode { ContactNumber, VelocityDeviation, Speed, Id };

struct RenderDesc {
  std::string name = "view";
  ColorMode color = ColorMode::ContactNumber;
  int width = 1024, height = 1024;
  double every = 0.0;        // s between frames; 0: first and last only
  Camera camera;             // the window at t = 0 (co-moving views then follow the slab)
  bool comoving = false;     // follow a slab leaving the aperture at vz0 and falling freely
  double comovingVz0 = 0.1;  // m/s, downward speed of the slab at the aperture
  double comovingStart = std::numeric_limits<double>::quiet_NaN();  // s; NaN: when the hopper opens
  std::vector<double> depths;             // co-moving: only frames when the slab is at these depths (m)
  double rangeMin = 0.0, rangeMax = 0.0;  // colour range; max <= min: automatic
  bool logScale = false;
  bool colorbar = true, scalebar = true;
  bool movie = false;  // encode the frames to MP4 at the end of the run
  bool cull = true;    // skip grains that cannot show (the image is the same)
  double fps = 25.0;
  long line = 0;
};

// What a frame shows.
struct Snapshot {
  double time = 0.0;
  std::vector<Vec3> position, velocity;
  std::vector<double> radius;
  std::vector<GrainId> id;
  static Snapshot of(const Grains& g, double time);
};

// Depth below the aperture (m, positive down) of a slab that left it at t0 with speed vz0 and falls freely:
// vz0 (t - t0) + g (t - t0)^2 / 2 (zero before t0).
inline double comovingDepth(double t, double t0, double vz0, double g) {
  const double tau = t - t0;
  return tau > 0.0 ? vz0 * tau + 0.5 * g * tau * tau : 0.0;
}
// The time at which that slab reaches `depth`.
inline double comovingTime(double depth, double t0, double vz0, double g) {
  return t0 + (std::sqrt(vz0 * vz0 + 2.0 * g * depth) - vz0) / g;
}

// Per-grain colours of a snapshot for a view (also used by tests). `o` must hold the observables.
std::vector<Rgba> grainColors(const RenderDesc& view, const Snapshot& s, const GrainObservables& o,
                              double& lo, double& hi);

class RenderView {
 public:
  // `contactRange`: l_c, for the contact number; `gravity`: |g| for co-moving cameras.
  RenderView(const RenderDesc& desc, std::string directory, double contactRange, double gravity);
  ~RenderView();
  const RenderDesc& desc() const { return desc_; }
  // Whether a frame is due at time t (its every, or the slab at one of its depths); `apertureOpened` gives
  // t0 for co-moving views without comovingStart (NaN: not yet). `last`: the final state of the run.
  bool due(double t, double apertureOpened, bool last) const;
  // Renders the next frame of the sequence (frame_NNNNNN.png, written on the background thread).
  void render(const Snapshot& s, double apertureOpened);
  // Renders one frame now to `path` (blocking write); returns the image.
  Image renderNow(const Snapshot& s, double apertureOpened, const std::string& path);
  void finish();  // waits for pending PNGs, encodes the movie if asked
  std::size_t frames() const { return frame_; }
  double drawSeconds() const { return drawSeconds_; }
  std::size_t lastDrawnGrains() const { return drawn_; }  // after occlusion culling
  double pngSeconds() const;
  Camera cameraAt(double t, double apertureOpened) const;

 private:
  Image compose(const Snapshot& s, double apertureOpened);
  RenderDesc desc_;
  std::string directory_;
  double contactRange_, gravity_;
  std::unique_ptr<SphereRenderer> renderer_;
  PngWriter png_;
  std::size_t frame_ = 0;
  double lastTime_ = -std::numeric_limits<double>::infinity();
  std::size_t nextDepth_ = 0;
  double drawSeconds_ = 0.0;
  std::size_t drawn_ = 0;
};

// Encodes DIR/frame_%06d.png to `output` (MP4, H.264) with the ffmpeg program, started without a shell.
// Throws with a clear message when ffmpeg is missing or fails.
void encodeMovie(const std::string& directory, const std::string& output, double fps);

}  // namespace gd
