// Reaction-curve tuning (include/duav/tuning.hpp).

#include "duav/tuning.hpp"

#include <Eigen/Dense>
#include <unsupported/Eigen/LevenbergMarquardt>

#include <algorithm>
#include <cmath>
#include <sstream>

#include "duav/error.hpp"

namespace duav {

double FopdtModel::response(double t_s, double t_step_s, double du) const {
  const double tp = t_s - t_step_s - delay_L_s;
  if (tp <= 0.0) return y0;
  return y0 + gain_K * du * (1.0 - std::exp(-tp / time_constant_T_s));
}

namespace {

void check_data(const StepResponse& d) {
  if (d.t_s.size() != d.y.size()) throw Error("step response: t and y differ in length");
  if (d.t_s.size() < 10) throw Error("step response: fewer than 10 samples");
  if (!(d.du != 0.0) || !std::isfinite(d.du)) throw Error("step response: the input step is 0");
  for (std::size_t k = 1; k < d.t_s.size(); ++k) {
    if (!(d.t_s[k] > d.t_s[k - 1])) throw Error("step response: times must increase strictly");
  }
  for (double v : d.y) {
    if (!std::isfinite(v)) throw Error("step response: non-finite output sample");
  }
  if (!(d.t_step_s >= d.t_s.front() && d.t_step_s < d.t_s.back())) {
    throw Error("step response: the step time lies outside the record");
  }
}

/// Least-squares line through the samples with t in [a, b]: (value at tc, slope, count).
struct Line {
  double value = 0.0, slope = 0.0;
  double slope_std_error = 0.0;  ///< from the residuals about the line
  std::size_t n = 0;
};
Line line_fit(const StepResponse& d, double a, double b, double tc) {
  // The samples are sorted by time: the window is an index range.
  const auto first =
      static_cast<std::size_t>(std::lower_bound(d.t_s.begin(), d.t_s.end(), a) - d.t_s.begin());
  const auto last =
      static_cast<std::size_t>(std::upper_bound(d.t_s.begin(), d.t_s.end(), b) - d.t_s.begin());
  Line l;
  if (last <= first) return l;
  l.n = last - first;
  double st = 0.0, sy = 0.0;
  for (std::size_t k = first; k < last; ++k) {
    st += d.t_s[k] - tc;
    sy += d.y[k];
  }
  const double n = static_cast<double>(l.n);
  const double tm = st / n, ym = sy / n;
  double stt = 0.0, sty = 0.0;
  for (std::size_t k = first; k < last; ++k) {
    const double dt = d.t_s[k] - tc - tm;
    stt += dt * dt;
    sty += dt * (d.y[k] - ym);
  }
  l.slope = stt > 0.0 ? sty / stt : 0.0;
  l.value = ym - l.slope * tm;
  if (l.n > 2 && stt > 0.0) {
    double rss = 0.0;
    for (std::size_t k = first; k < last; ++k) {
      const double r = d.y[k] - (l.value + l.slope * (d.t_s[k] - tc));
      rss += r * r;
    }
    l.slope_std_error = std::sqrt(rss / (n - 2.0) / stt);
  }
  return l;
}

double mean_over(const StepResponse& d, double a, double b, std::size_t* count) {
  double s = 0.0;
  std::size_t n = 0;
  for (std::size_t k = 0; k < d.t_s.size(); ++k) {
    if (d.t_s[k] >= a && d.t_s[k] < b) {
      s += d.y[k];
      ++n;
    }
  }
  *count = n;
  return n ? s / static_cast<double>(n) : 0.0;
}

double model_rmse(const StepResponse& d, const FopdtModel& m) {
  double ss = 0.0;
  std::size_t n = 0;
  for (std::size_t k = 0; k < d.t_s.size(); ++k) {
    if (d.t_s[k] < d.t_step_s) continue;
    const double r = d.y[k] - m.response(d.t_s[k], d.t_step_s, d.du);
    ss += r * r;
    ++n;
  }
  return n ? std::sqrt(ss / static_cast<double>(n)) : 0.0;
}

}  // namespace

FopdtFit fit_fopdt_tangent(const StepResponse& d, const TangentParams& p) {
  check_data(d);
  const double t_end = d.t_s.back();
  std::size_t n0 = 0, n1 = 0;
  double y0 = mean_over(d, d.t_step_s - p.baseline_window_s, d.t_step_s, &n0);
  if (n0 == 0) {
    throw Error("step response: no samples in the " + std::to_string(p.baseline_window_s) +
                " s before the step to fix the initial value");
  }
  const double y_final = mean_over(d, t_end - p.settle_window_s, t_end + 1.0, &n1);
  const double dy = y_final - y0;
  const Line tail = line_fit(d, t_end - p.settle_window_s, t_end, t_end);
  if (!(std::fabs(dy) > 0.0)) throw Error("step response: the output did not move");
  const double drift = std::fabs(tail.slope) * (t_end - d.t_step_s);
  // Unsettled: a drift that matters and that the noise cannot explain.
  if (drift > p.settled_fraction * std::fabs(dy) &&
      std::fabs(tail.slope) > 3.0 * tail.slope_std_error) {
    std::ostringstream os;
    os << "step response has not settled: the output still moves at " << tail.slope
       << " per s over the last " << p.settle_window_s << " s (" << drift
       << " over the record against a total change of " << dy
       << "). An integrating process (such as eq. 1 in open loop) has no reaction curve: "
          "stabilise it (stabiliser gains > 0) or record longer";
    throw Error(os.str());
  }
  // The steepest point of the response after the step, by local line fits.
  FopdtFit fit;
  fit.method = "tangent";
  const double sign = dy > 0.0 ? 1.0 : -1.0;
  double best = -1.0;
  for (std::size_t k = 0; k < d.t_s.size(); ++k) {
    const double tc = d.t_s[k];
    if (tc < d.t_step_s) continue;
    const Line l = line_fit(d, tc - p.slope_half_window_s, tc + p.slope_half_window_s, tc);
    if (l.n < 3) continue;
    if (sign * l.slope > best) {
      best = sign * l.slope;
      fit.inflection_t_s = tc;
      fit.inflection_y = l.value;
      fit.max_slope = l.slope;
    }
  }
  if (!(best > 0.0)) throw Error("step response: no rising stretch found after the step");
  FopdtModel& m = fit.model;
  m.y0 = y0;
  m.gain_K = dy / d.du;
  // Tangent y = y_i + S (t - t_i): meets y0 at t_i - (y_i - y0) / S, y_final dy / S later.
  m.delay_L_s = fit.inflection_t_s - (fit.inflection_y - y0) / fit.max_slope - d.t_step_s;
  m.time_constant_T_s = dy / fit.max_slope;
  fit.rmse = model_rmse(d, m);
  return fit;
}

namespace {

/// Residuals model - data over every sample; parameters (y0, K, L, log T) so that T stays
/// positive whatever step the optimiser takes.
struct FopdtResiduals : Eigen::DenseFunctor<double> {
  FopdtResiduals(const StepResponse& d)
      : Eigen::DenseFunctor<double>(4, static_cast<int>(d.t_s.size())), d_(d) {}
  int operator()(const InputType& x, ValueType& f) const {
    const FopdtModel m{x(0), x(1), x(2), std::exp(x(3))};
    for (std::size_t k = 0; k < d_.t_s.size(); ++k) {
      f(static_cast<Eigen::Index>(k)) = m.response(d_.t_s[k], d_.t_step_s, d_.du) - d_.y[k];
    }
    return 0;
  }
  int df(const InputType& x, JacobianType& j) const {
    const double K = x(1), L = x(2), T = std::exp(x(3));
    for (std::size_t k = 0; k < d_.t_s.size(); ++k) {
      const auto i = static_cast<Eigen::Index>(k);
      const double tp = d_.t_s[k] - d_.t_step_s - L;
      j(i, 0) = 1.0;
      if (tp > 0.0) {
        const double e = std::exp(-tp / T);
        j(i, 1) = d_.du * (1.0 - e);
        j(i, 2) = -K * d_.du * e / T;
        j(i, 3) = -K * d_.du * e * tp / T;  // d/dlogT = T d/dT = -K du e tp / T
      } else {
        j(i, 1) = j(i, 2) = j(i, 3) = 0.0;
      }
    }
    return 0;
  }
  const StepResponse& d_;
};

}  // namespace

FopdtFit fit_fopdt_least_squares(const StepResponse& d, const FopdtModel& initial) {
  check_data(d);
  if (!(initial.time_constant_T_s > 0.0)) throw Error("FOPDT fit: the initial T must be > 0");
  FopdtResiduals f(d);
  Eigen::VectorXd x(4);
  x << initial.y0, initial.gain_K, std::max(0.0, initial.delay_L_s),
      std::log(initial.time_constant_T_s);
  Eigen::LevenbergMarquardt<FopdtResiduals> lm(f);
  lm.setMaxfev(2000);
  const Eigen::LevenbergMarquardtSpace::Status status = lm.minimize(x);
  using S = Eigen::LevenbergMarquardtSpace::Status;
  if (status == S::ImproperInputParameters || status == S::TooManyFunctionEvaluation ||
      !x.allFinite()) {
    throw Error("FOPDT least-squares fit did not converge (Levenberg-Marquardt status " +
                std::to_string(static_cast<int>(status)) + ")");
  }
  FopdtFit fit;
  fit.method = "least_squares";
  fit.model = {x(0), x(1), x(2), std::exp(x(3))};
  // Standard errors in (y0, K, L, T) from the Jacobian at the optimum.
  const auto n = static_cast<Eigen::Index>(d.t_s.size());
  Eigen::VectorXd r(n);
  f(x, r);
  Eigen::MatrixXd J(n, 4);
  f.df(x, J);
  J.col(3) /= fit.model.time_constant_T_s;  // back from log T to T
  const double dof = static_cast<double>(n - 4);
  const double s2 = r.squaredNorm() / dof;
  const Eigen::MatrixXd JtJ = J.transpose() * J;
  const Eigen::FullPivLU<Eigen::MatrixXd> lu(JtJ);
  if (!lu.isInvertible()) throw Error("FOPDT fit: the data do not determine K, L and T");
  const Eigen::MatrixXd cov = s2 * lu.inverse();
  fit.std_error = {std::sqrt(cov(0, 0)), std::sqrt(cov(1, 1)), std::sqrt(cov(2, 2)),
                   std::sqrt(cov(3, 3))};
  fit.rmse = model_rmse(d, fit.model);
  return fit;
}

PidGains ziegler_nichols_classic(const FopdtModel& m, ZnController kind) {
  const double K = m.gain_K, L = m.delay_L_s, T = m.time_constant_T_s;
  if (!(std::isfinite(K) && K != 0.0)) throw Error("Ziegler-Nichols: the process gain K is 0");
  if (!(std::isfinite(L) && L > 0.0)) {
    throw Error("Ziegler-Nichols: the reaction-curve rules need a delay L > 0, got " +
                std::to_string(L) + " s");
  }
  if (!(std::isfinite(T) && T > 0.0)) throw Error("Ziegler-Nichols: T must be > 0");
  PidGains g;
  const double a = K * L / T;  // the table's "a": the tangent's intercept per unit input
  switch (kind) {
    case ZnController::kP:
      g.kp = 1.0 / a;
      break;
    case ZnController::kPI:
      g.kp = 0.9 / a;
      g.ki = g.kp / (L / 0.3);
      break;
    case ZnController::kPID:
      g.kp = 1.2 / a;
      g.ki = g.kp / (2.0 * L);
      g.kd = g.kp * 0.5 * L;
      break;
  }
  return g;
}

std::unique_ptr<Controller> make_step_test_controller(const StepTestParams& p) {
  if (!(p.step_time_s > 0.0 && p.step_time_s < p.duration_s)) {
    throw InvalidArgument("step test: need 0 < step_time_s < duration_s");
  }
  // The identification experiment's law with one step as its only excitation.
  IdentificationExperimentParams e;
  e.duration_s = p.duration_s;
  e.prior = p.prior;
  e.stabiliser = p.stabiliser;
  e.excitation.start_s = 0.0;
  e.excitation.prbs.amplitude_us = 0.0;
  e.excitation.steps = {{p.step_time_s, p.step_us}};
  return make_excitation_controller(e);
}

PidGains tuned_pid_gains(const PidGains& rule, const StabiliserParams& s) {
  // The stabiliser has no integral term.
  return {rule.kp + s.kp_us_per_mm, rule.ki, rule.kd + s.kd_us_s_per_mm};
}

}  // namespace duav
