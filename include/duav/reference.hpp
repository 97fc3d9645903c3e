#pragma once
// Altitude references z_d(t) with analytic first and second derivatives. At a corner of a
// piecewise-linear reference the second derivative is taken as 0 (no impulses): the controllers
// feed z_d'' forward, and an impulse is not something a sampled controller can apply.

#include <atomic>
#include <cstddef>
#include <memory>
#include <string>
#include <vector>

namespace duav {

struct ReferenceSample {
  double z_mm = 0.0;
  double zdot_mm_s = 0.0;
  double zddot_mm_s2 = 0.0;
};

/// A labelled stretch of the reference, for per-segment metrics ("ramp", "hold", "sine", ...).
struct Segment {
  double start_s = 0.0;
  double end_s = 0.0;
  std::string kind;
};

class Reference {
 public:
  virtual ~Reference() = default;
  virtual ReferenceSample at(double t_s) const = 0;
  /// Time after which the reference holds its last value; a run must cover it.
  virtual double end_time_s() const = 0;
  virtual std::vector<Segment> segments() const = 0;
};

struct Waypoint {
  double t_s = 0.0;
  double z_mm = 0.0;
};

/// Piecewise-linear reference through waypoints (strictly increasing times); holds the first
/// value before the first and the last value after the last waypoint.
class WaypointReference final : public Reference {
 public:
  explicit WaypointReference(std::vector<Waypoint> points);
  ReferenceSample at(double t_s) const override;
  double end_time_s() const override { return points_.back().t_s; }
  std::vector<Segment> segments() const override;
  const std::vector<Waypoint>& points() const { return points_; }

 private:
  /// Index of the segment the last query fell in. A loop asks for t in increasing order, so
  /// the next query almost always lands in the same segment or the one after: checked first,
  /// it saves the binary search. Relaxed atomic, so that queries from several threads stay
  /// well defined (each thread then only loses the shortcut, never the answer).
  class SegmentHint {
   public:
    SegmentHint() = default;
    SegmentHint(const SegmentHint& o) : index_(o.get()) {}
    SegmentHint& operator=(const SegmentHint& o) {
      set(o.get());
      return *this;
    }
    std::size_t get() const { return index_.load(std::memory_order_relaxed); }
    void set(std::size_t i) const { index_.store(i, std::memory_order_relaxed); }

   private:
    mutable std::atomic<std::size_t> index_{0};
  };

  std::size_t segment_of(double t_s) const;

  std::vector<Waypoint> points_;
  std::vector<double> slopes_mm_s_;  // slope of segment i, from waypoint i to i + 1
  SegmentHint hint_;
};

/// The trapezoid of eq. (31): ramps of 10 and -20/3 mm/s between holds at 300, 600, 400, 200 mm,
/// from 0 at t = 0 to 0 at t = 280 s.
WaypointReference make_trapezoid_eq31();

/// z_d = z0 before t_step, z0 + height after.
class StepReference final : public Reference {
 public:
  StepReference(double z0_mm, double height_mm, double t_step_s, double end_s);
  ReferenceSample at(double t_s) const override;
  double end_time_s() const override { return end_s_; }
  std::vector<Segment> segments() const override;

 private:
  double z0_mm_, height_mm_, t_step_s_, end_s_;
};

/// z_d = offset + amplitude * sin(omega t + phase) on [0, end_s].
class SineReference final : public Reference {
 public:
  SineReference(double offset_mm, double amplitude_mm, double frequency_rad_s, double phase_rad,
                double end_s);
  ReferenceSample at(double t_s) const override;
  double end_time_s() const override { return end_s_; }
  std::vector<Segment> segments() const override;

 private:
  double offset_mm_, amplitude_mm_, omega_, phase_rad_, end_s_;
};

}  // namespace duav
