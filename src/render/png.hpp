// PNG files with libpng: fast settings for image sequences (zlib level 1, no row filter), written under a
// temporary name and renamed.
#pragma once

#include <condition_variable>
#include <deque>
#include <mutex>
#include <string>
#include <thread>

#include "render/image.hpp"

namespace gd {

void writePng(const std::string& path, const Image& img, int compression = 1);
// Reads an RGBA (or RGB) PNG; throws on an invalid file. For tests and tools.
Image readPng(const std::string& path);

// Encodes frames on a background thread so that PNG compression overlaps the simulation; at most `depth`
// frames wait. The destructor (or flush) waits for every frame.
class PngWriter {
 public:
  explicit PngWriter(std::size_t depth = 2);
  ~PngWriter();
  void write(std::string path, Image img);
  void flush();
  double encodeSeconds() const { return encodeSeconds_; }

 private:
  void loop();
  std::mutex mutex_;
  std::condition_variable changed_;
  std::deque<std::pair<std::string, Image>> queue_;
  std::size_t depth_;
  bool stop_ = false, busy_ = false;
  double encodeSeconds_ = 0.0;
  std::string error_;
  std::thread thread_;
};

}  // namespace gd
