// Host side of the rig: calibration against hand-computed values, the hardware: config section,
// the termios port on a real pseudo-terminal, RigProcess and the experiment loop against the
// emulated Arduino in virtual time (VirtualRigLink: exact counts, milliseconds a test), and one
// flight through a real pseudo-terminal in real time.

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
#include <numeric>
#include <thread>

#include "duav/config.hpp"
#include "duav/error.hpp"
#include "duav/experiment.hpp"
#include "duav/pacer.hpp"
#include "duav/protocol.h"
#include "duav/reference.hpp"
#include "duav/rig_config.hpp"
#include "duav/rig_emulator.hpp"
#include "duav/rig_process.hpp"
#include "duav/rig_virtual_link.hpp"
#include "duav/serial_port.hpp"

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
      // Named as every --set override is, now that the section is read with the config.
      EXPECT_EQ(e.file(), "t.yaml (--set hardware.spin_wait_us)");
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
  // parse_config itself refuses it, in every mode, naming the file's line.
  try {
    parse_config(too_long, "t.yaml", {});
    ADD_FAILURE() << "accepted a spin of more than a period";
  } catch (const ConfigError& e) {
    EXPECT_EQ(e.key(), "hardware.spin_wait_us");
    EXPECT_EQ(e.line(), 8);
    EXPECT_NE(std::string(e.what()).find("sample period"), std::string::npos) << e.what();
  }
}

TEST(RigConfig, ASimulationValidatesTheHardwareSection) {
  // parse_config reads hardware: in every mode, into ExperimentConfig::hardware: a simulation
  // (no --hw) with a bad key fails as a flight would (a flight's parse_rig_params starts from the
  // same parse_config), naming file, line and key.
  const std::string yaml = rig_experiment(
      "hardware:\n"
      "  watchdog_timeout_s: 0.1\n"
      "  laser:\n"
      "    mm_per_vv: 80\n");
  try {
    parse_config(yaml, "sim.yaml", {});
    ADD_FAILURE() << "a simulation accepted an unknown hardware key";
  } catch (const ConfigError& e) {
    EXPECT_EQ(e.file(), "sim.yaml");
    EXPECT_EQ(e.key(), "hardware.laser.mm_per_vv") << e.what();
    EXPECT_EQ(e.line(), 9) << e.what();
    EXPECT_NE(std::string(e.what()).find("sim.yaml:9"), std::string::npos) << e.what();
  }
  EXPECT_THROW(parse_config(rig_experiment("hardware:\n  watchdog_timeout_s: 5\n"), "s.yaml", {}),
               ConfigError);  // beyond the device's 2-s limit
  // A valid section is parsed once, completed by the rest of the config.
  const ExperimentConfig cfg =
      parse_config(rig_experiment("hardware:\n  baud: 115200\n"), "ok.yaml", {});
  EXPECT_EQ(cfg.hardware.baud, 115200);
  EXPECT_DOUBLE_EQ(cfg.hardware.sample_time_s, cfg.run.sample_time_s);
  EXPECT_DOUBLE_EQ(cfg.hardware.pwm_max_us, cfg.actuator.pwm_max_us);
  EXPECT_DOUBLE_EQ(cfg.hardware.hover_pwm_us,
                   cfg.actuator.tau_esc0_us + cfg.plant.hover_tau_u_us());
  // No section: the defaults, completed the same way.
  EXPECT_EQ(parse_config(rig_experiment(""), "none.yaml", {}).hardware.baud, RigParams{}.baud);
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
// RigProcess against the emulated Arduino in virtual time (duav/rig_virtual_link.hpp): the
// device runs only while the host waits, with no threads and no sleeps, so every count below is
// exact and each test takes milliseconds. The wire at 1 Mbaud takes 10 us a byte (8N1).

RigParams rig_params(const std::string& device) {
  RigParams p;
  p.device = device;
  p.sample_time_s = 0.01;  // 100 Hz
  p.esc_arming_time_s = 0.2;
  p.watchdog_timeout_s = 0.1;  // the default: 10 ticks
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

constexpr std::int64_t kByteNs = 10'000;  // EmulatedRig::byte_time_s(1000000)
constexpr std::int64_t kPeriodNs = 10'000'000;

/// The bytes of one frame of `type` on the wire (COBS, delimiters).
std::int64_t frame_bytes(std::uint8_t type) {
  duav_message_t m{};
  m.type = type;
  m.version = DUAV_PROTOCOL_VERSION;
  std::uint8_t frame[DUAV_MAX_FRAME_SIZE];
  return duav_encode_frame(&m, frame, sizeof frame);
}

/// An EmulatedRig (eq. (1), no lag) and the RigProcess that flies it through a VirtualRigLink.
class VirtualFlight {
 public:
  explicit VirtualFlight(EmulatorParams ep, RigParams p = rig_params("emulated rig")) {
    IntegratorParams integrator;
    integrator.method = IntegratorMethod::kRk4;
    PlantParams plant;
    plant.lag.placement = LagPlacement::kNone;
    emu_ = std::make_unique<EmulatedRig>(ep, table5(), plant,
                                         make_plant(plant, Disturbance(), integrator), PlantState{},
                                         /*start_ns=*/0);
    emu_->set_tracing(true);
    RigConnector connector;
    connector.wall_clock = false;
    connector.open = [this](const RigParams&) -> std::unique_ptr<RigTransport> {
      auto link = std::make_unique<VirtualRigLink>(*emu_);
      link_ = link.get();
      return link;
    };
    rig_ = std::make_unique<RigProcess>(p, connector, /*nonce_seed=*/7u);
  }
  RigProcess& rig() { return *rig_; }
  EmulatedRig& emu() { return *emu_; }
  /// Between start() and safe_stop().
  VirtualRigLink& link() { return *link_; }
  std::int64_t now_ns() const { return link_->now_ns(); }

 private:
  std::unique_ptr<EmulatedRig> emu_;  // before rig_: the process's safe_stop still talks to it
  VirtualRigLink* link_ = nullptr;
  std::unique_ptr<RigProcess> rig_;
};

EmulatorParams quick_esc() {
  EmulatorParams ep;
  ep.esc_arming_s = 0.1;  // below hardware.esc_arming_time_s: the ESC is ready when armed
  return ep;
}

TEST(RigProcess, HandshakeArmsAndFliesEveryTickFresh) {
  VirtualFlight f(quick_esc());
  RigProcess& rig = f.rig();
  const Measurement m0 = rig.start();
  // ESC arming: held at minimum for esc_arming_time_s (0.2 s) before start() returns.
  EXPECT_GE(f.now_ns(), 200'000'000);
  ASSERT_TRUE(rig.device_info());
  EXPECT_EQ(rig.device_info()->adc_bits, 10);
  EXPECT_EQ(rig.device_info()->sample_period_us, 1000);
  EXPECT_EQ(m0.status, SampleStatus::kOk);
  EXPECT_DOUBLE_EQ(m0.applied_pwm_us, 1000.0);
  EXPECT_DOUBLE_EQ(m0.z_mm, table5().z_mm(0));  // on the ground: code 0, its centre 0.39 mm
  EXPECT_TRUE(std::isnan(m0.z_true_mm));
  EXPECT_FALSE(rig.is_realtime());  // a virtual clock: the loop times by ticks
  const Counters c0 = rig.counters();

  const std::int64_t s_ns = f.now_ns();
  for (int k = 1; k <= 60; ++k) {
    const Measurement m = rig.step(1900.0);
    EXPECT_DOUBLE_EQ(m.t_s, k * 0.01);
    // The reply to this tick's SET_PWM arrives 0.4 ms after it was sent: fresh every tick, and
    // the device applies the pulse at once.
    EXPECT_EQ(m.status, SampleStatus::kOk) << k;
    EXPECT_DOUBLE_EQ(m.applied_pwm_us, 1900.0) << k;
    EXPECT_EQ(f.now_ns(), s_ns + k * kPeriodNs);  // woken exactly at each deadline
  }
  const Counters c = rig.counters();
  auto delta = [&](const char* name) { return counter(c, name) - counter(c0, name); };
  // One SET_PWM and one TELEMETRY a tick, nothing lost, nothing late.
  EXPECT_EQ(delta("link_frames_sent"), 60);
  EXPECT_EQ(delta("link_frames_received"), 60);
  EXPECT_EQ(delta("link_telemetry_received"), 60);
  EXPECT_EQ(delta("link_acked_commands"), 60);
  EXPECT_EQ(delta("link_bytes_sent"), 60 * frame_bytes(DUAV_MSG_SET_PWM));
  EXPECT_EQ(delta("link_bytes_received"), 60 * frame_bytes(DUAV_MSG_TELEMETRY));
  // Every command of the session answered by telemetry, but HELLO (answered by DEVICE_INFO).
  EXPECT_EQ(counter(c, "link_acked_commands"), counter(c, "link_frames_sent") - 1);
  for (const char* zero : {"link_rejected_frames", "link_lost_device_frames", "rig_stale_ticks",
                           "rig_failsafe_ticks", "rig_missed_ticks", "rig_tick_late_max_us"}) {
    EXPECT_EQ(counter(c, zero), 0) << zero;
  }
  // Command to telemetry: the SET_PWM's bytes in, then the TELEMETRY's bytes out, 10 us each.
  EXPECT_EQ(counter(c, "link_latency_p50_us"),
            (frame_bytes(DUAV_MSG_SET_PWM) + frame_bytes(DUAV_MSG_TELEMETRY)) * kByteNs / 1000);
  rig.safe_stop();
  // At full climb eq. (1) gives ~7.2 mm/s^2: about 1.3 mm after 0.6 s.
  EXPECT_GT(f.emu().last_sample().z_true_mm, 0.5);
  EXPECT_EQ(f.emu().device().state, DUAV_DEVICE_DISARMED);
  EXPECT_EQ(counter(rig.counters(), "rig_disarmed"), 1);
}

TEST(RigProcess, SafeStopFliesTheDescentThenDisarms) {
  VirtualFlight f(EmulatorParams{});
  RigProcess& rig = f.rig();
  rig.start();
  for (int k = 0; k < 10; ++k) rig.step(1500.0);  // below hover: still on the ground
  rig.safe_stop();
  const Counters c = rig.counters();
  // The loop did not land (last command above the minimum): safe_stop flies the Descent. On the
  // ground (z = 0.39 mm, below touchdown_altitude_mm) from its first reading, and every reading
  // fresh, it is landed after touchdown_time_s = 0.2 s: exactly 20 ticks.
  EXPECT_EQ(counter(c, "rig_safe_stop_ticks"), 20);
  EXPECT_EQ(counter(c, "rig_disarmed"), 1);
  EXPECT_EQ(counter(c, "link_acked_commands"), counter(c, "link_frames_sent") - 1);
  // The device saw 1500 us, then the floor (hover 1597.94 - 300 = 1298 us, below the 1500 us it
  // had: no climb), then the minimum with the DISARM.
  std::vector<int> pwm;
  for (const auto& x : f.emu().trace()) {
    if (pwm.empty() ? x.device_pwm_us == 1500 : x.device_pwm_us != pwm.back()) {
      pwm.push_back(x.device_pwm_us);
    }
  }
  EXPECT_EQ(pwm, (std::vector<int>{1500, 1298, 1000}));
  EXPECT_EQ(f.emu().device().state, DUAV_DEVICE_DISARMED);
}

TEST(RigProcess, DryRunNeverArms) {
  RigParams p = rig_params("emulated rig");
  p.dry_run = true;
  VirtualFlight dry(EmulatorParams{}, p);
  RigProcess& rig = dry.rig();
  EXPECT_EQ(rig.start().status, SampleStatus::kOk);
  for (int k = 0; k < 20; ++k) {
    const Measurement m = rig.step(1800.0);
    EXPECT_EQ(m.status, SampleStatus::kOk) << k;  // a HEARTBEAT's telemetry every tick
    EXPECT_DOUBLE_EQ(m.applied_pwm_us, 1000.0);
  }
  // The handshake's HEARTBEAT's telemetry, then one a tick.
  EXPECT_EQ(counter(rig.counters(), "link_telemetry_received"), 1 + 20);
  rig.safe_stop();
  EXPECT_EQ(counter(rig.counters(), "rig_safe_stop_ticks"), 0);
  for (const auto& s : dry.emu().trace()) {
    EXPECT_EQ(s.device_state, DUAV_DEVICE_DISARMED);
    EXPECT_EQ(s.device_pwm_us, 1000);
  }
}

TEST(RigProcess, HostPauseTripsTheDeviceWatchdogAtItsTimeout) {
  VirtualFlight f(EmulatorParams{});
  RigProcess& rig = f.rig();
  rig.start();
  rig.step(1600.0);
  // The host is held off for 0.3 s (3 x the 0.1-s watchdog) while the device runs on.
  const std::int64_t paused_at = f.now_ns();
  f.link().wait_until(paused_at + 300'000'000, 0);
  // The first tick after the pause reads the device's FAILSAFE: detection in one tick.
  const Measurement m = rig.step(1600.0);
  EXPECT_EQ(m.status, SampleStatus::kFailsafe);
  EXPECT_DOUBLE_EQ(m.applied_pwm_us, 1000.0);
  EXPECT_EQ(counter(rig.counters(), "rig_watchdog_trips"), 1);
  EXPECT_EQ(counter(rig.counters(), "rig_missed_ticks"), 1);  // that tick was 0.29 s late
  EXPECT_EQ(f.emu().stats().watchdog_trips, 1);
  // The trip: the first 1-ms ADC sample more than watchdog_timeout_s after the last frame,
  // i.e. the timeout plus at most 1 ms (docs/rig.md, fault table).
  const auto& trace = f.emu().trace();
  const auto trip = std::find_if(trace.begin(), trace.end(), [](const EmulatorSample& x) {
    return x.flags & DUAV_FLAG_WATCHDOG;
  });
  ASSERT_NE(trip, trace.end());
  const auto last_rx_us = std::llround(trip->last_rx_s * 1e6);
  EXPECT_EQ(std::llround(trip->t_s * 1e3), (last_rx_us + 100'000) / 1000 + 1);
  // ... and the last frame was the SET_PWM of tick 1, sent at the pause's start.
  EXPECT_EQ(last_rx_us * 1000, paused_at - kPeriodNs + frame_bytes(DUAV_MSG_SET_PWM) * kByteNs);
  rig.safe_stop();
}

TEST(RigProcess, DisconnectIsALostLinkAtItsTick) {
  EmulatorParams ep;
  ep.faults.disconnect_after_s = 0.4;  // after the handshake and the 0.2 s arming
  VirtualFlight f(ep);
  RigProcess& rig = f.rig();
  rig.start();
  const std::int64_t s_ns = f.now_ns();
  // The fault fires at the first 1-ms sample 0.4 s after the first valid frame: the HELLO sent
  // at t = 0 and complete on the wire after its bytes. The tick whose wait spans that sample
  // finds the port hung up.
  const std::int64_t first_frame_ns = frame_bytes(DUAV_MSG_HELLO) * kByteNs;
  const std::int64_t fired_ns = (first_frame_ns + 400'000'000 + 999'999) / 1'000'000 * 1'000'000;
  const std::int64_t expected_tick = (fired_ns - s_ns + kPeriodNs - 1) / kPeriodNs;
  int k = 0;
  try {
    for (k = 1; k <= 100; ++k) rig.step(1000.0);
    FAIL() << "no error after the disconnect";
  } catch (const SerialError& e) {
    EXPECT_NE(std::string(e.what()).find("serial link lost"), std::string::npos) << e.what();
  }
  EXPECT_EQ(k, expected_tick);
  rig.safe_stop();  // nothing to talk to: no descent, no DISARM
  EXPECT_EQ(counter(rig.counters(), "rig_link_lost"), 1);
  EXPECT_EQ(counter(rig.counters(), "rig_disarmed"), 0);
}

TEST(RigProcess, DroppedFramesAreCountedOneForOne) {
  EmulatorParams ep = quick_esc();
  ep.faults.drop_fraction = 0.05;
  ep.seed = 3;
  RigParams p = rig_params("emulated rig");
  p.handshake_attempts = 6;
  VirtualFlight f(ep, p);
  RigProcess& rig = f.rig();
  rig.start();
  // From here on every device frame is revealed: start() ended on a received one, and the
  // confirmed DISARM of safe_stop() is received last.
  const Counters c0 = rig.counters();
  const EmulatorStats s0 = f.emu().stats();
  int lost_ticks = 0;
  int stale = 0;
  for (int k = 0; k < 300; ++k) {
    const EmulatorStats before = f.emu().stats();
    const Measurement m = rig.step(1000.0);
    const EmulatorStats& after = f.emu().stats();
    // Each tick exchanges one SET_PWM and one TELEMETRY: losing either leaves the tick stale.
    const bool lost = after.dropped_from_host != before.dropped_from_host ||
                      after.dropped_to_host != before.dropped_to_host;
    lost_ticks += lost;
    stale += m.status == SampleStatus::kStale;
    EXPECT_EQ(m.status == SampleStatus::kStale, lost) << k;
  }
  const Counters c1 = rig.counters();
  EXPECT_GT(lost_ticks, 0);
  EXPECT_EQ(counter(c1, "rig_stale_ticks") - counter(c0, "rig_stale_ticks"), stale);
  EXPECT_EQ(counter(c1, "link_acked_commands") - counter(c0, "link_acked_commands"),
            300 - lost_ticks);
  rig.safe_stop();  // its DISARM confirmed: no device frame lost after the last one received
  // Every device frame the wire lost is a gap in the device's seq, and nothing else is.
  const EmulatorStats& s1 = f.emu().stats();
  EXPECT_EQ(
      counter(rig.counters(), "link_lost_device_frames") - counter(c0, "link_lost_device_frames"),
      s1.dropped_to_host - s0.dropped_to_host + s1.tx_overruns - s0.tx_overruns);
  EXPECT_EQ(counter(rig.counters(), "rig_error_storm"), 0);
}

TEST(RigProcess, DelayedFramesShowInTheLatency) {
  EmulatorParams ep = quick_esc();
  ep.faults.delay_fraction = 0.05;
  ep.faults.delay_s = 0.02;
  VirtualFlight f(ep);
  RigProcess& rig = f.rig();
  rig.start();
  for (int k = 0; k < 200; ++k) rig.step(1000.0);
  ASSERT_GT(f.emu().stats().delayed, 0);
  const Counters c = rig.counters();
  // The longest wait is a delayed reply: the wire both ways plus the 20 ms it was held.
  EXPECT_EQ(
      counter(c, "link_latency_max_us"),
      (frame_bytes(DUAV_MSG_SET_PWM) + frame_bytes(DUAV_MSG_TELEMETRY)) * kByteNs / 1000 + 20'000);
  EXPECT_EQ(counter(c, "link_latency_p50_us"),
            (frame_bytes(DUAV_MSG_SET_PWM) + frame_bytes(DUAV_MSG_TELEMETRY)) * kByteNs / 1000);
  EXPECT_GT(counter(c, "rig_stale_ticks"), 0);
  EXPECT_EQ(counter(c, "link_lost_device_frames"), 0);  // late, not lost
  rig.safe_stop();
}

TEST(RigProcess, NoiseBetweenFramesIsNoErrorStorm) {
  // 1.6 kB/s of random bytes toward the host (issue 14): the decoder rejects them as it
  // resynchronises, but they arrive between frames, so no telemetry is lost and the storm limit
  // (10 in 50 ticks here) holds.
  EmulatorParams ep = quick_esc();
  ep.faults.garbage_bytes_per_s = 1600.0;
  VirtualFlight f(ep);
  RigProcess& rig = f.rig();
  rig.start();
  const Counters c0 = rig.counters();
  for (int k = 0; k < 150; ++k) {
    EXPECT_EQ(rig.step(1500.0).status, SampleStatus::kOk) << k;
  }
  const Counters c = rig.counters();
  EXPECT_EQ(counter(c, "link_telemetry_received") - counter(c0, "link_telemetry_received"), 150);
  EXPECT_GT(counter(c, "link_rejected_frames"), 10);  // the noise was there and was rejected
  EXPECT_EQ(counter(c, "link_lost_device_frames"), 0);
  EXPECT_EQ(counter(c, "rig_error_storm"), 0);
  rig.safe_stop();
  EXPECT_EQ(counter(rig.counters(), "rig_disarmed"), 1);
}

TEST(RigProcess, LightCorruptionIsToleratedAndCounted) {
  EmulatorParams ep = quick_esc();
  ep.faults.corrupt_fraction = 0.02;  // a bit flipped in one frame of 50, each direction
  RigParams p = rig_params("emulated rig");
  p.handshake_attempts = 6;
  VirtualFlight f(ep, p);
  RigProcess& rig = f.rig();
  rig.start();
  for (int k = 0; k < 300; ++k) EXPECT_NO_THROW(rig.step(1500.0)) << k;
  rig.safe_stop();
  const Counters c = rig.counters();
  const EmulatorStats& st = f.emu().stats();
  ASSERT_GT(st.corrupted_to_host, 0);
  ASSERT_GT(st.corrupted_from_host, 0);
  // CRC-16 detects every single-bit error: each frame corrupted toward the host is rejected,
  // once, or twice where the flip made a delimiter and split it.
  EXPECT_GE(counter(c, "link_rejected_frames"), st.corrupted_to_host);
  EXPECT_LE(counter(c, "link_rejected_frames"), 2 * st.corrupted_to_host);
  // The device reports what it rejected in its next telemetry (RX_ERROR), which may itself be
  // lost.
  EXPECT_GT(counter(c, "rig_device_rx_error_ticks"), 0);
  EXPECT_LE(counter(c, "rig_device_rx_error_ticks"), st.rejected_from_host);
  EXPECT_EQ(counter(c, "rig_error_storm"), 0);
  EXPECT_EQ(counter(c, "rig_disarmed"), 1);
}

TEST(RigProcess, CorruptionStormEndsTheRunAtTheRulesTick) {
  EmulatorParams ep;
  ep.faults.corrupt_fraction = 0.3;
  RigParams p = rig_params("emulated rig");
  p.handshake_attempts = 20;  // the handshake itself must get through the noise
  p.esc_arming_time_s = 0.0;
  VirtualFlight f(ep, p);
  RigProcess& rig = f.rig();
  rig.start();
  // The rule of docs/rig.md, kept here from the counters: a tick counts when the device's
  // frames lost, its ERROR replies or its RX_ERROR telemetry grew; more than 10 such ticks of
  // the last 50 end the run.
  auto threats = [&](const Counters& c) {
    return counter(c, "link_lost_device_frames") + counter(c, "link_device_errors") +
           counter(c, "rig_device_rx_error_ticks");
  };
  std::int64_t seen = threats(rig.counters());
  std::vector<int> window;
  int k = 0;
  bool stormed = false;
  for (k = 1; k <= 300 && !stormed; ++k) {
    try {
      rig.step(1500.0);
    } catch (const SerialError& e) {
      EXPECT_NE(std::string(e.what()).find("error storm"), std::string::npos) << e.what();
      stormed = true;
    }
    const std::int64_t now = threats(rig.counters());
    window.push_back(now > seen ? 1 : 0);
    seen = now;
    const int last50 =
        std::accumulate(window.end() - std::min<long>(50, window.size()), window.end(), 0);
    EXPECT_EQ(stormed, last50 > 10) << "tick " << k << ": " << last50 << " of the last 50";
  }
  ASSERT_TRUE(stormed);
  EXPECT_EQ(counter(rig.counters(), "rig_error_storm"), 1);
  EXPECT_GT(
      counter(rig.counters(), "link_crc_errors") + counter(rig.counters(), "link_cobs_errors"), 10);
  // The storm ends the run, and safe_stop still brings the vehicle down and disarms.
  rig.safe_stop();
  EXPECT_GT(counter(rig.counters(), "rig_safe_stop_ticks"), 0);
  EXPECT_EQ(counter(rig.counters(), "rig_disarmed"), 1);
  EXPECT_EQ(f.emu().device().state, DUAV_DEVICE_DISARMED);
}

TEST(RigProcess, ADeviceArmedByAnotherSessionRefusesTheHandshake) {
  // A pilot that got past the lock (another lock folder, another program) still cannot take the
  // vehicle: the device refuses its HELLO while the first pilot flies (docs/protocol.md). The
  // second session's HELLO goes onto the same wire as the first pilot's frames.
  VirtualFlight f(quick_esc());
  RigProcess& first = f.rig();
  first.start();
  for (int k = 0; k < 5; ++k) first.step(1700.0);
  duav_message_t hello{};
  hello.type = DUAV_MSG_HELLO;
  hello.version = DUAV_PROTOCOL_VERSION;
  hello.seq = 4242;
  std::uint8_t frame[DUAV_MAX_FRAME_SIZE];
  const std::uint8_t n = duav_encode_frame(&hello, frame, sizeof frame);
  f.emu().receive_from_host(frame, n, f.now_ns());
  // The first pilot's link reads every reply, the ERROR included; its flight goes on.
  for (int k = 0; k < 20; ++k) {
    const Measurement m = first.step(1700.0);
    EXPECT_EQ(m.status, SampleStatus::kOk);
    EXPECT_DOUBLE_EQ(m.applied_pwm_us, 1700.0);
  }
  EXPECT_EQ(counter(first.counters(), "link_device_errors"), 1);
  first.safe_stop();
  EXPECT_EQ(f.emu().device().state, DUAV_DEVICE_DISARMED);
}

/// A device that is only a script, behind the transport seam: it answers every frame the host
/// writes with `reply` (nothing if empty), at once, on a virtual clock.
class ScriptedDevice final : public RigTransport {
 public:
  explicit ScriptedDevice(std::vector<std::uint8_t> reply) : reply_(std::move(reply)) {}
  void write_all(const std::uint8_t*, std::size_t, double) override {
    pending_.insert(pending_.end(), reply_.begin(), reply_.end());
  }
  std::size_t read_until(std::uint8_t* buffer, std::size_t capacity,
                         std::int64_t deadline_ns) override {
    const std::size_t n = std::min(capacity, pending_.size());
    if (n == 0) {
      now_ = std::max(now_, deadline_ns);
      return 0;
    }
    std::copy(pending_.begin(), pending_.begin() + static_cast<long>(n), buffer);
    pending_.erase(pending_.begin(), pending_.begin() + static_cast<long>(n));
    return n;
  }
  std::int64_t now_ns() const override { return now_; }
  std::int64_t wait_until(std::int64_t deadline_ns, std::int64_t) override {
    now_ = std::max(now_, deadline_ns);
    return now_;
  }
  const std::string& name() const override { return name_; }

 private:
  std::vector<std::uint8_t> reply_;
  std::vector<std::uint8_t> pending_;
  std::int64_t now_ = 0;
  std::string name_ = "scripted device";
};

/// The connector of a ScriptedDevice.
RigConnector scripted(std::vector<std::uint8_t> reply) {
  RigConnector c;
  c.wall_clock = false;
  c.open = [reply](const RigParams&) -> std::unique_ptr<RigTransport> {
    return std::make_unique<ScriptedDevice>(reply);
  };
  return c;
}

TEST(RigProcess, NoDeviceNoHandshake) {
  RigParams p = rig_params("silent device");
  p.handshake_timeout_s = 0.05;
  p.handshake_attempts = 2;
  RigProcess rig(p, scripted({}));  // nobody answers
  try {
    rig.start();
    FAIL();
  } catch (const SerialError& e) {
    EXPECT_NE(std::string(e.what()).find("no reply to HELLO from silent device after 2 x 0.05 s"),
              std::string::npos)
        << e.what();
  }
  // Two HELLOs, nothing else.
  EXPECT_EQ(counter(rig.counters(), "link_frames_sent"), 2);
  EXPECT_EQ(counter(rig.counters(), "link_frames_received"), 0);
}

TEST(RigProcess, OtherProtocolVersionIsNamed) {
  // A device of the next protocol version: answers every frame with such a DEVICE_INFO.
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
  RigProcess rig(rig_params("next-version device"),
                 scripted(std::vector<std::uint8_t>(frame, frame + n + 2)));
  try {
    rig.start();
    ADD_FAILURE();
  } catch (const SerialError& e) {
    EXPECT_NE(
        std::string(e.what()).find("protocol version " + std::to_string(DUAV_PROTOCOL_VERSION + 1)),
        std::string::npos)
        << e.what();
  }
  EXPECT_EQ(counter(rig.counters(), "link_frames_sent"), 1);  // refused at the first reply
  EXPECT_EQ(counter(rig.counters(), "link_version_errors"), 1);
}

TEST(RigProcess, ADeviceThatMayNotBeFlownIsASafetyError) {
  // The link works, but the device may not or will not be flown: SafetyError, not SerialError
  // (both exit 1, docs/cli.md). A watchdog beyond the device's 2-s limit: it refuses the ARM.
  RigParams p = rig_params("emulated rig");
  p.watchdog_timeout_s = 3.0;
  VirtualFlight refused(EmulatorParams{}, p);
  try {
    refused.rig().start();
    ADD_FAILURE() << "armed with a watchdog the device refuses";
  } catch (const SafetyError& e) {
    EXPECT_NE(std::string(e.what()).find("device refused ARM"), std::string::npos) << e.what();
  }
  // A 12-bit calibration for the device's 10-bit ADC: every altitude would be wrong.
  p = rig_params("emulated rig");
  p.adc.bits = 12;
  VirtualFlight wrong_adc(EmulatorParams{}, p);
  try {
    wrong_adc.rig().start();
    ADD_FAILURE() << "flew a 10-bit device on a 12-bit calibration";
  } catch (const SafetyError& e) {
    EXPECT_NE(std::string(e.what()).find("has a 10-bit ADC"), std::string::npos) << e.what();
  }
  EXPECT_EQ(wrong_adc.emu().device().state, DUAV_DEVICE_DISARMED);  // never armed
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

TEST(RigProcess, SensorRangeIsTheLasersSpanByHand) {
  // Table 5 through the 10-bit ADC (0.78125 mm a code): code 0 reads 0.39 mm (the ground, within
  // the range), code 1023 799.61 mm (saturated at the far end: outside).
  const RigProcess rig(rig_params("/dev/null"));
  const std::optional<SensorRange> r = rig.sensor_range();
  ASSERT_TRUE(r);
  EXPECT_DOUBLE_EQ(r->min_mm, 0.390625 - 0.78125);
  EXPECT_DOUBLE_EQ(r->max_mm, 799.609375 - 0.390625);
}

// The experiment loop on the rig, in virtual time: what each fault of docs/rig.md's table does
// to a flight, and that the vehicle comes down before the sinks see the end.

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

/// Keeps every tick and the end of the run; optionally throws from its n-th tick (a sink whose
/// disk filled up).
class RecordingSink final : public TelemetrySink {
 public:
  explicit RecordingSink(int throw_at_tick = -1) : throw_at_tick_(throw_at_tick) {}
  void on_run_start(const RunInfo&) override {}
  void on_tick(const TickRecord& r) override {
    if (static_cast<int>(records.size()) + 1 == throw_at_tick_) {
      throw Error("timeseries.csv: disk full");
    }
    records.push_back(r);
  }
  void on_phase(const PhaseEvent&) override {}
  void on_run_end(const RunSummary& s) override {
    summary = s;
    ++ends;
  }
  std::vector<TickRecord> running() const {
    std::vector<TickRecord> out;
    for (const auto& r : records) {
      if (r.phase == RunPhase::kRunning) out.push_back(r);
    }
    return out;
  }
  std::vector<TickRecord> records;
  int ends = 0;
  RunSummary summary;

 private:
  int throw_at_tick_;
};

ExperimentOptions rig_run_options() {
  ExperimentOptions o;
  o.duration_s = 5.0;
  o.safety.max_stale_ticks = 20;
  o.landing.touchdown_time_s = 0.2;
  o.landing.max_duration_s = 2.0;
  return o;
}

/// Flies `f` for rig_run_options() at a fixed 1500 us (on the ground: below hover).
std::string fly(VirtualFlight& f, RecordingSink& sink, ExperimentOptions o = rig_run_options()) {
  FixedController controller(-80.0);  // 1500 us
  const WaypointReference ref({{0.0, 0.0}, {o.duration_s, 0.0}});
  Experiment exp(f.rig(), controller, ref, CommandChain(ActuatorLimits{}), VelocityEstimator({}),
                 o);
  exp.add_sink(&sink);
  try {
    exp.run(RunInfo{});
  } catch (const Error& e) {
    return e.what();
  }
  return "";
}

TEST(RigExperiment, AnExceptionInTheLoopDescendsAndDisarmsBeforeTheOutputsClose) {
  VirtualFlight f(EmulatorParams{});
  RecordingSink sink(30);  // ticks 0-28 sent 1500 us; the 30th record fails
  EXPECT_EQ(fly(f, sink), "timeseries.csv: disk full");
  ASSERT_EQ(sink.ends, 1);
  EXPECT_EQ(sink.summary.outcome, "error: timeseries.csv: disk full");
  const Counters& c = sink.summary.counters;
  // Read after safe_stop, which flew the Descent: on the ground at 1500 us, landed after the 20
  // fresh ticks of landing.touchdown_time_s, then DISARM.
  EXPECT_EQ(counter(c, "rig_safe_stop_ticks"), 20);
  EXPECT_EQ(counter(c, "rig_disarmed"), 1);
  EXPECT_EQ(counter(c, "rig_link_lost"), 0);
  EXPECT_EQ(counter(c, "rig_stale_ticks"), 0);
  EXPECT_EQ(counter(c, "link_acked_commands"), counter(c, "link_frames_sent") - 1);
  EXPECT_EQ(f.emu().device().state, DUAV_DEVICE_DISARMED);
  EXPECT_EQ(f.emu().trace().back().device_pwm_us, 1000);
}

TEST(RigExperiment, ALostLinkIsRecordedAndRethrown) {
  EmulatorParams ep;
  ep.faults.disconnect_after_s = 0.6;  // after the handshake and the 0.2 s arming
  VirtualFlight f(ep);
  RecordingSink sink;
  const std::string message = fly(f, sink);
  EXPECT_NE(message.find("serial link lost"), std::string::npos) << message;
  // What the vehicle does next is the device's watchdog: the message says so.
  EXPECT_NE(message.find("the device's watchdog sets the ESC to minimum 0.1 s after"),
            std::string::npos)
      << message;
  ASSERT_EQ(sink.ends, 1);
  EXPECT_EQ(sink.summary.outcome, "error: " + message);
  const Counters& c = sink.summary.counters;
  EXPECT_EQ(counter(c, "rig_link_lost"), 1);
  EXPECT_EQ(counter(c, "rig_disarmed"), 0);  // nothing could reach the device
  EXPECT_EQ(counter(c, "rig_safe_stop_ticks"), 0);
  // Every tick up to the failure had its telemetry.
  EXPECT_EQ(counter(c, "rig_stale_ticks"), 0);
  // The device, still powered, trips its watchdog watchdog_timeout_s after the last frame it
  // got, at its next 1-ms sample: failsafe, ESC at minimum.
  const auto end_ns = std::llround(f.emu().trace().back().t_s * 1e9);
  f.emu().advance(end_ns + 200'000'000);
  const auto& trace = f.emu().trace();
  const auto trip = std::find_if(trace.begin(), trace.end(), [](const EmulatorSample& x) {
    return x.device_state == DUAV_DEVICE_FAILSAFE;
  });
  ASSERT_NE(trip, trace.end());
  const auto last_rx_us = std::llround(trip->last_rx_s * 1e6);
  EXPECT_EQ(std::llround(trip->t_s * 1e3), (last_rx_us + 100'000) / 1000 + 1);
  EXPECT_EQ(trip->device_pwm_us, 1000);
}

TEST(RigExperiment, NoTelemetryForMaxStaleTicksIsALostLinkFlownDownFromTheFloor) {
  // The firmware stops for 0.5 s, 0.5 s after the handshake (0.3 s into the flight, after the
  // 0.2-s arming): no reply to any command that reaches it meanwhile.
  EmulatorParams ep;
  ep.faults.stall_at_s = 0.5;
  ep.faults.stall_duration_s = 0.5;
  VirtualFlight f(ep);
  RecordingSink sink;
  fly(f, sink);
  EXPECT_NE(sink.summary.outcome.find("lost link: no telemetry for 21 ticks"), std::string::npos)
      << sink.summary.outcome;
  const std::vector<TickRecord> running = sink.running();
  ASSERT_GT(running.size(), 21u);
  // The run ends on the (max_stale_ticks + 1)-th stale tick in a row, which the descent records
  // as its first tick (an aborting tick's command is never sent): the last 20 running ticks and
  // that one are stale, the one before them fresh.
  for (std::size_t i = running.size() - 20; i < running.size(); ++i) {
    EXPECT_EQ(running[i].meas.status, SampleStatus::kStale) << running[i].tick;
  }
  EXPECT_EQ(running[running.size() - 21].meas.status, SampleStatus::kOk);
  const TickRecord& aborting = sink.records[running.size()];
  EXPECT_EQ(aborting.tick, running.back().tick + 1);
  EXPECT_EQ(aborting.meas.status, SampleStatus::kStale);
  // ... and the last fresh one came before the stall began (0.5 s after the HELLO's last byte,
  // 0.5 s + 0.16 ms on the virtual clock; the flight started after the handshake and arming).
  EXPECT_LT(running[running.size() - 21].meas.t_s, 0.5);
  // The descent starts at the floor (hover 1597.94 - 300 us), not at the last command: the
  // commands may not arrive, and the device's watchdog covers the rest.
  EXPECT_NE(aborting.phase, RunPhase::kRunning);
  EXPECT_NEAR(aborting.command.pwm_us, 1597.94 - 300.0, 0.01);
  // When the firmware resumed, its watchdog (0.1 s) had expired: failsafe, ESC at minimum.
  EXPECT_EQ(f.emu().stats().watchdog_trips, 1);
  EXPECT_EQ(f.emu().trace().back().device_pwm_us, 1000);
}

TEST(RigExperiment, AReadingOutsideTheRangeOrAJumpIsCaughtAtOnce) {
  // 0.5 s after the handshake the laser reads far: past its range's end (saturated at 1000 mm)
  // or 100 mm farther than the vehicle on the ground, a jump no motion makes in a tick (500
  // mm/s x 0.01 s + 2 mm). Either is caught at the first such reading.
  for (const auto& [offset_mm, fault] : std::vector<std::pair<double, std::string>>{
           {2000.0, "outside the sensor's range"}, {100.0, "a jump from 0.390625 to 100"}}) {
    EmulatorParams ep;
    ep.faults.laser_offset_at_s = 0.5;
    ep.faults.laser_offset_mm = offset_mm;
    VirtualFlight f(ep);
    RecordingSink sink;
    fly(f, sink);
    EXPECT_NE(sink.summary.outcome.find(fault), std::string::npos) << sink.summary.outcome;
    const std::vector<TickRecord> running = sink.running();
    ASSERT_GT(running.size(), 2u);
    // Every running tick read the truth (the ground: code 0); the next one read the offset,
    // ended the run, and is the descent's first record (its command was never sent).
    for (const TickRecord& r : running) {
      EXPECT_DOUBLE_EQ(r.meas.z_mm, 0.390625) << offset_mm << " " << r.tick;
    }
    const TickRecord& aborting = sink.records.at(running.size());
    EXPECT_EQ(aborting.tick, running.back().tick + 1);
    EXPECT_GT(aborting.meas.z_mm, 90.0) << offset_mm;
    // A blind descent (at the floor, to landing.max_duration_s: 2 s here), then DISARM.
    EXPECT_EQ(counter(sink.summary.counters, "landing_touchdown"), 0) << offset_mm;
    EXPECT_EQ(counter(sink.summary.counters, "landing_ticks"), 200) << offset_mm;
    EXPECT_EQ(f.emu().device().state, DUAV_DEVICE_DISARMED) << offset_mm;
  }
}

TEST(RigExperiment, AFrozenReadingUnderThrustIsCaughtAtTheTickEquationOneGives) {
  // Full climb (1900 us) from the start; the laser freezes 2 s after the handshake, ~12 mm up.
  // The frozen check (docs/rig.md): a stretch of readings within 2 mm of where it began, under a
  // mean command whose eq. (1) acceleration less 1 mm/s^2 unmodelled is
  // a = 0.024674 x (1900 - 1597.94) - 1 = 6.453 mm/s^2, ends the run once a T^2 / 8 > 4 mm:
  // T > sqrt(32 / 6.453) = 2.227 s, i.e. at the stretch's 223rd tick after it began.
  EmulatorParams ep = quick_esc();
  ep.faults.stuck_sensor_at_s = 2.0;
  VirtualFlight f(ep);
  ExperimentOptions o = rig_run_options();
  o.landing.max_duration_s = 15.0;    // blind: at the floor until the timeout, then DISARM
  FixedController controller(320.0);  // 1900 us
  const WaypointReference ref({{0.0, 0.0}, {o.duration_s, 0.0}});
  Experiment exp(f.rig(), controller, ref, CommandChain(ActuatorLimits{}), VelocityEstimator({}),
                 o);
  RecordingSink sink;
  exp.add_sink(&sink);
  exp.run(RunInfo{});
  EXPECT_NE(sink.summary.outcome.find("frozen within 2 mm"), std::string::npos)
      << sink.summary.outcome;
  const std::vector<TickRecord> running = sink.running();
  const TickRecord& aborting = sink.records.at(running.size());
  // Where the last stretch began, by the rule: a reading more than 2 mm from the stretch's
  // first one (or on the ground) begins a new one.
  std::size_t anchor = 0;
  for (std::size_t i = 1; i < running.size(); ++i) {
    if (running[i].meas.z_mm <= 5.0 ||
        std::fabs(running[i].meas.z_mm - running[anchor].meas.z_mm) > 2.0) {
      anchor = i;
    }
  }
  EXPECT_GT(running[anchor].meas.z_mm, 5.0);  // off the ground
  EXPECT_EQ(aborting.tick - running[anchor].tick, 223);
  EXPECT_DOUBLE_EQ(aborting.meas.z_mm, running.back().meas.z_mm);  // still frozen
  // The blind descent flies the floor to the timeout (1500 ticks), and the vehicle is on the
  // ground when the device disarms.
  EXPECT_EQ(counter(sink.summary.counters, "landing_touchdown"), 0);
  EXPECT_EQ(counter(sink.summary.counters, "landing_ticks"), 1500);
  EXPECT_EQ(f.emu().device().state, DUAV_DEVICE_DISARMED);
  EXPECT_LE(f.emu().last_sample().z_true_mm, 0.5);
}

TEST(RigExperiment, AnEscThatIgnoresItsCommandsTripsTheTrackingLimitAtOnce) {
  // The ESC keeps its output (1900 us) from 1 s after the handshake on; the reference stays at
  // the ground, so the climb trips safety.max_tracking_error_mm (15 mm) at the first reading
  // above it. The descent's commands reach the device but not the motor: no software can land
  // such a vehicle; the host disarms at the descent's timeout and says so.
  EmulatorParams ep = quick_esc();
  ep.faults.esc_ignore_at_s = 1.0;
  VirtualFlight f(ep);
  ExperimentOptions o = rig_run_options();
  o.safety.max_tracking_error_mm = 15.0;
  FixedController controller(320.0);  // 1900 us
  const WaypointReference ref({{0.0, 0.0}, {o.duration_s, 0.0}});
  Experiment exp(f.rig(), controller, ref, CommandChain(ActuatorLimits{}), VelocityEstimator({}),
                 o);
  RecordingSink sink;
  exp.add_sink(&sink);
  exp.run(RunInfo{});
  EXPECT_NE(sink.summary.outcome.find("tracking error"), std::string::npos) << sink.summary.outcome;
  const std::vector<TickRecord> running = sink.running();
  for (const TickRecord& r : running) EXPECT_LE(r.meas.z_mm, 15.0) << r.tick;
  EXPECT_GT(sink.records.at(running.size()).meas.z_mm, 15.0);
  // The ESC held 1900 us from the fault to the end, whatever the device's pulse said.
  const auto& trace = f.emu().trace();
  EXPECT_EQ(trace.back().device_pwm_us, 1000);
  EXPECT_EQ(trace.back().device_state, DUAV_DEVICE_DISARMED);
  EXPECT_DOUBLE_EQ(trace.back().esc_pwm_us, 1900.0);
  EXPECT_EQ(counter(sink.summary.counters, "landing_ticks"), 200);  // the 2-s timeout
}

// --------------------------------------------------------------------------------------------
// The serial path in real time: RigProcess through a real pseudo-terminal to the emulated
// Arduino running in a thread (PtyEmulator, as duav_emulator runs it). What only real time can
// show stays here: the spin wait's CPU time, a silent port, a device of another protocol
// version. The rig integration tests (tests/integration/rig) fly duav_run against
// duav_emulator the same way.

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

/// rig_params() with a watchdog a machine busy compiling cannot trip: such a machine can hold a
/// thread off the CPU for 100 ms.
RigParams realtime_rig_params(const std::string& device) {
  RigParams p = rig_params(device);
  p.watchdog_timeout_s = 0.5;
  return p;
}

double thread_cpu_s() {
  timespec ts{};
  clock_gettime(CLOCK_THREAD_CPUTIME_ID, &ts);
  return static_cast<double>(ts.tv_sec) + static_cast<double>(ts.tv_nsec) * 1e-9;
}

TEST(RigProcessOverAPty, FliesAndSpinsOnTheCpu) {
  EmulatorParams ep;
  ep.esc_arming_s = 0.1;
  EmulatorThread emu(ep);
  RigParams p = realtime_rig_params(emu.device());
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

}  // namespace
}  // namespace duav
