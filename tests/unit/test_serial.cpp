// Host side of the rig (include/duav/rig.hpp): calibration against hand-computed values, the
// hardware: config section, the termios port on a real pseudo-terminal, and RigProcess against
// the emulated Arduino running in a thread (real time, at most a second per test).

#include <fcntl.h>
#include <gtest/gtest.h>
#include <sched.h>
#include <sys/file.h>
#include <termios.h>
#include <unistd.h>
#include <yaml-cpp/yaml.h>

#include <algorithm>
#include <atomic>
#include <chrono>
#include <cmath>
#include <cstring>
#include <ctime>
#include <fstream>
#include <memory>
#include <thread>

#include "duav/config.hpp"
#include "duav/error.hpp"
#include "duav/experiment.hpp"
#include "duav/pacer.hpp"
#include "duav/protocol.h"
#include "duav/reference.hpp"
#include "duav/rig.hpp"
#include "duav/rig_emulator.hpp"

namespace duav {
namespace {

RigCalibration table5() {
  return RigCalibration(AdcParams{}, LaserParams{}, LoadCellParams{});
}

// --------------------------------------------------------------------------------------------
// Calibration (Table 5: laser 200-1000 mm over 0-10 V, load cell 20 kgf at 10 V; 10-bit ADC at
// 5 V behind a 1:2 divider).

TEST(Calibration, AdcCodeCentres) {
  const RigCalibration c = table5();
  EXPECT_DOUBLE_EQ(c.adc_volts(0), 0.5 * 5.0 / 1024.0);
  EXPECT_DOUBLE_EQ(c.adc_volts(1023), 1023.5 * 5.0 / 1024.0);
  EXPECT_EQ(c.adc_code(2.5), 512);
  EXPECT_EQ(c.adc_code(2.5 - 1e-9), 511);
  EXPECT_EQ(c.adc_code(-1.0), 0);
  EXPECT_EQ(c.adc_code(5.0), 1023);  // the ADC saturates at full scale
}

TEST(Calibration, LaserByHand) {
  const RigCalibration c = table5();
  // Code 512: 512.5 x 5/1024 V at the ADC = 5.0048828125 V at the sensor = 200 + 80 x that mm;
  // minus the 200 mm ground reading.
  EXPECT_DOUBLE_EQ(c.z_mm(512), 80.0 * 5.0048828125);
  EXPECT_DOUBLE_EQ(c.z_resolution_mm(), 0.78125);  // 5 V / 1024 / 0.5 x 80 mm/V
  EXPECT_EQ(c.laser_code(400.0), 512);
  EXPECT_EQ(c.laser_code(-50.0), 0);     // below the laser's range: 0 V
  EXPECT_EQ(c.laser_code(900.0), 1023);  // above: 10 V, full scale
}

TEST(Calibration, QuantisationErrorIsAtMostHalfAStep) {
  const RigCalibration c = table5();
  for (double z = 0.0; z < 799.0; z += 0.173) {
    EXPECT_LE(std::fabs(c.z_mm(c.laser_code(z)) - z), 0.5 * 0.78125 + 1e-9) << z;
  }
}

TEST(Calibration, LaserLookingDown) {
  LaserParams down;
  down.distance_grows_with_altitude = false;
  down.ground_distance_mm = 900.0;  // mounted above: 900 mm to the vehicle on the ground
  const RigCalibration c(AdcParams{}, down, LoadCellParams{});
  // 300 mm up: 600 mm distance = 5 V = code 512.
  EXPECT_EQ(c.laser_code(300.0), 512);
  EXPECT_NEAR(c.z_mm(512), 300.0, 0.78125);
}

TEST(Calibration, PinVoltagesFollowTable5ThroughTheDivider) {
  // What the simulated rigs put on the ADC (Table 5: 200 mm at 0 V, 80 mm/V; 1:2 divider).
  const RigCalibration c = table5();
  EXPECT_DOUBLE_EQ(c.laser_pin_volts(0.0), 0.0);
  // z = 400 mm: distance 600 mm -> (600 - 200) / 80 = 5 V at the sensor, 2.5 V at the pin.
  EXPECT_DOUBLE_EQ(c.laser_pin_volts(400.0), 2.5);
  EXPECT_DOUBLE_EQ(c.laser_pin_volts(800.0), 5.0);
  // Out of range the sensor saturates at 0 and 10 V.
  EXPECT_DOUBLE_EQ(c.laser_pin_volts(-50.0), 0.0);
  EXPECT_DOUBLE_EQ(c.laser_pin_volts(900.0), 5.0);
  // Looking down from 1000 mm: z = 200 mm is 800 mm -> 7.5 V at the sensor, 3.75 V at the pin.
  LaserParams down;
  down.distance_grows_with_altitude = false;
  down.ground_distance_mm = 1000.0;
  EXPECT_DOUBLE_EQ(RigCalibration(AdcParams{}, down, LoadCellParams{}).laser_pin_volts(200.0),
                   3.75);
  // Load cell, 2 kgf/V: 2 kgf = 1 V at the sensor, 0.5 V at the pin; 10 V at 20 kgf and above.
  EXPECT_DOUBLE_EQ(c.load_pin_volts(2.0), 0.5);
  EXPECT_DOUBLE_EQ(c.load_pin_volts(20.0), 5.0);
  EXPECT_DOUBLE_EQ(c.load_pin_volts(30.0), 5.0);
}

TEST(Calibration, LoadCellByHand) {
  const RigCalibration c = table5();
  // 2.39 kgf (the vehicle's mass, section 4) = 1.195 V = 0.5975 V at the ADC = code 122.
  EXPECT_EQ(c.load_code(2.39), 122);
  EXPECT_DOUBLE_EQ(c.load_kgf(122), 122.5 * 5.0 / 1024.0 / 0.5 * 2.0);
}

// --------------------------------------------------------------------------------------------
// The hardware: section

RigParams parse_hw(const std::string& yaml) {
  return parse_rig_section(YAML::Load(yaml), "test.yaml", RigParams{});
}

TEST(RigConfig, ReadsEveryKey) {
  const RigParams p = parse_hw(R"(
baud: 115200
adc: {bits: 12, reference_v: 4.96}
laser: {divider_ratio: 0.49, mm_at_zero_v: 210, mm_per_v: 79, ground_distance_mm: 215,
        distance_grows_with_altitude: false, output_max_v: 10}
load_cell: {divider_ratio: 0.5, kgf_per_v: 2.1, zero_v: 0.02, output_max_v: 10}
esc_arming_time_s: 2.5
watchdog_timeout_s: 0.2
realtime_priority: 70
spin_wait_us: 250
error_storm: {max_errors: 5, window_ticks: 50}
handshake: {timeout_s: 0.3, attempts: 9}
)");
  EXPECT_EQ(p.baud, 115200);
  EXPECT_EQ(p.adc.bits, 12);
  EXPECT_DOUBLE_EQ(p.adc.reference_v, 4.96);
  EXPECT_DOUBLE_EQ(p.laser.adc.divider_ratio, 0.49);
  EXPECT_DOUBLE_EQ(p.laser.mm_at_zero_v, 210);
  EXPECT_DOUBLE_EQ(p.laser.mm_per_v, 79);
  EXPECT_DOUBLE_EQ(p.laser.ground_distance_mm, 215);
  EXPECT_FALSE(p.laser.distance_grows_with_altitude);
  EXPECT_DOUBLE_EQ(p.load_cell.kgf_per_v, 2.1);
  EXPECT_DOUBLE_EQ(p.load_cell.zero_v, 0.02);
  EXPECT_DOUBLE_EQ(p.esc_arming_time_s, 2.5);
  EXPECT_DOUBLE_EQ(p.watchdog_timeout_s, 0.2);
  EXPECT_EQ(p.realtime_priority, 70);
  EXPECT_DOUBLE_EQ(p.spin_wait_us, 250);
  EXPECT_EQ(p.error_storm_max_errors, 5);
  EXPECT_EQ(p.error_storm_window_ticks, 50);
  EXPECT_DOUBLE_EQ(p.handshake_timeout_s, 0.3);
  EXPECT_EQ(p.handshake_attempts, 9);
}

TEST(RigConfig, ErrorsNameTheKeyAndLine) {
  try {
    parse_hw("baud: 1000000\nlaser:\n  mm_per_vv: 80\n");
    FAIL() << "unknown key accepted";
  } catch (const ConfigError& e) {
    EXPECT_EQ(e.key(), "hardware.laser.mm_per_vv");
    EXPECT_EQ(e.line(), 3);
  }
  EXPECT_THROW(parse_hw("watchdog_timeout_s: 5\n"), ConfigError);  // device maximum is 2 s
  EXPECT_THROW(parse_hw("esc_arming_time_s: 11\n"), ConfigError);
  try {
    parse_hw("baud: 1000000\nspin_wait_us: -1\n");
    FAIL() << "negative spin wait accepted";
  } catch (const ConfigError& e) {
    EXPECT_EQ(e.key(), "hardware.spin_wait_us");
    EXPECT_EQ(e.line(), 2);
  }
  EXPECT_DOUBLE_EQ(parse_hw("baud: 1000000\n").spin_wait_us, 0.0);  // default: sleep only
  // 0.6 x 10 V = 6 V into a 5 V ADC: the top of the range would clip.
  EXPECT_THROW(parse_hw("laser: {divider_ratio: 0.6}\n"), ConfigError);
}

// A flyable experiment without its hardware: section, lines 1-5; a test appends the section
// from line 6 on (rig_experiment), so that the lines its errors name are those of its own text.
const std::string kRigExperimentHead = R"(name: t
run: {duration_s: 280, sample_time_s: 0.002}
reference: {type: trapezoid_eq31}
controller: {type: pid}
safety: {max_altitude_mm: 700, max_stale_ticks: 20}
)";

std::string rig_experiment(const std::string& hardware_section) {
  return kRigExperimentHead + hardware_section;
}

const std::string kMinimalExperiment =
    rig_experiment("hardware: {baud: 115200, watchdog_timeout_s: 0.1}\n");

TEST(RigConfig, CombinesConfigAndCommandLine) {
  const ExperimentConfig cfg = parse_config(kMinimalExperiment, "t.yaml", {});
  RigCommandLine cli;
  cli.device = "/dev/ttyACM0";
  RigParams p = parse_rig_params(cfg, cli);
  EXPECT_EQ(p.device, "/dev/ttyACM0");
  EXPECT_EQ(p.baud, 115200);
  EXPECT_DOUBLE_EQ(p.sample_time_s, 0.002);
  EXPECT_EQ(p.link_timeout_ticks, 20);
  EXPECT_DOUBLE_EQ(p.pwm_min_us, cfg.actuator.pwm_min_us);
  EXPECT_DOUBLE_EQ(p.landing.touchdown_time_s, cfg.landing.touchdown_time_s);
  EXPECT_DOUBLE_EQ(p.hover_pwm_us, cfg.actuator.tau_esc0_us + cfg.plant.hover_tau_u_us());
  EXPECT_DOUBLE_EQ(p.spin_wait_us, 0.0);
  cli.baud = 1000000;
  EXPECT_EQ(parse_rig_params(cfg, cli).baud, 1000000);
}

TEST(RigConfig, SpinWaitLiesBelowTheSamplePeriod) {
  RigCommandLine cli;
  cli.device = "/dev/ttyACM0";
  const std::string yaml = rig_experiment(
      "hardware:\n"
      "  watchdog_timeout_s: 0.1\n"
      "  spin_wait_us: 300\n");
  EXPECT_DOUBLE_EQ(parse_rig_params(parse_config(yaml, "t.yaml", {}), cli).spin_wait_us, 300.0);
  // 1999 us of a 2000-us period still sleeps a little; 2000 us would never sleep.
  EXPECT_DOUBLE_EQ(
      parse_rig_params(parse_config(yaml, "t.yaml", {"hardware.spin_wait_us=1999"}), cli)
          .spin_wait_us,
      1999.0);
  auto expect_rejected = [&](const std::vector<std::string>& sets) {
    try {
      parse_rig_params(parse_config(yaml, "t.yaml", sets), cli);
      ADD_FAILURE() << "accepted " << sets[0];
    } catch (const ConfigError& e) {
      EXPECT_EQ(e.key(), "hardware.spin_wait_us") << e.what();
      EXPECT_EQ(e.file(), "t.yaml");
    }
  };
  expect_rejected({"hardware.spin_wait_us=2000"});
  expect_rejected({"hardware.spin_wait_us=-5"});
  // At 100 Hz the same 2000 us is a fifth of the period.
  EXPECT_DOUBLE_EQ(
      parse_rig_params(
          parse_config(yaml, "t.yaml", {"run.sample_time_s=0.01", "hardware.spin_wait_us=2000"}),
          cli)
          .spin_wait_us,
      2000.0);
  // Written in the file, the error names its line.
  const std::string too_long = rig_experiment(
      "hardware:\n"
      "  watchdog_timeout_s: 0.1\n"
      "  spin_wait_us: 2500\n");
  // Through parse_config itself: the section it keeps carries the file's line marks.
  const ExperimentConfig cfg = parse_config(too_long, "t.yaml", {});
  try {
    parse_rig_params(cfg, cli);
    ADD_FAILURE() << "accepted a spin of more than a period";
  } catch (const ConfigError& e) {
    EXPECT_EQ(e.key(), "hardware.spin_wait_us");
    EXPECT_EQ(e.line(), 8);
    EXPECT_NE(std::string(e.what()).find("sample period"), std::string::npos) << e.what();
  }
}

TEST(RigConfig, AnErrorInTheHardwareSectionNamesItsLine) {
  RigCommandLine cli;
  cli.device = "/dev/ttyACM0";
  const std::string yaml = rig_experiment(
      "hardware:\n"
      "  watchdog_timeout_s: 0.1\n"
      "  laser:\n"
      "    mm_per_vv: 80\n");
  try {
    parse_rig_params(parse_config(yaml, "t.yaml", {}), cli);
    ADD_FAILURE() << "accepted an unknown hardware key";
  } catch (const ConfigError& e) {
    EXPECT_EQ(e.key(), "hardware.laser.mm_per_vv") << e.what();
    EXPECT_EQ(e.line(), 9) << e.what();
    EXPECT_NE(std::string(e.what()).find("t.yaml:9"), std::string::npos) << e.what();
  }
}

TEST(RigConfig, RefusesToFlyWithoutLimits) {
  RigCommandLine cli;
  cli.device = "/dev/ttyACM0";
  auto expect_key = [&](const std::vector<std::string>& sets, const std::string& key) {
    const ExperimentConfig cfg = parse_config(kMinimalExperiment, "t.yaml", sets);
    try {
      parse_rig_params(cfg, cli);
      ADD_FAILURE() << "accepted " << sets[0];
    } catch (const ConfigError& e) {
      EXPECT_EQ(e.key(), key) << e.what();
    }
  };
  expect_key({"safety.max_stale_ticks=0"}, "safety.max_stale_ticks");
  expect_key({"safety.max_altitude_mm=0"}, "safety.max_altitude_mm");
  expect_key({"run.sample_time_s=0.0005"}, "run.sample_time_s");
  // 0.05 s < 5 periods of 0.02 s: jitter alone would trip the device.
  expect_key({"run.sample_time_s=0.02", "hardware.watchdog_timeout_s=0.05"},
             "hardware.watchdog_timeout_s");
  expect_key({"actuator.pwm_min_us=900"}, "actuator.pwm_min_us");
  // A dry run keeps the ESC at minimum: no altitude limit needed.
  cli.dry_run = true;
  EXPECT_NO_THROW(parse_rig_params(
      parse_config(kMinimalExperiment, "t.yaml", {"safety.max_altitude_mm=0"}), cli));
}

// --------------------------------------------------------------------------------------------
// SerialPort on a pseudo-terminal

struct RawPty {
  int master = -1;
  std::string slave;
  RawPty() {
    master = posix_openpt(O_RDWR | O_NOCTTY | O_NONBLOCK);
    grantpt(master);
    unlockpt(master);
    slave = ptsname(master);
  }
  ~RawPty() {
    if (master >= 0) close(master);
  }
};

TEST(SerialPort, RejectsWhatIsNotASerialPort) {
  EXPECT_THROW(SerialPort("/nonexistent/tty", 115200), SerialError);
  try {
    SerialPort("/dev/null", 115200);
    FAIL();
  } catch (const SerialError& e) {
    EXPECT_NE(std::string(e.what()).find("not a serial device"), std::string::npos);
  }
  RawPty pty;
  try {
    SerialPort(pty.slave, 12345);
    FAIL();
  } catch (const SerialError& e) {
    EXPECT_NE(std::string(e.what()).find("unsupported baud rate 12345"), std::string::npos);
  }
}

TEST(SerialPort, OnePilotPerDeviceNamingTheRunningOne) {
  RawPty pty;
  SerialPort first(pty.slave, 115200);
  const std::string pid = "pid " + std::to_string(::getpid());
  // The lock file names the holder and is taken before the device is opened.
  std::ifstream lock(DeviceLock::lock_file_for(pty.slave));
  std::string owner;
  std::getline(lock, owner);
  EXPECT_EQ(owner, "duav_run " + pid);
  // A second opener, through the same path or a symlink to it, is refused naming the first.
  const std::string link = ::testing::TempDir() + "duav-lock-link";
  ::unlink(link.c_str());
  ASSERT_EQ(::symlink(pty.slave.c_str(), link.c_str()), 0);
  for (const std::string& path : {pty.slave, link}) {
    try {
      SerialPort second(path, 115200);
      ADD_FAILURE() << path;
    } catch (const SerialError& e) {
      EXPECT_NE(std::string(e.what()).find("in use by another pilot (duav_run " + pid),
                std::string::npos)
          << e.what();
    }
  }
  // The device itself is flock-ed too, for a pilot whose lock file lives elsewhere.
  const int fd = ::open(pty.slave.c_str(), O_RDWR | O_NOCTTY | O_NONBLOCK);
  if (fd >= 0) {  // TIOCEXCL refuses the open itself without CAP_SYS_ADMIN
    EXPECT_NE(::flock(fd, LOCK_EX | LOCK_NB), 0);
    ::close(fd);
  }
  ::unlink(link.c_str());
}

TEST(SerialPort, TheLockIsReleasedWithThePort) {
  RawPty pty;
  { SerialPort first(pty.slave, 115200); }
  EXPECT_NO_THROW(SerialPort(pty.slave, 115200));
}

TEST(SerialPort, ConfiguresRawModeAndSpeed) {
  RawPty pty;
  SerialPort port(pty.slave, 1000000);
  const int fd = ::open(pty.slave.c_str(), O_RDWR | O_NOCTTY);
  termios tio{};
  ASSERT_EQ(tcgetattr(fd, &tio), 0);
  EXPECT_EQ(cfgetospeed(&tio), static_cast<speed_t>(B1000000));
  EXPECT_EQ(tio.c_lflag & (ICANON | ECHO), 0u);
  EXPECT_EQ(tio.c_cflag & CSIZE, static_cast<tcflag_t>(CS8));
  close(fd);
}

TEST(SerialPort, MovesBytesBothWaysAndHonoursDeadlines) {
  RawPty pty;
  SerialPort port(pty.slave, 115200);
  const std::uint8_t out[] = {0, 1, 2, 0xFF, 0};
  port.write_all(out, sizeof out, 0.1);
  std::uint8_t got[16];
  ASSERT_EQ(read(pty.master, got, sizeof got), 5);  // raw: 0xFF and 0 pass unchanged
  EXPECT_EQ(std::memcmp(got, out, 5), 0);
  ASSERT_EQ(write(pty.master, out, 3), 3);
  EXPECT_EQ(port.read_until(got, sizeof got, monotonic_ns() + 50'000'000), 3u);
  const std::int64_t t0 = monotonic_ns();
  EXPECT_EQ(port.read_until(got, sizeof got, t0 + 30'000'000), 0u);
  const double waited_s = static_cast<double>(monotonic_ns() - t0) * 1e-9;
  EXPECT_GE(waited_s, 0.030);
  EXPECT_LT(waited_s, 0.5);
}

TEST(SerialPort, HangUpIsALostLink) {
  auto pty = std::make_unique<RawPty>();
  SerialPort port(pty->slave, 115200);
  pty.reset();  // the other end goes away, as when the USB cable is pulled
  std::uint8_t buf[8];
  try {
    port.read_until(buf, sizeof buf, monotonic_ns() + 100'000'000);
    FAIL() << "no error after hang-up";
  } catch (const SerialError& e) {
    EXPECT_NE(std::string(e.what()).find("link lost"), std::string::npos) << e.what();
  }
}

// --------------------------------------------------------------------------------------------
// RigProcess against the emulated Arduino, in real time

/// These tests keep real time. Where the machine allows it (CAP_SYS_NICE or an rtprio limit),
/// the test thread and the emulator thread it starts run at a low SCHED_FIFO priority, so that a
/// machine busy compiling does not starve them for tens of milliseconds; elsewhere they run
/// normally and the tolerances below still hold on an idle machine.
void try_realtime() {
  sched_param sp{};
  sp.sched_priority = 5;
  sched_setscheduler(0, SCHED_FIFO, &sp);
}

class EmulatorThread {
 public:
  explicit EmulatorThread(EmulatorParams params) {
    try_realtime();
    IntegratorParams integrator;
    integrator.method = IntegratorMethod::kRk4;
    PlantParams plant;
    plant.lag.placement = LagPlacement::kNone;
    rig_ = std::make_unique<EmulatedRig>(params, table5(), plant,
                                         make_plant(plant, Disturbance(), integrator), PlantState{},
                                         monotonic_ns());
    rig_->set_tracing(true);
    thread_ = std::thread([this] { pty_.run(*rig_, stop_, 0.0, 0.2); });
  }
  ~EmulatorThread() { stop(); }
  void stop() {
    stop_ = true;
    if (thread_.joinable()) thread_.join();
  }
  const std::string& device() const { return pty_.device_path(); }
  EmulatedRig& rig() { return *rig_; }  // only after stop()

 private:
  PtyEmulator pty_;
  std::unique_ptr<EmulatedRig> rig_;
  std::atomic<bool> stop_{false};
  std::thread thread_;
};

RigParams rig_params(const std::string& device) {
  RigParams p;
  p.device = device;
  p.sample_time_s = 0.01;  // 100 Hz: robust on a loaded test machine
  p.esc_arming_time_s = 0.2;
  // Generous: a test machine shared with compilers can hold a thread off the CPU for 100 ms.
  p.watchdog_timeout_s = 0.5;
  p.handshake_timeout_s = 0.2;
  p.handshake_attempts = 3;
  p.error_storm_window_ticks = 50;
  p.error_storm_max_errors = 10;
  p.landing.touchdown_time_s = 0.2;  // 20 ticks on the ground end a descent
  return p;
}

std::int64_t counter(const Counters& c, const std::string& name) {
  for (const auto& [k, v] : c) {
    if (k == name) return v;
  }
  ADD_FAILURE() << "no counter " << name;
  return -1;
}

TEST(RigProcess, HandshakeArmsAndFlies) {
  EmulatorParams ep;
  ep.esc_arming_s = 0.1;
  EmulatorThread emu(ep);
  RigProcess rig(rig_params(emu.device()));
  const std::int64_t t0 = monotonic_ns();
  const Measurement m0 = rig.start();
  // ESC arming: held at minimum for esc_arming_time_s before start() returns.
  EXPECT_GE(static_cast<double>(monotonic_ns() - t0) * 1e-9, 0.2);
  ASSERT_TRUE(rig.device_info());
  EXPECT_EQ(rig.device_info()->adc_bits, 10);
  EXPECT_EQ(rig.device_info()->sample_period_us, 1000);
  EXPECT_EQ(m0.status, SampleStatus::kOk);
  EXPECT_DOUBLE_EQ(m0.applied_pwm_us, 1000.0);
  EXPECT_DOUBLE_EQ(m0.z_mm, table5().z_mm(0));  // on the ground: code 0, its centre 0.39 mm
  EXPECT_TRUE(std::isnan(m0.z_true_mm));

  int ok = 0;
  Measurement m;
  for (int k = 1; k <= 60; ++k) {
    m = rig.step(1900.0);
    EXPECT_DOUBLE_EQ(m.t_s, k * 0.01);
    ok += m.status == SampleStatus::kOk;
  }
  // At full climb, eq. (1) gives ~7.2 mm/s^2: about 1.3 mm after 0.6 s; the telemetry shows
  // the commanded pulse. How many ticks find fresh telemetry depends on the scheduler (an idle
  // machine: all 60; seen under ctest -j2 on 2 loaded cores: 28), so this unit test asks only
  // that telemetry flowed and every command was acknowledged; the rig integration tests, run
  // alone at real-time priority, bound the stale ticks (tests/integration/rig/rigtest.py).
  const Counters c = rig.counters();
  EXPECT_DOUBLE_EQ(m.applied_pwm_us, 1900.0);
  EXPECT_GE(ok, 1);
  for (const auto& [k, v] : c) RecordProperty(k, std::to_string(v));
  EXPECT_EQ(counter(c, "link_rejected_frames"), 0);
  EXPECT_GE(counter(c, "link_acked_commands"), 60);
  EXPECT_GT(counter(c, "link_latency_p50_us"), 0);
  rig.safe_stop();
  emu.stop();
  EXPECT_GT(emu.rig().last_sample().z_true_mm, 0.5);
  EXPECT_EQ(emu.rig().device().state, DUAV_DEVICE_DISARMED);
}

double thread_cpu_s() {
  timespec ts{};
  clock_gettime(CLOCK_THREAD_CPUTIME_ID, &ts);
  return static_cast<double>(ts.tv_sec) + static_cast<double>(ts.tv_nsec) * 1e-9;
}

TEST(RigProcess, SpinWaitFliesAndSpinsOnTheCpu) {
  EmulatorParams ep;
  ep.esc_arming_s = 0.1;
  EmulatorThread emu(ep);
  RigParams p = rig_params(emu.device());
  p.spin_wait_us = 5000.0;  // half of the 10-ms period: large, so that its CPU time stands out
  RigProcess rig(p);
  rig.start();
  constexpr int kTicks = 50;
  const double cpu0_s = thread_cpu_s();
  Measurement m;
  for (int k = 1; k <= kTicks; ++k) {
    m = rig.step(1900.0);
    EXPECT_DOUBLE_EQ(m.t_s, k * 0.01);
  }
  const double cpu_s = thread_cpu_s() - cpu0_s;
  // The spin polls the clock for 50 x 5 ms = 0.25 s of wall time, all of it on the CPU at
  // SCHED_FIFO (0.250 s measured). Sleeping instead (spin_wait_us = 0), these 50 ticks cost
  // 3.4 ms of CPU. A tenth of the spin, 25 ms, separates the two and still holds when a loaded
  // machine hands this thread only a tenth of a core.
  EXPECT_GT(cpu_s, 0.1 * kTicks * 0.005) << "the thread slept through its spin wait";
  RecordProperty("spin_cpu_us", std::to_string(std::lround(cpu_s * 1e6)));
  EXPECT_EQ(rig.tick_lateness_ns().size(), static_cast<std::size_t>(kTicks));
  const Counters c = rig.counters();
  EXPECT_DOUBLE_EQ(m.applied_pwm_us, 1900.0);
  EXPECT_EQ(counter(c, "link_rejected_frames"), 0);
  EXPECT_GE(counter(c, "link_acked_commands"), kTicks);
  rig.safe_stop();
  EXPECT_EQ(counter(rig.counters(), "rig_disarmed"), 1);
  emu.stop();
  EXPECT_EQ(emu.rig().device().state, DUAV_DEVICE_DISARMED);
}

TEST(RigProcess, RefusesASpinWaitOfAPeriodOrMore) {
  RigParams p = rig_params("/dev/null");  // refused before any port is opened
  p.spin_wait_us = 10000.0;               // the whole 10-ms period: it would never sleep
  EXPECT_THROW(RigProcess{p}, SerialError);
  p.spin_wait_us = -1.0;
  EXPECT_THROW(RigProcess{p}, SerialError);
  p.spin_wait_us = 9999.0;
  EXPECT_NO_THROW(RigProcess{p});
}

TEST(RigProcess, SafeStopFliesTheDescentThenDisarms) {
  EmulatorThread emu(EmulatorParams{});
  RigProcess rig(rig_params(emu.device()));
  rig.start();
  for (int k = 0; k < 10; ++k) rig.step(1500.0);  // below hover: still on the ground
  rig.safe_stop();
  const Counters c = rig.counters();
  // The loop did not land (last command above the minimum): safe_stop flies the Descent. On the
  // ground (z = 0.39 mm) from its first reading, it is landed after touchdown_time_s = 20 fresh
  // readings, the 20th tick the ESC minimum; stale ticks (a loaded machine) add to that.
  EXPECT_GE(counter(c, "rig_safe_stop_ticks"), 20);
  EXPECT_EQ(counter(c, "rig_disarmed"), 1);
  emu.stop();
  // The device saw the floor (hover - 300 us = 1298 us, below the 1500 us it had: no climb),
  // then the minimum, then the DISARM.
  std::vector<int> pwm;
  for (const auto& x : emu.rig().trace()) {
    if (!pwm.empty() || x.device_pwm_us == 1500) pwm.push_back(x.device_pwm_us);
  }
  ASSERT_FALSE(pwm.empty());
  for (std::size_t i = 1; i < pwm.size(); ++i) EXPECT_LE(pwm[i], pwm[i - 1]);
  EXPECT_NE(std::find(pwm.begin(), pwm.end(), 1298), pwm.end());
  EXPECT_EQ(pwm.back(), 1000);
  EXPECT_EQ(emu.rig().device().state, DUAV_DEVICE_DISARMED);
}

TEST(RigProcess, SensorRangeIsTheLasersSpanByHand) {
  // Table 5 through the 10-bit ADC (0.78125 mm a code): code 0 reads 0.39 mm (the ground, within
  // the range), code 1023 799.61 mm (saturated at the far end: outside).
  const RigProcess rig(rig_params("/dev/null"));
  const std::optional<SensorRange> r = rig.sensor_range();
  ASSERT_TRUE(r);
  EXPECT_DOUBLE_EQ(r->min_mm, 0.390625 - 0.78125);
  EXPECT_DOUBLE_EQ(r->max_mm, 799.609375 - 0.390625);
}

TEST(RigProcess, NoiseBetweenFramesIsNoErrorStorm) {
  // 1.6 kB/s of random bytes toward the host (issue 14): the decoder rejects them as it
  // resynchronises, but no telemetry is lost, so the storm limit (10 in 50 ticks here) holds.
  EmulatorParams ep;
  ep.esc_arming_s = 0.1;
  ep.faults.garbage_bytes_per_s = 1600.0;
  EmulatorThread emu(ep);
  RigProcess rig(rig_params(emu.device()));
  rig.start();
  for (int k = 0; k < 150; ++k) EXPECT_NO_THROW(rig.step(1500.0)) << k;
  const Counters c = rig.counters();
  EXPECT_GT(counter(c, "link_rejected_frames"), 10);  // the noise was there and was rejected
  EXPECT_EQ(counter(c, "rig_error_storm"), 0);
  rig.safe_stop();
  emu.stop();
}

TEST(RigProcess, DryRunNeverArms) {
  EmulatorThread emu(EmulatorParams{});
  RigParams p = rig_params(emu.device());
  p.dry_run = true;
  RigProcess rig(p);
  EXPECT_EQ(rig.start().status, SampleStatus::kOk);
  for (int k = 0; k < 20; ++k) {
    const Measurement m = rig.step(1800.0);
    EXPECT_NE(m.status, SampleStatus::kFailsafe);
    EXPECT_DOUBLE_EQ(m.applied_pwm_us, 1000.0);
  }
  rig.safe_stop();
  emu.stop();
  for (const auto& s : emu.rig().trace()) {
    EXPECT_EQ(s.device_state, DUAV_DEVICE_DISARMED);
    EXPECT_EQ(s.device_pwm_us, 1000);
  }
}

TEST(RigProcess, HostPauseTripsTheDeviceWatchdog) {
  EmulatorThread emu(EmulatorParams{});
  RigProcess rig(rig_params(emu.device()));
  rig.start();
  rig.step(1600.0);
  std::this_thread::sleep_for(std::chrono::milliseconds(800));  // > 0.5 s watchdog
  Measurement m;
  for (int k = 0; k < 3; ++k) m = rig.step(1600.0);
  EXPECT_EQ(m.status, SampleStatus::kFailsafe);
  EXPECT_DOUBLE_EQ(m.applied_pwm_us, 1000.0);
  EXPECT_EQ(counter(rig.counters(), "rig_watchdog_trips"), 1);
  rig.safe_stop();
  emu.stop();
  EXPECT_EQ(emu.rig().stats().watchdog_trips, 1);
}

TEST(RigProcess, DisconnectThrowsLinkLost) {
  EmulatorParams ep;
  ep.faults.disconnect_after_s = 0.4;  // after the handshake, before 0.2 s arming + 0.5 s flight
  EmulatorThread emu(ep);
  RigProcess rig(rig_params(emu.device()));
  rig.start();
  try {
    for (int k = 0; k < 100; ++k) rig.step(1000.0);
    FAIL() << "no error after the disconnect";
  } catch (const SerialError& e) {
    EXPECT_NE(std::string(e.what()).find("link lost"), std::string::npos) << e.what();
  }
  const std::int64_t t0 = monotonic_ns();
  rig.safe_stop();  // nothing to talk to: returns at once
  EXPECT_LT(static_cast<double>(monotonic_ns() - t0) * 1e-9, 0.1);
  EXPECT_EQ(counter(rig.counters(), "rig_link_lost"), 1);
}

TEST(RigProcess, CorruptionStormEndsTheRun) {
  EmulatorParams ep;
  ep.faults.corrupt_fraction = 0.3;
  EmulatorThread emu(ep);
  RigParams p = rig_params(emu.device());
  p.handshake_attempts = 20;  // the handshake itself must get through the noise
  p.esc_arming_time_s = 0.0;
  RigProcess rig(p);
  rig.start();
  try {
    for (int k = 0; k < 300; ++k) rig.step(1000.0);
    FAIL() << "no error storm";
  } catch (const SerialError& e) {
    EXPECT_NE(std::string(e.what()).find("error storm"), std::string::npos) << e.what();
  }
  const Counters c = rig.counters();
  EXPECT_EQ(counter(c, "rig_error_storm"), 1);
  EXPECT_GT(counter(c, "link_crc_errors") + counter(c, "link_cobs_errors"), 10);
}

// The experiment loop on the rig when something throws: the vehicle comes down first, then the
// sinks see the failure with the counters of that descent (docs/rig.md, "Failsafes").

/// Asks for a fixed tau_u: tau_ESC = 1580 + tau_u (eq. 30).
class FixedController final : public Controller {
 public:
  explicit FixedController(double tau_u) : tau_u_(tau_u) {}
  const char* name() const override { return "fixed"; }
  void reset() override {}
  double update(const ControllerInput&) override { return tau_u_; }
  const ControllerTelemetry& telemetry() const override { return telemetry_; }

 private:
  double tau_u_;
  ControllerTelemetry telemetry_;
};

/// Keeps the end of the run; optionally throws from its n-th tick (a sink whose disk filled up).
class EndSink final : public TelemetrySink {
 public:
  explicit EndSink(int throw_at_tick = -1) : throw_at_tick_(throw_at_tick) {}
  void on_run_start(const RunInfo&) override {}
  void on_tick(const TickRecord&) override {
    if (++ticks == throw_at_tick_) throw Error("timeseries.csv: disk full");
  }
  void on_phase(RunPhase, const std::string&, double) override {}
  void on_run_end(const RunSummary& s) override {
    summary = s;
    ++ends;
  }
  int ticks = 0;
  int ends = 0;
  RunSummary summary;

 private:
  int throw_at_tick_;
};

ExperimentOptions rig_run_options() {
  ExperimentOptions o;
  o.duration_s = 5.0;
  o.safety.max_stale_ticks = 50;
  return o;
}

TEST(RigExperiment, AnExceptionInTheLoopDescendsAndDisarmsBeforeTheOutputsClose) {
  EmulatorThread emu(EmulatorParams{});
  RigProcess rig(rig_params(emu.device()));
  FixedController controller(-80.0);  // 1500 us
  const WaypointReference ref({{0.0, 0.0}, {5.0, 0.0}});
  Experiment exp(rig, controller, ref, CommandChain(ActuatorLimits{}), VelocityEstimator({}),
                 rig_run_options());
  EndSink sink(30);  // ticks 0-28 sent 1500 us; the 30th record fails
  exp.add_sink(&sink);
  try {
    exp.run(RunInfo{});
    FAIL() << "the sink's exception did not leave the loop";
  } catch (const Error& e) {
    EXPECT_STREQ(e.what(), "timeseries.csv: disk full");
  }
  ASSERT_EQ(sink.ends, 1);
  EXPECT_EQ(sink.summary.outcome, "error: timeseries.csv: disk full");
  const Counters& c = sink.summary.counters;
  // Read after safe_stop, which flew the Descent: on the ground at 1500 us, landed after the
  // 20 fresh ticks of landing.touchdown_time_s (more if a loaded machine made some stale),
  // then DISARM.
  EXPECT_GE(counter(c, "rig_safe_stop_ticks"), 20);
  EXPECT_EQ(counter(c, "rig_disarmed"), 1);
  EXPECT_EQ(counter(c, "rig_link_lost"), 0);
  EXPECT_GE(counter(c, "link_acked_commands"), 29);
  emu.stop();
  EXPECT_EQ(emu.rig().device().state, DUAV_DEVICE_DISARMED);
  EXPECT_EQ(emu.rig().trace().back().device_pwm_us, 1000);
}

TEST(RigExperiment, ALostLinkIsRecordedAndRethrown) {
  EmulatorParams ep;
  ep.faults.disconnect_after_s = 0.6;  // after the handshake and the 0.2 s arming
  EmulatorThread emu(ep);
  RigProcess rig(rig_params(emu.device()));
  FixedController controller(-80.0);
  const WaypointReference ref({{0.0, 0.0}, {5.0, 0.0}});
  Experiment exp(rig, controller, ref, CommandChain(ActuatorLimits{}), VelocityEstimator({}),
                 rig_run_options());
  EndSink sink;
  exp.add_sink(&sink);
  std::string message;
  try {
    exp.run(RunInfo{});
    FAIL() << "no error after the disconnect";
  } catch (const SerialError& e) {
    message = e.what();
  }
  EXPECT_NE(message.find("serial link lost"), std::string::npos) << message;
  // What the vehicle does next is the device's watchdog: the message says so.
  EXPECT_NE(message.find("watchdog"), std::string::npos) << message;
  ASSERT_EQ(sink.ends, 1);
  EXPECT_EQ(sink.summary.outcome, "error: " + message);
  EXPECT_GT(sink.summary.ticks, 0);
  EXPECT_LT(sink.summary.ticks, 500);
  const Counters& c = sink.summary.counters;
  EXPECT_EQ(counter(c, "rig_link_lost"), 1);
  EXPECT_EQ(counter(c, "rig_disarmed"), 0);  // nothing could reach the device
  EXPECT_EQ(counter(c, "rig_safe_stop_ticks"), 0);
  EXPECT_GT(counter(c, "link_telemetry_received"), 0);
}

TEST(RigProcess, NoDeviceNoHandshake) {
  try_realtime();
  RawPty silent;  // nobody answers
  RigParams p = rig_params(silent.slave);
  p.handshake_timeout_s = 0.05;
  p.handshake_attempts = 2;
  RigProcess rig(p);
  try {
    rig.start();
    FAIL();
  } catch (const SerialError& e) {
    EXPECT_NE(std::string(e.what()).find("no reply to HELLO"), std::string::npos) << e.what();
  }
}

TEST(RigProcess, ADeviceArmedByAnotherSessionRefusesTheHandshake) {
  // A pilot that got past the lock (another lock folder, another program) still cannot take the
  // vehicle: the device refuses its HELLO while the first pilot flies (docs/protocol.md).
  EmulatorParams ep;
  ep.esc_arming_s = 0.1;
  EmulatorThread emu(ep);
  RigProcess first(rig_params(emu.device()));
  first.start();
  for (int k = 0; k < 5; ++k) first.step(1700.0);
  // The second session speaks through its own link on the same pty (the lock is per open file
  // description, so this bypasses it only in the test's own process: see the lock test above).
  std::string error;
  std::thread second([&] {
    int fd = ::open(emu.device().c_str(), O_RDWR | O_NOCTTY | O_NONBLOCK);
    if (fd < 0) {
      error = "skip";
      return;
    }
    duav_message_t hello{};
    hello.type = DUAV_MSG_HELLO;
    hello.version = DUAV_PROTOCOL_VERSION;
    hello.seq = 4242;
    std::uint8_t frame[DUAV_MAX_FRAME_SIZE];
    const std::uint8_t n = duav_encode_frame(&hello, frame, sizeof frame);
    (void)!::write(fd, frame, n);
    ::close(fd);
    error = "sent";
  });
  second.join();
  if (error == "skip") GTEST_SKIP() << "TIOCEXCL keeps a second opener out without root";
  // Every tick's reply is read by the first pilot's link, the ERROR included.
  Measurement m;
  for (int k = 0; k < 20; ++k) m = first.step(1700.0);
  EXPECT_EQ(m.status, SampleStatus::kOk);
  EXPECT_DOUBLE_EQ(m.applied_pwm_us, 1700.0);
  EXPECT_GE(counter(first.counters(), "link_device_errors"), 1);
  first.safe_stop();
  emu.stop();
  EXPECT_EQ(emu.rig().device().state, DUAV_DEVICE_DISARMED);
}

TEST(RigProcess, OtherProtocolVersionIsNamed) {
  try_realtime();
  RawPty pty;
  std::atomic<bool> stop{false};
  // A device of the next protocol version: answers every frame with such a DEVICE_INFO.
  std::thread device([&] {
    std::uint8_t payload[DUAV_MAX_PAYLOAD_SIZE];
    std::uint8_t length = 0;
    duav_message_t info{};
    info.type = DUAV_MSG_DEVICE_INFO;
    duav_encode_payload(&info, payload, sizeof payload, &length);
    payload[0] = DUAV_PROTOCOL_VERSION + 1;
    const std::uint16_t crc = duav_crc16(payload, static_cast<std::uint8_t>(length - 2));
    payload[length - 2] = static_cast<std::uint8_t>(crc & 0xFF);
    payload[length - 1] = static_cast<std::uint8_t>(crc >> 8);
    std::uint8_t frame[DUAV_MAX_FRAME_SIZE] = {0};
    const int n = duav_cobs_encode(payload, length, frame + 1, DUAV_MAX_FRAME_SIZE - 2);
    frame[n + 1] = 0;
    std::uint8_t in[64];
    while (!stop) {
      if (read(pty.master, in, sizeof in) > 0) (void)!write(pty.master, frame, n + 2);
      std::this_thread::sleep_for(std::chrono::milliseconds(1));
    }
  });
  RigProcess rig(rig_params(pty.slave));
  try {
    rig.start();
    ADD_FAILURE();
  } catch (const SerialError& e) {
    EXPECT_NE(
        std::string(e.what()).find("protocol version " + std::to_string(DUAV_PROTOCOL_VERSION + 1)),
        std::string::npos)
        << e.what();
  }
  stop = true;
  device.join();
}

}  // namespace
}  // namespace duav
