// duav_hil: the real duav firmware in simavr, wired to the simulated rig, behind a
// pseudo-terminal that `duav_run --hw` flies (docs/firmware.md, "Hardware in the loop").
//
//   duav_hil --config configs/hw_fsmfc.yaml --link /tmp/duav-hil
//   duav_run --hw /tmp/duav-hil --config configs/hw_fsmfc.yaml
//
// The first line on stdout is the terminal's path. The simulation is paced to wall-clock time
// (the host keeps real time); --speed 0 runs it as fast as the core allows.
//
// Exit codes: 0 after SIGINT/SIGTERM or --duration, 1 when the simulation fails, 2 bad input.

#include <sys/prctl.h>
#include <time.h>

#include <boost/program_options.hpp>
#include <nlohmann/json.hpp>

#include <algorithm>
#include <atomic>
#include <cerrno>
#include <cmath>
#include <csignal>
#include <cstdio>
#include <fstream>
#include <iostream>
#include <memory>
#include <string>
#include <vector>

#include "board.hpp"
#include "duav/config.hpp"
#include "duav/error.hpp"
#include "duav/rig.hpp"
#include "hil_rig.hpp"
#include "pty_bridge.hpp"

#ifndef DUAV_FIRMWARE_ELF
#define DUAV_FIRMWARE_ELF ""
#endif

namespace po = boost::program_options;
using duav::hil::HilParams;

namespace {

std::atomic<bool> g_stop{false};
extern "C" void on_signal(int) {
  g_stop.store(true);
}

std::int64_t monotonic_ns() {
  timespec ts{};
  clock_gettime(CLOCK_MONOTONIC, &ts);
  return static_cast<std::int64_t>(ts.tv_sec) * 1000000000 + ts.tv_nsec;
}

void sleep_until_ns(std::int64_t deadline_ns) {
  timespec ts{};
  ts.tv_sec = deadline_ns / 1000000000;
  ts.tv_nsec = deadline_ns % 1000000000;
  while (clock_nanosleep(CLOCK_MONOTONIC, TIMER_ABSTIME, &ts, nullptr) == EINTR) {
    if (g_stop.load()) return;
  }
}

// The plant, disturbance, integrator, initial state and noise of the experiment config, and the
// sensors of its hardware: section, so that the harness simulates what the host calibrates for.
HilParams params_from_config(const duav::ExperimentConfig& config) {
  HilParams p;
  p.plant = config.plant;
  p.disturbance = config.disturbance;
  p.integrator = config.integrator;
  p.initial = config.initial;
  p.sensors.noise_std_mm = config.noise.std_mm;
  p.seed = config.run.seed;
  const duav::RigParams& rig = config.hardware;
  if (rig.adc.bits != 10 || std::abs(rig.adc.reference_v - 5.0) > 1e-9) {
    throw duav::ConfigError(config.source_file, "hardware.adc", 0,
                            "the simulated ATmega2560 has a 10-bit ADC referenced to AVcc = 5 V");
  }
  p.sensors.laser = rig.laser;
  p.sensors.load_cell = rig.load_cell;
  return p;
}

}  // namespace

int main(int argc, char** argv) {
  std::string elf = DUAV_FIRMWARE_ELF;
  std::string config_path;
  std::vector<std::string> sets;
  std::string link_path;
  std::string trace_path;
  std::string summary_path;
  double speed = 1.0;
  double duration_s = 0.0;
  std::uint32_t slice_us = 100;
  int realtime_priority = 0;
  HilParams defaults;
  po::options_description opts(
      "duav_hil: the duav firmware in simavr on the simulated rig, behind a pseudo-terminal");
  // clang-format off
  opts.add_options()
    ("help,h", "show this help")
    ("firmware,f", po::value<std::string>(&elf)->default_value(elf), "firmware ELF (duav.elf)")
    ("config,c", po::value<std::string>(&config_path),
        "experiment config: plant, disturbance, noise, initial state and hardware: sensors")
    ("set,s", po::value<std::vector<std::string>>(&sets)->composing(),
        "override a config key (as duav_run --set)")
    ("link,l", po::value<std::string>(&link_path), "also make this path a symlink to the pty")
    ("trace,t", po::value<std::string>(&trace_path), "CSV of the plant, pulse and ADC inputs per plant step")
    ("summary", po::value<std::string>(&summary_path), "JSON summary written at exit")
    ("speed", po::value<double>(&speed)->default_value(speed),
        "simulated seconds per wall-clock second; 0 = as fast as possible")
    ("duration", po::value<double>(&duration_s)->default_value(duration_s),
        "stop after this much simulated time, s (0 = run until SIGINT/SIGTERM)")
    ("slice-us", po::value<std::uint32_t>(&slice_us)->default_value(slice_us),
        "simulated time between pty exchanges and pacing checks, us")
    ("plant-step-us", po::value<std::uint32_t>(&defaults.plant_step_us)->default_value(defaults.plant_step_us),
        "plant integration step (zero-order hold of the ESC), us")
    ("esc-arming-s", po::value<double>(&defaults.esc.arming_s)->default_value(defaults.esc.arming_s),
        "idle pulses the ESC needs before it follows the throttle, s")
    ("realtime-priority", po::value<int>(&realtime_priority)->default_value(realtime_priority),
        "SCHED_FIFO priority of the simulation (0 = normal scheduling)")
    ("esc-signal-loss-s", po::value<double>(&defaults.esc.signal_loss_s)->default_value(defaults.esc.signal_loss_s),
        "no pulses for this long stops the motor and disarms the ESC, s");
  // clang-format on
  po::variables_map vm;
  try {
    po::store(po::parse_command_line(argc, argv, opts), vm);
    po::notify(vm);
  } catch (const po::error& e) {
    std::cerr << "duav_hil: " << e.what() << "\n(see duav_hil --help)\n";
    return 2;
  }
  if (vm.count("help")) {
    std::cout << opts << "\n";
    return 0;
  }
  if (elf.empty()) {
    std::cerr << "duav_hil: no firmware ELF (--firmware)\n";
    return 2;
  }
  if (speed < 0.0 || duration_s < 0.0 || slice_us == 0 || defaults.plant_step_us == 0 ||
      defaults.esc.arming_s < 0.0 || defaults.esc.signal_loss_s <= 0.0) {
    std::cerr << "duav_hil: --speed, --duration, --esc-arming-s must be >= 0; --slice-us, "
                 "--plant-step-us, --esc-signal-loss-s > 0\n";
    return 2;
  }

  HilParams params = defaults;
  try {
    if (!config_path.empty()) {
      params = params_from_config(duav::load_config(config_path, sets));
      params.plant_step_us = defaults.plant_step_us;
      params.esc = defaults.esc;
    } else if (!sets.empty()) {
      std::cerr << "duav_hil: --set needs --config\n";
      return 2;
    }
  } catch (const duav::ConfigError& e) {
    std::cerr << "duav_hil: " << e.what() << "\n";
    return 2;
  }

  struct sigaction sa {};
  sa.sa_handler = on_signal;
  sigemptyset(&sa.sa_mask);
  sigaction(SIGINT, &sa, nullptr);
  sigaction(SIGTERM, &sa, nullptr);
  std::signal(SIGPIPE, SIG_IGN);
  // Sleep precision: the pacing sleeps some ten thousand times a second.
  prctl(PR_SET_TIMERSLACK, 1000UL, 0UL, 0UL, 0UL);
  if (realtime_priority > 0) {
    // On a machine shared with compilers, a normally scheduled process can be held off the CPU
    // for longer than the firmware's watchdog; the host's real-time loop has the same problem.
    try {
      duav::enter_realtime(realtime_priority);
    } catch (const duav::Error& e) {
      std::cerr << "duav_hil: " << e.what() << "\n";
      return 1;
    }
  }

  std::unique_ptr<std::FILE, int (*)(std::FILE*)> trace(nullptr, &std::fclose);
  try {
    duav::hil::SimulatedBoard board(elf);
    duav::hil::HilRig rig(board, params);
    if (!trace_path.empty()) {
      trace.reset(std::fopen(trace_path.c_str(), "w"));
      if (!trace) {
        std::cerr << "duav_hil: cannot write " << trace_path << "\n";
        return 2;
      }
      static char buffer[1 << 20];
      std::setvbuf(trace.get(), buffer, _IOFBF, sizeof buffer);
      rig.trace_to(trace.get());
    }
    duav::hil::PtyBridge bridge(board, link_path);
    std::cout << bridge.device_path() << std::endl;

    const std::uint64_t slice = duav::hil::SimulatedBoard::cycles_from_us(slice_us);
    const std::uint64_t start_cycle = board.cycle();
    const std::int64_t start_ns = monotonic_ns();
    std::int64_t max_lag_ns = 0;
    std::int64_t late_slices = 0;  // slices finished more than 5 ms behind the wall clock
    while (!g_stop.load()) {
      bridge.pump();
      board.run_until(board.cycle() + slice);
      if (duration_s > 0.0 && board.time_s() >= duration_s) break;
      if (speed > 0.0) {
        const double sim_s =
            static_cast<double>(board.cycle() - start_cycle) / duav::hil::SimulatedBoard::kCpuHz;
        const std::int64_t target_ns = start_ns + static_cast<std::int64_t>(sim_s / speed * 1e9);
        const std::int64_t now_ns = monotonic_ns();
        if (now_ns < target_ns) {
          sleep_until_ns(target_ns);
        } else {
          // Behind: run on without sleeping until the simulation has caught up, so that the
          // firmware's clock stays with the host's.
          max_lag_ns = std::max(max_lag_ns, now_ns - target_ns);
          if (now_ns - target_ns > 5000000) ++late_slices;
        }
      }
    }
    bridge.pump();
    const double wall_s = static_cast<double>(monotonic_ns() - start_ns) * 1e-9;
    if (trace) std::fflush(trace.get());

    const duav::hil::HilStats& s = rig.stats();
    const duav::hil::BridgeStats& b = bridge.stats();
    nlohmann::json summary = {
        {"sim_time_s", board.time_s()},
        {"wall_time_s", wall_s},
        {"speed", wall_s > 0.0 ? board.time_s() / wall_s : 0.0},
        {"max_lag_ms", static_cast<double>(max_lag_ns) * 1e-6},
        {"late_slices", late_slices},
        {"plant_steps", s.plant_steps},
        {"pulses", s.pulses},
        {"min_pulse_us", s.min_pulse_us},
        {"max_pulse_us", s.max_pulse_us},
        {"out_of_range_pulses", s.out_of_range_pulses},
        {"esc_armings", s.esc_armings},
        {"esc_signal_losses", s.signal_losses},
        {"bytes_to_device", b.bytes_to_device},
        {"bytes_from_device", b.bytes_from_device},
        {"bytes_unheard", b.bytes_unheard},
        {"host_opens", b.host_opens},
        {"final_z_mm", rig.last().z_mm},
        {"stack_high_water_bytes", board.stack_high_water_bytes()},
    };
    std::cerr << "duav_hil: " << summary.dump() << "\n";
    if (!summary_path.empty()) {
      std::ofstream out(summary_path);
      out << summary.dump(2) << "\n";
      if (!out) {
        std::cerr << "duav_hil: cannot write " << summary_path << "\n";
        return 1;
      }
    }
  } catch (const std::exception& e) {
    if (trace) std::fflush(trace.get());
    std::cerr << "duav_hil: " << e.what() << "\n";
    return 1;
  }
  return 0;
}
