// duav_run: runs one altitude-control experiment from a YAML config. It only parses the command
// line and wires the parts; everything else lives in the libraries.
//
// Exit codes: 0 success, 1 runtime failure (solver, serial, aborted run), 2 bad input.

#include <boost/program_options.hpp>

#include <atomic>
#include <csignal>
#include <filesystem>
#include <iostream>
#include <optional>
#include <string>
#include <vector>

#include "duav/config.hpp"
#include "duav/error.hpp"
#include "duav/runner.hpp"
#include "duav/version.hpp"

namespace po = boost::program_options;

namespace {

constexpr int kExitOk = 0;
constexpr int kExitFailure = 1;
constexpr int kExitBadInput = 2;

std::atomic<bool> g_stop{false};

extern "C" void on_signal(int) { g_stop.store(true); }

void install_signal_handlers() {
  struct sigaction sa {};
  sa.sa_handler = on_signal;
  sigemptyset(&sa.sa_mask);
  sigaction(SIGINT, &sa, nullptr);
  sigaction(SIGTERM, &sa, nullptr);
}

struct Cli {
  std::string config;
  std::string output;
  std::vector<std::string> sets;
  std::optional<std::uint64_t> seed;
  std::optional<double> duration_s;
  std::optional<double> realtime;
  std::optional<std::string> lcm_url;
  bool quiet = false;
};

int run_simulation(const Cli& cli) {
  std::vector<std::string> overrides = cli.sets;
  if (cli.seed) overrides.push_back("run.seed=" + std::to_string(*cli.seed));
  const duav::ExperimentConfig config = duav::load_config(cli.config, overrides);

  duav::RunSettings settings;
  settings.output_dir = cli.output.empty() ? duav::default_output_dir(config) : cli.output;
  settings.duration_s = cli.duration_s;
  settings.realtime_factor = cli.realtime;
  settings.lcm_url = cli.lcm_url;
  settings.quiet = cli.quiet;

  auto process = duav::make_simulated_process(config);
  install_signal_handlers();
  const duav::ExperimentResult result =
      duav::run_experiment(config, *process, settings, std::cerr, &g_stop);
  if (!cli.quiet) {
    duav::print_summary_table(std::cout, result.summary);
    std::cout << "  outputs in " << settings.output_dir << "\n";
  }
  if (result.aborted) {
    std::cerr << "duav_run: run aborted: " << result.summary.outcome << "\n";
    return kExitFailure;
  }
  return kExitOk;
}

}  // namespace

int main(int argc, char** argv) {
  Cli cli;
  po::options_description opts("duav_run: altitude-control experiments for a ducted-fan UAV");
  // clang-format off
  opts.add_options()
    ("help,h", "show this help")
    ("version", "print the duav version")
    ("config,c", po::value<std::string>(&cli.config), "experiment config (YAML)")
    ("output,o", po::value<std::string>(&cli.output), "output folder (default out/<name>)")
    ("set,s", po::value<std::vector<std::string>>(&cli.sets)->composing(),
        "override a config key: --set controller.smc.k1_per_s=0.2 (repeatable)")
    ("seed", po::value<std::uint64_t>(), "random seed (overrides run.seed)")
    ("duration", po::value<double>(), "stop after this many seconds of experiment time")
    ("realtime", po::value<double>()->implicit_value(1.0),
        "pace the simulation to wall-clock time, optionally FACTOR times faster")
    ("lcm-url", po::value<std::string>(), "LCM URL (default $LCM_DEFAULT_URL, else LCM's default)")
    ("quiet,q", "print nothing but errors and warnings");
  // clang-format on

  po::variables_map vm;
  try {
    po::store(po::parse_command_line(argc, argv, opts), vm);
    po::notify(vm);
  } catch (const po::error& e) {
    std::cerr << "duav_run: " << e.what() << "\n(see duav_run --help)\n";
    return kExitBadInput;
  }
  if (vm.count("help")) {
    std::cout << opts << "\nExample: duav_run --config configs/sim_fsmfc.yaml\n";
    return kExitOk;
  }
  if (vm.count("version")) {
    std::cout << "duav " << duav::kVersion << "\n";
    return kExitOk;
  }
  if (vm.count("seed")) cli.seed = vm["seed"].as<std::uint64_t>();
  if (vm.count("duration")) {
    cli.duration_s = vm["duration"].as<double>();
    if (!(*cli.duration_s > 0.0)) {
      std::cerr << "duav_run: --duration must be positive\n";
      return kExitBadInput;
    }
  }
  if (vm.count("realtime")) {
    cli.realtime = vm["realtime"].as<double>();
    if (!(*cli.realtime > 0.0)) {
      std::cerr << "duav_run: --realtime FACTOR must be positive\n";
      return kExitBadInput;
    }
  }
  if (vm.count("lcm-url")) cli.lcm_url = vm["lcm-url"].as<std::string>();
  cli.quiet = vm.count("quiet") > 0;
  if (cli.config.empty()) {
    std::cerr << "duav_run: give --config FILE (see duav_run --help)\n";
    return kExitBadInput;
  }

  try {
    return run_simulation(cli);
  } catch (const duav::ConfigError& e) {
    std::cerr << "duav_run: " << e.what() << "\n";
    return kExitBadInput;
  } catch (const duav::SolverError& e) {
    std::cerr << "duav_run: solver failure: " << e.what() << "\n";
    return kExitFailure;
  } catch (const duav::Error& e) {
    std::cerr << "duav_run: " << e.what() << "\n";
    return kExitFailure;
  } catch (const std::exception& e) {
    std::cerr << "duav_run: internal error: " << e.what() << "\n";
    return kExitFailure;
  }
}
