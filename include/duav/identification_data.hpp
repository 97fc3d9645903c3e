#pragma once
// The data an identification fits: one sample per control tick (time, measured z, the held
// command), and the telemetry sink that records them from the experiment loop.

#include <limits>
#include <vector>

#include "duav/telemetry.hpp"

namespace duav {

struct IdentificationSample {
  double t_s = 0.0;
  double z_mm = 0.0;      ///< measured altitude at t_s
  double tau_u_us = 0.0;  ///< command applied (zero-order hold) from t_s to the next sample
  bool valid = true;      ///< false: stale or failsafe telemetry, or outside the running phase
  double z_true_mm = std::numeric_limits<double>::quiet_NaN();  ///< simulation only
};

struct IdentificationData {
  std::vector<IdentificationSample> samples;  ///< strictly increasing t_s
};

/// Collects IdentificationData from the experiment loop's ticks (running phase only).
class IdentificationRecorder final : public TelemetrySink {
 public:
  void on_run_start(const RunInfo&) override {}
  void on_tick(const TickRecord& tick) override;
  void on_phase(const PhaseEvent&) override {}
  void on_run_end(const RunSummary&) override {}
  const IdentificationData& data() const { return data_; }

 private:
  IdentificationData data_;
};

}  // namespace duav
