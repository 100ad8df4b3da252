#include "scene/scene.hpp"

namespace gd {

WorldSettings worldSettings(const SceneDesc& scene, int threads) {
  WorldSettings s;
  s.grainContacts = scene.grainContacts;
  s.wallContacts = scene.wallContacts;
  s.density = scene.density;
  s.gravity = scene.gravity;
  s.dt = scene.dt;
  s.integrator = scene.integrator;
  s.skin = scene.skin;
  s.skinMax = scene.skinMax;
  s.skinTime = scene.skinTime;
  s.flightTime = scene.flightTime;
  s.maxDtOverTc = scene.maxDtOverTc;
  s.threads = threads;
  return s;
}

std::unique_ptr<World> buildWorld(const SceneDesc& scene, int threads) {
  return buildWorld(scene, worldSettings(scene, threads));
}

void addSceneGrains(const SceneDesc& scene, World& world) {
  for (const GrainDesc& g : scene.grains)
    world.addGrain(g.position, 0.5 * g.diameter, g.velocity, g.angularVelocity);
}

std::unique_ptr<World> buildWorld(const SceneDesc& scene, const WorldSettings& settings, bool withGrains) {
  auto world = std::make_unique<World>(settings);
  if (withGrains) addSceneGrains(scene, *world);
  for (const WallDesc& w : scene.walls)
    world->addWall(w.geometry, w.motion);
  return world;
}

}  // namespace gd
