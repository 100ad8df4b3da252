// Time integration schemes. Each step is split around the force evaluation at t + dt:
//   predict:  positions to t + dt, and the velocities the contact laws see there (predictedVelocity);
//   correct:  velocities to t + dt from the new forces (and the kernels' event impulses);
//   closeAndPredict: one step's correct and the next one's predict, fused (World defers each step's
//             correct until the next step or until someone reads the grains).
// Time is an integer step count times dt.
#pragma once

#include <cstddef>
#include <cstdint>
#include <string>
#include <vector>

#include "core/grains.hpp"

namespace gd {

enum class Integrator {
  // Velocity Verlet (default): half kick, drift, half kick. The dashpot sees the predicted velocity
  // v + dt a and is taken implicitly per pair; contact events get their missed impulse. Second order in
  // dt for restitution, contact time and capture speed.
  Verlet,
  // Velocity Verlet as in LAMMPS (fix nve/sphere with pair gran/*): the dashpot sees the half-step
  // velocity, no event correction. First order wherever the dashpot matters. (Symplectic Euler and
  // leapfrog produce the same trajectory: they are this scheme with velocities sampled half a step apart.)
  VerletHalfStep,
};

const char* integratorName(Integrator s);
bool parseIntegrator(const std::string& name, Integrator& out);
std::vector<std::string> integratorNames();
// Whether the contact kernels apply event corrections for this scheme.
inline bool correctsEvents(Integrator s) {
  return s == Integrator::Verlet;
}

// Default of WorldSettings::parallelGrains: below this many grains the integration loops run on one thread.
constexpr std::size_t kParallelGrains = 8192;

// Drift: positions to t + dt and the predicted velocities. Returns whether some grain i has moved farther
// than sqrt(trigger2[i]) (m^2, N of them: s_i^2/4, or +inf for grains checked otherwise) from its skin
// reference. `rotation`: whether angular velocities evolve (torques exist; without, the predicted angular
// velocities, which only friction reads, are left as they are). `split`: threads + 1 grain
// indices, thread t takes grains [split[t], split[t+1]) (those of its blocks in the force pass, so that it
// finds them in its own cache); equal parts when it does not fit. Systems of at most `parallelGrains` grains
// run on one thread (fork and join would cost more). Results depend on neither.
bool predict(Integrator s, Grains& g, double dt, const double* trigger2, bool rotation, int threads,
             const std::vector<std::uint32_t>& split = {}, std::size_t parallelGrains = kParallelGrains);

// Kick: velocities to t + dt from the forces just computed.
void correct(Integrator s, Grains& g, double dt, bool rotation, int threads,
             const std::vector<std::uint32_t>& split = {}, std::size_t parallelGrains = kParallelGrains);

// correct() for the last step's forces, then predict(), in one pass over the grains' arrays instead of two:
// the same bits as the two calls.
bool closeAndPredict(Integrator s, Grains& g, double dt, const double* trigger2, bool rotation, int threads,
                     const std::vector<std::uint32_t>& split = {},
                     std::size_t parallelGrains = kParallelGrains);

}  // namespace gd
