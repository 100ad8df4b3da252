// graindrop: the command line on the engine.
#include <CLI/CLI.hpp>

#include <cstdio>
#include <cstring>
#include <exception>
#include <string>

#include "cli/analyze_command.hpp"
#include "cli/render_command.hpp"
#include "cli/run_command.hpp"

namespace {

// A number option's check: at least `least`, or above it when `strictly` (CLI::PositiveNumber's message
// names the range 0 to the largest double, which reads as if 0 were in it).
CLI::Validator atLeast(double least, bool strictly = false) {
  return CLI::Validator(
      [least, strictly](std::string& text) -> std::string {
        char* end = nullptr;
        const double v = std::strtod(text.c_str(), &end);
        if (end == text.c_str() || *end != '\0') return "expected a number, got '" + text + "'";
        if (strictly ? !(v > least) : !(v >= least))
          return std::string(strictly ? "must be above " : "must be at least ") +
                 CLI::detail::to_string(least) + ", got " + text;
        return "";
      },
      "");
}
CLI::Validator above(double least) {
  return atLeast(least, true);
}

}  // namespace

int main(int argc, char** argv) {
  CLI::App app{
      "graindrop: discrete-element simulation of cohesive granular flows (linear spring-dashpot contacts, "
      "Coulomb friction, hysteretic cohesion; Bullet broadphase)"};
  app.require_subcommand(1);

  gd::RunOptions run;
  CLI::App* runCmd = app.add_subcommand(
      "run",
      "Run a scene file and write its outputs (summary.json, trajectory.csv, walls.csv); a scene with "
      "[[sweep]] entries runs once per combination of their values, into <out>/<key=value,...>/ "
      "with an index in <out>/sweep.csv");
  runCmd->add_option("scene", run.scene, "Scene file (TOML), e.g. scenes/quickstart.toml")->required();
  runCmd->add_option("--out", run.outDir,
                     "Output directory (default: the scene's [output] directory, else renders/<scene name>; "
                     "a sweep's runs go in directories below it)");
  runCmd
      ->add_option(
          "--set", run.sets,
          "Override a scene value, e.g. --set material.restitution=0.4 or --set walls.0.remove_at=1e-3 "
          "(repeatable; values are TOML, strings may carry units: --set material.cohesion_force='\"100 "
          "nN\"')")
      ->expected(1)
      ->multi_option_policy(CLI::MultiOptionPolicy::TakeAll);
  runCmd
      ->add_option("--threads", run.threads,
                   "Worker threads (default: all hardware threads); results do not depend on it")
      ->check(atLeast(1));
  runCmd->add_flag("--quiet,-q", run.quiet, "No progress output");

  gd::RenderOptions render;
  CLI::App* renderCmd = app.add_subcommand(
      "render", "Draw the frames of a scene's [[render]] views from a checkpoint or a trajectory");
  renderCmd->add_option("scene", render.scene, "Scene file with the [[render]] views")->required();
  renderCmd
      ->add_option("--from", render.from, "checkpoint.bin (one frame) or trajectory.csv (a frame per output)")
      ->required()
      ->check(CLI::ExistingFile);
  renderCmd->add_option("--out", render.outDir, "Output directory (default: renders/<scene name>)");
  renderCmd->add_option("--view", render.views, "Only this view (repeatable)")
      ->expected(1)
      ->multi_option_policy(CLI::MultiOptionPolicy::TakeAll);
  renderCmd
      ->add_option("--opened", render.opened,
                   "Time the aperture opened, s, for co-moving views (default: the checkpoint's)")
      ->check(atLeast(0));

  gd::MovieOptions movie;
  CLI::App* movieCmd = app.add_subcommand(
      "movie", "Encode a directory of frame_NNNNNN.png to an MP4 (H.264) movie with ffmpeg");
  movieCmd->add_option("directory", movie.directory, "Directory of frames, e.g. renders/quickstart/contacts")
      ->required();
  movieCmd->add_option("--output,-o", movie.output, "Movie file (default: <directory>.mp4)");
  movieCmd->add_option("--fps", movie.fps, "Frames per second (default 25)")->check(atLeast(1e-3));

  gd::AnalyzeOptions analyze;
  CLI::App* analyzeCmd = app.add_subcommand("analyze",
                                            "The paper's stream observables from runs with snapshots: "
                                            "profiles, droplets, separations, fits, plots");
  analyzeCmd
      ->add_option(
          "runs", analyze.runs,
          "Run directories (with snapshots.h5 and summary.json), or a sweep's directory (its finished "
          "runs, from sweep.csv); several runs: the lambda0 fit")
      ->required();
  // The analysis's numbers, each with the bound that keeps it meaningful.
  auto number = [&](const char* name, auto& value, const char* help, CLI::Validator check) {
    analyzeCmd->add_option(name, value, help)->check(check);
  };
  number("--transient", analyze.transient, "s after the hopper opened left out (default 0.02)", atLeast(0));
  number("--saturation-depth", analyze.saturationDepth, "m below the aperture for N_sat (default 0.2)",
         above(0));
  number("--droplet-depth", analyze.dropletDepth,
         "m below the aperture where droplets are measured (default 0.2)", above(0));
  number("--droplet-minimum", analyze.dropletMinimum, "Grains of the smallest droplet (default 30)",
         atLeast(1));
  number("--skip-droplets", analyze.dropletSkip,
         "The first droplets to cross the measuring depth left out (the paper: 1000; default 0)", atLeast(0));
  bool noPlots = false;
  analyzeCmd->add_flag("--no-plots", noPlots, "CSV and JSON only");

  // Usage errors exit with 2, as bad scenes do, after a line that says what is wrong.
  if (argc > 1 && argv[1][0] != '-') {
    bool known = false;
    for (const CLI::App* c : app.get_subcommands([](const CLI::App*) { return true; }))
      known = known || c->get_name() == argv[1];
    if (!known) {
      std::fprintf(stderr,
                   "graindrop: error: unknown command '%s' (run, render, movie, analyze; see --help)\n",
                   argv[1]);
      return 2;
    }
  }
  try {
    app.parse(argc, argv);
  } catch (const CLI::ParseError& e) {
    if (e.get_exit_code() == 0) return app.exit(e);  // --help
    std::fprintf(stderr, "graindrop: error: %s\nRun with --help for more information.\n", e.what());
    return 2;
  }
  analyze.plots = !noPlots;
  try {
    if (*analyzeCmd) return gd::analyzeCommand(analyze);
    if (*runCmd) return gd::runCommand(run);
    if (*renderCmd) return gd::renderCommand(render);
    if (*movieCmd) return gd::movieCommand(movie);
  } catch (const std::exception& e) {  // the commands report their own errors; this is the last resort
    std::fprintf(stderr, "graindrop: error: %s\n", e.what());
    return 1;
  }
  return 0;
}
