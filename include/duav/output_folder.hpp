#pragma once
// An output folder owned by one run (docs/outputs.md): locked for as long as the run writes into
// it, and cleared of what an earlier run left before the run writes anything, so that
// summary.json, timeseries.csv and run.lcmlog always come from the same run.

#include <string>
#include <vector>

namespace duav {

/// The files a run writes into its folder: summary.json, timeseries.csv, run.lcmlog.
const std::vector<std::string>& run_output_files();

/// The lock file in an owned folder; it names the pid of the run that holds it.
constexpr const char* kOutputLockFile = ".duav.lock";
/// Where an earlier run's record is moved: <folder>/previous/<its run id>/.
constexpr const char* kPreviousRunsFolder = "previous";

class OutputFolder {
 public:
  /// Creates `dir` if needed, takes an advisory lock on <dir>/.duav.lock (flock, held until this
  /// object is destroyed) and clears run_output_files() of an earlier run:
  ///   - a simulation's record (summary.json says "process": "simulation") is removed: its
  ///     config, seed and version, all in summary.json, reproduce it;
  ///   - a record of no tick (a run that failed before its first sample, e.g. a rig that could
  ///     not be opened) is removed: it holds nothing but the failure;
  ///   - anything else (a rig flight, or files without a readable summary.json: a run that was
  ///     killed, or an older duav's) is moved, never deleted, into
  ///     <dir>/previous/<run id>/ (a suffix -2, -3, ... when that exists).
  /// Throws ConfigError naming the folder when it cannot be created, is locked by another run
  /// (the message names its pid), or the earlier files cannot be cleared; nothing has been
  /// written then.
  static OutputFolder claim(const std::string& dir);

  OutputFolder(OutputFolder&& other) noexcept;
  OutputFolder& operator=(OutputFolder&&) = delete;
  OutputFolder(const OutputFolder&) = delete;
  ~OutputFolder();

  const std::string& dir() const { return dir_; }
  /// Where the earlier run's record was moved, or "" when there was none or it was removed.
  const std::string& moved_to() const { return moved_to_; }

 private:
  OutputFolder(std::string dir, int lock_fd) : dir_(std::move(dir)), lock_fd_(lock_fd) {}
  std::string dir_;
  int lock_fd_ = -1;
  std::string moved_to_;
};

}  // namespace duav
