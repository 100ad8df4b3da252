// Per-grain observables of the paper (results and Appendix), from neighbour pairs (analysis/neighbours.hpp):
// - contact number C: neighbours whose centres are closer than d + l_c (contacts and cohesive neighbours);
// - local velocity deviation: for a grain with at least 3 neighbours within 1.5 d, the rms of its velocity
//   relative to theirs, sqrt(<|v_j - v_i|^2>_j), split into radial (x, y) and axial (z) parts; grains with
//   fewer neighbours are excluded (NaN), as in the paper;
// - speed |v|.
#pragma once

#include <cstdint>
#include <vector>

#include "analysis/neighbours.hpp"
#include "core/vec3.hpp"

namespace gd {

struct GrainObservables {
  std::vector<int> contactNumber;         // (N)
  std::vector<int> neighbours;            // (N) within the velocity-deviation range
  std::vector<double> velocityDeviation;  // (N) m/s, rms of v_j - v_i; NaN when excluded
  std::vector<double> radialDeviation2;   // (N) m^2/s^2, <(dv_x)^2 + (dv_y)^2>; NaN when excluded
  std::vector<double> axialDeviation2;    // (N) m^2/s^2, <(dv_z)^2>; NaN when excluded
  std::vector<double> speed;              // (N) m/s
};

struct ObservableSettings {
  double contactRange = 100e-9;  // l_c, m: C counts centres closer than r_i + r_j + l_c
  double deviationRange = 0.0;   // m; 0: 1.5 times the mean diameter
  int minimumNeighbours = 3;
};

GrainObservables grainObservables(const std::vector<Vec3>& position, const std::vector<Vec3>& velocity,
                                  const std::vector<double>& radius, const ObservableSettings& settings);
// The same from neighbour pairs already found (all pairs within settings.deviationRange > 0 and within
// r_i + r_j + contactRange).
GrainObservables grainObservables(const std::vector<NeighbourPair>& pairs, const std::vector<Vec3>& velocity,
                                  const std::vector<double>& radius, const ObservableSettings& settings);

}  // namespace gd
