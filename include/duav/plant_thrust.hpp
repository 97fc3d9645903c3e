#pragma once
// The thrust force of the plant model (docs/model.md, "Rig effects"): what a load cell under the
// fan carries, for both simulated rigs.

#include "duav/plant.hpp"

namespace duav {

/// The thrust force, in kgf, with the thrust following pwm_us at altitude z_mm:
/// m G(z) (1 + A(p) / g), the thrust term G(z) (g + A(p)) of the model's z'' times m / g, with A
/// the thrust map and G the ground effect (1 when off) of detail::PlantModel.
double thrust_kgf(const PlantParams& params, double pwm_us, double z_mm);

}  // namespace duav
