#include <cmath>
#include <string>

#include "duav/error.hpp"
#include "duav/plant.hpp"
#include "plant_factories.hpp"

namespace duav {

std::unique_ptr<Plant> make_plant(const PlantParams& params, const Disturbance& disturbance,
                                  const IntegratorParams& integrator) {
  if (!(params.lag.time_constant_s > 0.0)) {
    throw InvalidArgument("make_plant: the lag time constant must be positive");
  }
  if (!(params.top_stop_z_mm > params.ground_z_mm)) {
    throw InvalidArgument("make_plant: the top stop must lie above the ground");
  }
  if (!(params.friction_force_N >= 0.0) || !(params.mass_kg > 0.0)) {
    throw InvalidArgument("make_plant: friction must be >= 0 and the mass > 0");
  }
  switch (integrator.method) {
    case IntegratorMethod::kCvode:
      return detail::make_cvode_plant(params, disturbance, integrator);
    case IntegratorMethod::kArkode:
      return detail::make_arkode_plant(params, disturbance, integrator);
    case IntegratorMethod::kRk4:
      if (integrator.rk4_substeps < 1) {
        throw InvalidArgument("make_plant: rk4_substeps must be >= 1, got " +
                              std::to_string(integrator.rk4_substeps));
      }
      return detail::make_rk4_plant(params, disturbance, integrator.rk4_substeps);
  }
  throw InvalidArgument("make_plant: unknown integrator method");
}

}  // namespace duav

namespace duav::detail {

void check_advance(double t_s, double t_end_s, double commanded_pwm_us) {
  if (!std::isfinite(t_end_s) || !std::isfinite(commanded_pwm_us)) {
    throw InvalidArgument("Plant::advance_to: time and PWM must be finite");
  }
  if (t_end_s < t_s) {
    throw InvalidArgument("Plant::advance_to: t_end_s = " + std::to_string(t_end_s) +
                          " s is before the plant time " + std::to_string(t_s) + " s");
  }
}

}  // namespace duav::detail
