#include "io/output.hpp"

#include <charconv>
#include <cmath>
#include <fstream>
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

void AtomicFile::commit() {
  if (!file_) return;
  const bool ok = std::fflush(file_) == 0;
  std::fclose(file_);
  file_ = nullptr;
  if (!ok || std::rename(temporary_.c_str(), path_.c_str()) != 0)
    throw std::runtime_error(path_ + ": cannot write the file");
}

TrajectoryCsv::TrajectoryCsv(const std::string& path) : file_(path) {
  std::fputs("step,t,id,x,y,z,vx,vy,vz,wx,wy,wz\n", file_.handle());
}

namespace {

void append(std::vector<char>& out, double v) {
  char buf[32];
  const int n = std::snprintf(buf, sizeof buf, "%.17g", v);
  out.insert(out.end(), buf, buf + n);
}

void append(std::vector<char>& out, std::uint64_t v) {
  char buf[24];
  auto r = std::to_chars(buf, buf + sizeof buf, v);
  out.insert(out.end(), buf, r.ptr);
}

}  // namespace

void TrajectoryCsv::write(std::uint64_t step, double time, const Grains& g) {
  buffer_.clear();
  for (std::size_t i = 0; i < g.size(); ++i) {
    append(buffer_, step);
    buffer_.push_back(',');
    append(buffer_, time);
    buffer_.push_back(',');
    append(buffer_, std::uint64_t(g.id[i]));
    for (const Vec3* v : {&g.position[i], &g.velocity[i], &g.angularVelocity[i]})
      for (double c : {v->x, v->y, v->z}) {
        buffer_.push_back(',');
        append(buffer_, c);
      }
    buffer_.push_back('\n');
  }
  if (!buffer_.empty()) std::fwrite(buffer_.data(), 1, buffer_.size(), file_.handle());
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
  char buf[32];
  std::snprintf(buf, sizeof buf, "%.17g", v);
  s_ += buf;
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
