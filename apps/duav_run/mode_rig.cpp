// Rig mode (--hw DEVICE): the same experiment as a simulation, flown through the Arduino (or
// duav_emulator, or the firmware in simavr) by RigProcess (docs/rig.md).

#include <iostream>
#include <optional>

#include "duav/config.hpp"
#include "duav/rig.hpp"
#include "duav/runner.hpp"
#include "mode.hpp"

namespace po = boost::program_options;

namespace duav::cli {
namespace {

void add_options(po::options_description& opts) {
  // clang-format off
  opts.add_options()
    ("hw", po::value<std::string>()->value_name("DEVICE"),
        "fly the rig through the Arduino (or duav_emulator) at the serial DEVICE, e.g. "
        "/dev/ttyACM0, instead of simulating")
    ("baud", po::value<int>()->value_name("N"), "serial baud rate (default hardware.baud)")
    ("dry-run", "talk to the device but never arm it: the ESC stays at minimum");
  // clang-format on
}

int run(const CommonOptions& common, const po::variables_map& vm) {
  if (common.config.empty()) {
    std::cerr << "duav_run: give --config FILE with --hw (e.g. configs/hw_fsmfc.yaml)\n";
    return kExitBadInput;
  }
  RunSettings settings;
  settings.quiet = common.quiet;
  if (const int rc = run_settings_from(vm, settings); rc != kExitOk) return rc;
  if (settings.realtime_factor) {
    std::cerr << "duav_run: --realtime does not apply to --hw: the rig always runs in real time\n";
    return kExitBadInput;
  }
  ExperimentConfig config = load_config(common.config, overrides_from(common, vm));
  settings.output_dir = common.output.empty() ? default_output_dir(config) : common.output;

  RigCommandLine rig;
  rig.device = vm["hw"].as<std::string>();
  if (vm.count("baud")) rig.baud = vm["baud"].as<int>();
  rig.dry_run = vm.count("dry-run") > 0;
  if (rig.dry_run) {
    // The vehicle stays on the ground, so the tracking error grows by design.
    config.safety.max_tracking_error_mm = 0.0;
  }
  auto process = make_rig_process(config, rig);
  if (!common.quiet) {
    std::cerr << "duav_run: rig at " << rig.device << ", " << process->params().baud << " baud"
              << (rig.dry_run ? ", dry run (ESC held at minimum)" : "");
    if (process->params().spin_wait_us > 0.0) {
      std::cerr << ", spinning the last " << process->params().spin_wait_us << " us of each tick";
    }
    std::cerr << "; arming takes " << (rig.dry_run ? 0.0 : process->params().esc_arming_time_s)
              << " s\n";
  }
  // The loop safe-stops the rig however the run ends (descent, disarm) before it closes the
  // outputs; an exception then reaches main's one error handler.
  return fly_and_report(config, *process, settings, common.quiet);
}

}  // namespace

const Mode kRigMode{
    "rig",
    "hw",
    "fly the experiment on the rig (Arduino, ESC, laser altimeter)",
    "--hw DEVICE --config FILE [--baud N] [--dry-run] [options]",
    "Flies the experiment of the config FILE (configs/hw_*.yaml, with a hardware: section) on "
    "the rig at DEVICE, in real time, with the safety limits of the config; read docs/rig.md "
    "before a first flight. However the run ends (completed, a limit, a lost link, SIGINT or "
    "SIGTERM) the vehicle descends and is disarmed before the outputs are closed: "
    "summary.json, timeseries.csv and run.lcmlog as in a simulation, in --output (default "
    "out/<run.name>). Live telemetry is published on the LCM bus.\n\n"
    "--identify and --tune-zn take --hw DEVICE too, to run their experiment on the rig.",
    "--hw /dev/ttyACM0 --config configs/hw_fsmfc.yaml\n"
    "fly the paper's scenario with F-SMFC\n"
    "--hw /dev/ttyACM0 -c configs/hw_pid.yaml --dry-run --duration 10\n"
    "check the link and the sensors for 10 s without arming the ESC\n",
    "Rig options",
    add_options,
    run,
    {&kSimulationMode, nullptr}};

}  // namespace duav::cli
