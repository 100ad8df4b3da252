#include "io/checkpoint.hpp"

#include <fstream>
#include <iterator>
#include <stdexcept>

#include "core/binary_io.hpp"
#include "io/output.hpp"

namespace gd {

namespace {
constexpr const char* kCheckpointMagic = "graindrop checkpoint 1";

}  // namespace

void writeCheckpoint(const std::string& path, const World& world, const HopperController* hopper) {
  BinaryWriter out;
  out.tag(kCheckpointMagic);
  world.save(out);
  out.put<bool>(hopper != nullptr);
  if (hopper) hopper->save(out);
  writeFileAtomically(path, std::string(out.bytes().begin(), out.bytes().end()));
}

void readCheckpoint(const std::string& path, World& world, HopperController* hopper) {
  std::ifstream in(path, std::ios::binary);
  if (!in) throw std::runtime_error(path + ": cannot open checkpoint");
  const std::string bytes((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  BinaryReader r(bytes.data(), bytes.size(), path);
  r.expect(kCheckpointMagic);
  world.load(r);
  const bool hadHopper = r.get<bool>();
  if (hadHopper != (hopper != nullptr))
    r.fail(hadHopper ? "it holds a hopper and the scene has none"
                     : "the scene has a hopper and the checkpoint none");
  if (hopper) hopper->load(r);
}

}  // namespace gd
