// The identification fit (include/duav/identification_fit.hpp), in named steps:
//   check_samples -> estimate_motion -> find_stretches -> check_excitation, then for the named
//   terms: ParameterLayout -> solve (build_regression, project_out_lines, solve_scaled, and
//   Gauss-Newton for the nonlinear parameters) -> the identifiability test, which refuses the
//   worst-resolved term and solves again -> fill_result -> fitted_curve.

#include "duav/identification_fit.hpp"

#include <Eigen/Dense>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <limits>
#include <optional>
#include <sstream>

#include "duav/error.hpp"
#include "duav/plant.hpp"

namespace duav {

using Term = FitParams::Term;

const char* term_key(Term term) {
  switch (term) {
    case Term::kThrustCurvature:
      return "thrust_curvature";
    case Term::kDragLinear:
      return "drag_linear";
    case Term::kDragQuadratic:
      return "drag_quadratic";
    case Term::kGroundEffect:
      return "ground_effect";
    case Term::kMotorLag:
      return "motor_lag";
  }
  return "?";
}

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

const TermEstimate* IdentificationResult::term(const std::string& name) const {
  for (const TermEstimate& t : terms) {
    if (t.name == name) return &t;
  }
  return nullptr;
}

namespace {

using Samples = std::vector<IdentificationSample>;

// ---- step 1: the samples ---------------------------------------------------------------------

void check_samples(const Samples& s) {
  if (s.size() < 10) throw Error("identification: only " + std::to_string(s.size()) + " samples");
  for (std::size_t k = 1; k < s.size(); ++k) {
    if (!(s[k].t_s > s[k - 1].t_s)) {
      throw Error("identification: sample times must increase strictly (sample " +
                  std::to_string(k) + ")");
    }
  }
}

double noise_of(const Samples& s) {
  std::vector<double> z;
  for (const auto& x : s) z.push_back(x.valid ? x.z_mm : std::nan(""));
  return estimate_noise_std_mm(z);
}

// ---- step 2: z' and the direction of motion --------------------------------------------------

struct Motion {
  std::vector<double> velocity;  ///< centred local line fit; NaN where the window is not valid
  std::vector<int> direction;    ///< sign of z' where it is known clear of the stops, else 0
};

Motion estimate_motion(const Samples& s, const FitParams& fp, double noise_std_mm) {
  const std::size_t n = s.size();
  Motion m{std::vector<double>(n, std::nan("")), std::vector<int>(n, 0)};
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
      const double cnt = static_cast<double>(2 * w + 1);
      tm /= cnt;
      zm /= cnt;
      double stz = 0.0;
      for (std::size_t j = k - w; j <= k + w; ++j) {
        const double dt = s[j].t_s - s[k].t_s - tm;
        stt += dt * dt;
        stz += dt * (zr[j] - zm);
      }
      v = stz / stt;
    }
    m.velocity[k] = v;
    const double se = noise_std_mm / std::sqrt(stt);
    const double z = s[k].z_mm;
    const bool clear_of_stops =
        z > fp.ground_z_mm + fp.contact_margin_mm && z < fp.top_stop_z_mm - fp.contact_margin_mm;
    if (clear_of_stops && std::fabs(v) > std::max(fp.min_speed_mm_s, fp.sign_confidence * se)) {
      m.direction[k] = v > 0.0 ? 1 : -1;
    }
  }
  return m;
}

// ---- step 3: stretches of one known direction ------------------------------------------------

std::vector<Stretch> find_stretches(const Samples& s, const std::vector<int>& direction,
                                    const FitParams& fp) {
  std::vector<Stretch> out;
  for (std::size_t k = 0; k < s.size();) {
    if (direction[k] == 0) {
      ++k;
      continue;
    }
    std::size_t e = k;
    while (e + 1 < s.size() && direction[e + 1] == direction[k]) ++e;
    if (s[e].t_s - s[k].t_s >= fp.min_stretch_s && e - k + 1 >= 10) {
      Stretch st;
      st.first = k;
      st.last = e;
      st.direction = direction[k];
      out.push_back(st);
    }
    k = e + 1;
  }
  if (out.empty()) {
    std::ostringstream os;
    os << "identification: no usable data: no stretch of at least " << fp.min_stretch_s
       << " s where the vehicle is clear of the stops (margin " << fp.contact_margin_mm
       << " mm) and moves in a known direction (|z'| > " << fp.min_speed_mm_s << " mm/s and > "
       << fp.sign_confidence
       << " standard errors). Did it lift off? Is the excitation strong enough to move it?";
    throw Error(os.str());
  }
  return out;
}

std::size_t rows_of(const std::vector<Stretch>& stretches) {
  std::size_t rows = 0;
  for (const auto& st : stretches) rows += st.last - st.first + 1;
  return rows;
}

// ---- step 4: is b, c and F identifiable at all -----------------------------------------------

void check_excitation(const Samples& s, const std::vector<Stretch>& stretches, bool friction) {
  double u_min = std::numeric_limits<double>::infinity();
  double u_max = -u_min;
  std::size_t up = 0, down = 0;
  for (const Stretch& st : stretches) {
    (st.direction > 0 ? up : down) += 1;
    for (std::size_t k = st.first; k < st.last; ++k) {
      u_min = std::min(u_min, s[k].tau_u_us);
      u_max = std::max(u_max, s[k].tau_u_us);
    }
  }
  if (!(u_max - u_min > 1e-9 * std::max(1.0, std::fabs(u_max)))) {
    std::ostringstream os;
    os << "identification: no excitation: tau_u is constant (" << u_min << " us) over the "
       << rows_of(stretches) << " samples used, so b and c of eq. (1) cannot be separated (only "
       << "b tau_u + c is seen). Add steps or a PRBS to the command (excitation:)";
    throw Error(os.str());
  }
  if (friction && (up == 0 || down == 0)) {
    std::ostringstream os;
    os << "identification: the vehicle moved " << (up ? "up" : "down")
       << " only in every usable stretch (" << stretches.size()
       << "), so c and the friction of eq. (2) cannot be separated (only c " << (up ? "-" : "+")
       << " fbar_b/m is seen). Excite both directions, or fix the friction (fit.friction: fixed)";
    throw Error(os.str());
  }
}

// ---- the parameters of one solve -------------------------------------------------------------

enum class Col { kB, kC, kF, kSin, kCos, kA2, kK1, kK2 };
enum class Nl { kRadius, kHeight, kLag };

/// One parameter of the full vector: a linear column or a nonlinear parameter, with its name.
struct Param {
  bool linear = true;
  Col col = Col::kB;
  Nl nl = Nl::kRadius;
  std::size_t harmonic = 0;
  std::string name;  ///< parameter_names entry
  std::string key;   ///< config key (terms only)
  int term = -1;     ///< index into ParameterLayout::terms, -1 for b, c, F, d
};

/// Which parameters one solve estimates: the linear columns first, then the nonlinear ones.
struct ParameterLayout {
  std::vector<Term> terms;
  std::vector<Param> linear, nonlinear;
  bool ground = false, lag = false;
  std::size_t size() const { return linear.size() + nonlinear.size(); }
};

ParameterLayout layout_for(const FitParams& fp, bool friction, const std::vector<Term>& terms) {
  ParameterLayout L;
  L.terms = terms;
  L.linear.push_back({true, Col::kB, Nl::kRadius, 0, "b", "", -1});
  L.linear.push_back({true, Col::kC, Nl::kRadius, 0, "c", "", -1});
  if (friction) L.linear.push_back({true, Col::kF, Nl::kRadius, 0, "F = fbar_b/m", "", -1});
  for (std::size_t h = 0; h < fp.disturbance_frequencies_rad_s.size(); ++h) {
    const std::string w = std::to_string(fp.disturbance_frequencies_rad_s[h]);
    L.linear.push_back({true, Col::kSin, Nl::kRadius, h, "A_sin(" + w + " rad/s)", "", -1});
    L.linear.push_back({true, Col::kCos, Nl::kRadius, h, "A_cos(" + w + " rad/s)", "", -1});
  }
  for (std::size_t i = 0; i < terms.size(); ++i) {
    const int t = static_cast<int>(i);
    switch (terms[i]) {
      case Term::kThrustCurvature:
        L.linear.push_back({true, Col::kA2, Nl::kRadius, 0, "a_2 (thrust curvature)",
                            "curvature_mm_s2_per_us2", t});
        break;
      case Term::kDragLinear:
        L.linear.push_back(
            {true, Col::kK1, Nl::kRadius, 0, "k_1 (linear drag)", "linear_per_s", t});
        break;
      case Term::kDragQuadratic:
        L.linear.push_back(
            {true, Col::kK2, Nl::kRadius, 0, "k_2 (quadratic drag)", "quadratic_per_mm", t});
        break;
      case Term::kGroundEffect:
        L.ground = true;
        L.nonlinear.push_back(
            {false, Col::kB, Nl::kRadius, 0, "R (ground effect)", "rotor_radius_mm", t});
        L.nonlinear.push_back(
            {false, Col::kB, Nl::kHeight, 0, "h_0 (ground effect)", "rotor_height_at_z0_mm", t});
        break;
      case Term::kMotorLag:
        L.lag = true;
        L.nonlinear.push_back(
            {false, Col::kB, Nl::kLag, 0, "T_m (motor lag)", "time_constant_s", t});
        break;
    }
  }
  return L;
}

/// The nonlinear parameters' values, in ParameterLayout::nonlinear's order.
struct NonlinearValues {
  double radius_mm = 0.0, height_mm = 0.0, lag_s = 0.0;
};

NonlinearValues unpack(const ParameterLayout& L, const std::vector<double>& phi) {
  NonlinearValues v;
  for (std::size_t i = 0; i < L.nonlinear.size(); ++i) {
    (L.nonlinear[i].nl == Nl::kRadius   ? v.radius_mm
     : L.nonlinear[i].nl == Nl::kHeight ? v.height_mm
                                        : v.lag_s) = phi[i];
  }
  return v;
}

// ---- step 5: the regression at given nonlinear parameters ------------------------------------

/// The double-integral regressors X (rows x linear columns) and y = z - Y, with Y the double
/// integral of the known part g (G - 1) of z''.
struct Regression {
  Eigen::MatrixXd X;
  Eigen::VectorXd y, Y;
  bool valid = true;  ///< false: h <= R/4 somewhere (outside the ground effect's domain)
};

/// The command the thrust follows: tau_u, or tau_u through T_m p' = tau_u - p from p = tau_u at
/// the first sample, exact for the held command.
std::vector<double> thrust_command(const Samples& s, double lag_s) {
  std::vector<double> p(s.size());
  p[0] = s[0].tau_u_us;
  for (std::size_t k = 0; k + 1 < s.size(); ++k) {
    const double u = s[k].tau_u_us;
    p[k + 1] = lag_s > 0.0 ? u + (p[k] - u) * std::exp(-(s[k + 1].t_s - s[k].t_s) / lag_s) : u;
  }
  return p;
}

/// Over [0, h]: the integral and the double integral of exp(-a s).
struct ExpIntegrals {
  double i1, i2;
};
ExpIntegrals exp_integrals(double a, double h) {
  const double i1 = -std::expm1(-a * h) / a;
  return {i1, (h - i1) / a};
}

Regression build_regression(const Samples& s, const std::vector<Stretch>& stretches,
                            const Motion& motion, const FitParams& fp, const ParameterLayout& L,
                            const NonlinearValues& nl) {
  const std::size_t rows = rows_of(stretches), p = L.linear.size();
  Regression r;
  r.X.resize(static_cast<Eigen::Index>(rows), static_cast<Eigen::Index>(p));
  r.y.resize(static_cast<Eigen::Index>(rows));
  r.Y.resize(static_cast<Eigen::Index>(rows));
  const std::vector<double> cmd = thrust_command(s, L.lag ? nl.lag_s : 0.0);
  const double g = kStandardGravity_mm_s2;
  const double q = nl.radius_mm * nl.radius_mm / 16.0;  // (R/4)^2
  auto G = [&](double z) {
    if (!L.ground) return 1.0;
    const double h2 = (z + nl.height_mm) * (z + nl.height_mm);
    return 1.0 / (1.0 - q / h2);
  };
  if (L.ground) {
    for (const Stretch& st : stretches) {
      for (std::size_t k = st.first; k <= st.last; ++k) {
        const double h = s[k].z_mm + nl.height_mm;
        if (!(h > 0.0) || !(h * h > q * 1.0001) || !(nl.radius_mm > 0.0)) {
          r.valid = false;
          return r;
        }
      }
    }
  }
  // Accumulators of one stretch: value and first integral of each double integral.
  std::vector<double> X2(p), X1(p);
  Eigen::Index row = 0;
  for (const Stretch& st : stretches) {
    std::fill(X2.begin(), X2.end(), 0.0);
    std::fill(X1.begin(), X1.end(), 0.0);
    double Y2 = 0.0, Y1 = 0.0, Z1 = 0.0;
    const double t0 = s[st.first].t_s;
    for (std::size_t k = st.first; k <= st.last; ++k, ++row) {
      const double tau = s[k].t_s - t0;
      const double Gk = G(s[k].z_mm), pk = cmd[k], vk = motion.velocity[k];
      double yk = s[k].z_mm - Y2;
      if (fp.friction == FitParams::Friction::kFixed) {
        yk += st.direction * fp.fixed_friction_accel_mm_s2 * 0.5 * tau * tau;
      }
      r.y(row) = yk;
      r.Y(row) = Y2;
      for (std::size_t c = 0; c < p; ++c) {
        const Param& P = L.linear[c];
        const auto ci = static_cast<Eigen::Index>(c);
        double x = X2[c];
        switch (P.col) {
          case Col::kF:
            x = -st.direction * 0.5 * tau * tau;
            break;
          case Col::kSin:
          case Col::kCos: {
            // A sin(w t) in z'' is -A sin(w t) / w^2 in z, plus a line the stretch absorbs.
            const double om = fp.disturbance_frequencies_rad_s[P.harmonic];
            const double f = P.col == Col::kSin ? std::sin(om * s[k].t_s) : std::cos(om * s[k].t_s);
            x = -f / (om * om);
            break;
          }
          case Col::kK1:
            // The double integral of z' is the integral of z minus z0 t; the stretch's line
            // absorbs z0 t, so the regressor is minus the integral of the measured z.
            x = -Z1;
            break;
          default:
            break;  // accumulated below
        }
        r.X(row, ci) = x;
      }
      if (k == st.last) continue;
      // The interval [t_k, t_k+1]: the command is held; G and z' are taken at its midpoint
      // (second order in the sample time, as the trapezoid for the integral of z).
      const double h = s[k + 1].t_s - s[k].t_s, u = s[k].tau_u_us;
      const double Gm = 0.5 * (Gk + G(s[k + 1].z_mm));
      double i1p = u * h, i2p = 0.5 * u * h * h, i1pp = u * u * h, i2pp = 0.5 * u * u * h * h;
      if (L.lag && nl.lag_s > 0.0) {
        // p(t_k + r) = u + d exp(-r/T): its integrals and those of p^2, exactly.
        const double d = pk - u;
        const ExpIntegrals e1 = exp_integrals(1.0 / nl.lag_s, h);
        const ExpIntegrals e2 = exp_integrals(2.0 / nl.lag_s, h);
        i1p += d * e1.i1;
        i2p += d * e1.i2;
        i1pp += 2.0 * u * d * e1.i1 + d * d * e2.i1;
        i2pp += 2.0 * u * d * e1.i2 + d * d * e2.i2;
      }
      const double vm =
          0.5 * (vk * std::fabs(vk) + motion.velocity[k + 1] * std::fabs(motion.velocity[k + 1]));
      for (std::size_t c = 0; c < p; ++c) {
        double i1 = 0.0, i2 = 0.0;
        switch (L.linear[c].col) {
          case Col::kB:
            i1 = Gm * i1p;
            i2 = Gm * i2p;
            break;
          case Col::kC:
            i1 = Gm * h;
            i2 = Gm * 0.5 * h * h;
            break;
          case Col::kA2:
            i1 = Gm * i1pp;
            i2 = Gm * i2pp;
            break;
          case Col::kK2:
            i1 = -vm * h;
            i2 = -vm * 0.5 * h * h;
            break;
          default:
            break;  // closed form at each row
        }
        X2[c] += X1[c] * h + i2;
        X1[c] += i1;
      }
      const double w0m = g * (Gm - 1.0);
      Y2 += Y1 * h + 0.5 * w0m * h * h;
      Y1 += w0m * h;
      Z1 += 0.5 * (s[k].z_mm + s[k + 1].z_mm) * h;
    }
  }
  return r;
}

// ---- step 6: the stretches' (z0, v0) projected out -------------------------------------------

/// Removes the projection onto span{1, tau} from x over one stretch (Frisch-Waugh-Lovell), and
/// returns the intercept and slope that were removed.
std::pair<double, double> project_out_line(const Samples& s, const Stretch& st, double* x,
                                           Eigen::Index stride) {
  const std::size_t m = st.last - st.first + 1;
  const double t0 = s[st.first].t_s;
  double tau_mean = 0.0, mean = 0.0;
  for (std::size_t i = 0; i < m; ++i) {
    tau_mean += s[st.first + i].t_s - t0;
    mean += x[static_cast<Eigen::Index>(i) * stride];
  }
  tau_mean /= static_cast<double>(m);
  mean /= static_cast<double>(m);
  double cov = 0.0, stt = 0.0;
  for (std::size_t i = 0; i < m; ++i) {
    const double tc = s[st.first + i].t_s - t0 - tau_mean;
    cov += tc * (x[static_cast<Eigen::Index>(i) * stride] - mean);
    stt += tc * tc;
  }
  const double slope = cov / stt;
  for (std::size_t i = 0; i < m; ++i) {
    const double tc = s[st.first + i].t_s - t0 - tau_mean;
    x[static_cast<Eigen::Index>(i) * stride] -= mean + slope * tc;
  }
  return {mean - slope * tau_mean, slope};
}

/// Every column of M (rows in stretch order) with each stretch's line removed.
Eigen::MatrixXd project_out_lines(const Samples& s, const std::vector<Stretch>& stretches,
                                  Eigen::MatrixXd M) {
  for (Eigen::Index c = 0; c < M.cols(); ++c) {
    Eigen::Index row = 0;
    for (const Stretch& st : stretches) {
      project_out_line(s, st, M.col(c).data() + row, 1);
      row += static_cast<Eigen::Index>(st.last - st.first + 1);
    }
  }
  return M;
}

// ---- step 7: least squares on the column-scaled matrix ---------------------------------------

struct ScaledSolution {
  Eigen::VectorXd x;
  Eigen::MatrixXd inverse_normal;  ///< (A'A)^-1
  double condition_number = 0.0;
  bool singular = false;
  Eigen::VectorXd null_direction;  ///< scaled: the combination the data cannot see
};

ScaledSolution solve_scaled(const Eigen::MatrixXd& A, const Eigen::VectorXd& b) {
  const Eigen::Index p = A.cols();
  // Column scaling so that the singular values compare the parameters' information fairly.
  Eigen::VectorXd scale(p);
  for (Eigen::Index c = 0; c < p; ++c) {
    scale(c) = A.col(c).norm();
    if (!(scale(c) > 0.0)) scale(c) = 1.0;
  }
  const Eigen::MatrixXd As = A * scale.cwiseInverse().asDiagonal();
  const Eigen::HouseholderQR<Eigen::MatrixXd> qr(As);
  const Eigen::MatrixXd R = qr.matrixQR().topRows(p).triangularView<Eigen::Upper>();
  const Eigen::JacobiSVD<Eigen::MatrixXd> svd(R, Eigen::ComputeFullV);
  const Eigen::VectorXd sv = svd.singularValues();
  ScaledSolution out;
  out.condition_number = sv(0) / sv(p - 1);
  if (!(sv(p - 1) > 1e-9 * sv(0))) {
    out.singular = true;
    out.null_direction = svd.matrixV().col(p - 1);
    return out;
  }
  const Eigen::VectorXd qtb = (qr.householderQ().transpose() * b).head(p);
  out.x = R.triangularView<Eigen::Upper>().solve(qtb).cwiseQuotient(scale);
  // (A'A)^-1 = D^-1 (R'R)^-1 D^-1 for the scaled A = A D^-1.
  const Eigen::MatrixXd Rinv =
      R.triangularView<Eigen::Upper>().solve(Eigen::MatrixXd::Identity(p, p));
  out.inverse_normal = scale.cwiseInverse().asDiagonal() * (Rinv * Rinv.transpose()) *
                       scale.cwiseInverse().asDiagonal();
  return out;
}

// ---- step 8: solve, linearly or by Gauss-Newton ----------------------------------------------

struct Evaluation {
  Regression reg;
  Eigen::MatrixXd Xr;  ///< projected X
  Eigen::VectorXd yr;  ///< projected y
  ScaledSolution linear;
  double rss = std::numeric_limits<double>::infinity();
};

struct Solution {
  ParameterLayout layout;
  std::vector<double> phi;
  Evaluation at;          ///< at the solution
  Eigen::VectorXd theta;  ///< linear parameters, then phi
  Eigen::MatrixXd J;      ///< projected Jacobian of the fitted z, rows x size()
  ScaledSolution normal;  ///< of J
  int iterations = 0;
  bool converged = true;
};

class Solver {
 public:
  Solver(const Samples& s, const std::vector<Stretch>& st, const Motion& m, const FitParams& fp)
      : s_(s), st_(st), m_(m), fp_(fp) {}

  Evaluation evaluate(const ParameterLayout& L, const std::vector<double>& phi) const {
    Evaluation e;
    e.reg = build_regression(s_, st_, m_, fp_, L, unpack(L, phi));
    if (!e.reg.valid) return e;
    e.Xr = project_out_lines(s_, st_, e.reg.X);
    e.yr = project_out_lines(s_, st_, e.reg.y);
    e.linear = solve_scaled(e.Xr, e.yr);
    if (!e.linear.singular) e.rss = (e.yr - e.Xr * e.linear.x).squaredNorm();
    return e;
  }

  Solution solve(const ParameterLayout& L) const {
    Solution sol;
    sol.layout = L;
    sol.phi = start_values(L);
    sol.at = evaluate(L, sol.phi);
    if (!L.nonlinear.empty()) gauss_newton(sol);
    finish(sol);
    return sol;
  }

 private:
  /// Starting values of the nonlinear parameters from a coarse search: T_m on a logarithmic
  /// grid; the ground effect with G - 1 ~ (R/4)^2 / h^2, linear in (R/4)^2, on a grid of h_0.
  std::vector<double> start_values(const ParameterLayout& L) const {
    std::vector<double> phi(L.nonlinear.size(), 0.0);
    double z_min = std::numeric_limits<double>::infinity();
    for (const Stretch& st : st_) {
      for (std::size_t k = st.first; k <= st.last; ++k) z_min = std::min(z_min, s_[k].z_mm);
    }
    auto index = [&](Nl which) {
      for (std::size_t i = 0; i < L.nonlinear.size(); ++i) {
        if (L.nonlinear[i].nl == which) return static_cast<int>(i);
      }
      return -1;
    };
    const int iR = index(Nl::kRadius), iH = index(Nl::kHeight), iT = index(Nl::kLag);
    if (iT >= 0) phi[static_cast<std::size_t>(iT)] = 0.02;
    if (iR >= 0) {
      double best = std::numeric_limits<double>::infinity();
      // (R/4)^2 from the linear fit with one more column, the double integral of g / h^2, at
      // G = 1 otherwise.
      ParameterLayout flat = L;
      flat.ground = false;
      const Evaluation e0 = evaluate(flat, phi);
      for (int i = 0; i < 24 && !e0.linear.singular; ++i) {
        const double h_min = 10.0 * std::pow(1000.0, i / 23.0);  // 10 mm .. 10 m
        const double h0 = h_min - z_min;
        Eigen::MatrixXd Xq(e0.Xr.rows(), e0.Xr.cols() + 1);
        Xq.leftCols(e0.Xr.cols()) = e0.Xr;
        Eigen::VectorXd col(e0.Xr.rows());
        Eigen::Index row = 0;
        for (const Stretch& st : st_) {
          double c2 = 0.0, c1 = 0.0;
          for (std::size_t k = st.first; k <= st.last; ++k, ++row) {
            col(row) = c2;
            if (k == st.last) continue;
            const double h = s_[k + 1].t_s - s_[k].t_s;
            const double zm = 0.5 * (s_[k].z_mm + s_[k + 1].z_mm) + h0;
            const double w = kStandardGravity_mm_s2 / (zm * zm);
            c2 += c1 * h + 0.5 * w * h * h;
            c1 += w * h;
          }
        }
        Xq.rightCols(1) = project_out_lines(s_, st_, col);
        const ScaledSolution lin = solve_scaled(Xq, e0.yr);
        if (lin.singular) continue;
        const double q = lin.x(lin.x.size() - 1);
        const double rss = (e0.yr - Xq * lin.x).squaredNorm();
        if (q > 0.0 && rss < best && h_min * h_min > 1.1 * q) {
          best = rss;
          phi[static_cast<std::size_t>(iR)] = 4.0 * std::sqrt(q);
          phi[static_cast<std::size_t>(iH)] = h0;
        }
      }
      if (!std::isfinite(best)) {
        phi[static_cast<std::size_t>(iR)] = 1.0;  // no positive ground effect seen: start small
        phi[static_cast<std::size_t>(iH)] = 1000.0 - z_min;
      }
    }
    if (iT >= 0) {
      double best = std::numeric_limits<double>::infinity();
      for (double T : {0.002, 0.005, 0.01, 0.02, 0.05, 0.1, 0.2, 0.5, 1.0}) {
        std::vector<double> trial = phi;
        trial[static_cast<std::size_t>(iT)] = T;
        const Evaluation e = evaluate(L, trial);
        if (e.rss < best) {
          best = e.rss;
          phi = trial;
        }
      }
    }
    return phi;
  }

  double step_of(const ParameterLayout& L, std::size_t i, double value) const {
    return L.nonlinear[i].nl == Nl::kLag ? 1e-4 * std::max(value, 1e-3)
                                         : 1e-4 * std::max(std::fabs(value), 1.0);
  }

  /// d(projected fitted z)/dphi at fixed linear parameters, by central differences
  /// (rows x phi); NaN columns where a difference leaves the ground effect's domain.
  Eigen::MatrixXd nonlinear_derivatives(const ParameterLayout& L, const std::vector<double>& phi,
                                        const Eigen::VectorXd& beta) const {
    const Eigen::Index rows = static_cast<Eigen::Index>(rows_of(st_));
    Eigen::MatrixXd dz(rows, static_cast<Eigen::Index>(phi.size()));
    for (std::size_t i = 0; i < phi.size(); ++i) {
      const double d = step_of(L, i, phi[i]);
      Eigen::VectorXd zf[2];
      for (int side = 0; side < 2; ++side) {
        std::vector<double> p = phi;
        p[i] += side == 0 ? d : -d;
        const Regression r = build_regression(s_, st_, m_, fp_, L, unpack(L, p));
        if (!r.valid) {
          dz.setConstant(std::nan(""));
          return dz;
        }
        // The fitted z less the data: X beta - y = X beta + Y - z.
        zf[side] = project_out_lines(s_, st_, r.X * beta - r.y);
      }
      dz.col(static_cast<Eigen::Index>(i)) = (zf[0] - zf[1]) / (2.0 * d);
    }
    return dz;
  }

  /// Gauss-Newton on (beta, phi) with the linear part re-solved at each phi (variable
  /// projection, Kaufman's step); a step that does not lower the RSS is halved.
  void gauss_newton(Solution& sol) const {
    const ParameterLayout& L = sol.layout;
    sol.converged = false;
    for (int it = 1; it <= 40; ++it) {
      sol.iterations = it;
      if (sol.at.linear.singular || !std::isfinite(sol.at.rss)) return;
      const Eigen::MatrixXd dz = nonlinear_derivatives(L, sol.phi, sol.at.linear.x);
      if (!dz.allFinite()) return;
      Eigen::MatrixXd J(dz.rows(), static_cast<Eigen::Index>(L.size()));
      J << sol.at.Xr, dz;
      const Eigen::VectorXd resid = sol.at.yr - sol.at.Xr * sol.at.linear.x;
      const ScaledSolution step = solve_scaled(J, resid);
      if (step.singular) return;
      const auto nlin = static_cast<Eigen::Index>(L.linear.size());
      double lambda = 1.0;
      bool accepted = false;
      for (int half = 0; half < 12 && !accepted; ++half, lambda *= 0.5) {
        std::vector<double> trial = sol.phi;
        for (std::size_t i = 0; i < trial.size(); ++i) {
          trial[i] += lambda * step.x(nlin + static_cast<Eigen::Index>(i));
        }
        const NonlinearValues v = unpack(L, trial);
        if ((L.ground && !(v.radius_mm > 0.0)) || (L.lag && !(v.lag_s > 0.0))) continue;
        Evaluation e = evaluate(L, trial);
        if (e.rss < sol.at.rss) {
          double rel = 0.0;
          for (std::size_t i = 0; i < trial.size(); ++i) {
            rel =
                std::max(rel, std::fabs(trial[i] - sol.phi[i]) / (step_of(L, i, sol.phi[i]) * 1e4));
          }
          const double drop = (sol.at.rss - e.rss) / sol.at.rss;
          sol.phi = trial;
          sol.at = std::move(e);
          accepted = true;
          if (rel < 1e-7 || drop < 1e-13) {
            sol.converged = true;
            return;
          }
        }
      }
      if (!accepted) {
        // No step lowers the RSS: a minimum to the precision of the differences.
        sol.converged = true;
        return;
      }
    }
  }

  /// The full parameter vector, the Jacobian, dz''/dtheta and (J'J)^-1 at the solution.
  void finish(Solution& sol) const {
    const ParameterLayout& L = sol.layout;
    if (sol.at.linear.singular || !std::isfinite(sol.at.rss)) {
      sol.converged = false;
      sol.normal = sol.at.linear;
      return;
    }
    const auto nlin = static_cast<Eigen::Index>(L.linear.size());
    const auto np = static_cast<Eigen::Index>(L.size());
    sol.theta.resize(np);
    sol.theta.head(nlin) = sol.at.linear.x;
    for (std::size_t i = 0; i < sol.phi.size(); ++i)
      sol.theta(nlin + static_cast<Eigen::Index>(i)) = sol.phi[i];
    Eigen::MatrixXd dz;
    if (!L.nonlinear.empty()) {
      dz = nonlinear_derivatives(L, sol.phi, sol.at.linear.x);
      if (!dz.allFinite()) {
        sol.converged = false;
        sol.normal = sol.at.linear;
        return;
      }
    }
    sol.J.resize(sol.at.Xr.rows(), np);
    sol.J.leftCols(nlin) = sol.at.Xr;
    if (!L.nonlinear.empty()) {
      sol.J.rightCols(np - nlin) = dz;
    }
    sol.normal = solve_scaled(sol.J, sol.at.yr - sol.at.Xr * sol.at.linear.x);
  }

  const Samples& s_;
  const std::vector<Stretch>& st_;
  const Motion& m_;
  const FitParams& fp_;
};

// ---- step 9: the identifiability test --------------------------------------------------------

std::string hint_for(Term t) {
  switch (t) {
    case Term::kThrustCurvature:
      return "excite a wider range of tau_u (larger steps)";
    case Term::kDragLinear:
    case Term::kDragQuadratic:
      return "move faster: larger steps or sweeps "
             "(configs/experiments/identify_sim_drag.yaml)";
    case Term::kGroundEffect:
      return "fly near the ground, at several low heights "
             "(configs/experiments/identify_sim_ground.yaml)";
    case Term::kMotorLag:
      return "give it more command changes (a longer experiment, a shorter PRBS bit; "
             "configs/experiments/identify_sim_motor_lag.yaml), or measure the lag with a "
             "command step on the load cell";
  }
  return "";
}

/// |dz''/dtheta| of a linear term at the edge of the rig's envelope.
double envelope_sensitivity(Col col, const FitParams& fp) {
  const double u = std::max(std::fabs(fp.tau_u_min_us), std::fabs(fp.tau_u_max_us));
  switch (col) {
    case Col::kA2:
      return u * u;
    case Col::kK1:
      return fp.envelope_speed_mm_s;
    case Col::kK2:
      return fp.envelope_speed_mm_s * fp.envelope_speed_mm_s;
    default:
      return 0.0;
  }
}

std::string g4(double v);

std::string envelope_text(Col col, const FitParams& fp) {
  if (col == Col::kA2) {
    return "|tau_u| = " + g4(std::max(std::fabs(fp.tau_u_min_us), std::fabs(fp.tau_u_max_us))) +
           " us, the actuator's range";
  }
  return "|z'| = " + g4(fp.envelope_speed_mm_s) + " mm/s, fit.envelope_speed_mm_s";
}

std::string g4(double v) {
  char buf[32];
  std::snprintf(buf, sizeof buf, "%.4g", v);
  return buf;
}

/// The refusal of the worst-identified term of a solution, or nothing when every named term
/// passes the test of FitParams::term_resolution_mm_s2 and nonlinear_relative_std_error.
std::optional<RefusedTerm> identifiability(const Solution& sol, const FitParams& fp,
                                           double sigma2) {
  const ParameterLayout& L = sol.layout;
  if (L.terms.empty()) return std::nullopt;
  const std::vector<Param> all = [&] {
    std::vector<Param> v = L.linear;
    v.insert(v.end(), L.nonlinear.begin(), L.nonlinear.end());
    return v;
  }();
  if (sol.normal.singular || !sol.converged) {
    // The term whose parameter dominates the unidentified combination (or, without one, the
    // first nonlinear term: Gauss-Newton left its domain or failed).
    int worst = -1;
    std::string what;
    if (sol.normal.singular) {
      double big = 0.0;
      for (std::size_t i = 0; i < all.size(); ++i) {
        const double w = std::fabs(sol.normal.null_direction(static_cast<Eigen::Index>(i)));
        if (all[i].term >= 0 && w > big) {
          big = w;
          worst = all[i].term;
        }
      }
      what = "the data cannot separate it from the other parameters (condition number " +
             g4(sol.normal.condition_number) + ")";
    }
    if (worst < 0) {
      for (const Param& P : L.nonlinear) {
        worst = P.term;
        break;
      }
      what = "the nonlinear least squares found no minimum inside the term's domain";
    }
    if (worst < 0) return std::nullopt;  // b, c, F themselves: the caller's error
    const Term t = L.terms[static_cast<std::size_t>(worst)];
    return RefusedTerm{t, std::string("fit.terms: ") + term_key(t) +
                              " cannot be identified from "
                              "these data: " +
                              what + "; " + hint_for(t)};
  }
  int worst = -1;
  double worst_ratio = 1.0;
  std::string detail;
  for (std::size_t i = 0; i < all.size(); ++i) {
    if (all[i].term < 0) continue;
    const auto ii = static_cast<Eigen::Index>(i);
    const double value = sol.theta(ii);
    const double se = std::sqrt(sigma2 * sol.normal.inverse_normal(ii, ii));
    double ratio = 0.0;
    std::string why;
    if (all[i].linear) {
      const double resolution = se * envelope_sensitivity(all[i].col, fp);
      ratio = resolution / fp.term_resolution_mm_s2;
      why = "its standard error changes z'' by +- " + g4(resolution) +
            " mm/s^2 at the edge of the envelope (" + envelope_text(all[i].col, fp) +
            "), more than fit.term_resolution_mm_s2 = " + g4(fp.term_resolution_mm_s2) + " mm/s^2";
    } else {
      ratio = se / (fp.nonlinear_relative_std_error * std::fabs(value));
      why = "its standard error exceeds " + g4(100.0 * fp.nonlinear_relative_std_error) +
            " % of the estimate, so the data do not determine it (and the linearised error bar "
            "does not describe it)";
    }
    if (!(ratio <= 1.0) && (worst < 0 || ratio > worst_ratio)) {
      worst = all[i].term;
      worst_ratio = ratio;
      detail = all[i].key + " = " + g4(value) + " +- " + g4(se) + ": " + why;
    }
  }
  if (worst < 0) return std::nullopt;
  const Term t = L.terms[static_cast<std::size_t>(worst)];
  return RefusedTerm{t, std::string("fit.terms: ") + term_key(t) +
                            " cannot be identified from these data: " + detail + "; " +
                            hint_for(t)};
}

/// The error for b, c, F (and the disturbance) themselves being unidentifiable.
[[noreturn]] void throw_unidentified(const Solution& sol) {
  std::vector<Param> all = sol.layout.linear;
  all.insert(all.end(), sol.layout.nonlinear.begin(), sol.layout.nonlinear.end());
  std::ostringstream os;
  os << "identification: the data cannot separate the parameters (condition number "
     << sol.normal.condition_number << "); the unidentified combination is";
  for (std::size_t c = 0; c < all.size(); ++c) {
    os << " " << sol.normal.null_direction(static_cast<Eigen::Index>(c)) << " " << all[c].name;
  }
  os << " (scaled). Add excitation";
  throw Error(os.str());
}

// ---- step 10: the result ---------------------------------------------------------------------

void fill_result(const Solution& sol, const FitParams& fp, std::size_t nuisance,
                 IdentificationResult& res) {
  const ParameterLayout& L = sol.layout;
  const auto np = static_cast<Eigen::Index>(L.size());
  const auto rows = static_cast<std::size_t>(sol.J.rows());
  res.samples_used = rows;
  if (rows <= L.size() + nuisance) throw Error("identification: fewer samples than unknowns");
  res.dof = rows - L.size() - nuisance;
  const Eigen::VectorXd resid = sol.at.yr - sol.at.Xr * sol.at.linear.x;
  res.residual_std_mm = std::sqrt(resid.squaredNorm() / static_cast<double>(res.dof));
  res.condition_number = sol.normal.condition_number;
  res.gauss_newton_iterations = L.nonlinear.empty() ? 0 : sol.iterations;
  const double s2 = res.residual_std_mm * res.residual_std_mm;
  const Eigen::MatrixXd cov = s2 * sol.normal.inverse_normal;

  // Full order: b, c, F, the harmonics, then the terms' parameters in the terms' order.
  std::vector<Param> all = L.linear;
  all.insert(all.end(), L.nonlinear.begin(), L.nonlinear.end());
  std::vector<std::string> names{"b", "c", "F = fbar_b/m"};
  std::vector<Eigen::Index> full(all.size());
  for (std::size_t i = 0; i < all.size(); ++i) {
    if (all[i].term < 0) {
      if (all[i].col == Col::kB) full[i] = 0;
      if (all[i].col == Col::kC) full[i] = 1;
      if (all[i].col == Col::kF) full[i] = 2;
      if (all[i].col == Col::kSin || all[i].col == Col::kCos) {
        full[i] = static_cast<Eigen::Index>(names.size());
        names.push_back(all[i].name);
      }
    }
  }
  for (std::size_t t = 0; t < L.terms.size(); ++t) {
    for (std::size_t i = 0; i < all.size(); ++i) {
      if (all[i].term != static_cast<int>(t)) continue;
      full[i] = static_cast<Eigen::Index>(names.size());
      names.push_back(all[i].name);
      const auto ii = static_cast<Eigen::Index>(i);
      TermEstimate te;
      te.term = L.terms[t];
      te.name = all[i].key;
      te.value = sol.theta(ii);
      te.std_error = std::sqrt(cov(ii, ii));
      te.resolution_mm_s2 =
          all[i].linear ? te.std_error * envelope_sensitivity(all[i].col, fp) : std::nan("");
      res.terms.push_back(te);
    }
  }
  res.parameter_names = names;
  res.covariance.size = names.size();
  res.covariance.values.assign(names.size() * names.size(), 0.0);
  for (Eigen::Index a = 0; a < np; ++a) {
    for (Eigen::Index c = 0; c < np; ++c) {
      res.covariance
          .values[static_cast<std::size_t>(full[static_cast<std::size_t>(a)]) * names.size() +
                  static_cast<std::size_t>(full[static_cast<std::size_t>(c)])] = cov(a, c);
    }
  }
  auto estimate_of = [&](Col col, std::size_t h) {
    for (std::size_t i = 0; i < L.linear.size(); ++i) {
      if (L.linear[i].col == col && L.linear[i].harmonic == h) {
        const auto ii = static_cast<Eigen::Index>(i);
        return Estimate{sol.theta(ii), std::sqrt(cov(ii, ii))};
      }
    }
    return Estimate{};
  };
  res.b_mm_s2_per_us = estimate_of(Col::kB, 0);
  res.c_mm_s2 = estimate_of(Col::kC, 0);
  res.friction_accel_mm_s2 = res.friction_estimated ? estimate_of(Col::kF, 0)
                                                    : Estimate{fp.fixed_friction_accel_mm_s2, 0.0};
  for (std::size_t h = 0; h < fp.disturbance_frequencies_rad_s.size(); ++h) {
    DisturbanceEstimate d;
    d.frequency_rad_s = fp.disturbance_frequencies_rad_s[h];
    d.sine_mm_s2 = estimate_of(Col::kSin, h);
    d.cosine_mm_s2 = estimate_of(Col::kCos, h);
    res.disturbance.push_back(d);
  }
}

/// The fitted curve: each stretch's (z0, v0) from the unprojected residual, then
/// z = z0 + v0 tau + X beta + Y (less the fixed friction's part that y carries).
void fitted_curve(const Samples& s, const Solution& sol, const FitParams& fp,
                  IdentificationResult& res) {
  res.fitted_z_mm.assign(s.size(), std::nan(""));
  res.stretch_of_sample.assign(s.size(), -1);
  const Regression& r = sol.at.reg;
  const Eigen::VectorXd model = r.X * sol.at.linear.x;
  Eigen::Index row = 0;
  for (std::size_t j = 0; j < res.stretches.size(); ++j) {
    Stretch& st = res.stretches[j];
    const auto m = static_cast<Eigen::Index>(st.last - st.first + 1);
    Eigen::VectorXd resid = r.y.segment(row, m) - model.segment(row, m);
    const auto [z0, v0] = project_out_line(s, st, resid.data(), 1);
    st.z0_mm = z0;
    st.v0_mm_s = v0;
    const double t0 = s[st.first].t_s;
    for (Eigen::Index i = 0; i < m; ++i) {
      const std::size_t k = st.first + static_cast<std::size_t>(i);
      const double tau = s[k].t_s - t0;
      const double fixed = fp.friction == FitParams::Friction::kFixed
                               ? st.direction * fp.fixed_friction_accel_mm_s2 * 0.5 * tau * tau
                               : 0.0;
      res.fitted_z_mm[k] = z0 + v0 * tau + model(row + i) + r.Y(row + i) - fixed;
      res.stretch_of_sample[k] = static_cast<int>(j);
    }
    row += m;
  }
}

}  // namespace

IdentificationResult fit_plant_model(const IdentificationData& data, const FitParams& fp) {
  const Samples& s = data.samples;
  check_samples(s);
  for (double w : fp.disturbance_frequencies_rad_s) {
    if (!(w > 0.0) || !std::isfinite(w)) {
      throw Error("identification: disturbance frequencies must be positive");
    }
  }
  IdentificationResult res;
  res.friction_estimated = fp.friction == FitParams::Friction::kEstimate;
  res.noise_std_estimate_mm = noise_of(s);
  const Motion motion = estimate_motion(s, fp, res.noise_std_estimate_mm);
  res.velocity_estimate_mm_s = motion.velocity;
  res.stretches = find_stretches(s, motion.direction, fp);
  check_excitation(s, res.stretches, res.friction_estimated);

  // The named terms, each once; a refused term is dropped and the rest solved again.
  std::vector<Term> terms;
  for (Term t : fp.terms) {
    if (std::find(terms.begin(), terms.end(), t) == terms.end()) terms.push_back(t);
  }
  const Solver solver(s, res.stretches, motion, fp);
  const std::size_t nuisance = 2 * res.stretches.size();
  for (;;) {
    const Solution sol = solver.solve(layout_for(fp, res.friction_estimated, terms));
    const std::size_t rows = rows_of(res.stretches);
    const std::size_t dof =
        rows > sol.layout.size() + nuisance ? rows - sol.layout.size() - nuisance : 1;
    const double sigma2 = std::isfinite(sol.at.rss) ? sol.at.rss / static_cast<double>(dof) : 0.0;
    if (const auto refused = identifiability(sol, fp, sigma2)) {
      res.refused.push_back(*refused);
      terms.erase(std::find(terms.begin(), terms.end(), refused->term));
      continue;
    }
    if (sol.normal.singular) throw_unidentified(sol);
    fill_result(sol, fp, nuisance, res);
    fitted_curve(s, sol, fp, res);
    return res;
  }
}

}  // namespace duav
