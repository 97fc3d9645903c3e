// duav_run: runs altitude-control experiments for a ducted-fan UAV. It parses the command line,
// picks a mode and maps errors to exit codes; the work lives in the libraries.
//
// Exit codes: 0 success, 1 runtime failure (solver, serial, aborted run), 2 bad input.

#include <sys/wait.h>
#include <unistd.h>

#include <atomic>
#include <cerrno>
#include <csignal>
#include <cstdio>
#include <cstring>
#include <iostream>
#include <string>
#include <vector>

#include "duav/error.hpp"
#include "duav/version.hpp"
#include "mode.hpp"

namespace po = boost::program_options;

namespace duav::cli {

std::atomic<bool>& stop_flag() {
  static std::atomic<bool> flag{false};
  return flag;
}

namespace {
extern "C" void on_signal(int) {
  stop_flag().store(true);
}

// Modes with a trigger option come first; the simulation mode runs when none is given.
const Mode* const kModes[] = {&kIdentifyMode, &kTuneZnMode,  &kSweepMode,
                              &kRigMode,      &kCompareMode, &kSimulationMode};
}  // namespace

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
  if (vm.count("seed"))
    overrides.push_back("run.seed=" + std::to_string(vm["seed"].as<std::uint64_t>()));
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

}  // namespace duav::cli

int main(int argc, char** argv) {
  using namespace duav::cli;
  CommonOptions common;
  po::options_description opts("duav_run: altitude-control experiments for a ducted-fan UAV");
  // clang-format off
  opts.add_options()
    ("help,h", "show this help")
    ("version", "print the duav version")
    ("config,c", po::value<std::string>(&common.config), "experiment config (YAML)")
    ("output,o", po::value<std::string>(&common.output), "output folder (default out/<name>)")
    ("set,s", po::value<std::vector<std::string>>(&common.sets)->composing(),
        "override a config key: --set controller.smc.k1_per_s=0.2 (repeatable)")
    ("seed", po::value<std::uint64_t>(), "random seed (overrides run.seed)")
    ("quiet,q", "print nothing but errors and warnings");
  // clang-format on
  for (const Mode* mode : kModes) mode->add_options(opts);

  po::variables_map vm;
  try {
    po::store(po::parse_command_line(argc, argv, opts), vm);
    po::notify(vm);
  } catch (const po::error& e) {
    std::cerr << "duav_run: " << e.what() << "\n(see duav_run --help)\n";
    return kExitBadInput;
  }
  if (vm.count("help")) {
    std::cout << opts << "\nExample: duav_run --config configs/sim_fsmfc.yaml\n";
    return kExitOk;
  }
  if (vm.count("version")) {
    std::cout << "duav " << duav::kVersion << "\n";
    return kExitOk;
  }
  common.quiet = vm.count("quiet") > 0;

  const Mode* selected = nullptr;
  for (const Mode* mode : kModes) {
    if (mode->trigger[0] == '\0' || vm.count(mode->trigger)) {
      selected = mode;
      break;
    }
  }
  try {
    return selected->run(common, vm);
  } catch (const duav::ConfigError& e) {
    std::cerr << "duav_run: " << e.what() << "\n";
    return kExitBadInput;
  } catch (const duav::SolverError& e) {
    std::cerr << "duav_run: solver failure: " << e.what() << "\n";
    return kExitFailure;
  } catch (const duav::Error& e) {
    std::cerr << "duav_run: " << e.what() << "\n";
    return kExitFailure;
  } catch (const std::exception& e) {
    std::cerr << "duav_run: internal error: " << e.what() << "\n";
    return kExitFailure;
  }
}
