#include "render/png.hpp"

#include <png.h>

#include <chrono>
#include <cstdio>
#include <stdexcept>

namespace gd {

void writePng(const std::string& path, const Image& img, int compression) {
  const std::string tmp = path + ".tmp";
  std::FILE* f = std::fopen(tmp.c_str(), "wb");
  if (!f) throw std::runtime_error(tmp + ": cannot open for writing");
  png_structp png = png_create_write_struct(PNG_LIBPNG_VER_STRING, nullptr, nullptr, nullptr);
  png_infop info = png ? png_create_info_struct(png) : nullptr;
  if (!png || !info || setjmp(png_jmpbuf(png))) {
    png_destroy_write_struct(&png, &info);
    std::fclose(f);
    std::remove(tmp.c_str());
    throw std::runtime_error(path + ": PNG encoding failed");
  }
  png_init_io(png, f);
  png_set_compression_level(png, compression);
  png_set_filter(png, 0, PNG_FILTER_NONE);
  png_set_IHDR(png, info, png_uint_32(img.width), png_uint_32(img.height), 8, PNG_COLOR_TYPE_RGBA,
               PNG_INTERLACE_NONE, PNG_COMPRESSION_TYPE_DEFAULT, PNG_FILTER_TYPE_DEFAULT);
  png_write_info(png, info);
  for (int y = 0; y < img.height; ++y)
    png_write_row(png, const_cast<png_bytep>(img.pixels.data() + std::size_t(y) * img.width * 4));
  png_write_end(png, nullptr);
  png_destroy_write_struct(&png, &info);
  if (std::fclose(f) != 0 || std::rename(tmp.c_str(), path.c_str()) != 0) {
    std::remove(tmp.c_str());  // as AtomicFile::commit: a file that failed is not kept
    throw std::runtime_error(path + ": cannot write the file");
  }
}

Image readPng(const std::string& path) {
  png_image image{};
  image.version = PNG_IMAGE_VERSION;
  if (!png_image_begin_read_from_file(&image, path.c_str()))
    throw std::runtime_error(path + ": not a PNG file");
  image.format = PNG_FORMAT_RGBA;
  Image out(int(image.width), int(image.height));
  if (!png_image_finish_read(&image, nullptr, out.pixels.data(), 0, nullptr))
    throw std::runtime_error(path + ": cannot decode the PNG");
  return out;
}

PngWriter::PngWriter(std::size_t depth) : depth_(depth), thread_([this] { loop(); }) {}

PngWriter::~PngWriter() {
  {
    std::unique_lock<std::mutex> lock(mutex_);
    stop_ = true;
  }
  changed_.notify_all();
  thread_.join();
}

void PngWriter::write(std::string path, Image img) {
  std::unique_lock<std::mutex> lock(mutex_);
  changed_.wait(lock, [this] { return queue_.size() < depth_ || !error_.empty(); });
  if (!error_.empty()) throw std::runtime_error(error_);
  queue_.emplace_back(std::move(path), std::move(img));
  changed_.notify_all();
}

void PngWriter::flush() {
  std::unique_lock<std::mutex> lock(mutex_);
  changed_.wait(lock, [this] { return (queue_.empty() && !busy_) || !error_.empty(); });
  if (!error_.empty()) throw std::runtime_error(error_);
}

void PngWriter::loop() {
  for (;;) {
    std::pair<std::string, Image> job;
    {
      std::unique_lock<std::mutex> lock(mutex_);
      changed_.wait(lock, [this] { return stop_ || !queue_.empty(); });
      if (queue_.empty()) return;
      job = std::move(queue_.front());
      queue_.pop_front();
      busy_ = true;
    }
    const auto t0 = std::chrono::steady_clock::now();
    std::string error;
    try {
      writePng(job.first, job.second);
    } catch (const std::exception& e) {
      error = e.what();
    }
    std::unique_lock<std::mutex> lock(mutex_);
    encodeSeconds_ += std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    busy_ = false;
    if (!error.empty()) error_ = error;
    changed_.notify_all();
  }
}

}  // namespace gd
