#pragma once
// Shared by the identification and tuning modes (mode_identify.cpp, mode_tune_zn.cpp): the
// process to fly (simulation, or the rig with --hw), and the figure script.

#include <sys/wait.h>
#include <unistd.h>

#include <boost/program_options.hpp>
#include <iostream>
#include <memory>
#include <string>
#include <vector>

#include "duav/config.hpp"
#include "duav/process.hpp"
#include "duav/rig.hpp"
#include "duav/runner.hpp"

// Set by apps/analysis.cmake: the scripts folder of this source tree and its Python.
#ifndef DUAV_ANALYSIS_SCRIPTS
#define DUAV_ANALYSIS_SCRIPTS ""
#endif
#ifndef DUAV_ANALYSIS_PYTHON
#define DUAV_ANALYSIS_PYTHON "python3"
#endif

namespace duav::cli::analysis {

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
  std::vector<std::string> argv_s{python, dir + "/" + script};
  argv_s.insert(argv_s.end(), args.begin(), args.end());
  std::vector<char*> argv;
  for (auto& a : argv_s) argv.push_back(a.data());
  argv.push_back(nullptr);
  std::cout.flush();
  const pid_t pid = fork();
  if (pid == 0) {
    execvp(argv[0], argv.data());
    _exit(127);
  }
  int status = 0;
  if (pid < 0 || waitpid(pid, &status, 0) < 0 || !WIFEXITED(status) || WEXITSTATUS(status) != 0) {
    std::cerr << "duav_run: warning: " << script << " failed; the figure is missing (the data "
              << "files are complete)\n";
    return false;
  }
  return true;
}

}  // namespace duav::cli::analysis
