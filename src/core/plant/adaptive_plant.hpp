#pragma once
// The hybrid plant on an adaptive SUNDIALS integrator (CVODE or ARKODE's explicit RK): the
// pieces of the zero-order hold, the restarts at its jumps, the events and the regimes are written
// once here (adaptive_plant.cpp); a Stepper is only the integrator underneath. Neither knows
// which terms the model has: both call PlantModel::rhs and the model's event functions.

#include <functional>
#include <memory>
#include <string>

#include "plant_factories.hpp"
#include "plant_model.hpp"

namespace duav::detail {

/// What the integrator's callbacks evaluate: the model on the current piece and regime. The
/// plant owns it and changes `in` and `regime` only between integrator calls.
struct PieceProblem {
  const PlantModel* model = nullptr;
  PieceInput in;
  Regime regime;
  void rhs(double t, const double* x, double* xdot) const {
    model->rhs(x, in, model->disturbance(t, in), regime, xdot);
  }
  void events(double t, const double* x, double* g) const {
    // Free flight's event functions read only z and z': d_sys (a sine per term) is not needed.
    model->events(x, in, regime.held() ? model->disturbance(t, in) : 0.0, regime, g);
  }
};

/// An adaptive integrator with root finding over the plant's kNumEventFunctions event
/// functions, evaluating `problem` (which outlives it).
class Stepper {
 public:
  enum class Outcome { kReached, kRoot };
  virtual ~Stepper() = default;
  /// The state vector the integrator advances (size: the model's layout), valid for its life.
  virtual double* state() = 0;
  /// Drops every history and restarts at t from state(), with the crossing directions `dirs`
  /// and the first step h0 (0: the integrator's own choice).
  virtual void restart(double t, double h0, const int* dirs) = 0;
  /// No step beyond t1 (the end of the piece).
  virtual void set_stop_time(double t1) = 0;
  /// Integrates towards t1; *t_reached is where it stopped (t1, or the located root).
  virtual Outcome evolve(double t1, double* t_reached) = 0;
  /// Which event functions have a root at the last kRoot (nonzero entries).
  virtual void root_info(int* found) = 0;
  /// Steps and right-hand sides since construction (restarts included), and restarts.
  virtual IntegratorStats counters() const = 0;
  /// "CVODE" or "ARKODE", for messages.
  virtual const char* name() const = 0;
};

using StepperFactory = std::function<std::unique_ptr<Stepper>(PieceProblem* problem, int n)>;

/// The hybrid plant on the stepper `make` builds; `init_step_fraction` > 0 gives each restart
/// that fraction of the piece as its first step, `stop_at_samples` ends every integrator call at
/// the piece end (CvodeTuning).
std::unique_ptr<Plant> make_adaptive_plant(const PlantParams& params,
                                           const Disturbance& disturbance,
                                           const StepperFactory& make, double init_step_fraction,
                                           bool stop_at_samples);

std::unique_ptr<Stepper> make_cvode_stepper(PieceProblem* problem, int n,
                                            const IntegratorParams& integrator,
                                            const CvodeTuning& tuning);
std::unique_ptr<Stepper> make_arkode_stepper(PieceProblem* problem, int n,
                                             const IntegratorParams& integrator,
                                             const ArkodeTuning& tuning);

}  // namespace duav::detail
