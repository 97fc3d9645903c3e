#include "duav/experiment.hpp"

#include <cmath>
#include <exception>
#include <optional>
#include <sstream>
#include <string>
#include <utility>

#include "duav/error.hpp"
#include "duav/metrics.hpp"
#include "duav/pacer.hpp"

namespace duav {

ReferenceSample ReferencePrefilter::output(const ReferenceSample& r) const {
  ReferenceSample y;
  y.z_mm = x_;
  y.zdot_mm_s = (r.z_mm - x_) / T_;
  y.zddot_mm_s2 = (r.zdot_mm_s - y.zdot_mm_s) / T_;
  return y;
}

ReferenceSample ReferencePrefilter::start(const ReferenceSample& r0) {
  // At rest on the reference's initial value, as the vehicle of eq. (30) is.
  x_ = r0.z_mm;
  last_r_ = r0.z_mm;
  return output(r0);
}

ReferenceSample ReferencePrefilter::update(const ReferenceSample& r, double dt_s) {
  // For r(t) = r0 + s t on [0, h]: x(h) = r(h) - s T + (x0 - r0 + s T) exp(-h / T).
  const double slope = (r.z_mm - last_r_) / dt_s;
  x_ = r.z_mm - slope * T_ + (x_ - last_r_ + slope * T_) * std::exp(-dt_s / T_);
  last_r_ = r.z_mm;
  return output(r);
}

Experiment::Experiment(Process& process, Controller& controller, const Reference& reference,
                       CommandChain chain, VelocityEstimator estimator, ExperimentOptions options)
    : process_(process),
      controller_(controller),
      reference_(reference),
      chain_(chain),
      estimator_(estimator),
      options_(options) {}

namespace {

/// Why the run left the running phase early.
struct Abort {
  bool requested = false;
  std::string reason;
  RunPhase phase = RunPhase::kLanding;
};

/// The message of the exception in flight, for the outcome of a failed run.
std::string current_exception_text() {
  try {
    throw;
  } catch (const std::exception& e) {
    return e.what();
  } catch (...) {
    return "unknown exception";
  }
}

}  // namespace

ExperimentResult Experiment::run(const RunInfo& info, const std::atomic<bool>* stop_requested) {
  const double dt = process_.sample_time_s();
  const std::int64_t n_ticks = static_cast<std::int64_t>(std::llround(options_.duration_s / dt));
  const bool wall_clock = process_.is_realtime();
  const bool pace = !wall_clock && options_.realtime_factor > 0.0;
  Pacer pacer(pace ? dt / options_.realtime_factor : dt);
  const int decimation = std::max(1, options_.sink_decimation);

  RunMetrics metrics(reference_.segments());
  RunSummary summary;
  summary.run_id = info.run_id;
  summary.controller = info.controller;
  const std::int64_t wall_start_ns = monotonic_ns();

  // Each phase change carries the controller's counters at that moment (status_t).
  auto phase_event = [&](RunPhase phase, std::string message, double t_s) {
    return PhaseEvent{phase, std::move(message), t_s, controller_.counters()};
  };
  auto emit_phase = [&](RunPhase phase, std::string message, double t_s) {
    const PhaseEvent event = phase_event(phase, std::move(message), t_s);
    for (auto* s : sinks_) s->on_phase(event);
  };

  const bool prefilter = options_.reference_prefilter_time_constant_s > 0.0;
  ReferencePrefilter ref_filter(prefilter ? options_.reference_prefilter_time_constant_s : 1.0);
  auto tracked_at = [&](std::int64_t k, const ReferenceSample& r) {
    if (!prefilter) return r;
    return k == 0 ? ref_filter.start(r) : ref_filter.update(r, dt);
  };

  TickRecord rec;
  Abort abort;
  std::int64_t tick = 0;
  std::int64_t descent_ticks = -1;  // -1: no descent flown
  DescentEnd descent_end = DescentEnd::kFlying;
  auto finish = [&](std::string outcome) {
    summary.outcome = std::move(outcome);
    summary.final_phase = RunPhase::kDone;
    summary.overall = metrics.overall();
    summary.segments = metrics.per_segment();
    summary.counters = process_.counters();
    for (auto& c : controller_.counters()) summary.counters.push_back(std::move(c));
    if (pace) summary.counters.emplace_back("missed_deadlines", pacer.missed_deadlines());
    if (descent_ticks >= 0) {
      // The descent's record (docs/rig.md, "Landing"): how long, and whether it saw the ground.
      summary.counters.emplace_back("landing_ticks", descent_ticks);
      summary.counters.emplace_back("landing_touchdown",
                                    descent_end == DescentEnd::kLanded ? 1 : 0);
    }
    summary.ticks = tick;
    summary.wall_time_s = static_cast<double>(monotonic_ns() - wall_start_ns) * 1e-9;
  };
  try {
    for (auto* s : sinks_) s->on_run_start(info);
    Measurement m = process_.start();
    controller_.reset();
    chain_.reset(m.applied_pwm_us);
    estimator_.reset(m.z_mm, 0.0);
    if (pace) pacer.start();
    emit_phase(RunPhase::kRunning, "running", m.t_s);
    int stale_run = 0;
    double last_zdot_mm_s = 0.0;  // carried into the landing's records
    // The reading's plausibility, where the process says what its sensor can read (the rig).
    const std::optional<SensorRange> range = process_.sensor_range();
    std::optional<SensorCheck> sensor;
    if (range)
      sensor.emplace(options_.safety.sensor, *range, options_.landing.touchdown_altitude_mm, dt,
                     options_.hover_pwm_us, options_.b_mm_s2_per_us);

    for (; tick < n_ticks; ++tick) {
      const double t = static_cast<double>(tick) * dt;
      if (stop_requested && stop_requested->load()) {
        abort = {true, "stop requested (signal)", RunPhase::kLanding};
        break;
      }
      const ReferenceSample ref = reference_.at(t);
      const ReferenceSample tracked = tracked_at(tick, ref);
      const double zdot = tick == 0 ? 0.0 : estimator_.update(m, dt);
      last_zdot_mm_s = zdot;
      ControllerInput in{t, dt, tick == 0 ? m.z_mm : estimator_.altitude_mm(), zdot, tracked};
      const double tau_u = controller_.update(in);
      const CommandOutput cmd = chain_.process(tau_u, dt);
      controller_.on_applied(cmd.tau_u_applied_us);
      estimator_.on_applied(cmd.tau_u_applied_us);

      // Metrics judge tracking of the true altitude where the process knows it (simulation),
      // else the measurement (rig).
      const double z_for_metrics = std::isfinite(m.z_true_mm) ? m.z_true_mm : m.z_mm;
      const double error = z_for_metrics - ref.z_mm;
      metrics.add(t, error, cmd.tau_u_applied_us, cmd.saturated, dt);

      const double control_error_mm = m.z_mm - tracked.z_mm;
      rec.command = cmd;
      // The record only for a tick a sink receives: a sweep runs without sinks, and the wall
      // clock read alone was a twentieth of its tick.
      const bool emit = !sinks_.empty() && tick % decimation == 0;
      if (emit) {
        rec.tick = tick;
        rec.t_s = t;
        rec.wall_time_us = wall_clock_us();
        rec.ref = ref;
        rec.tracked = tracked;
        rec.meas = m;
        rec.zdot_estimate_mm_s = zdot;
        rec.error_mm = error;
        rec.control_error_mm = control_error_mm;
        rec.gains = controller_.telemetry();
        rec.phase = RunPhase::kRunning;
      }

      const SensorFault sensor_fault =
          sensor ? sensor->update(m.z_mm, m.status != SampleStatus::kStale, cmd.pwm_us,
                                  wall_clock ? static_cast<double>(monotonic_ns()) * 1e-9 : t)
                 : SensorFault::kNone;
      if (controller_.faulted()) {
        // An external controller that stopped answering: its last command was held as long as
        // allowed (controller.external.hold_ticks).
        abort = {true, controller_.fault(), RunPhase::kFailsafe};
      } else if (cmd.status == CommandStatus::kNonFinite) {
        abort = {true, "controller returned a non-finite command", RunPhase::kLanding};
      } else if (sensor_fault != SensorFault::kNone) {
        abort = {true, sensor->reason(), RunPhase::kFailsafe};
      } else if (m.status == SampleStatus::kFailsafe) {
        abort = {true, "device reports failsafe", RunPhase::kFailsafe};
      } else if (options_.safety.max_altitude_mm > 0.0 &&
                 m.z_mm > options_.safety.max_altitude_mm) {
        std::ostringstream os;
        os << "altitude " << m.z_mm << " mm above safety.max_altitude_mm "
           << options_.safety.max_altitude_mm;
        abort = {true, os.str(), RunPhase::kLanding};
      } else if (options_.safety.max_tracking_error_mm > 0.0 &&
                 std::fabs(control_error_mm) > options_.safety.max_tracking_error_mm) {
        std::ostringstream os;
        os << "tracking error " << control_error_mm << " mm beyond safety.max_tracking_error_mm "
           << options_.safety.max_tracking_error_mm;
        abort = {true, os.str(), RunPhase::kLanding};
      }
      stale_run = m.status == SampleStatus::kStale ? stale_run + 1 : 0;
      if (!abort.requested && options_.safety.max_stale_ticks > 0 &&
          stale_run > options_.safety.max_stale_ticks) {
        abort = {true, "lost link: no telemetry for " + std::to_string(stale_run) + " ticks",
                 RunPhase::kFailsafe};
      }
      // An aborting tick's command is never sent: the descent's first command replaces it, and
      // the descent records this tick with what was sent.
      if (abort.requested) break;
      if (emit) {
        for (auto* s : sinks_) s->on_tick(rec);
      }
      if (pace) pacer.wait_for_tick(tick + 1);
      m = process_.step(cmd.pwm_us);
    }

    // The controlled descent (duav/descent.hpp) after every abort, and after a completed run on
    // a process that must land; a simulated run that completed ends where it ended, so that its
    // records are those of the run. Then the safest state (the rig disarms here), before the
    // counters are read, so that summary.json includes the descent.
    if (abort.requested || process_.lands_after_run()) {
      const double t_start = static_cast<double>(tick) * dt;
      if (abort.requested && abort.phase != RunPhase::kLanding) {
        emit_phase(abort.phase, abort.reason, t_start);
      }
      emit_phase(RunPhase::kLanding,
                 abort.requested ? "controlled descent: " + abort.reason
                                 : std::string("controlled descent after the run"),
                 t_start);
      const ActuatorLimits& lim = chain_.limits();
      Descent descent(options_.landing,
                      DescentVehicle{options_.hover_pwm_us, lim.pwm_min_us, lim.pwm_max_us, dt});
      descent.start(last_zdot_mm_s);
      // The descent's records carry the last gains of the run (the controller is no longer
      // updated); the reference goes on as defined, so that the error column stays meaningful.
      rec.gains = controller_.telemetry();
      for (;;) {
        // A sensor found implausible is not believed again in this flight: the descent flies
        // blind at its floor to the timeout (duav/descent.hpp).
        const bool trusted =
            m.status != SampleStatus::kStale && (!sensor || sensor->fault() == SensorFault::kNone);
        const DescentCommand d = descent.update(m.z_mm, trusted);
        if (!sinks_.empty() && tick % decimation == 0) {
          rec.tick = tick;
          rec.t_s = static_cast<double>(tick) * dt;
          rec.wall_time_us = wall_clock_us();
          rec.ref = reference_.at(rec.t_s);
          rec.tracked = rec.ref;
          rec.meas = m;
          rec.zdot_estimate_mm_s = d.zdot_mm_s;
          rec.error_mm = (std::isfinite(m.z_true_mm) ? m.z_true_mm : m.z_mm) - rec.ref.z_mm;
          rec.control_error_mm = m.z_mm - rec.ref.z_mm;
          rec.command = CommandOutput{rec.command.tau_u_requested_us,
                                      d.pwm_us - lim.tau_esc0_us,
                                      d.pwm_us,
                                      false,
                                      false,
                                      CommandStatus::kOk};
          rec.phase = RunPhase::kLanding;
          for (auto* s : sinks_) s->on_tick(rec);
        }
        if (pace) pacer.wait_for_tick(tick + 1);
        m = process_.step(d.pwm_us);
        ++tick;
        if (d.done) break;
      }
      descent_ticks = descent.ticks();
      descent_end = descent.end();
    }
    process_.safe_stop();
  } catch (...) {
    // The vehicle first: nothing else is attempted before the process is in its safest state.
    process_.safe_stop();
    // Then the outputs are closed as after an abort, with what failed as the outcome ("error:",
    // as a sweep counts failed runs) and the counters after the safe stop, so that a failed run
    // leaves the same complete record. A sink that fails now must not hide the original error.
    try {
      finish("error: " + current_exception_text());
    } catch (...) {
    }
    for (auto* s : sinks_) {
      try {
        s->on_phase(phase_event(RunPhase::kDone, summary.outcome, static_cast<double>(tick) * dt));
        s->on_run_end(summary);
      } catch (...) {
      }
    }
    throw;
  }

  finish(abort.requested ? "aborted: " + abort.reason : "completed");
  emit_phase(RunPhase::kDone, summary.outcome, static_cast<double>(tick) * dt);
  for (auto* s : sinks_) s->on_run_end(summary);

  ExperimentResult result;
  result.summary = summary;
  result.aborted = abort.requested;
  return result;
}

}  // namespace duav
