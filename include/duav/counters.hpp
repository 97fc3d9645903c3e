#pragma once
// Named event counters for summary.json and summary_t (integrator work, link errors, missed
// external-controller replies, ...).

#include <cstdint>
#include <string>
#include <utility>
#include <vector>

namespace duav {

using Counters = std::vector<std::pair<std::string, std::int64_t>>;

}  // namespace duav
