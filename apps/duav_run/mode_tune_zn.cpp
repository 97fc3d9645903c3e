// Reaction-curve tuning mode (--tune-zn [FILE]): a step in tau_u on the lightly stabilised
// vehicle (simulation or rig with --hw), a FOPDT fit of the response by the tangent method and
// by least squares (duav/tuning.hpp), and the PID gains of Table 1's formula and of the classic
// Ziegler-Nichols table, written as runnable configs:
//   tune_zn.json, step_response.csv, pid_table1.yaml, pid_zn_classic.yaml, step_response.png
// into --output (default out/tune_zn-<config name>).

#include <iomanip>
#include <iostream>

#include "analysis_common.hpp"
#include "duav/error.hpp"
#include "duav/experiment.hpp"
#include "duav/output_folder.hpp"
#include "duav/tuning.hpp"
#include "duav/version.hpp"
#include "mode.hpp"

namespace po = boost::program_options;

namespace duav::cli {
namespace {

void add_options(po::options_description& opts) {
  // clang-format off
  opts.add_options()
    ("tune-zn", po::value<std::string>()->implicit_value("", "")->value_name("FILE"),
        "the step test FILE (configs/experiments/tune_zn_*.yaml: its config and step_test:); "
        "without FILE the built-in step test on --config");
  // clang-format on
}

void print_model(std::ostream& out, const char* name, const FopdtModel& m, const FopdtModel* se,
                 double rmse) {
  out << "  " << std::left << std::setw(15) << name << std::right << std::setprecision(5)
      << "K = " << m.gain_K;
  if (se) out << " +- " << std::setprecision(2) << se->gain_K << std::setprecision(5);
  out << " mm/us, L = " << m.delay_L_s;
  if (se) out << " +- " << std::setprecision(2) << se->delay_L_s << std::setprecision(5);
  out << " s, T = " << m.time_constant_T_s;
  if (se) out << " +- " << std::setprecision(2) << se->time_constant_T_s << std::setprecision(5);
  out << " s (rmse " << std::setprecision(3) << rmse << " mm)\n";
}

void print_gains(std::ostream& out, const char* name, const PidGains& g) {
  out << "  " << std::left << std::setw(34) << name << std::right << std::setprecision(5) << "Kp "
      << std::setw(9) << g.kp << "  KI " << std::setw(9) << g.ki << "  KD " << std::setw(9) << g.kd
      << "\n";
}

int run(const CommonOptions& common, const po::variables_map& vm) {
  const std::string file = vm["tune-zn"].as<std::string>();
  // Without a file: the built-in test, the defaults of the step_test: keys.
  StepTestSpec spec = file.empty() ? parse_step_test_spec("{}", "built-in step test", ".")
                                   : load_step_test_spec(file);
  const std::optional<ExperimentConfig> loaded =
      analysis::load_experiment_config(common, vm, spec.config_path, spec.overrides, "--tune-zn",
                                       "configs/experiments/tune_zn_sim.yaml");
  if (!loaded) return kExitBadInput;
  const ExperimentConfig& config = *loaded;
  complete_from_config(spec, config);
  if (vm.count("duration")) {
    std::cerr << "duav_run: --duration does not apply to --tune-zn (step_test.duration_s)\n";
    return kExitBadInput;
  }
  const std::string out_dir =
      common.output.empty() ? "out/tune_zn-" + config.run.name : common.output;
  // Created and locked before the experiment: a bad folder is refused (exit 2) before any
  // flight, and a second run into it while this one writes is refused too.
  const OutputFolder folder = OutputFolder::claim(out_dir);

  bool is_rig = false;
  auto process = analysis::make_process(config, vm, &is_rig);
  auto controller = make_step_test_controller(spec.test);
  IdentificationExperimentParams ramp;
  ramp.duration_s = spec.test.duration_s;
  ramp.stabiliser = spec.test.stabiliser;
  const WaypointReference reference(identification_waypoints(ramp, config.initial.z_mm));
  IdentificationRecorder recorder;
  if (!common.quiet) {
    std::cerr << "tune-zn: " << (is_rig ? "rig" : "simulation") << ", step of " << spec.test.step_us
              << " us at t = " << spec.test.step_time_s << " s, " << spec.test.duration_s << " s\n";
  }
  const ExperimentResult run_result =
      analysis::run_recorded(config, *process, *controller, reference, spec.test.duration_s,
                             "tune_zn-" + config.run.name, "step_test", recorder);
  if (run_result.aborted) {
    write_identification_data(out_dir, recorder.data(), "step_test.csv");
    std::cerr << "duav_run: step test aborted: " << run_result.summary.outcome
              << "; the data so far are in " << out_dir << "/step_test.csv\n";
    return kExitFailure;
  }
  TuningResult result;
  try {
    result = tune_from_step_test(recorder.data(), spec);
  } catch (const Error&) {
    write_identification_data(out_dir, recorder.data(), "step_test.csv");
    std::cerr << "duav_run: the step test's data are in " << out_dir << "/step_test.csv\n";
    throw;
  }
  write_tuning_outputs(out_dir, result, spec, config);
  const bool figure = analysis::run_figure_script(
      "plot_step_response.py", {out_dir, "--output", out_dir + "/step_response.png"});

  if (!common.quiet) {
    std::cout << "reaction curve of the stabilised vehicle (tau_u step " << spec.test.step_us
              << " us):\n";
    print_model(std::cout, "tangent", result.tangent.model, nullptr, result.tangent.rmse);
    if (result.least_squares) {
      print_model(std::cout, "least squares", result.least_squares->model,
                  &result.least_squares->std_error, result.least_squares->rmse);
    } else {
      std::cout << "  least squares failed: " << result.least_squares_error << "\n";
    }
    print_gains(std::cout, "Table 1 (as printed)", result.table1);
    print_gains(std::cout, "classic ZN, stabilised vehicle", result.classic_rule);
    print_gains(std::cout, "classic ZN + stabiliser (to fly)", result.classic_total);
    std::cout << "  outputs in " << out_dir << " (pid_table1.yaml, pid_zn_classic.yaml"
              << (figure ? ", step_response.png" : "") << ")\n";
  }
  return kExitOk;
}

}  // namespace

const Mode kTuneZnMode{
    "tune-zn",
    "tune-zn",
    "reaction-curve tuning: PID gains by Table 1 and by Ziegler-Nichols",
    "--tune-zn[=FILE] [--config FILE] [--hw DEVICE] [options]",
    "Steps tau_u on the lightly stabilised vehicle (in simulation, or on the rig with --hw), "
    "fits a first-order-plus-dead-time model by the tangent method and by least squares, and "
    "writes the PID gains of Table 1's formula and of the classic Ziegler-Nichols table as "
    "runnable configs: tune_zn.json, step_response.csv, pid_table1.yaml, pid_zn_classic.yaml "
    "and step_response.png into --output (default out/tune_zn-<run.name>). The step test's "
    "length is step_test.duration_s: --duration does not apply.",
    "--tune-zn=configs/experiments/tune_zn_sim.yaml\n"
    "tune on the simulated plant; then run out/tune_zn-sim_pid/pid_table1.yaml with --config\n"
    "--tune-zn --config configs/hw_pid.yaml --hw /dev/ttyACM0\n"
    "the built-in step test on the rig\n",
    "Tuning options",
    add_options,
    run,
    {&kRigMode, nullptr}};

}  // namespace duav::cli
