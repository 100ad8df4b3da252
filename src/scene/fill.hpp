// Block fills: lattices and random non-overlapping packings, reproducible from the scene's seed.
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include "core/random.hpp"
#include "scene/scene.hpp"

namespace gd {

// How far grains placed at the start would press into the walls there (those not removed at t = 0). A
// mesh's triangles are binned in a grid once, so that a query looks at the few near the grain.
class WallClearance {
 public:
  explicit WallClearance(const std::vector<WallDesc>& walls);  // keeps a reference to `walls`
  // The most a sphere (centre, radius r, m) presses into the walls, m (0 or less: clear of them all), and in
  // `which` the index of that wall.
  double overlap(const Vec3& centre, double r, std::size_t& which) const;

 private:
  struct MeshGrid {
    std::size_t wall = 0;
    Vec3 lo;
    double cell = 1.0;
    long n[3] = {1, 1, 1};
    std::vector<std::uint32_t> start, triangles;  // triangles of cell k: [start[k], start[k + 1])
  };
  const std::vector<WallDesc>& walls_;
  std::vector<MeshGrid> meshes_;
};

// Appends the grains of `fill` to `grains`. Random fills avoid every grain already in `grains`, and with
// clearOfWalls, lattices and random fills alike leave out grains that would touch a wall. Returns false with
// `why` set when the fill cannot be done (nothing fits, or too few random grains could be placed).
bool expandFill(const FillDesc& fill, std::uint64_t seed, int fillIndex, const WallClearance& walls,
                std::vector<GrainDesc>& grains, std::string& why);

// A grain pressing into a wall by at most this fraction of its radius touches it without a force worth the
// name (a lattice laid flush against a wall, to rounding).
constexpr double kWallTouchTolerance = 1e-9;

// Why a scene of `total` grains cannot run here ("" if it can): grain indices are 32-bit, and the engine
// needs about 1.8 KiB a grain in a dense packing (177 MB resident for the 60,300-grain dense bed, 287 MB for
// twice its height), so a count whose 1 KiB a grain exceeds the machine's memory is refused at once, rather
// than filled for hours or killed for its memory.
std::string grainLimit(double total);

// Finds a pair of overlapping grains among grains[firstNew, N) (unless amongNew is false) and between those
// and grains[0, firstNew). Returns true and the pair (a < b) if one exists. Over a grid of the centres' box:
// no all-pairs pass.
bool findOverlap(const std::vector<GrainDesc>& grains, std::size_t firstNew, std::size_t& a, std::size_t& b,
                 bool amongNew = true);

}  // namespace gd
