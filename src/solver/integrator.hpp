// Time integration schemes. Each step is split around the force evaluation at t + dt:
//   advance:  positions to t + dt, and the velocities the contact laws see there (predictedVelocity);
//   correct:  velocities to t + dt from the new forces (and the kernels' event impulses).
// World defers each step's correct until the next step's advance, which fuses the two, or until someone
// reads the grains.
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
constexpr std::size_t kParallelGrains = 1024;

// How a World steps its grains.
struct Stepping {
  Integrator scheme = Integrator::Verlet;
  double dt = 0.0;        // s
  bool rotation = false;  // angular velocities evolve (torques exist)
  bool uniform = false;   // all grains alike: grain 0's inverse mass and inertia serve all (no array read)
  int threads = 1;
  // threads + 1 grain indices: thread t takes grains [split[t], split[t+1]) (those of its blocks in the force
  // pass, so that it finds them in its own cache); equal parts when null or when it does not fit.
  const std::vector<std::uint32_t>* split = nullptr;
  // Systems of at most this many grains run on one thread (fork and join would cost more).
  std::size_t parallelGrains = kParallelGrains;
};

// Drift: positions to t + dt and the predicted velocities; with `closeLast`, first the last step's closing
// half kick (correct), fused into the same pass over the grains' arrays: the same bits as correct() then
// advance(). Returns whether some grain i has moved farther than sqrt(trigger2[i]) (m^2, N of them:
// s_i^2/4, or +inf for grains checked otherwise) from its skin reference. Without rotation the predicted
// angular velocities, which only friction reads, are left as they are. Results depend on neither the
// threads nor the split.
bool advance(const Stepping& s, Grains& g, const double* trigger2, bool closeLast);

// Kick: velocities to t + dt from the forces just computed.
void correct(const Stepping& s, Grains& g);

}  // namespace gd
