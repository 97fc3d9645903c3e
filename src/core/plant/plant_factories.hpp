#pragma once
// The integrators behind make_plant().

#include <memory>

#include "duav/plant.hpp"

namespace duav::detail {

/// Upper bound on the Adams order of the CVODE plant; chosen by measurement (docs/model.md).
constexpr int kCvodeMaxOrder = 5;

/// max_order is a tuning hook for bench_plant --sweep; runs use kCvodeMaxOrder.
std::unique_ptr<Plant> make_cvode_plant(const PlantParams& params, const Disturbance& disturbance,
                                        const IntegratorParams& integrator,
                                        int max_order = kCvodeMaxOrder);
std::unique_ptr<Plant> make_rk4_plant(const PlantParams& params, const Disturbance& disturbance,
                                      int substeps);

}  // namespace duav::detail
