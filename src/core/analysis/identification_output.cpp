// plant_identified.yaml and the truth of a simulated experiment
// (include/duav/identification_output.hpp); the CSV and JSON writers are in analysis_output.cpp.

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <sstream>

#include "duav/identification_output.hpp"

namespace duav {

namespace {

std::string test_of(const TermEstimate& t) {
  char buf[256];
  std::snprintf(buf, sizeof buf, "+- %.3g (1 sigma), t = %.3g: %s at 5 %% (|t| > 1.96)",
                t.std_error, t.t_ratio(), t.significant() ? "significant" : "NOT significant");
  return buf;
}

std::string clipped(const TermEstimate& t) {
  return t.value < 0.0 ? "; the estimate was negative and is clipped to 0" : "";
}

}  // namespace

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
  for (const RefusedTerm& t : r.refused) os << "# REFUSED " << t.reason << "\n";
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
    // The identified terms as plant.effects (docs/model.md), each with its test of "= 0"; the
    // config wants drag coefficients >= 0 and a positive lag, so a negative estimate is clipped.
    os << "  effects:\n";
    const TermEstimate* a2 = r.term("curvature_mm_s2_per_us2");
    const TermEstimate* k1 = r.term("linear_per_s");
    const TermEstimate* k2 = r.term("quadratic_per_mm");
    const TermEstimate* R = r.term("rotor_radius_mm");
    const TermEstimate* h0 = r.term("rotor_height_at_z0_mm");
    const TermEstimate* T = r.term("time_constant_s");
    if (a2) {
      std::snprintf(buf, sizeof buf,
                    "    thrust_map:\n      model: quadratic\n"
                    "      curvature_mm_s2_per_us2: %.9g   # %s\n",
                    a2->value, test_of(*a2).c_str());
      os << buf;
    }
    if (k1 || k2) {
      os << "    drag:\n";
      for (const TermEstimate* t : {k1, k2}) {
        if (!t) continue;
        std::snprintf(buf, sizeof buf, "      %s: %.9g   # %s%s\n", t->name.c_str(),
                      std::max(0.0, t->value), test_of(*t).c_str(), clipped(*t).c_str());
        os << buf;
      }
    }
    if (R && h0) {
      std::snprintf(buf, sizeof buf,
                    "    ground_effect:\n      rotor_radius_mm: %.9g   # %s\n"
                    "      rotor_height_at_z0_mm: %.9g   # %s\n",
                    R->value, test_of(*R).c_str(), h0->value, test_of(*h0).c_str());
      os << buf;
    }
    if (T) {
      std::snprintf(buf, sizeof buf, "    motor_lag:\n      time_constant_s: %.9g   # %s\n",
                    T->value, test_of(*T).c_str());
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

std::optional<double> true_term_value(const TruePlant& truth, const std::string& name) {
  const RigEffects& e = truth.effects;
  if (name == "curvature_mm_s2_per_us2") {
    return e.thrust.kind == ThrustMap::Kind::kPolynomial && e.thrust.coefficients.size() > 2
               ? e.thrust.coefficients[2]
               : 0.0;
  }
  if (name == "linear_per_s") return e.drag_linear_per_s;
  if (name == "quadratic_per_mm") return e.drag_quadratic_per_mm;
  if (name == "rotor_radius_mm") return e.ground_effect ? e.rotor_radius_mm : 0.0;
  if (name == "rotor_height_at_z0_mm") {
    return e.ground_effect ? std::optional<double>(e.rotor_height_at_z0_mm) : std::nullopt;
  }
  if (name == "time_constant_s") return e.motor_lag_time_constant_s;
  return std::nullopt;
}

}  // namespace duav
