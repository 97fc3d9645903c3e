#pragma once
// System identification of eq. (1)-(3) and the rig effects (duav_run --identify): includes the
// headers of its parts, one concept each:
//   identification_experiment.hpp  the experiment's command law (stabiliser + PRBS and steps)
//   identification_data.hpp        the recorded samples and their recorder
//   identification_fit_params.hpp  the fit's settings and the rig-effect terms it can name
//   identification_result.hpp      the estimates, standard errors, refused terms
//   identification_fit.hpp         fit_plant_model, the least-squares fit (its method)
//   identification_output.hpp      plant_identified.yaml, identification.csv/.json, the truth
//   identification_spec.hpp        the experiment file configs/experiments/identify_*.yaml

#include "duav/identification_data.hpp"
#include "duav/identification_experiment.hpp"
#include "duav/identification_fit.hpp"
#include "duav/identification_fit_params.hpp"
#include "duav/identification_output.hpp"
#include "duav/identification_result.hpp"
#include "duav/identification_spec.hpp"
