// graindrop: the command line on the engine.
#include <CLI/CLI.hpp>

#include "cli/run_command.hpp"

int main(int argc, char** argv) {
  CLI::App app{
      "graindrop: discrete-element simulation of cohesive granular flows (linear spring-dashpot contacts, "
      "Coulomb friction, hysteretic cohesion; Bullet broadphase)"};
  app.require_subcommand(1);

  gd::RunOptions run;
  CLI::App* runCmd = app.add_subcommand("run", "Run a scene file and write its outputs (summary.json, trajectory.csv)");
  runCmd->add_option("scene", run.scene, "Scene file (TOML), e.g. scenes/quickstart.toml")->required();
  runCmd->add_option("--out", run.outDir, "Output directory (default: the scene's [output] directory, else renders/<scene name>)");
  runCmd->add_option("--set", run.sets,
                     "Override a scene value, e.g. --set material.restitution=0.4 or --set walls.0.remove_at=1e-3 "
                     "(repeatable; values are TOML, strings may carry units: --set material.cohesion_force='\"100 nN\"')")
      ->expected(1)
      ->multi_option_policy(CLI::MultiOptionPolicy::TakeAll);
  runCmd->add_option("--threads", run.threads, "Worker threads (default: all hardware threads); results do not depend on it")
      ->check(CLI::PositiveNumber);
  runCmd->add_flag("--quiet,-q", run.quiet, "No progress output");

  CLI11_PARSE(app, argc, argv);
  if (*runCmd) return gd::runCommand(run);
  return 0;
}
