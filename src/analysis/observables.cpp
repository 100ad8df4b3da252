#include "analysis/observables.hpp"

#include <cmath>
#include <limits>

namespace gd {

GrainObservables grainObservables(const std::vector<Vec3>& position, const std::vector<Vec3>& velocity,
                                  const std::vector<double>& radius, const ObservableSettings& s) {
  double range = s.deviationRange;
  if (range <= 0.0) {
    double mean = 0.0;
    for (double r : radius)
      mean += 2.0 * r;
    range = radius.empty() ? 0.0 : 1.5 * mean / double(radius.size());
  }
  ObservableSettings t = s;
  t.deviationRange = range;
  // One search for both neighbourhoods: contacts (r_i + r_j + l_c) and the deviation range.
  return grainObservables(neighbourPairs(position, radius, s.contactRange, range, false), velocity, radius,
                          t);
}

GrainObservables grainObservables(const std::vector<NeighbourPair>& pairs, const std::vector<Vec3>& velocity,
                                  const std::vector<double>& radius, const ObservableSettings& s) {
  const std::size_t n = velocity.size();
  const double range = s.deviationRange;
  GrainObservables o;
  o.contactNumber.assign(n, 0);
  o.neighbours.assign(n, 0);
  o.speed.resize(n);
  for (std::size_t i = 0; i < n; ++i)
    o.speed[i] = norm(velocity[i]);
  std::vector<double> radial(n, 0.0), axial(n, 0.0);
  for (const NeighbourPair& p : pairs) {
    if (p.distance < radius[p.i] + radius[p.j] + s.contactRange) {
      ++o.contactNumber[p.i];
      ++o.contactNumber[p.j];
    }
    if (p.distance >= range) continue;
    const Vec3 dv = velocity[p.j] - velocity[p.i];
    const double r2 = dv.x * dv.x + dv.y * dv.y, a2 = dv.z * dv.z;
    radial[p.i] += r2, radial[p.j] += r2, axial[p.i] += a2, axial[p.j] += a2;
    ++o.neighbours[p.i];
    ++o.neighbours[p.j];
  }
  const double nan = std::numeric_limits<double>::quiet_NaN();
  o.velocityDeviation.resize(n);
  o.radialDeviation2.resize(n);
  o.axialDeviation2.resize(n);
  for (std::size_t i = 0; i < n; ++i) {
    const int k = o.neighbours[i];
    if (k < s.minimumNeighbours) {
      o.velocityDeviation[i] = o.radialDeviation2[i] = o.axialDeviation2[i] = nan;
      continue;
    }
    o.radialDeviation2[i] = radial[i] / k;
    o.axialDeviation2[i] = axial[i] / k;
    o.velocityDeviation[i] = std::sqrt(o.radialDeviation2[i] + o.axialDeviation2[i]);
  }
  return o;
}

}  // namespace gd
