#include "plant_model.hpp"

#include <algorithm>
#include <limits>
#include <string>

#include "duav/error.hpp"
#include "duav/plant_thrust.hpp"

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

PlantModel::PlantModel(const PlantParams& p, const Disturbance& disturbance)
    : m_(p),
      d_(disturbance),
      thrust_kind_(p.effects.thrust.kind),
      ground_effect_(p.effects.ground_effect),
      ge_quarter_radius_(0.25 * p.effects.rotor_radius_mm),
      ge_offset_(p.effects.rotor_height_at_z0_mm),
      ge_quarter_radius_sq_(ge_quarter_radius_ * ge_quarter_radius_),
      k1_(p.effects.drag_linear_per_s),
      k2_(p.effects.drag_quadratic_per_mm),
      has_drag_(k1_ != 0.0 || k2_ != 0.0),
      inv_lag_T_(1.0 / p.lag.time_constant_s),
      inv_motor_T_(p.effects.motor_lag_time_constant_s > 0.0
                       ? 1.0 / p.effects.motor_lag_time_constant_s
                       : 0.0) {
  const RigEffects& e = p.effects;
  int n = 2;
  if (m_.lag == PlantLag::kActuator) layout_.actuator = n++;
  if (e.motor_lag_time_constant_s > 0.0) layout_.motor = n++;
  if (m_.lag == PlantLag::kSensor) layout_.sensor = n++;
  layout_.size = n;
  pwm_slot_ = layout_.motor >= 0 ? layout_.motor : layout_.actuator;
  has_lags_ = n > 2;
  if (!(e.motor_lag_time_constant_s >= 0.0)) {
    throw InvalidArgument("plant model: the motor lag time constant must be >= 0");
  }
  if (!(k1_ >= 0.0) || !(k2_ >= 0.0)) {
    throw InvalidArgument("plant model: drag coefficients must be >= 0");
  }
  switch (thrust_kind_) {
    case ThrustMap::Kind::kLinear:
      break;
    case ThrustMap::Kind::kPolynomial:
      if (e.thrust.coefficients.size() < 2) {
        throw InvalidArgument("plant model: a thrust polynomial needs at least a_0 and a_1");
      }
      poly_ = e.thrust.coefficients;
      break;
    case ThrustMap::Kind::kTable: {
      const auto& tp = e.thrust.table_pwm_us;
      const auto& tk = e.thrust.table_thrust_kgf;
      if (tp.size() < 2 || tp.size() != tk.size()) {
        throw InvalidArgument("plant model: a thrust table needs >= 2 (PWM, kgf) pairs");
      }
      for (std::size_t i = 0; i < tp.size(); ++i) {
        if (i > 0 && !(tp[i] > tp[i - 1] && tk[i] > tk[i - 1])) {
          throw InvalidArgument("plant model: the thrust table must increase strictly");
        }
        table_p_.push_back(tp[i]);
        // z'' = T/m - g with T = m_T g: g (m_T / m - 1).
        table_a_.push_back(kStandardGravity_mm_s2 * (tk[i] / p.mass_kg - 1.0));
      }
      break;
    }
  }
  if (ground_effect_ && !(p.ground_z_mm + ge_offset_ > ge_quarter_radius_)) {
    throw InvalidArgument(
        "plant model: the ground effect needs the rotor above R/4 at the ground stop");
  }
}

double PlantModel::table_accel(double pwm_us) const {
  // Segment i holds pwm in [p_i, p_{i+1}]; the end segments extend beyond the table.
  const auto it = std::upper_bound(table_p_.begin() + 1, table_p_.end() - 1, pwm_us);
  const auto i = static_cast<std::size_t>(it - table_p_.begin()) - 1;
  const double w = (pwm_us - table_p_[i]) / (table_p_[i + 1] - table_p_[i]);
  return table_a_[i] + w * (table_a_[i + 1] - table_a_[i]);
}

double PlantModel::thrust_slope(double pwm_us) const {
  switch (thrust_kind_) {
    case ThrustMap::Kind::kLinear:
      return m_.b;
    case ThrustMap::Kind::kPolynomial: {
      const double x = pwm_us - m_.tau0;
      double sum = 0.0;
      for (std::size_t k = poly_.size(); k-- > 1;)
        sum = sum * x + static_cast<double>(k) * poly_[k];
      return sum;
    }
    case ThrustMap::Kind::kTable: {
      const auto it = std::upper_bound(table_p_.begin() + 1, table_p_.end() - 1, pwm_us);
      const auto i = static_cast<std::size_t>(it - table_p_.begin()) - 1;
      return (table_a_[i + 1] - table_a_[i]) / (table_p_[i + 1] - table_p_[i]);
    }
  }
  return 0.0;
}

StateVector PlantModel::pack(const PlantState& s) const {
  StateVector x{};
  x[StateLayout::kZ] = s.z_mm;
  x[StateLayout::kV] = s.zdot_mm_s;
  const double lagged = std::isfinite(s.lagged_command_us) ? s.lagged_command_us : s.applied_pwm_us;
  if (layout_.actuator >= 0) {
    x[static_cast<std::size_t>(layout_.actuator)] = layout_.motor >= 0 ? lagged : s.applied_pwm_us;
  }
  if (layout_.motor >= 0) x[static_cast<std::size_t>(layout_.motor)] = s.applied_pwm_us;
  if (layout_.sensor >= 0) x[static_cast<std::size_t>(layout_.sensor)] = s.sensed_z_mm;
  return x;
}

PlantState PlantModel::unpack(double t, const double* x, double u_us, PlantMode mode) const {
  PlantState s;
  s.t_s = t;
  s.z_mm = x[StateLayout::kZ];
  s.zdot_mm_s = x[StateLayout::kV];
  s.applied_pwm_us = thrust_pwm(x, u_us);
  s.lagged_command_us = layout_.actuator >= 0 ? x[layout_.actuator] : u_us;
  s.sensed_z_mm = layout_.sensor >= 0 ? x[layout_.sensor] : x[StateLayout::kZ];
  s.mode = mode;
  return s;
}

}  // namespace detail

double thrust_accel_mm_s2(const PlantParams& params, double pwm_us) {
  return detail::PlantModel(params, Disturbance()).thrust_accel(pwm_us);
}

double thrust_kgf(const PlantParams& params, double pwm_us, double z_mm) {
  const detail::PlantModel model(params, Disturbance());
  return params.mass_kg * model.ground_factor(z_mm) *
         (1.0 + model.thrust_accel(pwm_us) / kStandardGravity_mm_s2);
}

double hover_pwm_us(const PlantParams& params, double lo_us, double hi_us) {
  const detail::PlantModel model(params, Disturbance());
  // Scan in 1-us cells for the first rising sign change, then bisect it to rounding.
  const int cells = std::max(1, static_cast<int>(std::ceil(hi_us - lo_us)));
  double a = lo_us, fa = model.thrust_accel(a);
  for (int i = 1; i <= cells; ++i) {
    const double b = i == cells ? hi_us : lo_us + i;
    const double fb = model.thrust_accel(b);
    if (fa <= 0.0 && fb >= 0.0 && fb > fa) {
      double l = a, h = b;
      for (int k = 0; k < 200 && h - l > 1e-12; ++k) {
        const double m = 0.5 * (l + h);
        (model.thrust_accel(m) < 0.0 ? l : h) = m;
      }
      return 0.5 * (l + h);
    }
    a = b;
    fa = fb;
  }
  return std::numeric_limits<double>::quiet_NaN();
}

namespace detail {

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
