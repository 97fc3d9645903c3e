// duav_emulator: the rig's Arduino as a program. It opens a pseudo-terminal pair, prints the
// device path (first line of stdout), and behaves as the firmware does — the same protocol code
// and watchdog — with the core library's plant in real time behind an ADC and an ESC model, and
// faults injected on request (docs/rig.md, "Emulator").
//
//   duav_emulator --config configs/hw_fsmfc.yaml --link /tmp/duav-rig &
//   duav_run --config configs/hw_fsmfc.yaml --hw /tmp/duav-rig
//
// Exit codes: 0 stopped (signal, --duration, or after the disconnect fault), 2 bad input,
// 1 runtime failure.

#include <sys/prctl.h>
#include <unistd.h>

#include <atomic>
#include <boost/program_options.hpp>
#include <cerrno>
#include <csignal>

#include <cstring>
#include <fstream>
#include <iomanip>
#include <iostream>
#include <memory>
#include <string>
#include <vector>

#include "duav/config.hpp"
#include "duav/error.hpp"
#include "duav/pacer.hpp"
#include "duav/rig.hpp"
#include "duav/rig_emulator.hpp"

namespace po = boost::program_options;

namespace {

std::atomic<bool> g_stop{false};
extern "C" void on_signal(int) {
  g_stop.store(true);
}

void write_trace(const std::string& path, const std::vector<duav::EmulatorSample>& trace) {
  std::ofstream out(path);
  // Microsecond resolution: the tests compare watchdog trip times against a 1 ms tick.
  out << std::setprecision(12);
  out << "t_s,z_true_mm,zdot_true_mm_s,device_pwm_us,esc_pwm_us,esc_armed,device_state,flags,"
         "laser_adc,load_adc,last_rx_s\n";
  for (const auto& s : trace) {
    out << s.t_s << ',' << s.z_true_mm << ',' << s.zdot_true_mm_s << ',' << s.device_pwm_us << ','
        << s.esc_pwm_us << ',' << (s.esc_armed ? 1 : 0) << ',' << static_cast<int>(s.device_state)
        << ',' << static_cast<int>(s.flags) << ',' << s.laser_adc << ',' << s.load_adc << ','
        << s.last_rx_s << '\n';
  }
}

int run(const po::variables_map& vm) {
  const std::string config_path = vm["config"].as<std::string>();
  std::vector<std::string> sets;
  if (vm.count("set")) sets = vm["set"].as<std::vector<std::string>>();
  const duav::ExperimentConfig config = duav::load_config(config_path, sets);
  const duav::RigParams& rig = config.hardware;

  duav::EmulatorParams params;
  params.baud = vm.count("baud") ? vm["baud"].as<int>() : rig.baud;
  params.seed = vm.count("seed") ? vm["seed"].as<std::uint64_t>() : config.run.seed + 1000;
  params.noise_std_mm = config.noise.std_mm;
  params.esc_arming_s = vm["esc-arming-s"].as<double>();
  duav::EmulatorFaults& f = params.faults;
  f.drop_fraction = vm["drop"].as<double>();
  f.corrupt_fraction = vm["corrupt"].as<double>();
  f.delay_fraction = vm["delay"].as<double>();
  f.delay_s = vm["delay-ms"].as<double>() / 1000.0;
  f.stall_at_s = vm["stall-at"].as<double>();
  f.stall_duration_s = vm["stall-for"].as<double>();
  f.disconnect_after_s = vm["disconnect-after"].as<double>();
  f.stuck_sensor_at_s = vm["stuck-sensor-at"].as<double>();
  f.esc_ignore_at_s = vm["esc-ignore-at"].as<double>();
  f.laser_offset_at_s = vm["laser-offset-at"].as<double>();
  f.garbage_bytes_per_s = vm["garbage-bps"].as<double>();
  f.laser_offset_mm = vm["laser-offset-mm"].as<double>();
  for (double p : {f.drop_fraction, f.corrupt_fraction, f.delay_fraction}) {
    if (!(p >= 0.0 && p <= 1.0)) {
      std::cerr << "duav_emulator: --drop, --corrupt and --delay are fractions in [0, 1]\n";
      return 2;
    }
  }
  if (params.baud <= 0) {
    std::cerr << "duav_emulator: --baud must be positive\n";
    return 2;
  }

  auto plant =
      duav::make_plant(config.plant, duav::Disturbance(config.disturbance), config.integrator);
  const duav::RigCalibration calibration(rig.adc, rig.laser, rig.load_cell);

  prctl(PR_SET_TIMERSLACK, 1UL, 0UL, 0UL, 0UL);
  if (const int prio = vm["realtime-priority"].as<int>(); prio > 0) {
    try {
      duav::enter_realtime(prio);
    } catch (const duav::Error& e) {
      std::cerr << "duav_emulator: " << e.what() << "\n";
      return 1;
    }
  }
  duav::PtyEmulator pty;
  std::string link;
  if (vm.count("link")) {
    link = vm["link"].as<std::string>();
    ::unlink(link.c_str());
    if (::symlink(pty.device_path().c_str(), link.c_str()) != 0) {
      std::cerr << "duav_emulator: cannot create " << link << ": " << std::strerror(errno) << "\n";
      return 1;
    }
  }
  struct sigaction sa {};
  sa.sa_handler = on_signal;
  sigemptyset(&sa.sa_mask);
  sigaction(SIGINT, &sa, nullptr);
  sigaction(SIGTERM, &sa, nullptr);
  std::signal(SIGPIPE, SIG_IGN);

  const std::int64_t start_ns = duav::monotonic_ns();
  duav::EmulatedRig rig_model(params, calibration, config.plant, std::move(plant), config.initial,
                              start_ns);
  const std::string trace_path = vm.count("trace") ? vm["trace"].as<std::string>() : "";
  rig_model.set_tracing(!trace_path.empty());

  std::cout << (link.empty() ? pty.device_path() : link) << std::endl;
  std::cerr << "duav_emulator: device " << pty.device_path()
            << (link.empty() ? "" : " (" + link + ")") << ", " << params.baud
            << " baud wire model, ESC arming " << params.esc_arming_s << " s, ADC resolution "
            << calibration.z_resolution_mm() << " mm\n";
  // After the cable is pulled the device keeps running (its watchdog must still act) for
  // --linger-s, which the trace covers.
  pty.run(rig_model, g_stop, vm["duration"].as<double>(), vm["linger-s"].as<double>());
  if (rig_model.disconnected()) std::cerr << "duav_emulator: disconnect fault: device closed\n";

  if (!link.empty()) ::unlink(link.c_str());
  if (!trace_path.empty()) write_trace(trace_path, rig_model.trace());
  const duav::EmulatorStats& s = rig_model.stats();
  std::cerr << "duav_emulator: frames from host " << s.frames_from_host << " (rejected "
            << s.rejected_from_host << "), to host " << s.frames_to_host << "; dropped "
            << s.dropped_from_host << " from / " << s.dropped_to_host << " to host, corrupted "
            << s.corrupted_from_host << " / " << s.corrupted_to_host << ", delayed " << s.delayed
            << ", tx overruns " << s.tx_overruns << ", rx overruns " << s.rx_overruns
            << "; watchdog trips " << s.watchdog_trips << "\n";
  return 0;
}

}  // namespace

int main(int argc, char** argv) {
  po::options_description opts(
      "duav_emulator: the rig's Arduino (protocol, watchdog, ADC, ESC, plant) on a "
      "pseudo-terminal");
  // clang-format off
  opts.add_options()
    ("help,h", "show this help")
    ("config,c", po::value<std::string>(), "experiment config: plant, noise and hardware: sections")
    ("set,s", po::value<std::vector<std::string>>()->composing(), "override a config key")
    ("link", po::value<std::string>(), "also create this symlink to the device (removed on exit)")
    ("baud", po::value<int>(), "baud rate of the wire-time model (default hardware.baud)")
    ("seed", po::value<std::uint64_t>(), "seed of noise and faults (default run.seed + 1000)")
    ("esc-arming-s", po::value<double>()->default_value(1.0),
        "the ESC spins only after this long at minimum pulse")
    ("duration", po::value<double>()->default_value(0.0), "exit after this many seconds (0 = never)")
    ("realtime-priority", po::value<int>()->default_value(0),
        "run at this SCHED_FIFO priority (1-99; 0 = normal scheduling)")
    ("trace", po::value<std::string>(), "write the true state every ADC sample to this CSV on exit")
    ("drop", po::value<double>()->default_value(0.0), "fraction of frames lost (each direction)")
    ("corrupt", po::value<double>()->default_value(0.0), "fraction of frames with a flipped bit")
    ("delay", po::value<double>()->default_value(0.0), "fraction of device frames delayed")
    ("delay-ms", po::value<double>()->default_value(20.0), "how long a delayed frame is held")
    ("stall-at", po::value<double>()->default_value(-1.0),
        "firmware stops running this many s after the first host frame")
    ("stall-for", po::value<double>()->default_value(0.5), "stall duration in s")
    ("disconnect-after", po::value<double>()->default_value(-1.0),
        "close the device this many s after the first host frame (cable pulled)")
    ("linger-s", po::value<double>()->default_value(3.0),
        "after the disconnect, keep the device running this long, then exit")
    ("stuck-sensor-at", po::value<double>()->default_value(-1.0),
        "laser reading freezes this many s after the first host frame")
    ("garbage-bps", po::value<double>()->default_value(0.0),
        "random bytes per second toward the host, between frames (line noise)")
    ("laser-offset-at", po::value<double>()->default_value(-1.0),
        "laser reads --laser-offset-mm farther from this many s after the first host frame")
    ("laser-offset-mm", po::value<double>()->default_value(0.0),
        "the offset of --laser-offset-at (a jump; past the range end, a saturated reading)")
    ("esc-ignore-at", po::value<double>()->default_value(-1.0),
        "ESC ignores the pulse from this many s after the first host frame");
  // clang-format on
  po::variables_map vm;
  try {
    po::store(po::parse_command_line(argc, argv, opts), vm);
    po::notify(vm);
  } catch (const po::error& e) {
    std::cerr << "duav_emulator: " << e.what() << "\n";
    return 2;
  }
  if (vm.count("help")) {
    std::cout << opts << "\n";
    return 0;
  }
  if (!vm.count("config")) {
    std::cerr << "duav_emulator: give --config FILE (the plant to emulate)\n";
    return 2;
  }
  try {
    return run(vm);
  } catch (const duav::ConfigError& e) {
    std::cerr << "duav_emulator: " << e.what() << "\n";
    return 2;
  } catch (const std::exception& e) {
    std::cerr << "duav_emulator: " << e.what() << "\n";
    return 1;
  }
}
