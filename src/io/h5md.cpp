#include "io/h5md.hpp"

#include <hdf5.h>

#include <algorithm>
#include <cstdio>
#include <stdexcept>

#include "io/output.hpp"

namespace gd {

namespace {

void check(herr_t status, const std::string& what) {
  if (status < 0) throw std::runtime_error("HDF5: " + what);
}

hid_t checked(hid_t id, const std::string& what) {
  if (id < 0) throw std::runtime_error("HDF5: " + what);
  return id;
}

void stringAttribute(hid_t object, const char* name, const std::string& value) {
  const hid_t type = H5Tcopy(H5T_C_S1);
  H5Tset_size(type, value.size() + 1);
  const hid_t space = H5Screate(H5S_SCALAR);
  const hid_t a = H5Acreate2(object, name, type, space, H5P_DEFAULT, H5P_DEFAULT);
  H5Awrite(a, type, value.c_str());
  H5Aclose(a);
  H5Sclose(space);
  H5Tclose(type);
}

template <class T>
void attribute(hid_t object, const char* name, hid_t type, const std::vector<T>& values) {
  const hsize_t n = values.size();
  const hid_t space = H5Screate_simple(1, &n, nullptr);
  const hid_t a = H5Acreate2(object, name, type, space, H5P_DEFAULT, H5P_DEFAULT);
  H5Awrite(a, type, values.data());
  H5Aclose(a);
  H5Sclose(space);
}

hid_t group(hid_t parent, const char* name) {
  return checked(H5Gcreate2(parent, name, H5P_DEFAULT, H5P_DEFAULT, H5P_DEFAULT), name);
}

// An extendible dataset [frames, particles(, 3)].
struct Series {
  hid_t step = -1, time = -1, value = -1;
  int rank = 2;  // of value
  hid_t type = H5T_NATIVE_DOUBLE;
};

hid_t extendible(hid_t parent, const char* name, hid_t type, int rank, const hsize_t* chunk, const void* fill,
                 bool compress) {
  hsize_t dims[3] = {0, 0, 3}, maxdims[3] = {H5S_UNLIMITED, H5S_UNLIMITED, 3};
  if (rank == 1) maxdims[0] = H5S_UNLIMITED;
  const hid_t space = H5Screate_simple(rank, dims, maxdims);
  const hid_t plist = H5Pcreate(H5P_DATASET_CREATE);
  H5Pset_chunk(plist, rank, chunk);
  if (compress) {
    H5Pset_shuffle(plist);
    H5Pset_deflate(plist, 1);
  }
  if (fill) H5Pset_fill_value(plist, type, fill);
  const hid_t d = checked(H5Dcreate2(parent, name, type, space, H5P_DEFAULT, plist, H5P_DEFAULT), name);
  H5Pclose(plist);
  H5Sclose(space);
  return d;
}

Series series(hid_t particles, const char* name, hid_t type, int rank, const void* fill) {
  Series s;
  s.rank = rank;
  s.type = type;
  const hid_t g = group(particles, name);
  const hsize_t chunk1 = 1024;
  s.step = extendible(g, "step", H5T_NATIVE_INT64, 1, &chunk1, nullptr, false);
  s.time = extendible(g, "time", H5T_NATIVE_DOUBLE, 1, &chunk1, nullptr, false);
  const hsize_t chunk[3] = {1, 8192, 3};
  s.value = extendible(g, "value", type, rank, chunk, fill, true);
  H5Gclose(g);
  return s;
}

void appendScalar(hid_t d, hsize_t frame, hid_t type, const void* v) {
  const hsize_t size = frame + 1;
  check(H5Dset_extent(d, &size), "extend");
  const hid_t file = H5Dget_space(d);
  const hsize_t start = frame, count = 1;
  H5Sselect_hyperslab(file, H5S_SELECT_SET, &start, nullptr, &count, nullptr);
  const hid_t mem = H5Screate_simple(1, &count, nullptr);
  check(H5Dwrite(d, type, mem, file, H5P_DEFAULT, v), "write");
  H5Sclose(mem);
  H5Sclose(file);
}

void appendFrame(Series& s, hsize_t frame, hsize_t particles, hsize_t width, std::int64_t step, double time,
                 const void* data) {
  appendScalar(s.step, frame, H5T_NATIVE_INT64, &step);
  appendScalar(s.time, frame, H5T_NATIVE_DOUBLE, &time);
  hsize_t dims[3];
  const hid_t current = H5Dget_space(s.value);
  H5Sget_simple_extent_dims(current, dims, nullptr);
  H5Sclose(current);
  hsize_t size[3] = {frame + 1, std::max(dims[1], width), 3};
  check(H5Dset_extent(s.value, size), "extend");
  const hid_t file = H5Dget_space(s.value);
  const hsize_t start[3] = {frame, 0, 0}, count[3] = {1, particles, 3};
  H5Sselect_hyperslab(file, H5S_SELECT_SET, start, nullptr, count, nullptr);
  const hid_t mem = H5Screate_simple(s.rank, count, nullptr);
  if (particles) check(H5Dwrite(s.value, s.type, mem, file, H5P_DEFAULT, data), "write frame");
  H5Sclose(mem);
  H5Sclose(file);
}

}  // namespace

struct H5mdWriter::Impl {
  hid_t file = -1;
  Series position, velocity, id, radius;
  std::string temporary;
  IdOrder order;  // each frame's grains in id order, as trajectory.csv's rows
};

H5mdWriter::H5mdWriter(const std::string& path, const std::map<std::string, double>& parameters)
    : impl_(std::make_unique<Impl>()), path_(path) {
  impl_->temporary = path + ".tmp";
  impl_->file =
      checked(H5Fcreate(impl_->temporary.c_str(), H5F_ACC_TRUNC, H5P_DEFAULT, H5P_DEFAULT), impl_->temporary);
  const hid_t h5md = group(impl_->file, "h5md");
  attribute(h5md, "version", H5T_NATIVE_INT, std::vector<int>{1, 1});
  const hid_t author = group(h5md, "author");
  stringAttribute(author, "name", "graindrop user");
  H5Gclose(author);
  const hid_t creator = group(h5md, "creator");
  stringAttribute(creator, "name", "graindrop");
  stringAttribute(creator, "version", "0.1.0");
  H5Gclose(creator);
  H5Gclose(h5md);
  const hid_t particles = group(impl_->file, "particles");
  const hid_t all = group(particles, "all");
  const hid_t box = group(all, "box");
  attribute(box, "dimension", H5T_NATIVE_INT, std::vector<int>{3});
  stringAttribute(box, "boundary", "none");
  H5Gclose(box);
  const std::int64_t noId = -1;
  impl_->position = series(all, "position", H5T_NATIVE_DOUBLE, 3, nullptr);
  impl_->velocity = series(all, "velocity", H5T_NATIVE_DOUBLE, 3, nullptr);
  impl_->id = series(all, "id", H5T_NATIVE_INT64, 2, &noId);
  impl_->radius = series(all, "radius", H5T_NATIVE_DOUBLE, 2, nullptr);
  H5Gclose(all);
  H5Gclose(particles);
  const hid_t params = group(impl_->file, "parameters");
  const hid_t gd = group(params, "graindrop");
  for (const auto& [k, v] : parameters)
    attribute(gd, k.c_str(), H5T_NATIVE_DOUBLE, std::vector<double>{v});
  H5Gclose(gd);
  H5Gclose(params);
}

H5mdWriter::~H5mdWriter() {
  if (impl_->file >= 0) {
    for (Series* s : {&impl_->position, &impl_->velocity, &impl_->id, &impl_->radius})
      for (hid_t d : {s->step, s->time, s->value})
        H5Dclose(d);
    // Not closed by close() (an error during the run): keep the frames written so far, under the final name.
    if (H5Fclose(impl_->file) >= 0) std::rename(impl_->temporary.c_str(), path_.c_str());
  }
}

void H5mdWriter::append(std::uint64_t step, double time, const Grains& g) {
  const hsize_t n = g.size(), frame = frames_;
  const std::vector<std::uint32_t>& order = impl_->order.of(g);
  std::vector<Vec3> position(n), velocity(n);
  std::vector<std::int64_t> ids(n);
  std::vector<double> radius(n);
  for (std::size_t k = 0; k < n; ++k) {
    const std::uint32_t i = order[k];
    position[k] = g.position[i], velocity[k] = g.velocity[i], ids[k] = std::int64_t(g.id[i]);
    radius[k] = g.radius[i];
  }
  appendFrame(impl_->position, frame, n, n, std::int64_t(step), time, position.data());
  appendFrame(impl_->velocity, frame, n, n, std::int64_t(step), time, velocity.data());
  appendFrame(impl_->id, frame, n, n, std::int64_t(step), time, ids.data());
  appendFrame(impl_->radius, frame, n, n, std::int64_t(step), time, radius.data());
  ++frames_;
}

void H5mdWriter::close() {
  if (impl_->file < 0) return;
  for (Series* s : {&impl_->position, &impl_->velocity, &impl_->id, &impl_->radius})
    for (hid_t d : {s->step, s->time, s->value})
      H5Dclose(d);
  check(H5Fclose(impl_->file), "close");
  impl_->file = -1;
  if (std::rename(impl_->temporary.c_str(), path_.c_str()) != 0)
    throw std::runtime_error(path_ + ": cannot rename");
}

struct H5mdReader::Impl {
  hid_t file = -1;
  hid_t position = -1, velocity = -1, id = -1, radius = -1;
  std::vector<std::int64_t> steps;
  std::vector<double> times;
  hsize_t width = 0;
};

H5mdReader::H5mdReader(const std::string& path) : impl_(std::make_unique<Impl>()) {
  // Every failure below is reported by its own message: HDF5's diagnostic stack on stderr would only bury
  // it (a file that is not HDF5 printed ten lines of it before ours).
  H5Eset_auto2(H5E_DEFAULT, nullptr, nullptr);
  impl_->file = H5Fopen(path.c_str(), H5F_ACC_RDONLY, H5P_DEFAULT);
  if (impl_->file < 0) throw std::runtime_error(path + ": not an HDF5 file");
  auto open = [&](const char* name) {
    return checked(H5Dopen2(impl_->file, name, H5P_DEFAULT), path + ": no " + name);
  };
  impl_->position = open("/particles/all/position/value");
  impl_->velocity = open("/particles/all/velocity/value");
  impl_->id = open("/particles/all/id/value");
  impl_->radius = open("/particles/all/radius/value");
  const hid_t time = open("/particles/all/position/time"), step = open("/particles/all/position/step");
  const hid_t space = H5Dget_space(time);
  hsize_t frames = 0;
  H5Sget_simple_extent_dims(space, &frames, nullptr);
  H5Sclose(space);
  impl_->times.resize(frames);
  impl_->steps.resize(frames);
  if (frames) {
    H5Dread(time, H5T_NATIVE_DOUBLE, H5S_ALL, H5S_ALL, H5P_DEFAULT, impl_->times.data());
    H5Dread(step, H5T_NATIVE_INT64, H5S_ALL, H5S_ALL, H5P_DEFAULT, impl_->steps.data());
  }
  H5Dclose(time);
  H5Dclose(step);
  hsize_t dims[3];
  const hid_t vs = H5Dget_space(impl_->position);
  H5Sget_simple_extent_dims(vs, dims, nullptr);
  H5Sclose(vs);
  impl_->width = dims[1];
  // Parameters: every attribute of /parameters/graindrop.
  const hid_t g = H5Gopen2(impl_->file, "/parameters/graindrop", H5P_DEFAULT);
  if (g >= 0) {
    H5O_info_t info;
    H5Oget_info2(g, &info, H5O_INFO_NUM_ATTRS);
    for (hsize_t k = 0; k < info.num_attrs; ++k) {
      const hid_t a = H5Aopen_by_idx(g, ".", H5_INDEX_NAME, H5_ITER_INC, k, H5P_DEFAULT, H5P_DEFAULT);
      char name[256];
      H5Aget_name(a, sizeof name, name);
      double v = 0.0;
      H5Aread(a, H5T_NATIVE_DOUBLE, &v);
      parameters_[name] = v;
      H5Aclose(a);
    }
    H5Gclose(g);
  }
}

H5mdReader::~H5mdReader() {
  for (hid_t d : {impl_->position, impl_->velocity, impl_->id, impl_->radius})
    if (d >= 0) H5Dclose(d);
  if (impl_->file >= 0) H5Fclose(impl_->file);
}

std::size_t H5mdReader::frames() const {
  return impl_->times.size();
}
double H5mdReader::time(std::size_t k) const {
  return impl_->times.at(k);
}

H5mdFrame H5mdReader::frame(std::size_t k) const {
  const hsize_t w = impl_->width;
  auto read = [&](hid_t d, hid_t type, int rank, void* out) {
    const hid_t file = H5Dget_space(d);
    const hsize_t start[3] = {k, 0, 0}, count[3] = {1, w, 3};
    H5Sselect_hyperslab(file, H5S_SELECT_SET, start, nullptr, count, nullptr);
    const hid_t mem = H5Screate_simple(rank, count, nullptr);
    check(H5Dread(d, type, mem, file, H5P_DEFAULT, out), "read frame");
    H5Sclose(mem);
    H5Sclose(file);
  };
  std::vector<Vec3> position(w), velocity(w);
  std::vector<double> radius(w);
  std::vector<std::int64_t> id(w);
  if (w) {
    read(impl_->position, H5T_NATIVE_DOUBLE, 3, position.data());
    read(impl_->velocity, H5T_NATIVE_DOUBLE, 3, velocity.data());
    read(impl_->id, H5T_NATIVE_INT64, 2, id.data());
    read(impl_->radius, H5T_NATIVE_DOUBLE, 2, radius.data());
  }
  H5mdFrame f;
  f.step = std::uint64_t(impl_->steps.at(k));
  f.time = impl_->times.at(k);
  for (hsize_t i = 0; i < w; ++i) {
    if (id[i] < 0) continue;
    f.position.push_back(position[i]);
    f.velocity.push_back(velocity[i]);
    f.radius.push_back(radius[i]);
    f.id.push_back(GrainId(id[i]));
  }
  return f;
}

}  // namespace gd
