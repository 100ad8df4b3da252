#include "solver/integrator.hpp"

namespace gd {

const char* integratorName(Integrator s) {
  switch (s) {
    case Integrator::Verlet:
      return "verlet";
    case Integrator::VerletHalfStep:
      return "verlet_halfstep";
  }
  return "?";
}

std::vector<std::string> integratorNames() { return {"verlet", "verlet_halfstep"}; }

bool parseIntegrator(const std::string& name, Integrator& out) {
  for (Integrator s : {Integrator::Verlet, Integrator::VerletHalfStep})
    if (name == integratorName(s)) {
      out = s;
      return true;
    }
  return false;
}

bool predict(Integrator s, Grains& g, double dt, double halfSkin, bool rotation, int threads) {
  const long n = long(g.size());
  const double h = 0.5 * dt, limit2 = halfSkin * halfSkin;
  int moved = 0;
#pragma omp parallel for schedule(static) num_threads(threads) reduction(| : moved)
  for (long i = 0; i < n; ++i) {
    const double im = g.inverseMass[i];
    Vec3& v = g.velocity[i];
    v += g.force[i] * (h * im);  // half kick with the forces at t
    g.predictedVelocity[i] = s == Integrator::Verlet ? v + g.force[i] * (h * im) : v;
    g.position[i] += v * dt;
    if (rotation) {
      const double iI = g.inverseInertia[i];
      Vec3& w = g.angularVelocity[i];
      w += g.torque[i] * (h * iI);
      g.predictedAngularVelocity[i] = s == Integrator::Verlet ? w + g.torque[i] * (h * iI) : w;
    } else {
      g.predictedAngularVelocity[i] = g.angularVelocity[i];
    }
    if (norm2(g.position[i] - g.skinReference[i]) > limit2) moved |= 1;
  }
  return moved != 0;
}

void correct(Integrator, Grains& g, double dt, bool rotation, int threads) {
  const long n = long(g.size());
  const double k = 0.5 * dt;
#pragma omp parallel for schedule(static) num_threads(threads)
  for (long i = 0; i < n; ++i) {
    g.velocity[i] += g.force[i] * (k * g.inverseMass[i]);
    if (rotation) g.angularVelocity[i] += g.torque[i] * (k * g.inverseInertia[i]);
  }
}

}  // namespace gd
