// STL files (ASCII or binary) as triangle meshes for mesh walls.
#pragma once

#include <memory>
#include <string>

#include "collision/wall_geometry.hpp"

namespace gd {

// Reads `path`; coordinates are multiplied by `scale` (e.g. 1e-3 for a file in millimetres) and then
// translated by `offset`. Facets of no area (height below 1e-6 of the longest edge) are dropped. Throws
// std::runtime_error naming the file on a malformed file or one without a facet of some area.
std::shared_ptr<TriangleMesh> loadStl(const std::string& path, double scale = 1.0, const Vec3& offset = {});

}  // namespace gd
