// Checkpoint files: the World's whole state and the hopper controller's, resumed bit for bit.
#pragma once

#include <string>

#include "scene/hopper.hpp"
#include "solver/world.hpp"

namespace gd {

// Writes atomically (temporary name, then rename).
void writeCheckpoint(const std::string& path, const World& world, const HopperController* hopper);
// Into a world built from the scene without its grains (and a hopper controller if the scene has one).
void readCheckpoint(const std::string& path, World& world, HopperController* hopper);
// The grains a checkpoint holds and its walls' states (World::readStart), read without a world; throws
// std::runtime_error naming the file if it is none or is cut short before them.
World::SavedStart checkpointStart(const std::string& path);
// Why the file at `path` is not a graindrop checkpoint, naming it ("" if it opens as one): its opening tag,
// read alone.
std::string checkpointHeaderError(const std::string& path);

}  // namespace gd
