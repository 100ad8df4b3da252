// Run outputs: files written under a temporary name and renamed when complete, the trajectory CSV and a
// small JSON writer for summary.json.
#pragma once

#include <cstdio>
#include <string>
#include <vector>

#include "core/grains.hpp"

namespace gd {

// A file written as `path`.tmp and renamed to `path` by commit(): an interrupted or failed run never leaves
// a half-written file under the final name.
class AtomicFile {
 public:
  explicit AtomicFile(std::string path);
  ~AtomicFile();
  AtomicFile(const AtomicFile&) = delete;
  AtomicFile& operator=(const AtomicFile&) = delete;
  std::FILE* handle() { return file_; }
  // Throws, naming the file, if a write has failed (a full disk); the destructor then removes the temporary.
  void check() const;
  void commit();
  const std::string& path() const { return path_; }

 private:
  std::string path_, temporary_;
  std::FILE* file_ = nullptr;
};

// The grains' indices in id order, for outputs that list the grains by id. The engine re-orders its grains
// only now and then (spatial sorts, grains added or removed): the last order serves as long as the ids it
// visits still rise (ids are unique, so there is one such order).
class IdOrder {
 public:
  const std::vector<std::uint32_t>& of(const Grains& grains);

 private:
  std::vector<std::uint32_t> order_;
};

// trajectory.csv: step,t,id,x,y,z,vx,vy,vz,wx,wy,wz with 17 significant digits (printf's "%.17g"), each
// frame's rows in id order (whatever order the engine keeps its grains in), formatted on `threads` threads.
class TrajectoryCsv {
 public:
  explicit TrajectoryCsv(const std::string& path, int threads = 1);
  void write(std::uint64_t step, double time, const Grains& grains);
  void commit() { file_.commit(); }

 private:
  AtomicFile file_;
  int threads_;
  std::vector<std::vector<char>> chunks_;  // formatted rows, kChunkRows grains each
  std::vector<std::size_t> used_;          // characters of each chunk's rows in this frame
  IdOrder order_;
};

// A CSV field: quoted when it holds a comma, a quote or a line break (a quote inside doubled).
std::string csvField(const std::string& text);
// One line of CSV as its cells, csvField's quoting undone (quoted cells may hold commas).
std::vector<std::string> csvCells(const std::string& line);

// A double in 17 significant digits: the text of printf's "%.17g" (as trajectory.csv and summary.json write
// it), so that it reads back to the bit.
std::string fullPrecision(double v);

// Minimal JSON object writer (numbers in full precision).
class Json {
 public:
  Json& begin();
  Json& end();
  Json& key(const std::string& k);
  Json& value(double v);
  Json& value(std::uint64_t v);
  Json& value(long v) { return value(double(v)); }
  Json& value(int v) { return value(double(v)); }
  Json& value(bool v);
  Json& value(const std::string& v);
  Json& value(const char* v) { return value(std::string(v)); }
  template <class T>
  Json& field(const std::string& k, const T& v) {
    return key(k).value(v);
  }
  const std::string& str() const { return s_; }

 private:
  void separator();
  std::string s_;
  std::vector<bool> first_;
  bool afterKey_ = false;
};

// Writes `text` to `path` atomically.
void writeFileAtomically(const std::string& path, const std::string& text);

// "CPU model, N cores" of this machine, for results that must say where they were measured.
std::string machineDescription();

}  // namespace gd
