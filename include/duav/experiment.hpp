#pragma once
// The experiment loop. It knows a Process (simulation or rig), a Controller, a Reference, the
// command chain and its sinks, and nothing about how the process is implemented.

#include <atomic>
#include <memory>
#include <vector>

#include "duav/command_chain.hpp"
#include "duav/controller.hpp"
#include "duav/descent.hpp"
#include "duav/process.hpp"
#include "duav/reference.hpp"
#include "duav/safety_limits.hpp"
#include "duav/telemetry.hpp"
#include "duav/velocity_estimator.hpp"

namespace duav {

struct ExperimentOptions {
  double duration_s = 280.0;
  /// 0 = as fast as possible; otherwise wall time = sim time / factor (absolute deadlines). A
  /// process that is_realtime() is always paced at 1.
  double realtime_factor = 0.0;
  SafetyLimits safety;
  /// The controlled descent (duav/descent.hpp), flown after every abort, and after a completed
  /// run too when the process must land (Process::lands_after_run: the rig).
  LandingParams landing;
  /// Hover thrust of the descent: tau_ESC0 + (-c / b) of the config's plant (eq. 1).
  double hover_pwm_us = 1597.94;
  /// b of eq. (1), for the frozen-sensor check's expected motion.
  double b_mm_s2_per_us = 0.024674;
  /// Time constant of the first-order prefilter on the reference (LagPlacement::kReference);
  /// 0 = the controller tracks the reference as defined.
  double reference_prefilter_time_constant_s = 0.0;
  /// Publish every Nth tick to the sinks (telemetry.rate_hz); metrics use every tick.
  int sink_decimation = 1;
};

struct ExperimentResult {
  RunSummary summary;
  bool aborted = false;
};

/// First-order prefilter T x' = r - x on a sampled reference, advanced exactly for a reference
/// that is linear between samples (first-order hold): exact for piecewise-linear references whose
/// corners fall on sample instants, such as eq. (31) at any sample time dividing 1 s.
class ReferencePrefilter {
 public:
  explicit ReferencePrefilter(double time_constant_s) : T_(time_constant_s) {}
  ReferenceSample start(const ReferenceSample& r0);
  ReferenceSample update(const ReferenceSample& r, double dt_s);

 private:
  ReferenceSample output(const ReferenceSample& r) const;
  double T_;
  double x_ = 0.0;
  double last_r_ = 0.0;
};

class Experiment {
 public:
  Experiment(Process& process, Controller& controller, const Reference& reference,
             CommandChain chain, VelocityEstimator estimator, ExperimentOptions options);
  void add_sink(TelemetrySink* sink) { sinks_.push_back(sink); }
  /// Runs to duration_s, or until stop_requested turns true, then flies the descent (after a
  /// completed run only if process.lands_after_run()) and safe-stops. On an exception the
  /// process is safe-stopped first, then the sinks get on_run_end with the outcome "error: ..."
  /// and the process's counters, then the exception is rethrown.
  ExperimentResult run(const RunInfo& info, const std::atomic<bool>* stop_requested = nullptr);

 private:
  Process& process_;
  Controller& controller_;
  const Reference& reference_;
  CommandChain chain_;
  VelocityEstimator estimator_;
  ExperimentOptions options_;
  std::vector<TelemetrySink*> sinks_;
};

}  // namespace duav
