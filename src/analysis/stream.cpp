#include "analysis/stream.hpp"

#include <Eigen/Eigenvalues>
#include <algorithm>
#include <numeric>

#include "analysis/neighbours.hpp"
#include "analysis/observables.hpp"

namespace gd {

namespace {

constexpr double kPiConstant = 3.14159265358979323846;

struct UnionFind {
  std::vector<std::uint32_t> parent;
  explicit UnionFind(std::size_t n) : parent(n) { std::iota(parent.begin(), parent.end(), 0u); }
  std::uint32_t find(std::uint32_t i) {
    while (parent[i] != i)
      i = parent[i] = parent[parent[i]];
    return i;
  }
  void join(std::uint32_t a, std::uint32_t b) {
    a = find(a), b = find(b);
    if (a != b) parent[std::max(a, b)] = std::min(a, b);
  }
};

Networks networksFromPairs(std::size_t n, const std::vector<NeighbourPair>& pairs,
                           const std::vector<double>& radius, double lc) {
  Networks net;
  net.contactNumber.assign(n, 0);
  UnionFind uf(n);
  for (const NeighbourPair& p : pairs)
    if (p.distance < radius[p.i] + radius[p.j] + lc) {
      ++net.contactNumber[p.i], ++net.contactNumber[p.j];
      uf.join(p.i, p.j);
    }
  net.label.resize(n);
  net.size.assign(n, 0);
  for (std::uint32_t i = 0; i < n; ++i)
    ++net.size[net.label[i] = uf.find(std::uint32_t(i))];
  return net;
}

}  // namespace

Networks findNetworks(const std::vector<Vec3>& position, const std::vector<double>& radius,
                      double cohesionRange) {
  return networksFromPairs(position.size(), neighbourPairs(position, radius, cohesionRange, 0.0, false),
                           radius, cohesionRange);
}

DropletShape dropletShape(const std::vector<Vec3>& p, double diameter) {
  DropletShape s;
  s.grains = p.size();
  if (p.empty()) return s;
  Vec3 c;
  for (const Vec3& x : p)
    c += x;
  c = c * (1.0 / double(p.size()));
  Eigen::Matrix3d cov = Eigen::Matrix3d::Zero();
  for (const Vec3& x : p) {
    const Eigen::Vector3d d(x.x - c.x, x.y - c.y, x.z - c.z);
    cov += d * d.transpose();
  }
  Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> eig(cov);
  const Eigen::Vector3d a = eig.eigenvectors().col(2);  // the largest eigenvalue: the principal axis
  s.centre = c;
  s.axis = {a.x(), a.y(), a.z()};
  double lo = 1e300, hi = -1e300;
  double reach[10];
  std::fill(reach, reach + 10, -1.0);
  // Two directions perpendicular to the axis, for the angle around it.
  Vec3 e1 = std::fabs(s.axis.x) < 0.9 ? Vec3{1, 0, 0} : Vec3{0, 1, 0};
  e1 -= s.axis * dot(e1, s.axis);
  e1 = e1 * (1.0 / norm(e1));
  const Vec3 e2 = cross(s.axis, e1);
  for (const Vec3& x : p) {
    const Vec3 d = x - c;
    const double along = dot(d, s.axis);
    lo = std::min(lo, along), hi = std::max(hi, along);
    const double u = dot(d, e1), v = dot(d, e2);
    const double phi = std::atan2(v, u) + kPiConstant;  // [0, 2 pi]
    const int sector = std::min(9, int(phi / (2.0 * kPiConstant) * 10.0));
    reach[sector] = std::max(reach[sector], std::hypot(u, v));
  }
  s.height = hi - lo + diameter;
  double sum = 0.0;
  for (double r : reach)
    sum += (r < 0.0 ? 0.0 : r) + 0.5 * diameter;  // an empty sector: the axis only
  s.width = 2.0 * sum / 10.0;
  return s;
}

StreamAnalysis::StreamAnalysis(const StreamSettings& settings) : s_(settings) {}

std::size_t StreamAnalysis::binIndex(double depth, double width, std::vector<Sum>& bins) {
  const double x = (depth + s_.hopperDepth) / width;
  if (x < 0.0) return SIZE_MAX;
  const std::size_t k = std::size_t(x);
  if (k >= bins.size()) bins.resize(k + 1);
  return k;
}

void StreamAnalysis::add(const Frame& f) {
  const std::vector<Vec3>& x = *f.position;
  const std::vector<Vec3>& v = *f.velocity;
  const std::vector<double>& r = *f.radius;
  const std::size_t n = x.size();
  const double dt = std::isnan(previousTime_) ? 0.0 : f.time - previousTime_;
  previousTime_ = f.time;
  if (f.time < s_.startTime || n == 0) return;
  ++frames_;
  ObservableSettings os;
  os.contactRange = s_.cohesionRange;
  os.deviationRange = 1.5 * s_.diameter;
  const std::vector<NeighbourPair> pairs = neighbourPairs(x, r, os.contactRange, os.deviationRange, false);
  const Networks net = networksFromPairs(n, pairs, r, s_.cohesionRange);
  const GrainObservables o = grainObservables(pairs, v, r, os);
  for (std::size_t i = 0; i < n; ++i) {
    const double depth = -x[i].z;
    std::size_t k = binIndex(depth, s_.contactBin, contact_);
    if (k != SIZE_MAX) contact_[k].value += net.contactNumber[i], ++contact_[k].count;
    if (std::fabs(depth - s_.c0Depth) < 0.5 * s_.contactBin) c0_.value += net.contactNumber[i], ++c0_.count;
    k = binIndex(depth, s_.networkBin, network_);
    if (k != SIZE_MAX) network_[k].value += net.size[net.label[i]], ++network_[k].count;
    if (std::isnan(o.velocityDeviation[i])) continue;  // fewer than 3 neighbours within 1.5 d
    const double x0 = (depth + s_.hopperDepth) / s_.deviationBin;
    if (x0 < 0.0) continue;
    const std::size_t bin = std::size_t(x0);
    if (bin >= deviation_.size()) deviation_.resize(bin + 1);
    DeviationBin& dev = deviation_[bin];
    dev.radial += o.radialDeviation2[i];
    dev.axial += o.axialDeviation2[i];
    dev.total += o.radialDeviation2[i] + o.axialDeviation2[i];
    ++dev.samples;
  }
  // Droplets: networks of at least dropletMinimum grains whose centre of mass crossed dropletDepth since the
  // last snapshot.
  std::vector<std::vector<std::uint32_t>> members;
  std::vector<std::uint32_t> slot(n, UINT32_MAX);
  for (std::uint32_t i = 0; i < n; ++i) {
    const std::uint32_t l = net.label[i];
    if (net.size[l] < s_.dropletMinimum) continue;
    if (slot[l] == UINT32_MAX) slot[l] = std::uint32_t(members.size()), members.emplace_back();
    members[slot[l]].push_back(i);
  }
  for (const auto& m : members) {
    Vec3 c, vc;
    for (std::uint32_t i : m)
      c += x[i], vc += v[i];
    c = c * (1.0 / double(m.size())), vc = vc * (1.0 / double(m.size()));
    const double depth = -c.z, before = depth + vc.z * dt;  // its depth at the last snapshot
    if (!(depth >= s_.dropletDepth && before < s_.dropletDepth) || dt <= 0.0) continue;
    if (dropletsSkipped_ < s_.dropletSkip) {  // formed during the start of the stream (the plug)
      ++dropletsSkipped_;
      continue;
    }
    Droplet d;
    d.time = f.time;
    std::vector<Vec3> pos;
    for (std::uint32_t i : m)
      pos.push_back(x[i]), d.ids.push_back((*f.id)[i]);
    d.shape = dropletShape(pos, s_.diameter);
    std::sort(d.ids.begin(), d.ids.end());
    droplets_.push_back(std::move(d));
  }
}

void StreamAnalysis::trackDroplets(const Frame& f) {
  if (pairs_.empty() && droplets_.size() >= 2)
    for (std::size_t k = 0; k + 1 < droplets_.size(); ++k) {
      DropletPair p;
      p.lower = k, p.upper = k + 1;  // crossing order: the lower one crossed first
      pairs_.push_back(p);
    }
  if (pairs_.empty()) return;
  GrainId maxId = 0;
  for (GrainId id : *f.id)
    maxId = std::max(maxId, id);
  std::vector<std::uint32_t> index(maxId + 1, UINT32_MAX);
  for (std::uint32_t i = 0; i < f.id->size(); ++i)
    index[(*f.id)[i]] = i;
  std::vector<double> depth(droplets_.size(), NAN);
  for (std::size_t k = 0; k < droplets_.size(); ++k) {
    double z = 0.0;
    bool all = true;
    for (GrainId id : droplets_[k].ids) {
      if (id > maxId || index[id] == UINT32_MAX) {
        all = false;
        break;
      }
      z += (*f.position)[index[id]].z;
    }
    if (all) depth[k] = -z / double(droplets_[k].ids.size());
  }
  for (DropletPair& p : pairs_) {
    if (std::isnan(depth[p.lower]) || std::isnan(depth[p.upper])) continue;
    p.t.push_back(f.time);
    p.dz.push_back(depth[p.lower] - depth[p.upper]);
    p.dv.push_back(0.5 * (depth[p.lower] + depth[p.upper]));  // the midpoint's depth, for now
  }
}

void StreamAnalysis::finish() {
  for (DropletPair& p : pairs_) {
    const std::size_t n = p.t.size();
    if (n < 3) {
      p.t.clear(), p.dz.clear(), p.dv.clear();
      continue;
    }
    const std::vector<double> mid = p.dv;
    // t = 0 when the midpoint crosses the aperture (linear interpolation).
    double t0 = NAN;
    for (std::size_t k = 1; k < n && std::isnan(t0); ++k)
      if (mid[k - 1] < 0.0 && mid[k] >= 0.0)
        t0 = p.t[k - 1] + (p.t[k] - p.t[k - 1]) * (-mid[k - 1]) / (mid[k] - mid[k - 1]);
    // dv = d(dz)/dt by central differences.
    std::vector<double> dv(n);
    for (std::size_t k = 0; k < n; ++k) {
      const std::size_t a = k == 0 ? 0 : k - 1, b = k + 1 == n ? n - 1 : k + 1;
      dv[k] = (p.dz[b] - p.dz[a]) / (p.t[b] - p.t[a]);
    }
    p.dv = dv;
    p.dvf = dv.back();
    if (!std::isnan(t0)) {
      for (std::size_t k = 1; k < n; ++k)
        if (p.t[k] >= t0) {
          const double w = (t0 - p.t[k - 1]) / (p.t[k] - p.t[k - 1]);
          p.dz0 = p.dz[k - 1] + w * (p.dz[k] - p.dz[k - 1]);
          p.dv0 = dv[k - 1] + w * (dv[k] - dv[k - 1]);
          break;
        }
      for (double& t : p.t)
        t -= t0;
    }
  }
}

std::vector<ProfileBin> StreamAnalysis::contactProfile() const {
  std::vector<ProfileBin> out;
  for (std::size_t k = 0; k < contact_.size(); ++k)
    if (contact_[k].count)
      out.push_back({(double(k) + 0.5) * s_.contactBin - s_.hopperDepth,
                     contact_[k].value / double(contact_[k].count), contact_[k].count});
  return out;
}

double StreamAnalysis::contactZero() const {
  return c0_.count ? c0_.value / double(c0_.count) : NAN;
}

std::vector<ProfileBin> StreamAnalysis::networkProfile() const {
  std::vector<ProfileBin> out;
  for (std::size_t k = 0; k < network_.size(); ++k)
    if (network_[k].count)
      out.push_back({(double(k) + 0.5) * s_.networkBin - s_.hopperDepth,
                     network_[k].value / double(network_[k].count), network_[k].count});
  return out;
}

std::vector<DeviationBin> StreamAnalysis::deviationProfile() const {
  std::vector<DeviationBin> out;
  for (std::size_t k = 0; k < deviation_.size(); ++k)
    if (deviation_[k].samples) {
      DeviationBin b = deviation_[k];
      const double n = double(b.samples);
      b.total /= n, b.radial /= n, b.axial /= n;
      b.depth = (double(k) + 0.5) * s_.deviationBin - s_.hopperDepth;
      out.push_back(b);
    }
  return out;
}

double StreamAnalysis::saturationNetworkSize() const {
  for (const ProfileBin& b : networkProfile())
    if (std::fabs(b.depth - s_.saturationDepth) <= 0.5 * s_.networkBin + 1e-12) return b.mean;
  return NAN;
}

double StreamAnalysis::separationSlope() const {
  double xy = 0.0, xx = 0.0;
  for (const DropletPair& p : pairs_)
    if (std::isfinite(p.dz0) && std::isfinite(p.dv0)) {
      const double x = p.dz0 / s_.diameter;
      xy += x * p.dv0, xx += x * x;
    }
  return xx > 0.0 ? xy / xx : NAN;
}

double StreamAnalysis::freeFallAxialDeviation(double depth, double dz, double vz0, double g) {
  auto v = [&](double z) { return vz0 * std::sqrt(1.0 + 2.0 * g * std::max(z, 0.0) / (vz0 * vz0)); };
  const double d = v(depth + dz) - v(depth);
  return d * d;
}

double StreamAnalysis::fitAxialNeighbourhood() const {
  const double v0 = s_.apertureVelocity;
  if (!(v0 > 0.0)) return NAN;
  std::vector<DeviationBin> data;
  for (const DeviationBin& b : deviationProfile())
    if (b.depth >= 1e-3 && b.axial > 0.0 && b.samples >= 10) data.push_back(b);
  if (data.size() < 3) return NAN;
  auto cost = [&](double logDz) {
    const double dz = std::exp(logDz);
    double c = 0.0;
    for (const DeviationBin& b : data) {
      const double r = std::log(b.axial) - std::log(freeFallAxialDeviation(b.depth, dz, v0, s_.gravity));
      c += r * r;
    }
    return c;
  };
  // Golden-section search over dz in [0.05 d, 50 d].
  double a = std::log(0.05 * s_.diameter), b = std::log(50.0 * s_.diameter);
  const double g = 0.5 * (std::sqrt(5.0) - 1.0);
  double c = b - g * (b - a), d = a + g * (b - a);
  for (int k = 0; k < 100; ++k) {
    if (cost(c) < cost(d))
      b = d;
    else
      a = c;
    c = b - g * (b - a), d = a + g * (b - a);
  }
  return std::exp(0.5 * (a + b));
}

double StreamAnalysis::contactTrend() const {
  const double c0 = contactZero();
  double sx = 0, sy = 0, sxx = 0, sxy = 0, n = 0;
  for (const ProfileBin& b : contactProfile())
    if (b.depth >= s_.c0Depth - 1e-12 && b.samples >= 20 && c0 > 0) {
      const double y = b.mean / c0;
      sx += b.depth, sy += y, sxx += b.depth * b.depth, sxy += b.depth * y, ++n;
    }
  if (n < 3) return NAN;
  return (n * sxy - sx * sy) / (n * sxx - sx * sx);
}

std::string streamRegime(double contactTrend, double peakNetwork, double deepNetwork,
                         double stalledFraction) {
  if (stalledFraction > 0.3) return "drip";
  if (std::isnan(contactTrend)) return "undetermined";  // too little stream to tell
  if (!(contactTrend > 0.0)) return "spray";
  if (peakNetwork > 100.0 && deepNetwork < 0.8 * peakNetwork) return "droplet";
  return "cluster";
}

double fitDropletStress(const std::vector<double>& force, const std::vector<double>& lambda0) {
  // lambda = c sqrt(F) with c = s^(-1/2): c = sum(lambda sqrt F) / sum(F).
  double num = 0.0, den = 0.0;
  for (std::size_t k = 0; k < force.size(); ++k)
    if (std::isfinite(lambda0[k]) && force[k] > 0.0) num += lambda0[k] * std::sqrt(force[k]), den += force[k];
  if (den <= 0.0 || num <= 0.0) return NAN;
  const double c = num / den;
  return 1.0 / (c * c);
}

}  // namespace gd
