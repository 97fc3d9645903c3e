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
};

std::unique_ptr<Plant> make_cvode_plant(const PlantParams& params, const Disturbance& disturbance,
                                        const IntegratorParams& integrator,
                                        const CvodeTuning& tuning = CvodeTuning{});
std::unique_ptr<Plant> make_rk4_plant(const PlantParams& params, const Disturbance& disturbance,
                                      int substeps);

}  // namespace duav::detail
