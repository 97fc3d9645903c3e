#pragma once
// The files a run leaves in its output folder: timeseries.csv (one row per logged tick) and
// summary.json (config echo, seed, version, every metric, counters).

#include <fstream>
#include <memory>
#include <string>

#include "duav/telemetry.hpp"

namespace duav {

/// Column names of timeseries.csv, in order (units in the names): the telemetry field table
/// (python/duav/columns.csv, docs/telemetry.md "Telemetry fields").
const std::vector<std::string>& csv_columns();

class CsvSink final : public TelemetrySink {
 public:
  /// One row per `decimation` control ticks (output.csv_decimation): the ticks k with
  /// k % decimation == 0, whatever telemetry.rate_hz is. Throws duav::Error when the file cannot
  /// be created.
  CsvSink(const std::string& path, int decimation);
  void on_run_start(const RunInfo&) override {}
  void on_tick(const TickRecord& tick) override;
  void on_phase(const PhaseEvent&) override {}
  void on_run_end(const RunSummary&) override;

 private:
  std::ofstream out_;
  std::string path_;
  int decimation_;
  std::string line_;  ///< one row, reused so that a row does not allocate
};

/// Writes summary.json at the end of the run.
class SummaryJsonSink final : public TelemetrySink {
 public:
  explicit SummaryJsonSink(std::string path) : path_(std::move(path)) {}
  void on_run_start(const RunInfo& info) override { info_ = info; }
  void on_tick(const TickRecord&) override {}
  void on_phase(const PhaseEvent&) override {}
  void on_run_end(const RunSummary& summary) override;

 private:
  std::string path_;
  RunInfo info_;
};

/// summary.json as text (also used by tools that merge summaries).
std::string summary_to_json(const RunInfo& info, const RunSummary& summary);

/// Writes `text` to `path` through a temporary file beside it and a rename, so that `path`
/// either does not exist or is complete, wherever the process is killed. Throws duav::Error.
void write_file_atomically(const std::string& path, const std::string& text);

/// One CSV field (RFC 4180): as it is, or in double quotes with inner quotes doubled when it
/// holds a comma, a quote or a newline.
std::string csv_field(const std::string& s);

}  // namespace duav
