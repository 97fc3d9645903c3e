#include <nlohmann/json.hpp>

#include <unistd.h>

#include <cmath>
#include <cstdio>
#include <fstream>

#include "duav/error.hpp"
#include "duav/metrics.hpp"
#include "duav/output.hpp"

namespace duav {

namespace {

nlohmann::json metrics_json(const MetricValues& m) {
  return {{"samples", m.samples},
          {"duration_s", m.duration_s},
          {"rmse_mm", m.rmse_mm},
          {"mae_mm", m.mae_mm},
          {"max_abs_error_mm", m.max_abs_error_mm},
          {"iae_mm_s", m.iae_mm_s},
          {"itae_mm_s2", m.itae_mm_s2},
          {"control_effort_us2_s", m.control_effort_us2_s},
          {"mean_abs_tau_u_us", m.mean_abs_tau_u_us},
          {"chattering_us", m.chattering_us},
          {"time_saturated_s", m.time_saturated_s}};
}

}  // namespace

std::string summary_to_json(const RunInfo& info, const RunSummary& s) {
  nlohmann::json j;
  j["run_id"] = info.run_id;
  j["controller"] = info.controller;
  j["version"] = info.version;
  j["seed"] = info.seed;
  // Whether the record can be recreated (a simulation, from config and seed) or not (a flight):
  // a later run into the same folder removes the one and moves the other aside (OutputFolder).
  j["process"] = info.utime_is_wall_clock ? "rig" : "simulation";
  j["sample_time_s"] = info.sample_time_s;
  j["outcome"] = s.outcome;
  j["ticks"] = s.ticks;
  j["wall_time_s"] = s.wall_time_s;
  j["metrics"] = metrics_json(s.overall);
  nlohmann::json warnings = nlohmann::json::array();
  if (const std::string w = saturation_warning(s.overall); !w.empty()) warnings.push_back(w);
  j["warnings"] = warnings;
  nlohmann::json segs = nlohmann::json::array();
  for (const auto& seg : s.segments) {
    nlohmann::json e = metrics_json(seg.values);
    e["kind"] = seg.segment.kind;
    e["start_s"] = seg.segment.start_s;
    e["end_s"] = seg.segment.end_s;
    segs.push_back(e);
  }
  j["segments"] = segs;
  nlohmann::json counters = nlohmann::json::object();
  for (const auto& [name, value] : s.counters) counters[name] = value;
  j["counters"] = counters;
  j["config"] = info.config_text;
  return j.dump(2) + "\n";
}

void write_file_atomically(const std::string& path, const std::string& text) {
  const std::string tmp = path + ".tmp" + std::to_string(::getpid());
  {
    std::ofstream out(tmp);
    out << text;
    out.flush();
    if (!out) throw Error("cannot write " + tmp);
  }
  if (std::rename(tmp.c_str(), path.c_str()) != 0) {
    std::remove(tmp.c_str());
    throw Error("cannot rename " + tmp + " to " + path);
  }
}

void SummaryJsonSink::on_run_end(const RunSummary& summary) {
  // Atomically: a job killed while writing leaves no half summary for --merge to trip on.
  write_file_atomically(path_, summary_to_json(info_, summary));
}

}  // namespace duav
