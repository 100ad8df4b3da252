// Trajectory snapshots in HDF5, after the H5MD convention (h5md.nongnu.org), readable by h5py and ParaView:
//   /h5md                               version = [1, 1], author, creator
//   /particles/all/box                  dimension = 3, boundary = none
//   /particles/all/{position,velocity}  step [F], time [F] (s), value [F, N, 3] (m, m/s)
//   /particles/all/{id,radius}          step, time, value [F, N] (id -1 and radius 0 mark empty slots)
//   /parameters/graindrop               the run's physical parameters, as attributes
// The particle axis grows with the largest count seen (grains are inserted and removed during a hopper run).
// Datasets are chunked per frame and compressed (shuffle + deflate). The file is written under a temporary
// name and renamed when closed (also when a run stops on an error: the frames written so far are kept).
#pragma once

#include <cstdint>
#include <map>
#include <memory>
#include <string>
#include <vector>

#include "core/grains.hpp"

namespace gd {

struct H5mdFrame {
  std::uint64_t step = 0;
  double time = 0.0;
  std::vector<Vec3> position, velocity;
  std::vector<double> radius;
  std::vector<GrainId> id;
};

class H5mdWriter {
 public:
  H5mdWriter(const std::string& path, const std::map<std::string, double>& parameters);
  ~H5mdWriter();
  H5mdWriter(const H5mdWriter&) = delete;
  H5mdWriter& operator=(const H5mdWriter&) = delete;
  void append(std::uint64_t step, double time, const Grains& grains);
  void close();  // flushes and renames to the final name
  std::size_t frames() const { return frames_; }

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
  std::string path_;
  std::size_t frames_ = 0;
};

class H5mdReader {
 public:
  explicit H5mdReader(const std::string& path);
  ~H5mdReader();
  std::size_t frames() const;
  double time(std::size_t frame) const;
  H5mdFrame frame(std::size_t k) const;
  const std::map<std::string, double>& parameters() const { return parameters_; }

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
  std::map<std::string, double> parameters_;
};

}  // namespace gd
