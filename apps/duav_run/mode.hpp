#pragma once
// duav_run's modes. Each mode declares its own command-line options and runs when its trigger
// option is given; main.cpp only parses, dispatches and maps errors to exit codes.

#include <boost/program_options.hpp>

#include <atomic>
#include <string>
#include <vector>

#include "duav/runner.hpp"

namespace duav::cli {

constexpr int kExitOk = 0;
constexpr int kExitFailure = 1;
constexpr int kExitBadInput = 2;

/// Options every mode shares (parsed by main.cpp).
struct CommonOptions {
  std::string config;
  std::string output;
  std::vector<std::string> sets;  ///< --set overrides, in order
  bool quiet = false;
};

struct Mode {
  const char* name;
  /// The option whose presence selects this mode ("" for the default simulation mode).
  const char* trigger;
  void (*add_options)(boost::program_options::options_description& options);
  int (*run)(const CommonOptions& common, const boost::program_options::variables_map& vm);
};

/// Set by SIGINT, SIGTERM, SIGHUP or SIGQUIT; the experiment loop lands when it turns true.
std::atomic<bool>& stop_flag();
void install_signal_handlers();

/// --set overrides plus the typed options that are shorthand for one (--seed).
std::vector<std::string> overrides_from(const CommonOptions& common,
                                        const boost::program_options::variables_map& vm);

/// Runs argv[0] (looked up in PATH when it has no slash) and returns its exit status, or -1
/// when it could not be started or did not exit normally. A signal arriving meanwhile (the
/// run's SIGINT handler) does not cut the wait short.
int run_program(const std::vector<std::string>& argv);

/// --duration, --realtime and --lcm-url (declared by the simulation mode), checked into
/// `settings`. Returns kExitOk or kExitBadInput (after printing why).
int run_settings_from(const boost::program_options::variables_map& vm, RunSettings& settings);

// The modes, in dispatch order (the first whose trigger is present runs).
extern const Mode kSimulationMode;
extern const Mode kCompareMode;  // --compare CONFIG... (mode_compare.cpp)
extern const Mode kRigMode;      // --hw DEVICE [--baud N] [--dry-run] (mode_rig.cpp)

// System identification, reaction-curve tuning and sweeps.
extern const Mode kIdentifyMode;  // --identify[=FILE] (mode_identify.cpp)
extern const Mode kTuneZnMode;    // --tune-zn[=FILE] (mode_tune_zn.cpp)
extern const Mode kSweepMode;     // --sweep FILE (mode_sweep.cpp)

}  // namespace duav::cli
