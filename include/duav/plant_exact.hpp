#pragma once
// The exact reference of issue 2: eq. (1)-(3) without friction and without the stops is linear
// and time-invariant between control samples (zero-order hold), driven by the sine, constant and
// step terms of d_sys, so it discretises exactly with a matrix exponential. Used to measure the
// integration error of the CVODE and RK4 plants (tests, bench_plant) — not a plant for runs: it
// has no contact or friction model.

#include <memory>

#include "duav/plant.hpp"

namespace duav {

/// Exact discretisation x(t1) = expm(A (t1 - t0)) x(t0) of eq. (1) with the plant's lag, on the
/// state augmented by the disturbance oscillators (sin, cos per sine term), the held command and
/// the constant/step level. Throws duav::InvalidArgument when friction_force_N > 0, and
/// duav::Error when the altitude leaves [ground_z_mm, top_stop_z_mm] at the end of an
/// advance_to (the linear model does not hold there). state().mode is always kFree.
std::unique_ptr<Plant> make_exact_linear_plant(const PlantParams& params,
                                               const Disturbance& disturbance);

}  // namespace duav
