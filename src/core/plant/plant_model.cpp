#include "plant_model.hpp"

#include <algorithm>
#include <string>

#include "duav/error.hpp"

namespace duav {

double Disturbance::at(double t_s) const {
  double sum = 0.0;
  for (const DisturbanceTerm& term : terms_) {
    switch (term.kind) {
      case DisturbanceTerm::Kind::kSine:
        sum += term.amplitude_mm_s2 * std::sin(term.frequency_rad_s * t_s + term.phase_rad);
        break;
      case DisturbanceTerm::Kind::kConstant:
        sum += term.amplitude_mm_s2;
        break;
      case DisturbanceTerm::Kind::kStep:
        if (term.start_s <= t_s && t_s < term.end_s) sum += term.amplitude_mm_s2;
        break;
    }
  }
  return sum;
}

namespace detail {

DisturbanceSplit::DisturbanceSplit(const Disturbance& d) {
  for (const DisturbanceTerm& term : d.terms()) {
    switch (term.kind) {
      case DisturbanceTerm::Kind::kSine:
        sines_.push_back({term.amplitude_mm_s2, term.frequency_rad_s, term.phase_rad});
        smooth_bound_ += std::abs(term.amplitude_mm_s2);
        break;
      case DisturbanceTerm::Kind::kConstant:
        constant_ += term.amplitude_mm_s2;
        break;
      case DisturbanceTerm::Kind::kStep:
        steps_.push_back({term.amplitude_mm_s2, term.start_s, term.end_s});
        if (std::isfinite(term.start_s)) switches_.push_back(term.start_s);
        if (std::isfinite(term.end_s) && term.end_s < 1e299) switches_.push_back(term.end_s);
        break;
    }
  }
  std::sort(switches_.begin(), switches_.end());
  switches_.erase(std::unique(switches_.begin(), switches_.end()), switches_.end());
}

double DisturbanceSplit::held(double t_s) const {
  double sum = constant_;
  for (const Step& s : steps_) {
    if (s.start <= t_s && t_s < s.end) sum += s.amplitude;
  }
  return sum;
}

double DisturbanceSplit::next_switch_after(double t_s) const {
  auto it = std::upper_bound(switches_.begin(), switches_.end(), t_s);
  return it == switches_.end() ? std::numeric_limits<double>::infinity() : *it;
}

ModelConstants::ModelConstants(const PlantParams& p)
    : b(p.b_mm_s2_per_us),
      c(p.c_mm_s2),
      tau0(p.tau_esc0_us),
      friction(p.friction_accel_mm_s2()),
      ground(p.ground_z_mm),
      top(p.top_stop_z_mm),
      lag_T(p.lag.time_constant_s),
      lag(plant_lag(p.lag)) {}

namespace {
// Friction direction in free flight: without friction there is nothing to hold fixed.
int direction(const ModelConstants& m, int sign) {
  return m.friction > 0.0 ? sign : 0;
}
}  // namespace

Regime settle(const ModelConstants& m, double& z, double& zdot, double a_net) {
  const double f = m.friction;
  if (z <= m.ground && zdot <= 0.0) {
    // Inelastic ground stop: the ground absorbs the downward velocity (the guide bars carry
    // the vehicle onto a rigid base; no rebound is modelled).
    z = m.ground;
    zdot = 0.0;
    if (a_net > f) return {PlantMode::kFree, direction(m, +1)};
    return {PlantMode::kOnGround, 0};
  }
  if (z >= m.top && zdot >= 0.0) {
    z = m.top;
    zdot = 0.0;
    if (a_net < -f) return {PlantMode::kFree, direction(m, -1)};
    return {PlantMode::kAtTopStop, 0};
  }
  if (zdot > 0.0) return {PlantMode::kFree, direction(m, +1)};
  if (zdot < 0.0) return {PlantMode::kFree, direction(m, -1)};
  // At rest between the stops: static friction holds up to fbar_b/m (eq. 2 at z' = 0).
  if (a_net > f) return {PlantMode::kFree, direction(m, +1)};
  if (a_net < -f) return {PlantMode::kFree, direction(m, -1)};
  if (f > 0.0) return {PlantMode::kStuck, 0};
  return {PlantMode::kFree, 0};
}

Regime after_event(const ModelConstants& m, EventKind kind, double& z, double& zdot, double a_net) {
  switch (kind) {
    case EventKind::kVelocityZero:
      zdot = 0.0;
      return settle(m, z, zdot, a_net);
    case EventKind::kGroundContact:
      z = m.ground;
      zdot = 0.0;
      return settle(m, z, zdot, a_net);
    case EventKind::kTopContact:
      z = m.top;
      zdot = 0.0;
      return settle(m, z, zdot, a_net);
    case EventKind::kReleaseUp:
      // The root finder reports the release where a_net - fbar_b/m has just turned positive;
      // settle() on that boundary value could stick again and loop on the same instant.
      zdot = 0.0;
      return {PlantMode::kFree, direction(m, +1)};
    case EventKind::kReleaseDown:
      zdot = 0.0;
      return {PlantMode::kFree, direction(m, -1)};
  }
  return settle(m, z, zdot, a_net);
}

bool releases(const ModelConstants& m, const Regime& r, double a_net, EventKind* kind) {
  const double f = m.friction;
  switch (r.mode) {
    case PlantMode::kStuck:
      if (a_net > f) {
        *kind = EventKind::kReleaseUp;
        return true;
      }
      if (a_net < -f) {
        *kind = EventKind::kReleaseDown;
        return true;
      }
      return false;
    case PlantMode::kOnGround:
      if (a_net > f) {
        *kind = EventKind::kReleaseUp;
        return true;
      }
      return false;
    case PlantMode::kAtTopStop:
      if (a_net < -f) {
        *kind = EventKind::kReleaseDown;
        return true;
      }
      return false;
    case PlantMode::kFree:
      return false;
  }
  return false;
}

void event_functions(const ModelConstants& m, const Regime& r, double z, double zdot, double a_net,
                     double* g) {
  const double f = m.friction;
  switch (r.mode) {
    case PlantMode::kFree:
      g[0] = r.dir != 0 ? r.dir * zdot + (r.armed_velocity ? 0.0 : kVelocityEventTol_mm_s) : 1.0;
      g[1] = z - m.ground + (r.armed_ground ? 0.0 : kContactEventTol_mm);
      g[2] = z - m.top - (r.armed_top ? 0.0 : kContactEventTol_mm);
      return;
    case PlantMode::kStuck:
      g[0] = a_net - f;
      g[1] = a_net + f;
      g[2] = 1.0;
      return;
    case PlantMode::kOnGround:
      g[0] = a_net - f;
      g[1] = 1.0;
      g[2] = 1.0;
      return;
    case PlantMode::kAtTopStop:
      g[0] = a_net + f;
      g[1] = 1.0;
      g[2] = 1.0;
      return;
  }
}

void event_directions(const ModelConstants& /*m*/, const Regime& r, int* dirs) {
  switch (r.mode) {
    case PlantMode::kFree:
      dirs[0] = -1;  // dir z' falling through 0: the vehicle has come to rest and turns
      dirs[1] = -1;  // reaching the ground from above
      dirs[2] = +1;  // reaching the top stop from below
      return;
    case PlantMode::kStuck:
      dirs[0] = +1;
      dirs[1] = -1;
      dirs[2] = 0;
      return;
    case PlantMode::kOnGround:
      dirs[0] = +1;
      dirs[1] = 0;
      dirs[2] = 0;
      return;
    case PlantMode::kAtTopStop:
      dirs[0] = -1;
      dirs[1] = 0;
      dirs[2] = 0;
      return;
  }
}

EventKind event_kind(const Regime& r, int slot) {
  switch (r.mode) {
    case PlantMode::kFree:
      if (slot == 1) return EventKind::kGroundContact;
      if (slot == 2) return EventKind::kTopContact;
      return EventKind::kVelocityZero;
    case PlantMode::kStuck:
      return slot == 0 ? EventKind::kReleaseUp : EventKind::kReleaseDown;
    case PlantMode::kOnGround:
      return EventKind::kReleaseUp;
    case PlantMode::kAtTopStop:
      return EventKind::kReleaseDown;
  }
  return EventKind::kVelocityZero;
}

HeldChannel start_channel(const ModelConstants& m, const Regime& r, double t0, double z,
                          double zdot, double lag, double u, double d_held) {
  HeldChannel ch;
  ch.t0 = t0;
  ch.z0 = z;
  ch.moving = !r.held();
  ch.v0 = ch.moving ? zdot : 0.0;
  ch.lag0 = lag;
  ch.u = u;
  // Thrust b (p - tau0) = b (u - tau0) + b (p0 - u) exp(-tau/T) with the actuator lag.
  ch.accel = m.b * (u - m.tau0) + m.c - m.friction * r.dir + d_held;
  ch.lag_gain = m.lag == PlantLag::kActuator ? m.b * (lag - u) : 0.0;
  return ch;
}

PlantState default_state(const ModelConstants& m) {
  PlantState s;
  s.z_mm = std::min(std::max(s.z_mm, m.ground), m.top);
  s.sensed_z_mm = s.z_mm;
  return s;
}

void check_initial_state(const ModelConstants& m, const PlantState& s) {
  if (!std::isfinite(s.t_s) || !std::isfinite(s.z_mm) || !std::isfinite(s.zdot_mm_s) ||
      !std::isfinite(s.applied_pwm_us) || !std::isfinite(s.sensed_z_mm)) {
    throw Error("plant initial state: every value must be finite");
  }
  if (s.z_mm < m.ground || s.z_mm > m.top) {
    throw Error("plant initial state: z = " + std::to_string(s.z_mm) +
                " mm lies outside the stops [" + std::to_string(m.ground) + ", " +
                std::to_string(m.top) + "] mm");
  }
}

}  // namespace detail
}  // namespace duav
