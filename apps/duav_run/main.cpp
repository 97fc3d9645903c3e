// duav_run: runs altitude-control experiments for a ducted-fan UAV. It parses the command line,
// picks a mode and maps errors to exit codes; the work lives in the libraries.
//
// Exit codes: 0 success, 1 runtime failure (solver, serial, aborted run), 2 bad input, 128 + N
// for a run stopped by signal N (130 SIGINT, 143 SIGTERM) after it landed and wrote its outputs.

#include <sys/wait.h>
#include <unistd.h>

#include <atomic>
#include <cerrno>
#include <csignal>
#include <cstdio>
#include <cstring>
#include <iostream>
#include <set>
#include <string>
#include <vector>

#include "duav/error.hpp"
#include "duav/lcm_controller_link.hpp"
#include "duav/version.hpp"
#include "mode.hpp"

namespace po = boost::program_options;

namespace duav::cli {

std::atomic<bool>& stop_flag() {
  static std::atomic<bool> flag{false};
  return flag;
}

std::atomic<int>& stop_signal() {
  static std::atomic<int> signal{0};
  return signal;
}

namespace {
extern "C" void on_signal(int signal) {
  int none = 0;
  stop_signal().compare_exchange_strong(none, signal);
  stop_flag().store(true);
}
}  // namespace

// The first mode whose trigger option is given runs (the simulation mode when none is): the
// rig's --hw comes last, so that --identify --hw DEVICE identifies on the rig.
const Mode* const kModes[] = {&kSimulationMode, &kCompareMode, &kSweepMode, &kIdentifyMode,
                              &kTuneZnMode,     &kRigMode,     nullptr};

void install_signal_handlers() {
  struct sigaction sa {};
  sa.sa_handler = on_signal;
  sigemptyset(&sa.sa_mask);
  // Every way a user or a session can ask a run to end lands it: Ctrl-C, kill, a closed
  // terminal or dropped SSH session (SIGHUP) and Ctrl-\ (SIGQUIT, which would dump core).
  for (int sig : {SIGINT, SIGTERM, SIGHUP, SIGQUIT}) sigaction(sig, &sa, nullptr);
  // With the terminal gone, a write to a pipe whose reader died must fail, not kill the run
  // mid-descent.
  std::signal(SIGPIPE, SIG_IGN);
}

std::vector<std::string> overrides_from(const CommonOptions& common, const po::variables_map& vm) {
  std::vector<std::string> overrides = common.sets;
  if (vm.count("seed")) {
    overrides.push_back("run.seed=" + std::to_string(vm["seed"].as<SeedOption>().value));
  }
  return overrides;
}

int run_program(const std::vector<std::string>& argv) {
  std::vector<char*> args;
  for (const auto& a : argv) args.push_back(const_cast<char*>(a.c_str()));
  args.push_back(nullptr);
  std::cout.flush();
  const pid_t pid = fork();
  if (pid < 0) return -1;
  if (pid == 0) {
    execvp(args[0], args.data());
    std::fprintf(stderr, "duav_run: cannot start %s: %s\n", args[0], std::strerror(errno));
    _exit(127);
  }
  int status = 0;
  while (waitpid(pid, &status, 0) < 0) {
    if (errno != EINTR) return -1;
  }
  if (!WIFEXITED(status)) return -1;
  return WEXITSTATUS(status) == 127 ? -1 : WEXITSTATUS(status);
}

namespace {

bool is_trigger(const Mode& mode, const std::string& token) {
  const std::string option = std::string("--") + mode.trigger;
  return mode.trigger[0] != '\0' &&
         (token == option || token.compare(0, option.size() + 1, option + "=") == 0);
}

/// Help is looked for before parsing, so that `--sweep --help` is help on the sweep mode rather
/// than --help taken as the sweep's FILE. Returns whether help was asked for; `mode` is the mode
/// asked about: named after --help, or the first trigger option given, or the simulation mode
/// when --config is given alone (nullptr: the overview). `unknown` names a topic that is no mode.
bool help_requested(const std::vector<std::string>& args, const Mode*& mode, std::string& unknown) {
  bool help = false;
  const Mode* named = nullptr;
  const Mode* triggered = nullptr;
  bool config = false;
  for (std::size_t i = 0; i < args.size(); ++i) {
    const std::string& a = args[i];
    if (a == "--") break;
    std::string topic;
    if (a == "--help" || a == "-h") {
      help = true;
      if (i + 1 < args.size() && args[i + 1].compare(0, 1, "-") != 0) topic = args[++i];
    } else if (a.compare(0, 7, "--help=") == 0) {
      help = true;
      topic = a.substr(7);
    }
    if (!topic.empty()) {
      for (const Mode* const* m = kModes; *m; ++m) {
        if (topic == (*m)->name || topic == (*m)->trigger) named = *m;
      }
      if (!named) unknown = topic;
    }
    for (const Mode* const* m = kModes; *m; ++m) {
      if (!triggered && is_trigger(**m, a)) triggered = *m;
    }
    if (a == "--config" || a == "-c" || a.compare(0, 9, "--config=") == 0) config = true;
  }
  mode = named ? named : triggered ? triggered : config ? &kSimulationMode : nullptr;
  return help;
}

/// The long names of the options a mode takes: its own, those of the modes it shares, and the
/// common ones.
std::set<std::string> accepted_options(const Mode& mode, const po::options_description& common) {
  std::set<std::string> names;
  auto add = [&names](const po::options_description& d) {
    for (const auto& o : d.options()) names.insert(o->long_name());
  };
  add(common);
  for (const Mode* m : {&mode, mode.also[0], mode.also[1]}) {
    if (!m) continue;
    po::options_description own;
    m->add_options(own);
    add(own);
  }
  return names;
}

/// The mode that declares option `name`.
const Mode* owner_of(const std::string& name) {
  for (const Mode* const* m = kModes; *m; ++m) {
    po::options_description own;
    (*m)->add_options(own);
    if (own.find_nothrow(name, false)) return *m;
  }
  return nullptr;
}

std::string mode_flag(const Mode& mode) {
  return mode.trigger[0] ? std::string("--") + mode.trigger : std::string("a simulation");
}

}  // namespace

}  // namespace duav::cli

int main(int argc, char** argv) {
  using namespace duav::cli;
  const std::vector<std::string> args(argv + 1, argv + argc);
  {
    const Mode* topic = nullptr;
    std::string unknown;
    if (help_requested(args, topic, unknown)) {
      if (!unknown.empty()) {
        std::cerr << "duav_run: --help " << unknown << ": no such mode (see duav_run --help)\n";
        return kExitBadInput;
      }
      if (topic) {
        print_mode_help(std::cout, *topic);
      } else {
        print_overview(std::cout);
      }
      return kExitOk;
    }
  }

  CommonOptions common;
  po::options_description common_opts;
  add_common_options(common_opts, common);
  po::options_description opts;
  opts.add(common_opts);
  for (const Mode* const* m = kModes; *m; ++m) (*m)->add_options(opts);

  po::variables_map vm;
  try {
    // No positional arguments: a stray word is an error, not silently ignored.
    po::store(po::command_line_parser(argc, argv)
                  .options(opts)
                  .positional(po::positional_options_description())
                  .run(),
              vm);
    po::notify(vm);
  } catch (const po::too_many_positional_options_error&) {
    std::cerr << "duav_run: an argument that belongs to no option (each option takes one value, "
                 "--compare and --merge several)\n(see duav_run --help)\n";
    return kExitBadInput;
  } catch (const po::error& e) {
    std::cerr << "duav_run: " << e.what() << "\n(see duav_run --help)\n";
    return kExitBadInput;
  }
  if (vm.count("version")) {
    std::cout << "duav " << duav::kVersion << "\n";
    return kExitOk;
  }
  common.quiet = vm.count("quiet") > 0;
  // controller.type: external over LCM in every mode (a sweep builds its controllers in the core).
  duav::enable_external_controllers();

  const Mode* selected = &kSimulationMode;
  for (const Mode* const* m = kModes; *m; ++m) {
    if ((*m)->trigger[0] != '\0' && vm.count((*m)->trigger)) {
      selected = *m;
      break;
    }
  }
  // An option of another mode is a mistake (--threads without --sweep would do nothing).
  const std::set<std::string> accepted = accepted_options(*selected, common_opts);
  for (const auto& [name, value] : vm) {
    if (value.defaulted() || accepted.count(name)) continue;
    const Mode* owner = owner_of(name);
    std::cerr << "duav_run: --" << name << " does not apply to " << mode_flag(*selected);
    if (owner) std::cerr << " (it is an option of " << mode_flag(*owner) << ")";
    std::cerr << "\n(see duav_run --help " << selected->name << ")\n";
    return kExitBadInput;
  }

  int rc = kExitOk;
  try {
    rc = selected->run(common, vm);
  } catch (const duav::ConfigError& e) {
    std::cerr << "duav_run: " << e.what() << "\n";
    return kExitBadInput;
  } catch (const duav::SolverError& e) {
    std::cerr << "duav_run: solver failure: " << e.what() << "\n";
    rc = kExitFailure;
  } catch (const duav::InvalidArgument& e) {
    // A violated precondition: the config reader lets no bad value through (error.hpp).
    std::cerr << "duav_run: internal error: " << e.what() << "\n";
    rc = kExitFailure;
  } catch (const duav::Error& e) {
    std::cerr << "duav_run: " << e.what() << "\n";
    rc = kExitFailure;
  } catch (const std::exception& e) {
    std::cerr << "duav_run: internal error: " << e.what() << "\n";
    rc = kExitFailure;
  }
  // A run that a signal stopped (it has landed and written its outputs) says so in its exit
  // code, as a shell would for a process the signal killed; bad input stays 2.
  if (const int signal = stop_signal().load(); signal != 0 && rc != kExitBadInput) {
    return kExitSignalBase + signal;
  }
  return rc;
}
