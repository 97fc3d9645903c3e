// Identification mode (--identify [FILE]): flies the identification experiment (lift-off under a
// light stabiliser, then a PRBS and/or steps in tau_u) in simulation or on the rig (--hw), fits
// b, c and fbar_b of eq. (1)-(2) and the rig-effect terms the file names by least squares
// (duav/identification_fit.hpp), says which named terms the data cannot identify, and writes
//   identification.json   estimates, standard errors, covariance, fit quality (and, in
//                         simulation, the true values and z-scores)
//   identification.csv    the data with the fitted z and the residual
//   plant_identified.yaml a plant: section for configs
//   identification.png    the fit-quality figure (scripts/plot_identification.py)
// into --output (default out/identify-<config name>).

#include <cmath>
#include <cstdio>
#include <iomanip>
#include <iostream>

#include "analysis_common.hpp"
#include "duav/error.hpp"
#include "duav/experiment.hpp"
#include "duav/identification.hpp"
#include "duav/output_folder.hpp"
#include "duav/version.hpp"
#include "mode.hpp"

namespace po = boost::program_options;

namespace duav::cli {
namespace {

void add_options(po::options_description& opts) {
  // clang-format off
  opts.add_options()
    ("identify", po::value<std::string>()->implicit_value("", "")->value_name("FILE"),
        "the identification experiment FILE (configs/experiments/identify_*.yaml: its config, "
        "excitation and fit); without FILE the built-in experiment on --config");
  // clang-format on
}

void print_estimate(std::ostream& out, const char* name, const Estimate& e, const char* unit,
                    std::optional<double> truth) {
  out << "  " << std::left << std::setw(18) << name << std::right << std::setw(14)
      << std::setprecision(6) << e.value << " +- " << std::setw(10) << std::setprecision(3)
      << e.std_error << "  " << std::left << std::setw(12) << unit;
  if (truth) {
    out << std::right << " true " << std::setw(12) << std::setprecision(6) << *truth;
    if (e.std_error > 0.0) {
      out << "  (" << std::showpos << std::fixed << std::setprecision(2)
          << (e.value - *truth) / e.std_error << " sigma)" << std::noshowpos;
      out.unsetf(std::ios::fixed);
    }
  }
  out << "\n";
}

int run(const CommonOptions& common, const po::variables_map& vm) {
  const std::string file = vm["identify"].as<std::string>();
  // Without a file: the built-in experiment, the defaults of the experiment: and fit: keys.
  IdentificationSpec spec = file.empty()
                                ? parse_identification_spec("{}", "built-in experiment", ".")
                                : load_identification_spec(file);
  const std::optional<ExperimentConfig> loaded =
      analysis::load_experiment_config(common, vm, spec.config_path, spec.overrides, "--identify",
                                       "configs/experiments/identify_sim.yaml");
  if (!loaded) return kExitBadInput;
  const ExperimentConfig& config = *loaded;
  complete_from_config(spec, config);
  if (vm.count("duration")) {
    const double d = vm["duration"].as<double>();
    if (!(d > spec.experiment.stabiliser.lift_time_s)) {
      std::cerr << "duav_run: --duration must exceed the lift time ("
                << spec.experiment.stabiliser.lift_time_s << " s)\n";
      return kExitBadInput;
    }
    spec.experiment.duration_s = d;
  }
  const std::string out_dir =
      common.output.empty() ? "out/identify-" + config.run.name : common.output;
  // Created and locked before the experiment: a bad folder is refused (exit 2) before any
  // flight, and a second run into it while this one writes is refused too.
  const OutputFolder folder = OutputFolder::claim(out_dir);

  bool is_rig = false;
  auto process = analysis::make_process(config, vm, &is_rig);
  auto controller = make_excitation_controller(spec.experiment);
  const WaypointReference reference(identification_waypoints(spec.experiment, config.initial.z_mm));
  IdentificationRecorder recorder;
  if (!common.quiet) {
    std::cerr << "identify: " << (is_rig ? "rig" : "simulation") << ", "
              << spec.experiment.duration_s << " s at " << process->sample_time_s() * 1000.0
              << " ms; PRBS " << spec.experiment.excitation.prbs.amplitude_us << " us, "
              << spec.experiment.excitation.steps.size()
              << " steps from t = " << spec.experiment.excitation.start_s << " s\n";
  }
  const ExperimentResult run_result =
      analysis::run_recorded(config, *process, *controller, reference, spec.experiment.duration_s,
                             "identify-" + config.run.name, controller->name(), recorder);
  if (run_result.aborted) {
    write_identification_data(out_dir, recorder.data());
    std::cerr << "duav_run: identification experiment aborted: " << run_result.summary.outcome
              << "; the data so far are in " << out_dir << "/identification.csv\n";
    return kExitFailure;
  }

  IdentificationResult fit;
  try {
    fit = fit_plant_model(recorder.data(), spec.fit);
  } catch (const Error&) {
    write_identification_data(out_dir, recorder.data());
    std::cerr << "duav_run: the data are in " << out_dir << "/identification.csv\n";
    throw;
  }
  std::optional<TruePlant> truth;
  if (!is_rig) truth = true_plant_of(config, spec.fit.disturbance_frequencies_rad_s);
  const std::string provenance = std::string(is_rig ? "rig" : "simulation") + " experiment, " +
                                 config.source_file + (file.empty() ? "" : " with " + file) +
                                 ", duav " + kVersion;
  write_identification_outputs(out_dir, recorder.data(), fit, config.plant.mass_kg, provenance,
                               truth, run_result.summary.counters);
  const bool figure = analysis::run_figure_script(
      "plot_identification.py", {out_dir, "--output", out_dir + "/identification.png"});

  for (const RefusedTerm& t : fit.refused)
    std::cerr << "duav_run: identification: " << t.reason << "\n";
  if (!common.quiet) {
    std::cout << "identification (" << fit.samples_used << " samples in " << fit.stretches.size()
              << " stretches; residual " << std::setprecision(4) << fit.residual_std_mm
              << " mm, noise estimate ";
    if (fit.noise_std_estimate_mm > 0.0) {
      std::cout << fit.noise_std_estimate_mm << " mm";
    } else {
      std::cout << "0 (quantised data)";
    }
    std::cout << "; condition number " << std::setprecision(3) << fit.condition_number << "):\n";
    const auto t = [&](double v) { return truth ? std::optional<double>(v) : std::nullopt; };
    print_estimate(std::cout, "b", fit.b_mm_s2_per_us, "mm/s^2/us", t(config.plant.b_mm_s2_per_us));
    print_estimate(std::cout, "c", fit.c_mm_s2, "mm/s^2", t(config.plant.c_mm_s2));
    print_estimate(std::cout, fit.friction_estimated ? "fbar_b/m" : "fbar_b/m (fixed)",
                   fit.friction_accel_mm_s2, "mm/s^2", t(config.plant.friction_accel_mm_s2()));
    print_estimate(std::cout, "fbar_b", fit.friction_force_N(config.plant.mass_kg), "N",
                   t(config.plant.friction_force_N));
    for (std::size_t h = 0; h < fit.disturbance.size(); ++h) {
      const DisturbanceEstimate& d = fit.disturbance[h];
      const std::string w = std::to_string(d.frequency_rad_s).substr(0, 5);
      print_estimate(std::cout, ("d sin " + w + "t").c_str(), d.sine_mm_s2, "mm/s^2",
                     truth ? t(truth->disturbance[h].sine_mm_s2.value) : std::nullopt);
      print_estimate(std::cout, ("d cos " + w + "t").c_str(), d.cosine_mm_s2, "mm/s^2",
                     truth ? t(truth->disturbance[h].cosine_mm_s2.value) : std::nullopt);
    }
    for (const TermEstimate& te : fit.terms) {
      const std::optional<double> tv = truth ? true_term_value(*truth, te.name) : std::nullopt;
      print_estimate(std::cout, te.name.c_str(), {te.value, te.std_error}, "", tv);
      std::cout << "    " << term_key(te.term) << ": t = " << std::setprecision(3) << te.t_ratio()
                << (te.significant() ? ", significant" : ", NOT significant")
                << " at 5 % (|t| > 1.96); ";
      if (std::isnan(te.resolution_mm_s2)) {
        std::cout << "standard error " << 100.0 * te.std_error / std::fabs(te.value)
                  << " % of the estimate\n";
      } else {
        std::cout << "changes z'' by +- " << te.resolution_mm_s2
                  << " mm/s^2 at the envelope's edge\n";
      }
    }
    if (is_rig) {
      // Late or stale ticks break the zero-order-hold timing the fit assumes.
      std::cout << "  rig:";
      for (const auto& [name, value] : run_result.summary.counters) {
        if (name == "rig_stale_ticks" || name == "rig_missed_ticks" ||
            name == "rig_tick_late_p99_us" || name == "rig_watchdog_trips") {
          std::cout << " " << name.substr(4) << " " << value;
        }
      }
      std::cout << "\n";
    }
    std::cout << "  outputs in " << out_dir << " (plant_identified.yaml"
              << (figure ? ", identification.png" : "") << ")\n";
  }
  return kExitOk;
}

}  // namespace

const Mode kIdentifyMode{
    "identify",
    "identify",
    "estimate eq. (1)-(2) and the named rig effects from an experiment",
    "--identify[=FILE] [--config FILE] [--hw DEVICE] [options]",
    "Flies the identification experiment (lift-off under a light stabiliser, then a PRBS "
    "and/or steps in tau_u), in simulation or on the rig with --hw, fits b, c and fbar_b of "
    "eq. (1)-(2) and the rig-effect terms the file names (fit.terms: thrust_curvature, "
    "drag_linear, drag_quadratic, ground_effect, motor_lag) by least squares, refuses with the "
    "reason a named term the data cannot identify, and writes identification.json (estimates, "
    "standard errors, "
    "covariance, fit quality; in simulation the true values too), identification.csv, "
    "plant_identified.yaml (a plant: section for configs) and identification.png into "
    "--output (default out/identify-<run.name>). --config replaces the experiment file's "
    "config:; --duration must exceed the lift time.",
    "--identify=configs/experiments/identify_sim.yaml\n"
    "identify the simulated plant and compare with its true values\n"
    "--identify=configs/experiments/identify_hw.yaml --hw /dev/ttyACM0\n"
    "identify the rig\n",
    "Identification options",
    add_options,
    run,
    {&kRigMode, nullptr}};

}  // namespace duav::cli
