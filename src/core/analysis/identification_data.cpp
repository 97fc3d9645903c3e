// The identification data's recorder (include/duav/identification_data.hpp).

#include "duav/identification_data.hpp"

#include <cmath>

namespace duav {

void IdentificationRecorder::on_tick(const TickRecord& tick) {
  // The experiment's record; the descent that follows every flight on the rig (and every
  // abort) is in timeseries.csv, not among the samples to fit.
  if (tick.phase == RunPhase::kLanding) return;
  IdentificationSample s;
  s.t_s = tick.t_s;
  s.z_mm = tick.meas.z_mm;
  s.tau_u_us = tick.command.tau_u_applied_us;
  s.valid = tick.phase == RunPhase::kRunning && tick.meas.status == SampleStatus::kOk &&
            std::isfinite(tick.meas.z_mm) && tick.command.status != CommandStatus::kNonFinite;
  s.z_true_mm = tick.meas.z_true_mm;
  data_.samples.push_back(s);
}

}  // namespace duav
