#include "io/checkpoint.hpp"

#include <cstdint>
#include <cstring>
#include <fstream>
#include <iterator>
#include <stdexcept>

#include "core/binary_io.hpp"
#include "io/output.hpp"

namespace gd {

namespace {
constexpr const char* kCheckpointMagic = "graindrop checkpoint 1";

// A checkpoint opens with its tag's length (8 bytes) and the tag, "graindrop checkpoint <version>": any
// other file (a summary.json given by mistake, say) is said to be none, not a truncated one. `bytes`: the
// file's first bytes at least.
std::string headerError(const std::string& bytes) {
  const std::string family = "graindrop checkpoint";
  std::uint64_t tagLength = 0;
  if (bytes.size() >= 8) std::memcpy(&tagLength, bytes.data(), 8);
  if (bytes.size() < 8 + family.size() || tagLength < family.size() || tagLength > 64 ||
      bytes.compare(8, family.size(), family) != 0)
    return "not a graindrop checkpoint (a checkpoint.bin of `graindrop run` starts with '" +
           std::string(kCheckpointMagic) + "')";
  return "";
}

// The file's bytes, checked to open as a checkpoint; throws std::runtime_error naming it.
std::string checkpointBytes(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) throw std::runtime_error(path + ": cannot open checkpoint");
  std::string bytes((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  if (const std::string why = headerError(bytes); !why.empty()) throw std::runtime_error(path + ": " + why);
  return bytes;
}

}  // namespace

void writeCheckpoint(const std::string& path, const World& world, const HopperController* hopper) {
  BinaryWriter out;
  out.tag(kCheckpointMagic);
  world.save(out);
  out.put<bool>(hopper != nullptr);
  if (hopper) hopper->save(out);
  writeFileAtomically(path, std::string(out.bytes().begin(), out.bytes().end()));
}

World::SavedStart checkpointStart(const std::string& path) {
  const std::string bytes = checkpointBytes(path);
  BinaryReader r(bytes.data(), bytes.size(), path);
  r.expect(kCheckpointMagic);
  return World::readStart(r);
}

std::string checkpointHeaderError(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) return path + ": cannot open checkpoint";
  std::string head(8 + 64, '\0');
  in.read(head.data(), std::streamsize(head.size()));
  head.resize(std::size_t(in.gcount()));
  const std::string why = headerError(head);
  return why.empty() ? why : path + ": " + why;
}

void readCheckpoint(const std::string& path, World& world, HopperController* hopper) {
  const std::string bytes = checkpointBytes(path);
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
