// System identification of eq. (1)-(2) (include/duav/identification.hpp).

#include "duav/identification.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <limits>
#include <sstream>
#include <stdexcept>

#include "duav/error.hpp"

namespace duav {

// ---- PRBS ------------------------------------------------------------------------------------

namespace {

/// Feedback taps of maximum-length LFSRs (Xilinx XAPP052, Table 3), by register length.
const std::vector<std::vector<int>>& lfsr_taps() {
  static const std::vector<std::vector<int>> taps{{},
                                                  {},
                                                  {2, 1},
                                                  {3, 2},
                                                  {4, 3},
                                                  {5, 3},
                                                  {6, 5},
                                                  {7, 6},
                                                  {8, 6, 5, 4},
                                                  {9, 5},
                                                  {10, 7},
                                                  {11, 9},
                                                  {12, 6, 4, 1},
                                                  {13, 4, 3, 1},
                                                  {14, 5, 3, 1},
                                                  {15, 14},
                                                  {16, 15, 13, 4},
                                                  {17, 14},
                                                  {18, 11},
                                                  {19, 6, 2, 1},
                                                  {20, 17}};
  return taps;
}

}  // namespace

Prbs::Prbs(PrbsParams params) : params_(params) {
  const int n = params_.order;
  if (n < 2 || n > 20) throw std::invalid_argument("Prbs: order must be 2..20");
  if (!(params_.bit_time_s > 0.0)) throw std::invalid_argument("Prbs: bit_time_s must be > 0");
  const std::uint32_t full = (1u << n) - 1u;
  std::uint32_t state = params_.seed & full;
  if (state == 0) throw std::invalid_argument("Prbs: the seed must be nonzero in its low bits");
  std::uint32_t mask = 0;
  for (int t : lfsr_taps()[static_cast<std::size_t>(n)]) mask |= 1u << (t - 1);
  bits_.resize(full);
  for (std::uint32_t k = 0; k < full; ++k) {
    bits_[k] = (state & 1u) ? 1 : -1;
    const std::uint32_t feedback = static_cast<std::uint32_t>(__builtin_parity(state & mask));
    state = ((state << 1) | feedback) & full;
  }
}

int Prbs::bit(std::int64_t n) const {
  const auto p = static_cast<std::int64_t>(bits_.size());
  return bits_[static_cast<std::size_t>(((n % p) + p) % p)];
}

double Prbs::at(double t_s) const {
  if (params_.amplitude_us == 0.0 || t_s < 0.0) return 0.0;
  // The small offset keeps a sample time that lands on a bit edge (t = k * bit_time up to
  // rounding) on the new bit.
  const auto n = static_cast<std::int64_t>(std::floor(t_s / params_.bit_time_s + 1e-9));
  return params_.amplitude_us * bit(n);
}

// ---- the experiment's controller -------------------------------------------------------------

namespace {

class ExcitationController final : public Controller {
 public:
  explicit ExcitationController(const IdentificationExperimentParams& p)
      : p_(p),
        prbs_(p.excitation.prbs.amplitude_us != 0.0 ? p.excitation.prbs
                                                    : PrbsParams{0.0, 1.0, 2, 1}) {
    if (!(p_.prior.b_mm_s2_per_us > 0.0)) {
      throw std::invalid_argument("identification: the prior b must be > 0");
    }
    for (std::size_t i = 1; i < p_.excitation.steps.size(); ++i) {
      if (!(p_.excitation.steps[i].t_s > p_.excitation.steps[i - 1].t_s)) {
        throw std::invalid_argument("identification: step times must increase");
      }
    }
  }
  const char* name() const override { return "identification"; }
  void reset() override {
    started_ = false;
    v_filtered_ = 0.0;
  }
  double update(const ControllerInput& in) override {
    const StabiliserParams& s = p_.stabiliser;
    if (!started_) {
      last_z_ = in.z_mm;
      started_ = true;
    } else if (in.dt_s > 0.0) {
      const double raw = (in.z_mm - last_z_) / in.dt_s;
      last_z_ = in.z_mm;
      const double tau = s.velocity_filter_time_constant_s;
      const double alpha = tau > 0.0 ? 1.0 - std::exp(-in.dt_s / tau) : 1.0;
      v_filtered_ += alpha * (raw - v_filtered_);
    }
    const double e = in.z_mm - in.ref.z_mm;
    const double e_dot = v_filtered_ - in.ref.zdot_mm_s;
    // Hover feed-forward from the prior, -c/b (eq. 1 with z'' = 0).
    const double hover = -p_.prior.c_mm_s2 / p_.prior.b_mm_s2_per_us;
    const double u = hover - s.kp_us_per_mm * e - s.kd_us_s_per_mm * e_dot + excitation(in.t_s);
    tel_.kp = s.kp_us_per_mm;
    tel_.kd = s.kd_us_s_per_mm;
    return u;
  }
  const ControllerTelemetry& telemetry() const override { return tel_; }

 private:
  double excitation(double t_s) const {
    const double t = t_s - p_.excitation.start_s;
    if (t < 0.0) return 0.0;
    double offset = 0.0;
    for (const InputStep& st : p_.excitation.steps) {
      if (t + 1e-9 >= st.t_s) offset = st.offset_us;
    }
    return offset + prbs_.at(t);
  }

  IdentificationExperimentParams p_;
  Prbs prbs_;
  ControllerTelemetry tel_;
  bool started_ = false;
  double last_z_ = 0.0;
  double v_filtered_ = 0.0;
};

}  // namespace

std::unique_ptr<Controller> make_excitation_controller(const IdentificationExperimentParams& p) {
  return std::make_unique<ExcitationController>(p);
}

std::vector<Waypoint> identification_waypoints(const IdentificationExperimentParams& p,
                                               double z0_mm) {
  const StabiliserParams& s = p.stabiliser;
  if (!(s.lift_time_s > 0.0) || !(p.duration_s > s.lift_time_s)) {
    throw std::invalid_argument("identification: need 0 < lift_time_s < duration_s");
  }
  return {{0.0, z0_mm}, {s.lift_time_s, s.setpoint_mm}, {p.duration_s, s.setpoint_mm}};
}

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

// ---- the fit ---------------------------------------------------------------------------------

double estimate_noise_std_mm(const std::vector<double>& z) {
  std::vector<double> d2;
  for (std::size_t k = 1; k + 1 < z.size(); ++k) {
    const double d = z[k + 1] - 2.0 * z[k] + z[k - 1];
    if (std::isfinite(d)) d2.push_back(std::fabs(d));
  }
  if (d2.empty()) return 0.0;
  std::nth_element(d2.begin(), d2.begin() + static_cast<std::ptrdiff_t>(d2.size() / 2), d2.end());
  const double median = d2[d2.size() / 2];
  // A second difference of white noise has variance 6 sigma^2; the median of |N(0, s^2)| is
  // 0.6745 s. Quantised data (an ADC channel) without noise repeat codes, so that most second
  // differences are exactly 0 and so is the estimate: their error is not white noise.
  return median / 0.6744897501960817 / std::sqrt(6.0);
}

Estimate IdentificationResult::friction_force_N(double mass_kg) const {
  return {friction_accel_mm_s2.value * mass_kg / 1000.0,
          friction_accel_mm_s2.std_error * mass_kg / 1000.0};
}

namespace {

/// Removes the projection onto span{1, tau} from x over one stretch (Frisch-Waugh-Lovell), and
/// returns the intercept and slope that were removed.
std::pair<double, double> project_out_line(const std::vector<double>& tau_centred, double tau_mean,
                                           double sum_tau2, double* x, std::size_t n) {
  double mean = 0.0;
  for (std::size_t i = 0; i < n; ++i) mean += x[i];
  mean /= static_cast<double>(n);
  double cov = 0.0;
  for (std::size_t i = 0; i < n; ++i) cov += tau_centred[i] * (x[i] - mean);
  const double slope = cov / sum_tau2;
  for (std::size_t i = 0; i < n; ++i) x[i] -= mean + slope * tau_centred[i];
  return {mean - slope * tau_mean, slope};
}

}  // namespace

IdentificationResult fit_plant_model(const IdentificationData& data, const FitParams& fp) {
  const auto& s = data.samples;
  const std::size_t n = s.size();
  if (n < 10) throw Error("identification: only " + std::to_string(n) + " samples recorded");
  for (std::size_t k = 1; k < n; ++k) {
    if (!(s[k].t_s > s[k - 1].t_s)) {
      throw Error("identification: sample times must increase strictly (sample " +
                  std::to_string(k) + ")");
    }
  }
  IdentificationResult res;
  res.friction_estimated = fp.friction == FitParams::Friction::kEstimate;

  // Noise level from the valid samples, for the direction test and as a check of the fit.
  {
    std::vector<double> z;
    for (const auto& x : s) z.push_back(x.valid ? x.z_mm : std::nan(""));
    res.noise_std_estimate_mm = estimate_noise_std_mm(z);
  }

  // z' by a centred local line fit; unknown (NaN) where the window is not all valid.
  res.velocity_estimate_mm_s.assign(n, std::nan(""));
  std::vector<int> direction(n, 0);
  {
    const double mean_dt = (s.back().t_s - s.front().t_s) / static_cast<double>(n - 1);
    const auto w =
        static_cast<std::size_t>(std::max(1.0, std::round(fp.velocity_half_window_s / mean_dt)));
    std::vector<std::size_t> invalid_before(n + 1, 0);  // prefix count of invalid samples
    for (std::size_t k = 0; k < n; ++k) invalid_before[k + 1] = invalid_before[k] + !s[k].valid;
    bool uniform = true;
    for (std::size_t k = 1; k < n && uniform; ++k) {
      uniform = std::fabs(s[k].t_s - s[k - 1].t_s - mean_dt) < 1e-6 * mean_dt;
    }
    // Altitudes relative to the first valid one keep the running sums small; invalid samples
    // enter them as 0 (no window that contains one is used).
    double z_ref = 0.0;
    for (const auto& x : s) {
      if (x.valid) {
        z_ref = x.z_mm;
        break;
      }
    }
    std::vector<double> zr(n);
    for (std::size_t k = 0; k < n; ++k) zr[k] = s[k].valid ? s[k].z_mm - z_ref : 0.0;
    const double half = static_cast<double>(w);
    // Uniform sampling: slope = sum j z_{k+j} / (h sum j^2), with the sums slid along in O(1).
    const double sum_j2 = half * (half + 1.0) * (2.0 * half + 1.0) / 3.0;
    double A = 0.0, B = 0.0;  // sum z_i and sum (i - k) z_i over the window of k
    if (uniform && 2 * w < n) {
      for (std::size_t i = 0; i <= 2 * w; ++i) {
        A += zr[i];
        B += (static_cast<double>(i) - half) * zr[i];
      }
    }
    for (std::size_t k = w; k + w < n; ++k) {
      if (uniform && k > w) {
        // Window k-1 -> k: z_{k-1-w} leaves, z_{k+w} enters, every offset drops by one.
        A += zr[k + w] - zr[k - 1 - w];
        B += half * zr[k - 1 - w] + (half + 1.0) * zr[k + w] - A;
      }
      if (invalid_before[k + w + 1] - invalid_before[k - w] != 0) continue;
      double v = 0.0, stt = 0.0;
      if (uniform) {
        stt = mean_dt * mean_dt * sum_j2;
        v = B / (mean_dt * sum_j2);
      } else {
        double tm = 0.0, zm = 0.0;
        for (std::size_t j = k - w; j <= k + w; ++j) {
          tm += s[j].t_s - s[k].t_s;
          zm += zr[j];
        }
        const double m = static_cast<double>(2 * w + 1);
        tm /= m;
        zm /= m;
        double stz = 0.0;
        for (std::size_t j = k - w; j <= k + w; ++j) {
          const double dt = s[j].t_s - s[k].t_s - tm;
          stt += dt * dt;
          stz += dt * (zr[j] - zm);
        }
        v = stz / stt;
      }
      res.velocity_estimate_mm_s[k] = v;
      const double se = res.noise_std_estimate_mm / std::sqrt(stt);
      const double z = s[k].z_mm;
      const bool clear_of_stops =
          z > fp.ground_z_mm + fp.contact_margin_mm && z < fp.top_stop_z_mm - fp.contact_margin_mm;
      if (clear_of_stops && std::fabs(v) > std::max(fp.min_speed_mm_s, fp.sign_confidence * se)) {
        direction[k] = v > 0.0 ? 1 : -1;
      }
    }
  }

  // Stretches: maximal runs of one known direction, long enough.
  for (std::size_t k = 0; k < n;) {
    if (direction[k] == 0) {
      ++k;
      continue;
    }
    std::size_t e = k;
    while (e + 1 < n && direction[e + 1] == direction[k]) ++e;
    if (s[e].t_s - s[k].t_s >= fp.min_stretch_s && e - k + 1 >= 10) {
      Stretch st;
      st.first = k;
      st.last = e;
      st.direction = direction[k];
      res.stretches.push_back(st);
    }
    k = e + 1;
  }
  if (res.stretches.empty()) {
    std::ostringstream os;
    os << "identification: no usable data: no stretch of at least " << fp.min_stretch_s
       << " s where the vehicle is clear of the stops (margin " << fp.contact_margin_mm
       << " mm) and moves in a known direction (|z'| > " << fp.min_speed_mm_s << " mm/s and > "
       << fp.sign_confidence
       << " standard errors). Did it lift off? Is the excitation strong enough to move it?";
    throw Error(os.str());
  }

  // Regressors, exact for the zero-order-held command: U'' = tau_u, Q'' = 1 from the stretch
  // start. A sinusoidal disturbance A_s sin(w t) + A_c cos(w t) in eq. (3) adds
  // -(A_s sin(w t) + A_c cos(w t)) / w^2 to z, plus a line the stretch's (z0, v0) absorb.
  const std::size_t harmonics = fp.disturbance_frequencies_rad_s.size();
  for (FitParams::Term term : fp.terms) {
    if (term == FitParams::Term::kMotorLag) {
      throw Error(
          "identification: fit.terms: motor_lag cannot be identified by this fit: the lag's time "
          "constant enters z through exp(-t/T_m), not linearly, and with the 1-2 s stretches of "
          "this experiment a lag of tens of ms changes z by less than the noise. Measure it with "
          "a step of the command on the load cell instead (docs/model.md, \"Rig effects\")");
    }
  }
  const std::size_t extra = fp.terms.size();
  const std::size_t p = (res.friction_estimated ? 3 : 2) + 2 * harmonics + extra;
  // Column c of X holds parameter full[c] of (b, c, F, A_s1, A_c1, ...).
  std::vector<std::size_t> full{0, 1};
  if (res.friction_estimated) full.push_back(2);
  for (std::size_t h = 0; h < 2 * harmonics + extra; ++h) full.push_back(3 + h);
  std::vector<std::string> names{"b", "c", "F = fbar_b/m"};
  for (double w : fp.disturbance_frequencies_rad_s) {
    if (!(w > 0.0) || !std::isfinite(w)) {
      throw Error("identification: disturbance frequencies must be positive");
    }
    names.push_back("A_sin(" + std::to_string(w) + " rad/s)");
    names.push_back("A_cos(" + std::to_string(w) + " rad/s)");
  }
  for (FitParams::Term term : fp.terms) {
    names.push_back(term == FitParams::Term::kThrustCurvature ? "a_2 (thrust curvature)"
                                                              : "k_1 (linear drag)");
  }
  const std::size_t first_term = (res.friction_estimated ? 3 : 2) + 2 * harmonics;
  const std::size_t first_harmonic = res.friction_estimated ? 3 : 2;
  std::size_t rows = 0;
  for (const auto& st : res.stretches) rows += st.last - st.first + 1;
  Eigen::MatrixXd X(rows, p);
  Eigen::VectorXd y(rows);
  std::size_t up = 0, down = 0;
  double u_min = std::numeric_limits<double>::infinity();
  double u_max = -u_min;
  res.stretch_of_sample.assign(n, -1);
  std::size_t row = 0;
  for (std::size_t j = 0; j < res.stretches.size(); ++j) {
    const Stretch& st = res.stretches[j];
    (st.direction > 0 ? up : down) += 1;
    const std::size_t m = st.last - st.first + 1;
    const double t0 = s[st.first].t_s;
    double U1 = 0.0, U2 = 0.0, W1 = 0.0, W2 = 0.0, Z1 = 0.0;
    for (std::size_t i = 0; i < m; ++i) {
      const std::size_t k = st.first + i;
      const double tau = s[k].t_s - t0;
      const double q = 0.5 * tau * tau;
      X(row + i, 0) = U2;
      X(row + i, 1) = q;
      double yk = s[k].z_mm;
      if (res.friction_estimated) {
        X(row + i, 2) = -st.direction * q;
      } else {
        yk += st.direction * fp.fixed_friction_accel_mm_s2 * q;
      }
      for (std::size_t h = 0; h < harmonics; ++h) {
        const double w = fp.disturbance_frequencies_rad_s[h];
        X(row + i, first_harmonic + 2 * h) = -std::sin(w * s[k].t_s) / (w * w);
        X(row + i, first_harmonic + 2 * h + 1) = -std::cos(w * s[k].t_s) / (w * w);
      }
      for (std::size_t e = 0; e < extra; ++e) {
        X(row + i, first_term + e) = fp.terms[e] == FitParams::Term::kThrustCurvature ? W2 : -Z1;
      }
      y(row + i) = yk;
      res.stretch_of_sample[k] = static_cast<int>(j);
      if (i + 1 < m) {
        // The command held over [t_k, t_k+1] moves U by exactly this much.
        const double h = s[k + 1].t_s - s[k].t_s;
        const double u = s[k].tau_u_us;
        U2 += U1 * h + 0.5 * u * h * h;
        U1 += u * h;
        // tau_u^2 is held too: W'' = tau_u^2 exactly. z' = v integrates to z - z0; the drag
        // regressor is the integral of the measured z (trapezoid), -k_1 (Z - z0 t).
        W2 += W1 * h + 0.5 * u * u * h * h;
        W1 += u * u * h;
        Z1 += 0.5 * (s[k].z_mm + s[k + 1].z_mm) * h;
        u_min = std::min(u_min, u);
        u_max = std::max(u_max, u);
      }
    }
    row += m;
  }
  if (!(u_max - u_min > 1e-9 * std::max(1.0, std::fabs(u_max)))) {
    std::ostringstream os;
    os << "identification: no excitation: tau_u is constant (" << u_min << " us) over the " << rows
       << " samples used, so b and c of eq. (1) cannot be separated (only b tau_u + c "
       << "is seen). Add steps or a PRBS to the command (excitation:)";
    throw Error(os.str());
  }
  if (res.friction_estimated && (up == 0 || down == 0)) {
    std::ostringstream os;
    os << "identification: the vehicle moved " << (up ? "up" : "down")
       << " only in every usable stretch (" << res.stretches.size()
       << "), so c and the friction of eq. (2) cannot be separated (only c " << (up ? "-" : "+")
       << " fbar_b/m is seen). Excite both directions, or fix the friction (fit.friction: fixed)";
    throw Error(os.str());
  }

  // Project out each stretch's (z0, v0).
  Eigen::MatrixXd Xr = X;
  Eigen::VectorXd yr = y;
  row = 0;
  for (const Stretch& st : res.stretches) {
    const std::size_t m = st.last - st.first + 1;
    std::vector<double> tc(m);
    double tau_mean = 0.0;
    for (std::size_t i = 0; i < m; ++i) tau_mean += s[st.first + i].t_s - s[st.first].t_s;
    tau_mean /= static_cast<double>(m);
    double sum_tau2 = 0.0;
    for (std::size_t i = 0; i < m; ++i) {
      tc[i] = s[st.first + i].t_s - s[st.first].t_s - tau_mean;
      sum_tau2 += tc[i] * tc[i];
    }
    std::vector<double> buf(m);
    for (std::size_t c = 0; c <= p; ++c) {
      for (std::size_t i = 0; i < m; ++i) buf[i] = c < p ? Xr(row + i, c) : yr(row + i);
      project_out_line(tc, tau_mean, sum_tau2, buf.data(), m);
      for (std::size_t i = 0; i < m; ++i) (c < p ? Xr(row + i, c) : yr(row + i)) = buf[i];
    }
    row += m;
  }

  res.samples_used = rows;
  const std::size_t nuisance = 2 * res.stretches.size();
  if (rows <= p + nuisance) throw Error("identification: fewer samples than unknowns");
  res.dof = rows - p - nuisance;

  // Column scaling so that the singular values compare the parameters' information fairly.
  Eigen::VectorXd scale(p);
  for (std::size_t c = 0; c < p; ++c) {
    scale(c) = Xr.col(c).norm();
    if (!(scale(c) > 0.0)) scale(c) = 1.0;
  }
  const Eigen::MatrixXd Xs = Xr * scale.cwiseInverse().asDiagonal();
  const Eigen::HouseholderQR<Eigen::MatrixXd> qr(Xs);
  const Eigen::MatrixXd R = qr.matrixQR().topRows(p).triangularView<Eigen::Upper>();
  const Eigen::JacobiSVD<Eigen::MatrixXd> svd(R, Eigen::ComputeFullV);
  const Eigen::VectorXd sv = svd.singularValues();
  res.condition_number = sv(0) / sv(p - 1);
  if (!(sv(p - 1) > 1e-9 * sv(0))) {
    // The right singular vector of the smallest singular value is the combination the data
    // cannot see.
    const Eigen::VectorXd v = svd.matrixV().col(p - 1);
    std::ostringstream os;
    os << "identification: the data cannot separate the parameters (condition number "
       << res.condition_number << "); the unidentified combination is";
    for (std::size_t c = 0; c < p; ++c) os << " " << v(c) << " " << names[full[c]];
    os << " (scaled). Add excitation";
    throw Error(os.str());
  }
  const Eigen::VectorXd qty = (qr.householderQ().transpose() * yr).head(p);
  const Eigen::VectorXd theta_s = R.triangularView<Eigen::Upper>().solve(qty);
  const Eigen::VectorXd theta = theta_s.cwiseQuotient(scale);

  const Eigen::VectorXd resid = yr - Xr * theta;
  const double rss = resid.squaredNorm();
  res.residual_std_mm = std::sqrt(rss / static_cast<double>(res.dof));
  // (X'X)^-1 = D^-1 (R'R)^-1 D^-1 for the scaled X = Xr D^-1.
  const Eigen::MatrixXd Rinv =
      R.triangularView<Eigen::Upper>().solve(Eigen::MatrixXd::Identity(p, p));
  const Eigen::MatrixXd cov_s = Rinv * Rinv.transpose();
  Eigen::MatrixXd cov = res.residual_std_mm * res.residual_std_mm *
                        scale.cwiseInverse().asDiagonal() * cov_s *
                        scale.cwiseInverse().asDiagonal();
  res.parameter_names = names;
  res.covariance = Eigen::MatrixXd::Zero(3 + 2 * harmonics + extra, 3 + 2 * harmonics + extra);
  for (std::size_t a = 0; a < p; ++a) {
    for (std::size_t c = 0; c < p; ++c) res.covariance(full[a], full[c]) = cov(a, c);
  }
  res.b_mm_s2_per_us = {theta(0), std::sqrt(cov(0, 0))};
  res.c_mm_s2 = {theta(1), std::sqrt(cov(1, 1))};
  res.friction_accel_mm_s2 = res.friction_estimated ? Estimate{theta(2), std::sqrt(cov(2, 2))}
                                                    : Estimate{fp.fixed_friction_accel_mm_s2, 0.0};
  for (std::size_t h = 0; h < harmonics; ++h) {
    const std::size_t cs = first_harmonic + 2 * h;
    DisturbanceEstimate d;
    d.frequency_rad_s = fp.disturbance_frequencies_rad_s[h];
    d.sine_mm_s2 = {theta(cs), std::sqrt(cov(cs, cs))};
    d.cosine_mm_s2 = {theta(cs + 1), std::sqrt(cov(cs + 1, cs + 1))};
    res.disturbance.push_back(d);
  }
  for (std::size_t e = 0; e < extra; ++e) {
    const std::size_t col = first_term + e;
    TermEstimate te;
    te.term = fp.terms[e];
    te.name =
        te.term == FitParams::Term::kThrustCurvature ? "curvature_mm_s2_per_us2" : "linear_per_s";
    te.value = theta(col);
    te.std_error = std::sqrt(cov(col, col));
    res.terms.push_back(te);
  }

  // The fitted curve: each stretch's (z0, v0) from the unprojected residual.
  res.fitted_z_mm.assign(n, std::nan(""));
  row = 0;
  for (Stretch& st : res.stretches) {
    const std::size_t m = st.last - st.first + 1;
    const double t0 = s[st.first].t_s;
    std::vector<double> tc(m), r(m);
    double tau_mean = 0.0;
    for (std::size_t i = 0; i < m; ++i) tau_mean += s[st.first + i].t_s - t0;
    tau_mean /= static_cast<double>(m);
    double sum_tau2 = 0.0;
    for (std::size_t i = 0; i < m; ++i) {
      tc[i] = s[st.first + i].t_s - t0 - tau_mean;
      sum_tau2 += tc[i] * tc[i];
      r[i] = y(row + i) - X.row(row + i).dot(theta);
    }
    std::vector<double> r_copy = r;
    const auto [z0, v0] = project_out_line(tc, tau_mean, sum_tau2, r_copy.data(), m);
    st.z0_mm = z0;
    st.v0_mm_s = v0;
    for (std::size_t i = 0; i < m; ++i) {
      const std::size_t k = st.first + i;
      const double tau = s[k].t_s - t0;
      // y = z + s F_fixed q when friction is fixed; undo it for the fitted z.
      const double fixed = res.friction_estimated
                               ? 0.0
                               : st.direction * fp.fixed_friction_accel_mm_s2 * 0.5 * tau * tau;
      res.fitted_z_mm[k] = z0 + v0 * tau + X.row(row + i).dot(theta) - fixed;
    }
    row += m;
  }
  return res;
}

std::string identified_plant_yaml(const IdentificationResult& r, double mass_kg,
                                  const std::string& provenance) {
  char buf[2048];
  const Estimate fb = r.friction_force_N(mass_kg);
  std::ostringstream os;
  os << "# Plant parameters of eq. (1)-(2) identified by duav_run --identify\n";
  os << "# " << provenance << "\n";
  std::snprintf(buf, sizeof buf,
                "# %zu samples in %zu stretches, residual %.4g mm (noise estimate %.4g mm), "
                "condition number %.3g\n",
                r.samples_used, r.stretches.size(), r.residual_std_mm, r.noise_std_estimate_mm,
                r.condition_number);
  os << buf;
  os << "# Paste this section into an experiment config (or apply it with --set).\n";
  os << "plant:\n";
  std::snprintf(buf, sizeof buf, "  b_mm_s2_per_us: %.9g   # eq. (1), +- %.3g (1 sigma)\n",
                r.b_mm_s2_per_us.value, r.b_mm_s2_per_us.std_error);
  os << buf;
  std::snprintf(buf, sizeof buf, "  c_mm_s2: %.9g   # eq. (1), +- %.3g (1 sigma)\n",
                r.c_mm_s2.value, r.c_mm_s2.std_error);
  os << buf;
  if (r.friction_estimated) {
    std::snprintf(buf, sizeof buf,
                  "  friction_force_N: %.9g   # fbar_b of eq. (2), +- %.3g (1 sigma)%s\n",
                  std::max(0.0, fb.value), fb.std_error,
                  fb.value < 0.0 ? "; the estimate was negative and is clipped to 0" : "");
  } else {
    std::snprintf(buf, sizeof buf,
                  "  friction_force_N: %.9g   # fbar_b of eq. (2), fixed (not fitted)\n", fb.value);
  }
  os << buf;
  std::snprintf(buf, sizeof buf, "  mass_kg: %.9g   # m, given (converts F = fbar_b/m to N)\n",
                mass_kg);
  os << buf;
  if (!r.terms.empty()) {
    // The extended terms as plant.effects (docs/model.md); each with its test of "= 0".
    os << "  effects:\n";
    for (const TermEstimate& t : r.terms) {
      const char* verdict = t.significant() ? "significant" : "NOT significant";
      if (t.term == FitParams::Term::kThrustCurvature) {
        std::snprintf(buf, sizeof buf,
                      "    thrust_map: {model: quadratic, curvature_mm_s2_per_us2: %.9g}   # +- "
                      "%.3g (1 sigma), t = %.3g: %s at 5 %% (|t| > 1.96)\n",
                      t.value, t.std_error, t.t_ratio(), verdict);
      } else {
        std::snprintf(buf, sizeof buf,
                      "    drag: {linear_per_s: %.9g}   # +- %.3g (1 sigma), t = %.3g: %s at 5 %% "
                      "(|t| > 1.96)%s\n",
                      std::max(0.0, t.value), t.std_error, t.t_ratio(), verdict,
                      t.value < 0.0 ? "; the estimate was negative and is clipped to 0" : "");
      }
      os << buf;
    }
  }
  for (const DisturbanceEstimate& d : r.disturbance) {
    // A sin(w t + phi) = A cos(phi) sin(w t) + A sin(phi) cos(w t).
    const double a = std::hypot(d.sine_mm_s2.value, d.cosine_mm_s2.value);
    const double phi = std::atan2(d.cosine_mm_s2.value, d.sine_mm_s2.value);
    std::snprintf(buf, sizeof buf,
                  "# d_sys of eq. (3) at %.6g rad/s, fitted alongside (a disturbance: entry, not "
                  "plant:):\n#   {type: sine, amplitude_mm_s2: %.6g, frequency_rad_s: %.6g, "
                  "phase_rad: %.6g}\n",
                  d.frequency_rad_s, a, d.frequency_rad_s, phi);
    os << buf;
  }
  return os.str();
}

}  // namespace duav
