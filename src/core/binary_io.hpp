// Little binary streams for checkpoints: trivially copyable values and vectors, written as they are in
// memory (a checkpoint is read back by the same build on the same kind of machine), with a tag before each
// section so that a truncated or foreign file is refused with a clear message.
#pragma once

#include <cstdint>
#include <cstring>
#include <stdexcept>
#include <string>
#include <type_traits>
#include <vector>

namespace gd {

class BinaryWriter {
 public:
  template <class T>
  void put(const T& v) {
    static_assert(std::is_trivially_copyable_v<T>);
    const auto* p = reinterpret_cast<const char*>(&v);
    bytes_.insert(bytes_.end(), p, p + sizeof(T));
  }
  template <class T>
  void putVector(const std::vector<T>& v) {
    static_assert(std::is_trivially_copyable_v<T>);
    put<std::uint64_t>(v.size());
    const auto* p = reinterpret_cast<const char*>(v.data());
    bytes_.insert(bytes_.end(), p, p + v.size() * sizeof(T));
  }
  void putString(const std::string& s) {
    put<std::uint64_t>(s.size());
    bytes_.insert(bytes_.end(), s.begin(), s.end());
  }
  void tag(const char* name) { putString(name); }
  const std::vector<char>& bytes() const { return bytes_; }

 private:
  std::vector<char> bytes_;
};

class BinaryReader {
 public:
  BinaryReader(const char* data, std::size_t size, std::string source)
      : p_(data), end_(data + size), source_(std::move(source)) {}
  template <class T>
  T get() {
    static_assert(std::is_trivially_copyable_v<T>);
    need(sizeof(T));
    T v;
    std::memcpy(&v, p_, sizeof(T));
    p_ += sizeof(T);
    return v;
  }
  template <class T>
  void getVector(std::vector<T>& v) {
    const auto n = get<std::uint64_t>();
    need(n * sizeof(T));
    v.resize(n);
    if (n) std::memcpy(v.data(), p_, n * sizeof(T));
    p_ += n * sizeof(T);
  }
  std::string getString() {
    const auto n = get<std::uint64_t>();
    need(n);
    std::string s(p_, p_ + n);
    p_ += n;
    return s;
  }
  bool atEnd() const { return p_ == end_; }
  void expect(const char* name) {
    const std::string got = getString();
    if (got != name) fail("expected section '" + std::string(name) + "', found '" + got + "'");
  }
  [[noreturn]] void fail(const std::string& why) const {
    throw std::runtime_error(source_ + ": bad checkpoint: " + why);
  }

 private:
  void need(std::size_t n) const {
    if (std::size_t(end_ - p_) < n) fail("the file ends early (truncated?)");
  }
  const char* p_;
  const char* end_;
  std::string source_;
};

}  // namespace gd
