#pragma once
// Shared by the identification and tuning modes (mode_identify.cpp, mode_tune_zn.cpp): their
// experiment config, the process to fly (simulation, or the rig with --hw), the recorded run, and
// the figure script.

#include <boost/program_options.hpp>
#include <iostream>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "duav/config.hpp"
#include "duav/identification.hpp"
#include "duav/process.hpp"
#include "duav/rig.hpp"
#include "duav/run_builder.hpp"
#include "mode.hpp"

// Set by apps/analysis.cmake: the scripts folder of this source tree and its Python.
#ifndef DUAV_ANALYSIS_SCRIPTS
#define DUAV_ANALYSIS_SCRIPTS ""
#endif
#ifndef DUAV_ANALYSIS_PYTHON
#define DUAV_ANALYSIS_PYTHON "python3"
#endif

namespace duav::cli::analysis {

/// The experiment config of an analysis mode: --config, else the experiment file's config:,
/// with the file's set: overrides first and the command line's after (the command line wins).
/// Empty, after saying why, when neither names a config; `flag` and `example` go into that
/// message (e.g. "--identify", "configs/experiments/identify_sim.yaml").
inline std::optional<ExperimentConfig> load_experiment_config(
    const CommonOptions& common, const boost::program_options::variables_map& vm,
    const std::string& spec_config_path, std::vector<std::string> overrides,
    const std::string& flag, const std::string& example) {
  const std::string config_path = common.config.empty() ? spec_config_path : common.config;
  if (config_path.empty()) {
    std::cerr << "duav_run: " << flag << " needs an experiment config: give --config FILE, or a "
              << "file with config: (" << flag << "=" << example << ")\n";
    return std::nullopt;
  }
  const auto cli_overrides = overrides_from(common, vm);
  overrides.insert(overrides.end(), cli_overrides.begin(), cli_overrides.end());
  return load_config(config_path, overrides);
}

/// Flies `controller` along `reference` for duration_s, every tick into `recorder` (the fits
/// need the command as it was held between ticks, not between logged rows), stoppable by
/// SIGINT/SIGTERM like any run.
inline ExperimentResult run_recorded(const ExperimentConfig& config, Process& process,
                                     Controller& controller, const Reference& reference,
                                     double duration_s, const std::string& run_id,
                                     const std::string& controller_name,
                                     IdentificationRecorder& recorder) {
  RunOverrides overrides;
  overrides.duration_s = duration_s;
  ExperimentOptions options = make_experiment_options(config, overrides);
  options.sink_decimation = 1;
  ConfiguredRun run(config, process, controller, reference, options);
  run.add_sink(&recorder);
  RunInfo info = run.info(run_id);
  info.controller = controller_name;
  install_signal_handlers();
  return run.run(info, &stop_flag());
}

/// The rig when the rig mode's --hw is given (with its --baud and --dry-run), else the simulated
/// plant of the config. `is_rig` tells which.
inline std::unique_ptr<Process> make_process(const ExperimentConfig& config,
                                             const boost::program_options::variables_map& vm,
                                             bool* is_rig) {
  *is_rig = vm.count("hw") > 0;
  if (!*is_rig) return make_simulated_process(config);
  RigCommandLine cli;
  cli.device = vm["hw"].as<std::string>();
  if (vm.count("baud")) cli.baud = vm["baud"].as<int>();
  cli.dry_run = vm.count("dry-run") > 0;
  return make_rig_process(config, cli);
}

/// Runs scripts/<script> with `args` through the project's Python; a missing or failing script
/// is a warning (the data files are what matters). Returns whether it succeeded.
inline bool run_figure_script(const std::string& script, const std::vector<std::string>& args) {
  const char* env_dir = std::getenv("DUAV_SCRIPTS");
  const char* env_py = std::getenv("DUAV_PYTHON");
  const std::string dir = env_dir ? env_dir : DUAV_ANALYSIS_SCRIPTS;
  const std::string python = env_py ? env_py : DUAV_ANALYSIS_PYTHON;
  if (dir.empty()) {
    std::cerr << "duav_run: warning: no scripts folder known; skipping the figure (set "
                 "$DUAV_SCRIPTS)\n";
    return false;
  }
  std::vector<std::string> argv{python, dir + "/" + script};
  argv.insert(argv.end(), args.begin(), args.end());
  if (run_program(argv) != 0) {
    std::cerr << "duav_run: warning: " << script << " failed; the figure is missing (the data "
              << "files are complete)\n";
    return false;
  }
  return true;
}

}  // namespace duav::cli::analysis
