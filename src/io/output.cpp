#include "io/output.hpp"

#include <algorithm>
#include <charconv>
#include <cmath>
#include <fstream>
#include <numeric>
#include <stdexcept>
#include <thread>

namespace gd {

AtomicFile::AtomicFile(std::string path) : path_(std::move(path)), temporary_(path_ + ".tmp") {
  file_ = std::fopen(temporary_.c_str(), "wb");
  if (!file_) throw std::runtime_error(temporary_ + ": cannot open for writing");
}

AtomicFile::~AtomicFile() {
  if (file_) {
    std::fclose(file_);
    std::remove(temporary_.c_str());
  }
}

void AtomicFile::check() const {
  if (file_ && std::ferror(file_)) throw std::runtime_error(path_ + ": cannot write the file");
}

void AtomicFile::commit() {
  if (!file_) return;
  // A write that failed earlier (a full disk) leaves the error flag set even where the last flush succeeds.
  const bool ok = std::fflush(file_) == 0 && std::ferror(file_) == 0;
  const bool closed = std::fclose(file_) == 0;
  file_ = nullptr;
  if (!ok || !closed || std::rename(temporary_.c_str(), path_.c_str()) != 0) {
    std::remove(temporary_.c_str());  // a file that failed is not kept, under either name
    throw std::runtime_error(path_ + ": cannot write the file");
  }
}

TrajectoryCsv::TrajectoryCsv(const std::string& path, int threads)
    : file_(path), threads_(std::max(1, threads)) {
  std::fputs("step,t,id,x,y,z,vx,vy,vz,wx,wy,wz\n", file_.handle());
}

namespace {

// 17 significant digits: std::to_chars in the general format with a precision writes what printf's "%.17g"
// writes in the C locale (the standard defines it so), byte for byte, in far less time
// (bench/output/results.md). Writes at most kDoubleChars characters.
constexpr std::size_t kDoubleChars = 24;  // "-1.2345678901234567e-308"
char* putDouble(char* p, double v) {
  return std::to_chars(p, p + kDoubleChars, v, std::chars_format::general, 17).ptr;
}

char* putInteger(char* p, std::uint64_t v) {
  return std::to_chars(p, p + 20, v).ptr;
}

// Grains per chunk of formatted rows, and a row's longest text: "step,t," (at most 20 + 24 + 2), the id
// (20), nine numbers with their commas and the newline.
constexpr std::size_t kChunkRows = 2048;
constexpr std::size_t kRowChars = 46 + 20 + 9 * (kDoubleChars + 1) + 1;

}  // namespace

const std::vector<std::uint32_t>& IdOrder::of(const Grains& g) {
  const std::size_t n = g.size();
  bool sorted = order_.size() == n;
  for (std::size_t k = 1; k < n && sorted; ++k)
    sorted = g.id[order_[k - 1]] < g.id[order_[k]];
  if (!sorted) {
    order_.resize(n);
    std::iota(order_.begin(), order_.end(), 0u);
    std::sort(order_.begin(), order_.end(),
              [&](std::uint32_t a, std::uint32_t b) { return g.id[a] < g.id[b]; });
  }
  return order_;
}

void TrajectoryCsv::write(std::uint64_t step, double time, const Grains& g) {
  // "step,t," is the same on every row of a frame: formatted once.
  char prefix[48];
  char* e = putInteger(prefix, step);
  *e++ = ',';
  e = putDouble(e, time);
  *e++ = ',';
  const std::size_t prefixChars = std::size_t(e - prefix), n = g.size();
  const std::vector<std::uint32_t>& order = order_.of(g);  // the rows in id order
  // Each chunk's rows formatted by one thread into its own buffer, then written in order: the same bytes for
  // any thread count.
  const long chunks = long((n + kChunkRows - 1) / kChunkRows);
  if (chunks_.size() < std::size_t(chunks)) {
    chunks_.resize(std::size_t(chunks));
    used_.resize(std::size_t(chunks));
  }
#pragma omp parallel for num_threads(threads_) schedule(dynamic) if (threads_ > 1 && chunks > 1)
  for (long c = 0; c < chunks; ++c) {
    const std::size_t begin = std::size_t(c) * kChunkRows, end = std::min(n, begin + kChunkRows);
    std::vector<char>& text = chunks_[std::size_t(c)];
    if (text.size() < (end - begin) * kRowChars) text.resize((end - begin) * kRowChars);  // kept: no refill
    char* p = text.data();
    for (std::size_t k = begin; k < end; ++k) {
      const std::size_t i = order[k];
      p = std::copy(prefix, prefix + prefixChars, p);
      p = putInteger(p, std::uint64_t(g.id[i]));
      for (const Vec3* v : {&g.position[i], &g.velocity[i], &g.angularVelocity[i]})
        for (double x : {v->x, v->y, v->z}) {
          *p++ = ',';
          p = putDouble(p, x);
        }
      *p++ = '\n';
    }
    used_[std::size_t(c)] = std::size_t(p - text.data());
  }
  for (long c = 0; c < chunks; ++c)
    std::fwrite(chunks_[std::size_t(c)].data(), 1, used_[std::size_t(c)], file_.handle());
  // A write that failed (a full disk) stops the run at this frame, not hours later at commit().
  file_.check();
}

std::string csvField(const std::string& text) {
  if (text.find_first_of(",\"\n\r") == std::string::npos) return text;
  std::string out = "\"";
  for (const char ch : text)
    out += ch == '"' ? std::string("\"\"") : std::string(1, ch);
  return out + "\"";
}

std::vector<std::string> csvCells(const std::string& line) {
  std::vector<std::string> cells(1);
  bool quoted = false;
  for (std::size_t k = 0; k < line.size(); ++k) {
    const char ch = line[k];
    if (quoted && ch == '"' && k + 1 < line.size() && line[k + 1] == '"')
      cells.back() += '"', ++k;
    else if (ch == '"')
      quoted = !quoted;
    else if (ch == ',' && !quoted)
      cells.emplace_back();
    else
      cells.back() += ch;
  }
  return cells;
}

std::string fullPrecision(double v) {
  char buf[kDoubleChars];
  return std::string(buf, putDouble(buf, v));
}

void Json::separator() {
  if (afterKey_) {
    afterKey_ = false;
    return;
  }
  if (!first_.empty()) {
    if (!first_.back()) s_ += ",";
    first_.back() = false;
    s_ += "\n" + std::string(2 * first_.size(), ' ');
  }
}

Json& Json::begin() {
  separator();
  s_ += "{";
  first_.push_back(true);
  return *this;
}

Json& Json::end() {
  const bool empty = first_.back();
  first_.pop_back();
  if (!empty) s_ += "\n" + std::string(2 * first_.size(), ' ');
  s_ += "}";
  if (first_.empty()) s_ += "\n";
  return *this;
}

Json& Json::key(const std::string& k) {
  separator();
  s_ += "\"" + k + "\": ";
  afterKey_ = true;
  return *this;
}

Json& Json::value(double v) {
  separator();
  if (!std::isfinite(v)) {
    s_ += "null";
    return *this;
  }
  s_ += fullPrecision(v);
  return *this;
}

Json& Json::value(std::uint64_t v) {
  separator();
  s_ += std::to_string(v);
  return *this;
}

Json& Json::value(bool v) {
  separator();
  s_ += v ? "true" : "false";
  return *this;
}

Json& Json::value(const std::string& v) {
  separator();
  s_ += "\"";
  for (char ch : v) {
    if (ch == '"' || ch == '\\') s_ += '\\';
    if (ch == '\n') {
      s_ += "\\n";
      continue;
    }
    s_ += ch;
  }
  s_ += "\"";
  return *this;
}

void writeFileAtomically(const std::string& path, const std::string& text) {
  AtomicFile f(path);
  std::fwrite(text.data(), 1, text.size(), f.handle());
  f.commit();
}

std::string machineDescription() {
  std::ifstream cpu("/proc/cpuinfo");
  std::string line, model = "unknown CPU";
  while (std::getline(cpu, line))
    if (line.rfind("model name", 0) == 0) {
      model = line.substr(line.find(':') + 2);
      break;
    }
  return model + ", " + std::to_string(std::thread::hardware_concurrency()) + " hardware threads";
}

}  // namespace gd
