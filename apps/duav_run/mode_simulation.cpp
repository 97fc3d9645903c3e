// Default mode: one simulated experiment from --config.

#include <iostream>
#include <optional>

#include "duav/config.hpp"
#include "duav/runner.hpp"
#include "mode.hpp"

namespace po = boost::program_options;

namespace duav::cli {
namespace {

void add_options(po::options_description& opts) {
  // clang-format off
  opts.add_options()
    ("duration", po::value<double>(), "stop after this many seconds of experiment time")
    ("realtime", po::value<double>()->implicit_value(1.0),
        "pace the simulation to wall-clock time, optionally FACTOR times faster")
    ("lcm-url", po::value<std::string>(),
        "LCM URL (default $LCM_DEFAULT_URL, else LCM's default)");
  // clang-format on
}

}  // namespace

int run_settings_from(const po::variables_map& vm, RunSettings& settings) {
  if (vm.count("duration")) {
    settings.duration_s = vm["duration"].as<double>();
    if (!(*settings.duration_s > 0.0)) {
      std::cerr << "duav_run: --duration must be positive\n";
      return kExitBadInput;
    }
  }
  if (vm.count("realtime")) {
    settings.realtime_factor = vm["realtime"].as<double>();
    if (!(*settings.realtime_factor > 0.0)) {
      std::cerr << "duav_run: --realtime FACTOR must be positive\n";
      return kExitBadInput;
    }
  }
  if (vm.count("lcm-url")) settings.lcm_url = vm["lcm-url"].as<std::string>();
  return kExitOk;
}

namespace {

int run(const CommonOptions& common, const po::variables_map& vm) {
  if (common.config.empty()) {
    std::cerr << "duav_run: give --config FILE (see duav_run --help)\n";
    return kExitBadInput;
  }
  RunSettings settings;
  settings.quiet = common.quiet;
  if (const int rc = run_settings_from(vm, settings); rc != kExitOk) return rc;
  const ExperimentConfig config = load_config(common.config, overrides_from(common, vm));
  settings.output_dir = common.output.empty() ? default_output_dir(config) : common.output;

  auto process = make_simulated_process(config);
  install_signal_handlers();
  const ExperimentResult result =
      run_experiment(config, *process, settings, std::cerr, &stop_flag());
  if (!common.quiet) {
    print_summary_table(std::cout, result.summary);
    std::cout << "  outputs in " << settings.output_dir << "\n";
  } else {
    print_run_warnings(std::cerr, result.summary, "duav_run: warning: ");
  }
  if (result.aborted) {
    std::cerr << "duav_run: run aborted: " << result.summary.outcome << "\n";
    return kExitFailure;
  }
  return kExitOk;
}

}  // namespace

const Mode kSimulationMode{"simulation", "", add_options, run};

}  // namespace duav::cli
