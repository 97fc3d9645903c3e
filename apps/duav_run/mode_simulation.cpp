// Default mode: one simulated experiment from --config.

#include <iostream>
#include <optional>

#include "duav/config.hpp"
#include "duav/runner.hpp"
#include "mode.hpp"

namespace po = boost::program_options;

namespace duav::cli {

// The simulation and the rig (mode_rig.cpp) end a run the same way.
int fly_and_report(const ExperimentConfig& config, Process& process, const RunSettings& settings,
                   bool quiet) {
  install_signal_handlers();
  const ExperimentResult result =
      run_experiment(config, process, settings, std::cerr, &stop_flag());
  if (!quiet) {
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

namespace {

void add_options(po::options_description& opts) {
  // clang-format off
  opts.add_options()
    ("realtime", po::value<double>()->implicit_value(1.0, "")->value_name("FACTOR"),
        "pace the simulation to the wall clock, FACTOR times faster (default 1), and publish "
        "live on the LCM bus (simulation only: the rig always runs in real time)")
    ("lcm-url", po::value<std::string>()->value_name("URL"),
        "publish live on this LCM bus (default telemetry.lcm_url, else $LCM_DEFAULT_URL, else "
        "udpm://239.255.76.67:7667?ttl=0), even when the run is not paced");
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
  return fly_and_report(config, *process, settings, common.quiet);
}

}  // namespace

const Mode kSimulationMode{
    "simulation",
    "",
    "one simulated experiment from a config (the default mode)",
    "--config FILE [--realtime[=FACTOR]] [--lcm-url URL] [options]",
    "Simulates the experiment of the config FILE (plant, controller, reference, disturbance, "
    "noise) and writes summary.json (every metric, the effective config, seed, version), "
    "timeseries.csv (one row per output.csv_decimation ticks) and run.lcmlog (every event as "
    "LCM messages) into --output, default out/<run.name>. It prints the summary table.\n\n"
    "Unpaced, a simulation runs as fast as the CPU allows and records everything in "
    "run.lcmlog; it publishes live on the LCM bus only when asked: --realtime, --lcm-url or "
    "telemetry.publish: true (docs/telemetry.md).",
    "--config configs/sim_fsmfc.yaml\n"
    "the paper's scenario with F-SMFC; outputs in out/sim_fsmfc\n"
    "-c configs/sim_pid.yaml --set noise.std_mm=0.5 --seed 7 -o out/noisy\n"
    "PID with 0.5 mm of measurement noise, seed 7\n"
    "--config configs/sim_smc.yaml --duration 30 --realtime\n"
    "the first 30 s at wall-clock pace, live on the LCM bus (watch it with scripts/lcm-spy)\n",
    "Simulation options",
    add_options,
    run,
    {nullptr, nullptr}};

}  // namespace duav::cli
