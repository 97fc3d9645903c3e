// bench_rig: timing of the rig loop (a benchmark, not a test). For each baud rate and loop rate
// it starts duav_emulator (or uses a real device), runs RigProcess for a fixed time and reports
//   - tick jitter: how late each tick woke after its absolute deadline, and the error of each
//     period against the nominal one (p50, p99, max), missed ticks (late by > half a period);
//   - command-to-telemetry latency: SET_PWM written -> its TELEMETRY (matched by ack_seq) read;
//   - the theoretical wire time of that round trip beside it: (11 + 22) bytes x 10 bits / baud;
//   - the machine's floor: a bare loop at the same rate, priority and spin wait, with no rig.
// A pty moves bytes instantly; duav_emulator models the wire by releasing each frame only when
// its last byte would have left a UART at the configured baud (docs/performance.md).
//
//   bench_rig --config configs/hw_fsmfc.yaml [--rates 100,250,500] [--bauds 115200,1000000]
//             [--seconds 10] [--realtime-priority 80] [--spin-wait-us N]
//             [--emulator PATH | --device /dev/ttyACM0]
// --spin-wait-us (default: the config's hardware.spin_wait_us) applies to the rig loop and to the
// bare loop alike, so that each row compares like with like; the header line states it.

#include <sched.h>
#include <signal.h>
#include <sys/prctl.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <iomanip>
#include <iostream>
#include <sstream>
#include <string>
#include <vector>

#include "duav/config.hpp"
#include "duav/error.hpp"
#include "duav/pacer.hpp"
#include "duav/rig.hpp"

namespace {

std::vector<int> parse_list(const std::string& text) {
  std::vector<int> out;
  std::stringstream ss(text);
  std::string item;
  while (std::getline(ss, item, ',')) out.push_back(std::stoi(item));
  return out;
}

double percentile_us(std::vector<std::int64_t> v, double p) {
  if (v.empty()) return 0.0;
  std::sort(v.begin(), v.end());
  const auto k = static_cast<std::size_t>(std::ceil(p / 100.0 * static_cast<double>(v.size())));
  return static_cast<double>(v[std::min(v.size() - 1, k == 0 ? 0 : k - 1)]) / 1000.0;
}

struct Emulator {
  pid_t pid = -1;
  std::string device;
};

Emulator start_emulator(const std::string& exe, const std::string& config, int baud, int prio) {
  int out[2];
  if (pipe(out) != 0) throw duav::Error("pipe failed");
  const pid_t pid = fork();
  if (pid == 0) {
    dup2(out[1], STDOUT_FILENO);
    close(out[0]);
    close(out[1]);
    const std::string b = std::to_string(baud), p = std::to_string(prio);
    execl(exe.c_str(), exe.c_str(), "--config", config.c_str(), "--baud", b.c_str(),
          "--realtime-priority", p.c_str(), "--esc-arming-s", "0", static_cast<char*>(nullptr));
    _exit(127);
  }
  close(out[1]);
  std::string line;
  char c;
  while (read(out[0], &c, 1) == 1 && c != '\n') line += c;
  close(out[0]);
  if (line.empty()) throw duav::Error("duav_emulator did not print its device (" + exe + ")");
  return {pid, line};
}

/// The machine's own floor: how late a bare loop of duav::wait_until_ns at the same rate,
/// priority and spin wakes, the same wait as RigProcess's (hardware.spin_wait_us). What the rig
/// loop adds on top of this is the rig code's share.
std::vector<std::int64_t> baseline_lateness_ns(int rate, double seconds, std::int64_t spin_ns) {
  const std::int64_t period = std::llround(1e9 / rate);
  const std::int64_t ticks = std::llround(seconds * rate);
  std::vector<std::int64_t> late;
  const std::int64_t t0 = duav::monotonic_ns();
  for (std::int64_t k = 1; k <= ticks; ++k) {
    const std::int64_t deadline = t0 + k * period;
    late.push_back(duav::wait_until_ns(deadline, spin_ns) - deadline);
  }
  return late;
}

void stop_emulator(const Emulator& e) {
  if (e.pid <= 0) return;
  kill(e.pid, SIGTERM);
  int status = 0;
  waitpid(e.pid, &status, 0);
}

}  // namespace

int main(int argc, char** argv) {
  // Plain argument parsing: benchmarks link only the duav libraries.
  std::string config_path = "configs/hw_fsmfc.yaml";
  std::string rates = "100,250,500", bauds = "115200,1000000";
  std::string emulator_exe, device;
  double seconds = 10.0;
  int prio = 0;
  double spin_wait_us = -1.0;  // < 0: the config's hardware.spin_wait_us
  for (int i = 1; i < argc; ++i) {
    const std::string a = argv[i];
    auto value = [&]() -> std::string {
      if (i + 1 >= argc) throw std::invalid_argument(a + " needs a value");
      return argv[++i];
    };
    try {
      if (a == "--config") {
        config_path = value();
      } else if (a == "--rates") {
        rates = value();
      } else if (a == "--bauds") {
        bauds = value();
      } else if (a == "--seconds") {
        seconds = std::stod(value());
      } else if (a == "--realtime-priority") {
        prio = std::stoi(value());
      } else if (a == "--spin-wait-us") {
        spin_wait_us = std::stod(value());
        if (!(spin_wait_us >= 0.0)) throw std::invalid_argument("must be >= 0");
      } else if (a == "--emulator") {
        emulator_exe = value();
      } else if (a == "--device") {
        device = value();
      } else {
        std::cout << "usage: bench_rig [--config FILE] [--rates 100,250,500] "
                     "[--bauds 115200,1000000] [--seconds S] [--realtime-priority N] "
                     "[--spin-wait-us N (default hardware.spin_wait_us)] "
                     "[--emulator PATH | --device DEV]\n";
        return a == "--help" || a == "-h" ? 0 : 2;
      }
    } catch (const std::exception& e) {
      std::cerr << "bench_rig: " << a << ": " << e.what() << "\n";
      return 2;
    }
  }
  if (emulator_exe.empty()) {
    emulator_exe = (std::filesystem::canonical("/proc/self/exe").parent_path().parent_path() /
                    "apps" / "duav_emulator")
                       .string();
  }

  prctl(PR_SET_TIMERSLACK, 1UL, 0UL, 0UL, 0UL);
  if (prio > 0) {
    sched_param sp{};
    sp.sched_priority = prio;
    if (sched_setscheduler(0, SCHED_FIFO, &sp) != 0) {
      std::cerr << "bench_rig: SCHED_FIFO priority " << prio << " not permitted\n";
      return 1;
    }
  }
  try {
    const duav::ExperimentConfig config = duav::load_config(config_path, {});
    if (spin_wait_us < 0.0) {
      spin_wait_us = config.hardware.spin_wait_us;
    }
    std::cout << "bench_rig: " << config_path << ", " << seconds << " s per row, "
              << (prio > 0 ? "SCHED_FIFO priority " + std::to_string(prio) : "normal scheduling")
              << ", spin wait " << spin_wait_us << " us (rig loop and bare sleep alike)\n";
    std::cout << "| baud | rate [Hz] | wire time cmd+telemetry [us] | latency p50 / p99 / max [us] "
                 "| tick lateness p50 / p99 / max [us] | period error p99 / max [us] "
                 "| missed ticks | stale ticks | ticks | bare sleep lateness p99 / max [us] |\n"
              << "| --- | --- | --- | --- | --- | --- | --- | --- | --- | --- |\n";
    for (int baud : parse_list(bauds)) {
      for (int rate : parse_list(rates)) {
        if (spin_wait_us * rate >= 1e6) {
          std::ostringstream os;
          os << "spin wait " << spin_wait_us << " us is not below the period at " << rate << " Hz";
          throw duav::Error(os.str());
        }
        const std::vector<std::int64_t> baseline =
            baseline_lateness_ns(rate, seconds, std::llround(spin_wait_us * 1e3));
        Emulator emu;
        duav::RigCommandLine cli;
        if (!device.empty()) {
          cli.device = device;
        } else {
          emu = start_emulator(emulator_exe, config_path, baud, prio);
          cli.device = emu.device;
        }
        cli.baud = baud;
        duav::ExperimentConfig c = config;
        c.run.sample_time_s = 1.0 / rate;
        duav::RigParams params = duav::parse_rig_params(c, cli);
        params.esc_arming_time_s = 0.0;
        params.realtime_priority = prio;
        params.spin_wait_us = spin_wait_us;  // RigProcess refuses one of a period or more
        std::vector<std::int64_t> lateness, latency;
        duav::Counters counters;
        std::int64_t ticks = 0;
        {
          duav::RigProcess rig(params);
          rig.start();
          ticks = std::llround(seconds * rate);
          for (std::int64_t k = 0; k < ticks; ++k) rig.step(params.pwm_min_us);
          counters = rig.counters();
          // Element-wise: any bulk copy (operator=, assign) is inlined into a memmove that GCC 12
          // at -O3 flags with a -Wnonnull false positive.
          for (const std::int64_t v : rig.tick_lateness_ns()) lateness.push_back(v);
          for (const std::int64_t v : rig.link()->latencies_ns()) latency.push_back(v);
          rig.safe_stop();
        }
        stop_emulator(emu);
        std::vector<std::int64_t> period_error;
        for (std::size_t i = 1; i < lateness.size(); ++i) {
          period_error.push_back(std::llabs(lateness[i] - lateness[i - 1]));
        }
        auto counter = [&](const std::string& name) {
          for (const auto& [k, v] : counters) {
            if (k == name) return v;
          }
          return std::int64_t{0};
        };
        const double wire_us = (11 + 22) * 10.0 / baud * 1e6;
        std::cout << std::fixed << std::setprecision(0) << "| " << baud << " | " << rate << " | "
                  << wire_us << " | " << percentile_us(latency, 50) << " / "
                  << percentile_us(latency, 99) << " / " << percentile_us(latency, 100) << " | "
                  << percentile_us(lateness, 50) << " / " << percentile_us(lateness, 99) << " / "
                  << percentile_us(lateness, 100) << " | " << percentile_us(period_error, 99)
                  << " / " << percentile_us(period_error, 100) << " | "
                  << counter("rig_missed_ticks") << " | " << counter("rig_stale_ticks") << " | "
                  << ticks << " | " << percentile_us(baseline, 99) << " / "
                  << percentile_us(baseline, 100) << " |" << std::endl;
      }
    }
  } catch (const std::exception& e) {
    std::cerr << "bench_rig: " << e.what() << "\n";
    return 1;
  }
  return 0;
}
