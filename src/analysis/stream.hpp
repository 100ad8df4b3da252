// The paper's stream observables (Waitukaitis et al. 2011, results and Appendix), from snapshots of a run.
// Depth z is measured downward from the aperture (z = -position.z); the hopper is at z < 0.
//   - contact number C: neighbours whose centres are closer than d + l_c; <C(z)> in 1 mm bins, normalised by
//     C_0 = <C(z = 1 mm)>;
//   - network size N: the number of grains connected to a grain through chains of pairs closer than d + l_c
//     (union-find), averaged over grains in 5 mm bins; the saturation N_sat = <N(z = 20 cm)>;
//   - mean squared velocity deviation <(dv)^2> and its radial (x, y) and axial (z) parts, in 100 um bins
//     (analysis/observables.hpp: grains with fewer than 3 neighbours within 1.5 d excluded);
//   - droplets: networks of at least 30 grains whose centre of mass is more than 20 cm below the aperture,
//     counted once, when their centre of mass crosses that depth: height lambda_d (the extent along the
//     principal axis of the grain positions, plus d) and width w_d (twice the mean, over 36-degree sectors
//     around that axis, of the largest radial distance plus d/2);
//   - separation of adjacent droplets, followed back in time through every snapshot: dz(t), dv(t) = d(dz)/dt,
//     dz_0 and dv_0 when the pair's midpoint crosses the aperture, dv_f at the end, and the fit
//     dv_0 = alpha dz_0 / d to compare with g d / v_z0 (paper eq. 3).
// All averages are over the snapshots at or after `startTime` (the opening of the hopper plus a transient).
#pragma once

#include <cmath>
#include <cstdint>
#include <functional>
#include <limits>
#include <string>
#include <vector>

#include "core/grains.hpp"
#include "core/vec3.hpp"

namespace gd {

struct StreamSettings {
  double diameter = 200e-6;                                            // d, m
  double cohesionRange = 100e-9;                                       // l_c, m
  double gravity = 9.81;                                               // m/s^2
  double startTime = 0.0;                                              // s
  double contactBin = 1e-3, networkBin = 5e-3, deviationBin = 100e-6;  // m
  double c0Depth = 1e-3;                                               // m
  double saturationDepth = 0.2;                                        // m
  std::size_t dropletMinimum = 30;
  std::size_t dropletSkip = 0;  // the first droplets to cross (the farthest at the end; paper: 1000) left out
  double dropletDepth = 0.2;    // m
  double apertureVelocity = std::numeric_limits<double>::quiet_NaN();  // v_z0 > 0, m/s (for the fits)
  double hopperDepth = 0.02;  // m above the aperture included in the profiles
};

// Connected components of the graph of pairs closer than r_i + r_j + l_c.
struct Networks {
  std::vector<std::uint32_t> label;  // (N) component of each grain
  std::vector<std::uint32_t> size;   // size of each component, by label
  std::vector<int> contactNumber;    // (N)
};
Networks findNetworks(const std::vector<Vec3>& position, const std::vector<double>& radius,
                      double cohesionRange);

struct DropletShape {
  std::size_t grains = 0;
  Vec3 centre;          // m
  Vec3 axis;            // unit principal axis
  double height = 0.0;  // lambda_d, m
  double width = 0.0;   // w_d, m
};
DropletShape dropletShape(const std::vector<Vec3>& position, double diameter);

struct ProfileBin {
  double depth = 0.0;  // bin centre, m below the aperture (negative: in the hopper)
  double mean = 0.0;
  std::uint64_t samples = 0;
};

struct DeviationBin {
  double depth = 0.0;
  double total = 0.0, radial = 0.0, axial = 0.0;  // m^2/s^2
  std::uint64_t samples = 0;
};

struct Droplet {
  double time = 0.0;  // s, when its centre of mass crossed dropletDepth
  DropletShape shape;
  std::vector<GrainId> ids;
};

struct DropletPair {
  std::size_t lower = 0, upper = 0;  // indices into droplets (lower crossed first)
  std::vector<double> t, dz, dv;     // track; t = 0 when the midpoint crosses the aperture
  double dz0 = NAN, dv0 = NAN, dvf = NAN;
};

struct Frame {
  double time = 0.0;
  const std::vector<Vec3>* position = nullptr;
  const std::vector<Vec3>* velocity = nullptr;
  const std::vector<double>* radius = nullptr;
  const std::vector<GrainId>* id = nullptr;
};

class StreamAnalysis {
 public:
  explicit StreamAnalysis(const StreamSettings& settings);
  // First pass: every snapshot in time order.
  void add(const Frame& frame);
  // Second pass (separations of adjacent droplets): every snapshot again, in time order; then finish().
  void trackDroplets(const Frame& frame);
  void finish();

  const StreamSettings& settings() const { return s_; }
  std::vector<ProfileBin> contactProfile() const;  // <C(z)>
  double contactZero() const;                      // C_0: <C> of the grains within 0.5 mm of c0Depth
  std::vector<ProfileBin> networkProfile() const;  // <N(z)>
  std::vector<DeviationBin> deviationProfile() const;
  double saturationNetworkSize() const;  // <N(saturationDepth)>; NaN without data
  const std::vector<Droplet>& droplets() const { return droplets_; }
  const std::vector<DropletPair>& pairs() const { return pairs_; }
  std::size_t framesUsed() const { return frames_; }
  double separationSlope() const;  // alpha of dv0 = alpha dz0/d, m/s; NaN without pairs
  // Fit of the axial deviation by free fall (paper eqs. 1-2): the neighbourhood size dz; NaN without v_z0.
  double fitAxialNeighbourhood() const;
  static double freeFallAxialDeviation(double depth, double dz, double vz0, double g);
  // Slope of C(z)/C_0 against depth over the stream (1/m).
  double contactTrend() const;

 private:
  StreamSettings s_;
  struct Sum {
    double value = 0.0;
    std::uint64_t count = 0;
  };
  std::vector<Sum> contact_, network_;
  Sum c0_;  // grains within half a contact bin of c0Depth
  std::vector<DeviationBin> deviation_;
  std::vector<Droplet> droplets_;
  std::vector<DropletPair> pairs_;
  double previousTime_ = NAN;
  std::size_t frames_ = 0;
  std::size_t dropletsSkipped_ = 0;
  std::size_t binIndex(double depth, double width, std::vector<Sum>& bins);
};

// The regime label: spray, cluster, droplet or drip (rule in docs/analysis.md).
std::string streamRegime(double contactTrend, double peakNetwork, double deepNetwork, double stalledFraction);

// lambda_0 = (F_coh / s)^(1/2) across runs: the stress s (N/m^2) that fits best (least squares in lambda).
double fitDropletStress(const std::vector<double>& cohesionForce, const std::vector<double>& lambda0);

}  // namespace gd
