#pragma once
// The integrators behind make_plant().

#include <memory>

#include "duav/plant.hpp"

namespace duav::detail {

/// SUNDIALS options of the CVODE plant, chosen by measurement (bench_plant --sweep,
/// docs/model.md "CVODE"); runs use the defaults, the benchmark varies them.
struct CvodeTuning {
  int max_order = 5;                ///< Adams-Moulton order cap
  double init_step_fraction = 0.0;  ///< first step after a restart, as a fraction of the piece
                                    ///< (0: CVODE's own estimate)
  bool stop_at_samples = true;      ///< CVodeSetStopTime at each piece end (no step past it)
  bool fused_ops = false;           ///< N_VEnableFusedOps_Serial on the state vector
  bool bdf = false;                 ///< BDF with Newton and a dense linear solver, not Adams
};

/// Options of the ARKODE explicit Runge-Kutta plant (bench_plant --sweep, docs/model.md
/// "ARKODE").
struct ArkodeTuning {
  int table = -1;               ///< ARKODE_ERKTableID; -1: Dormand-Prince 7-4-5 (the default)
  bool keep_step = true;        ///< a restart starts with the step size the integrator had
  bool stop_at_samples = true;  ///< ERKStepSetStopTime at each piece end
};

std::unique_ptr<Plant> make_cvode_plant(const PlantParams& params, const Disturbance& disturbance,
                                        const IntegratorParams& integrator,
                                        const CvodeTuning& tuning = CvodeTuning{});
std::unique_ptr<Plant> make_arkode_plant(const PlantParams& params, const Disturbance& disturbance,
                                         const IntegratorParams& integrator,
                                         const ArkodeTuning& tuning = ArkodeTuning{});
std::unique_ptr<Plant> make_rk4_plant(const PlantParams& params, const Disturbance& disturbance,
                                      int substeps);

/// Plant::advance_to's precondition, the same for the RK4 and the adaptive plants: a finite PWM
/// and a finite end time not before the plant's time `t_s`. Throws InvalidArgument.
void check_advance(double t_s, double t_end_s, double commanded_pwm_us);

}  // namespace duav::detail
