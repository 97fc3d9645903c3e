// Altitude references with analytic derivatives. See include/duav/reference.hpp.
#include <algorithm>
#include <cmath>
#include <string>
#include <utility>

#include "duav/error.hpp"
#include "duav/reference.hpp"

namespace duav {

namespace {

void require(bool ok, const std::string& what) {
  if (!ok) throw InvalidArgument(what);
}

}  // namespace

// ---------------------------------------------------------------------------------------------
// WaypointReference

WaypointReference::WaypointReference(std::vector<Waypoint> points) : points_(std::move(points)) {
  require(!points_.empty(), "WaypointReference: at least one waypoint is needed");
  for (std::size_t i = 0; i < points_.size(); ++i) {
    require(std::isfinite(points_[i].t_s) && std::isfinite(points_[i].z_mm),
            "WaypointReference: waypoint " + std::to_string(i + 1) + " is not finite");
    if (i > 0) {
      require(points_[i].t_s > points_[i - 1].t_s,
              "WaypointReference: waypoint times must be strictly increasing (waypoint " +
                  std::to_string(i + 1) + ")");
    }
  }
  slopes_mm_s_.reserve(points_.size() - 1);
  for (std::size_t i = 0; i + 1 < points_.size(); ++i) {
    const Waypoint& a = points_[i];
    const Waypoint& b = points_[i + 1];
    slopes_mm_s_.push_back((b.z_mm - a.z_mm) / (b.t_s - a.t_s));
  }
}

std::size_t WaypointReference::segment_of(double t_s) const {
  // Segment i covers [t_i, t_{i+1}): right-continuous, so at a corner t_i the slope of the
  // segment that *starts* at t_i applies, as in eq. (31)'s "if t < t_i" cases. The caller has
  // already handled t before the first and at or after the last waypoint.
  const std::size_t i = hint_.get();
  if (i + 1 < points_.size() && points_[i].t_s <= t_s) {
    if (t_s < points_[i + 1].t_s) return i;
    if (i + 2 < points_.size() && t_s < points_[i + 2].t_s) {
      hint_.set(i + 1);
      return i + 1;
    }
  }
  const auto next = std::upper_bound(points_.begin(), points_.end(), t_s,
                                     [](double t, const Waypoint& w) { return t < w.t_s; });
  const auto found = static_cast<std::size_t>(next - points_.begin()) - 1;
  hint_.set(found);
  return found;
}

ReferenceSample WaypointReference::at(double t_s) const {
  ReferenceSample s;
  if (t_s < points_.front().t_s) {
    s.z_mm = points_.front().z_mm;
    return s;
  }
  if (t_s >= points_.back().t_s) {
    s.z_mm = points_.back().z_mm;
    return s;
  }
  const std::size_t i = segment_of(t_s);
  s.z_mm = points_[i].z_mm + slopes_mm_s_[i] * (t_s - points_[i].t_s);
  s.zdot_mm_s = slopes_mm_s_[i];
  // z_d'' is zero inside every segment and taken as zero at the corners (no impulses).
  s.zddot_mm_s2 = 0.0;
  return s;
}

std::vector<Segment> WaypointReference::segments() const {
  std::vector<Segment> out;
  out.reserve(points_.size() > 0 ? points_.size() - 1 : 0);
  for (std::size_t i = 1; i < points_.size(); ++i) {
    const bool level = points_[i].z_mm == points_[i - 1].z_mm;
    out.push_back({points_[i - 1].t_s, points_[i].t_s, level ? "hold" : "ramp"});
  }
  return out;
}

WaypointReference make_trapezoid_eq31() {
  // The corners of eq. (31): 10 mm/s up to 300 and 600 mm, -20/3 mm/s down to 400, 200 and 0 mm.
  return WaypointReference({{0.0, 0.0},
                            {30.0, 300.0},
                            {60.0, 300.0},
                            {90.0, 600.0},
                            {130.0, 600.0},
                            {160.0, 400.0},
                            {190.0, 400.0},
                            {220.0, 200.0},
                            {250.0, 200.0},
                            {280.0, 0.0}});
}

// ---------------------------------------------------------------------------------------------
// StepReference

StepReference::StepReference(double z0_mm, double height_mm, double t_step_s, double end_s)
    : z0_mm_(z0_mm), height_mm_(height_mm), t_step_s_(t_step_s), end_s_(end_s) {
  require(std::isfinite(z0_mm) && std::isfinite(height_mm) && std::isfinite(t_step_s) &&
              std::isfinite(end_s),
          "StepReference: parameters must be finite");
  require(t_step_s >= 0.0, "StepReference: the step time must be >= 0");
  require(end_s > t_step_s, "StepReference: the end time must be after the step");
}

ReferenceSample StepReference::at(double t_s) const {
  // The step's derivatives are impulses, which no sampled controller can apply: they are zero.
  ReferenceSample s;
  s.z_mm = t_s < t_step_s_ ? z0_mm_ : z0_mm_ + height_mm_;
  return s;
}

std::vector<Segment> StepReference::segments() const {
  std::vector<Segment> out;
  if (t_step_s_ > 0.0) out.push_back({0.0, t_step_s_, "hold"});
  out.push_back({t_step_s_, end_s_, "step"});
  return out;
}

// ---------------------------------------------------------------------------------------------
// SineReference

SineReference::SineReference(double offset_mm, double amplitude_mm, double frequency_rad_s,
                             double phase_rad, double end_s)
    : offset_mm_(offset_mm),
      amplitude_mm_(amplitude_mm),
      omega_(frequency_rad_s),
      phase_rad_(phase_rad),
      end_s_(end_s) {
  require(std::isfinite(offset_mm) && std::isfinite(amplitude_mm) &&
              std::isfinite(frequency_rad_s) && std::isfinite(phase_rad) && std::isfinite(end_s),
          "SineReference: parameters must be finite");
  require(frequency_rad_s >= 0.0, "SineReference: the frequency must be >= 0");
  require(end_s > 0.0, "SineReference: the end time must be > 0");
}

ReferenceSample SineReference::at(double t_s) const {
  ReferenceSample s;
  // Outside [0, end] the reference holds the boundary value (Reference::end_time_s contract);
  // the velocity and acceleration jump there, as a hold after a moving reference must.
  const bool inside = t_s >= 0.0 && t_s <= end_s_;
  const double t = std::clamp(t_s, 0.0, end_s_);
  const double angle = omega_ * t + phase_rad_;
  s.z_mm = offset_mm_ + amplitude_mm_ * std::sin(angle);
  if (inside) {
    s.zdot_mm_s = amplitude_mm_ * omega_ * std::cos(angle);
    s.zddot_mm_s2 = -amplitude_mm_ * omega_ * omega_ * std::sin(angle);
  }
  return s;
}

std::vector<Segment> SineReference::segments() const {
  return {{0.0, end_s_, "sine"}};
}

}  // namespace duav
