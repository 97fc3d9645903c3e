#pragma once
// duav_run's modes. Each mode declares its own command-line options, its usage, examples and
// help text, and runs when its trigger option is given; main.cpp only parses, dispatches and
// maps errors to exit codes, and help.cpp lays the text out (docs/cli.md is generated from it).

#include <boost/program_options.hpp>

#include <atomic>
#include <charconv>
#include <limits>
#include <string>
#include <vector>

#include "duav/runner.hpp"

namespace duav::cli {

constexpr int kExitOk = 0;
constexpr int kExitFailure = 1;
constexpr int kExitBadInput = 2;
/// A run stopped by signal N exits 128 + N, the code a shell reports for a process that signal
/// killed (130 for SIGINT, 143 for SIGTERM), after it has landed and written its outputs.
constexpr int kExitSignalBase = 128;

/// Options every mode shares (parsed by main.cpp).
struct CommonOptions {
  std::string config;
  std::string output;
  std::vector<std::string> sets;  ///< --set overrides, in order
  bool quiet = false;
};

struct Mode {
  const char* name;  ///< "sweep": duav_run --help sweep
  /// The option whose presence selects this mode ("" for the default simulation mode).
  const char* trigger;
  const char* brief;  ///< one line for the overview
  /// Usage lines after "duav_run ", separated by '\n'.
  const char* usage;
  /// What the mode does and writes: paragraphs separated by "\n\n", wrapped by the help.
  const char* description;
  /// Pairs of lines: a command after "duav_run ", then what it does.
  const char* examples;
  const char* options_title;  ///< "Sweep options"
  void (*add_options)(boost::program_options::options_description& options);
  int (*run)(const CommonOptions& common, const boost::program_options::variables_map& vm);
  /// Modes whose options this one accepts too (their section is shown in its help), ending in
  /// nullptr: the rig's options for --identify, the simulation's pacing for --hw.
  const Mode* also[2];
};

/// Set by SIGINT, SIGTERM, SIGHUP or SIGQUIT; the experiment loop lands when it turns true.
std::atomic<bool>& stop_flag();
/// The first stop signal received, 0 while there was none.
std::atomic<int>& stop_signal();
void install_signal_handlers();

/// One run of `config` on `process` through the loop (run_experiment, signals handled), then
/// what the simulation and the rig both print: the summary table and the output folder (with
/// common.quiet only the run's warnings), and on an abort its outcome. Returns kExitOk, or
/// kExitFailure for an aborted run.
int fly_and_report(const ExperimentConfig& config, Process& process, const RunSettings& settings,
                   bool quiet);

/// A whole number from 0 to Max for an unsigned option (--seed, --max-runs, --threads). Unlike
/// boost::lexical_cast it refuses a sign: "--seed -1" is bad input, not 18446744073709551615.
template <class T, T Max = std::numeric_limits<T>::max()>
struct Unsigned {
  T value = 0;
};

/// --seed: run.seed's range (0 to INT64_MAX, config.cpp: LCM carries it as an int64).
using SeedOption = Unsigned<std::uint64_t, std::numeric_limits<std::int64_t>::max()>;

template <class T, T Max>
void validate(boost::any& v, const std::vector<std::string>& tokens, Unsigned<T, Max>*, int) {
  namespace po = boost::program_options;
  po::validators::check_first_occurrence(v);
  const std::string& s = po::validators::get_single_string(tokens);
  T out{};
  const auto [end, ec] = std::from_chars(s.data(), s.data() + s.size(), out);
  if (s.empty() || ec != std::errc() || end != s.data() + s.size() || out > Max) {
    po::error_with_option_name e(
        "the argument '%value%' for option '%canonical_option%' is not "
        "a whole number from 0 to " +
        std::to_string(Max));
    e.set_substitute("value", s);
    throw e;
  }
  v = Unsigned<T, Max>{out};
}

/// --set overrides plus the typed options that are shorthand for one (--seed).
std::vector<std::string> overrides_from(const CommonOptions& common,
                                        const boost::program_options::variables_map& vm);

/// Runs argv[0] (looked up in PATH when it has no slash) and returns its exit status, or -1
/// when it could not be started or did not exit normally. A signal arriving meanwhile (the
/// run's SIGINT handler) does not cut the wait short.
int run_program(const std::vector<std::string>& argv);

/// --duration, --realtime and --lcm-url, checked into `settings`. Returns kExitOk or
/// kExitBadInput (after printing why).
int run_settings_from(const boost::program_options::variables_map& vm, RunSettings& settings);

// The modes.
extern const Mode kSimulationMode;
extern const Mode kCompareMode;  // --compare CONFIG... (mode_compare.cpp)
extern const Mode kRigMode;      // --hw DEVICE [--baud N] [--dry-run] (mode_rig.cpp)

// System identification, reaction-curve tuning and sweeps.
extern const Mode kIdentifyMode;  // --identify[=FILE] (mode_identify.cpp)
extern const Mode kTuneZnMode;    // --tune-zn[=FILE] (mode_tune_zn.cpp)
extern const Mode kSweepMode;     // --sweep FILE (mode_sweep.cpp)

/// Every mode, in dispatch order (main.cpp), ending in nullptr.
extern const Mode* const kModes[];

/// The options every mode shares (help, version, config, output, set, seed, duration, quiet).
void add_common_options(boost::program_options::options_description& options,
                        CommonOptions& common);

/// duav_run --help: every mode in one line, the shared options, the exit codes.
void print_overview(std::ostream& out);
/// duav_run --help MODE (or --MODE --help): usage, description, the mode's options and those
/// it shares, examples, exit codes.
void print_mode_help(std::ostream& out, const Mode& mode);

}  // namespace duav::cli
