// Block fills: lattices and random non-overlapping packings, reproducible from the scene's seed.
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include "core/random.hpp"
#include "scene/scene.hpp"

namespace gd {

// Appends the grains of `fill` to `grains`. Random fills avoid every grain already in `grains`. Returns
// false with `why` set when the fill cannot be done (nothing fits, or too few random grains could be placed).
bool expandFill(const FillDesc& fill, std::uint64_t seed, int fillIndex, std::vector<GrainDesc>& grains,
                std::string& why);

// Finds a pair of overlapping grains among grains[firstNew, N) and between those and grains[0, firstNew).
// Returns true and the pair (a < b) if one exists. Over a grid of the centres' box: no all-pairs pass.
bool findOverlap(const std::vector<GrainDesc>& grains, std::size_t firstNew, std::size_t& a, std::size_t& b);

}  // namespace gd
