#include "collision/stl.hpp"

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <cstdlib>
#include <cstring>
#include <fstream>
#include <map>
#include <sstream>
#include <stdexcept>
#include <tuple>

namespace gd {

void TriangleMesh::computeNormals() {
  normals.resize(triangles.size());
  for (std::size_t t = 0; t < triangles.size(); ++t) {
    const Vec3& a = vertices[triangles[t][0]];
    const Vec3 n = cross(vertices[triangles[t][1]] - a, vertices[triangles[t][2]] - a);
    const double l = norm(n);
    normals[t] = l > 0.0 ? n * (1.0 / l) : Vec3{0, 0, 1};
  }
}

namespace {

// Shares vertices that are bit-identical, so that edges shared by triangles are recognised.
struct VertexPool {
  std::map<std::tuple<double, double, double>, std::uint32_t> index;
  TriangleMesh& mesh;
  std::uint32_t add(const Vec3& v) {
    auto [it, inserted] = index.emplace(std::make_tuple(v.x, v.y, v.z), std::uint32_t(mesh.vertices.size()));
    if (inserted) mesh.vertices.push_back(v);
    return it->second;
  }
};

}  // namespace

std::shared_ptr<TriangleMesh> loadStl(const std::string& path, double scale, const Vec3& offset) {
  std::ifstream in(path, std::ios::binary);
  if (!in) throw std::runtime_error(path + ": cannot open STL file");
  std::string bytes((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  auto mesh = std::make_shared<TriangleMesh>();
  VertexPool pool{{}, *mesh};
  std::size_t facet = 0;  // counted from 1 as read, for errors
  auto vertex = [&](double x, double y, double z) {
    if (!std::isfinite(x) || !std::isfinite(y) || !std::isfinite(z))
      throw std::runtime_error(path + ": facet " + std::to_string(facet) +
                               " has a corner that is not a finite number");
    return pool.add(Vec3{x, y, z} * scale + offset);
  };

  bool binary = false;
  if (bytes.size() >= 84) {
    std::uint32_t count;
    std::memcpy(&count, bytes.data() + 80, 4);
    binary = bytes.size() == 84 + std::size_t(count) * 50;
  }
  if (binary) {
    std::uint32_t count;
    std::memcpy(&count, bytes.data() + 80, 4);
    for (std::uint32_t t = 0; t < count; ++t) {
      facet = t + 1;
      const char* p = bytes.data() + 84 + std::size_t(t) * 50 + 12;  // skip the stored normal
      std::array<std::uint32_t, 3> tri;
      for (int k = 0; k < 3; ++k) {
        float c[3];
        std::memcpy(c, p + 12 * k, 12);
        tri[k] = vertex(c[0], c[1], c[2]);
      }
      mesh->triangles.push_back(tri);
    }
  } else {
    std::istringstream text(bytes);
    std::string word;
    std::array<std::uint32_t, 3> tri{};
    int corner = 0;
    // "path:line: facet N: ", the line of the word read last, for errors.
    auto where = [&] {
      const std::streamoff at = text.eof() ? std::streamoff(bytes.size()) : std::streamoff(text.tellg());
      const auto line = 1 + std::count(bytes.begin(), bytes.begin() + at, '\n');
      return path + ":" + std::to_string(line) + ": facet " + std::to_string(facet) + ": ";
    };
    // A coordinate as strtod reads it, the whole word (so that nan and inf reach vertex's finite check).
    auto coordinate = [&] {
      std::string w;
      if (!(text >> w)) throw std::runtime_error(where() + "vertex with fewer than three coordinates");
      char* end = nullptr;
      const double v = std::strtod(w.c_str(), &end);
      if (end == w.c_str() || *end != '\0')
        throw std::runtime_error(where() + "vertex coordinate '" + w + "' is not a number");
      return v;
    };
    while (text >> word) {
      if (word == "facet") ++facet;
      if (word == "vertex") {
        const double x = coordinate(), y = coordinate(), z = coordinate();
        if (corner < 3) tri[corner] = vertex(x, y, z);
        ++corner;
      } else if (word == "endloop") {
        if (corner != 3) throw std::runtime_error(where() + "a facet needs exactly three vertices");
        mesh->triangles.push_back(tri);
        corner = 0;
      }
    }
  }
  // Facets of no area (collinear or repeated corners, common in exported files) add no surface, but their
  // normal would be arbitrary: dropped. "No area": the triangle's height below 1e-6 of its longest edge,
  // a margin above the rounding of a binary file's float corners.
  auto flat = [&](const std::array<std::uint32_t, 3>& t) {
    const Vec3 &a = mesh->vertices[t[0]], &b = mesh->vertices[t[1]], &c = mesh->vertices[t[2]];
    const double longest2 = std::max({norm2(b - a), norm2(c - b), norm2(a - c)});
    const double twiceArea = norm(cross(b - a, c - a));
    return !(twiceArea > 1e-6 * longest2);  // height = twiceArea / longest
  };
  mesh->triangles.erase(std::remove_if(mesh->triangles.begin(), mesh->triangles.end(), flat),
                        mesh->triangles.end());
  if (mesh->triangles.empty()) throw std::runtime_error(path + ": no triangles with an area in STL file");
  mesh->computeNormals();
  return mesh;
}

}  // namespace gd
