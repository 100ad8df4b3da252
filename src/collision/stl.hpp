// STL files (ASCII or binary) as triangle meshes for mesh walls.
#pragma once

#include <memory>
#include <string>

#include "collision/wall_geometry.hpp"

namespace gd {

// Reads `path`; coordinates are multiplied by `scale` (e.g. 1e-3 for a file in millimetres) and then
// translated by `offset`. Throws std::runtime_error naming the file on a malformed or empty file.
std::shared_ptr<TriangleMesh> loadStl(const std::string& path, double scale = 1.0, const Vec3& offset = {});

}  // namespace gd
