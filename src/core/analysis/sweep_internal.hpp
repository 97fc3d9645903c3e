#pragma once
// Helpers shared by the sweep's source files.

#include <yaml-cpp/yaml.h>

#include <optional>
#include <string>

#include "duav/config.hpp"

namespace duav::detail {

/// The number at a dotted key ("plant.b_mm_s2_per_us", "disturbance.0.amplitude_mm_s2") of a
/// YAML tree; nothing when the key is absent or not a number.
std::optional<double> scalar_at(const YAML::Node& root, const std::string& dotted_key);

/// The value a parsed config uses for a key its file may leave out (the loader's default), for
/// the keys a sweep commonly scales; nothing for other keys.
std::optional<double> known_default(const ExperimentConfig& config, const std::string& dotted_key);

}  // namespace duav::detail
