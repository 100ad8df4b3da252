// Offscreen sphere rendering with OSMesa (OpenGL 4.5 core profile, llvmpipe) and the GLSL impostor shaders
// of shaders/: one instanced camera-facing quad per grain, ray-cast per pixel for exact silhouettes and
// depths. Positions are made relative to the camera target in double precision before they become floats.
#pragma once

#include <memory>
#include <string>
#include <vector>

#include "core/vec3.hpp"
#include "render/image.hpp"

namespace gd {

struct Camera {
  bool perspective = false;
  Vec3 target{0, 0, 0};     // m, centre of the view
  Vec3 direction{0, 1, 0};  // the camera looks along it
  Vec3 up{0, 0, 1};
  double width = 0.01, height = 0.01;  // orthographic window, m
  double fovY = 0.5;                   // perspective: vertical field of view, rad
  double distance = 0.05;              // perspective: eye = target - direction * distance, m
};

// Where the shaders are: $GRAINDROP_SHADERS, next to the binary (shaders/), the installed share directory,
// or the source tree. Throws when none holds them.
std::string findShaderDirectory();

class SphereRenderer {
 public:
  SphereRenderer(int width, int height, const std::string& shaderDirectory = findShaderDirectory());
  ~SphereRenderer();
  SphereRenderer(const SphereRenderer&) = delete;
  SphereRenderer& operator=(const SphereRenderer&) = delete;

  Image draw(const std::vector<Vec3>& centres, const std::vector<double>& radii,
             const std::vector<Rgba>& colors, const Camera& camera, Rgba background = {0, 0, 0, 255});
  // Pixel position (x right, y down, from the top-left corner) of a world point, and its view depth (m).
  Vec3 project(const Vec3& p, const Camera& camera) const;
  std::vector<Vec3> project(const std::vector<Vec3>& points, const Camera& camera) const;
  // Pixels per metre at the target (orthographic: everywhere).
  double pixelsPerMetre(const Camera& camera) const;
  int width() const { return width_; }
  int height() const { return height_; }

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
  int width_, height_;
};

}  // namespace gd
