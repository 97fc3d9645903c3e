// The emulated Arduino flies the rig effects of the config's plant (docs/model.md, "Rig
// effects"), in virtual time: EmulatedRig built as duav_emulator builds it (make_plant of the
// config's plant:, disturbance: and integrator:), its true state against the simulation of the
// same config under the ESC output it recorded, its load cell against the closed form
// T = m G(z) (1 + A(p_m) / g) with p_m the motor lag's exact step response, and drag's terminal
// velocity.

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <memory>
#include <string>
#include <vector>

#include "duav/config.hpp"
#include "duav/plant.hpp"
#include "duav/protocol.h"
#include "duav/rig.hpp"
#include "duav/rig_emulator.hpp"

namespace duav {
namespace {

constexpr std::int64_t kMs = 1'000'000;
constexpr double kG = kStandardGravity_mm_s2;

RigCalibration calibration() {
  return RigCalibration(AdcParams{}, LaserParams{}, LoadCellParams{});  // Table 5
}

/// A host in virtual time that arms the device and then holds each PWM of a profile, one
/// SET_PWM every 50 ms (which also feeds the device's watchdog). Replies are read and dropped.
class Host {
 public:
  explicit Host(const ExperimentConfig& config) {
    EmulatorParams params;
    params.esc_arming_s = 0.0;  // the ESC follows from the first idle pulse
    // As duav_emulator builds it (apps/duav_emulator.cpp).
    rig_ = std::make_unique<EmulatedRig>(
        params, calibration(), config.plant,
        make_plant(config.plant, Disturbance(config.disturbance), config.integrator),
        config.initial, 0);
    rig_->set_tracing(true);
    duav_message_t arm{};
    arm.type = DUAV_MSG_ARM;
    arm.body.arm = {1000, 0, 1000, 2000};
    send(arm);
  }

  /// Commands pwm_us from now for duration_s.
  void hold(std::uint16_t pwm_us, double duration_s) {
    const std::int64_t end = now_ + std::llround(duration_s * 1e9);
    while (now_ < end) {
      duav_message_t m{};
      m.type = DUAV_MSG_SET_PWM;
      m.body.set_pwm.pwm_us = pwm_us;
      send(m);
      now_ = std::min(end, now_ + 50 * kMs);
      rig_->advance(now_);
      rig_->take_output(now_);
    }
  }

  const std::vector<EmulatorSample>& trace() const { return rig_->trace(); }

 private:
  void send(duav_message_t msg) {
    msg.seq = seq_++;
    std::uint8_t frame[DUAV_MAX_FRAME_SIZE];
    const std::uint8_t n = duav_encode_frame(&msg, frame, sizeof frame);
    rig_->receive_from_host(frame, n, now_);
  }
  std::unique_ptr<EmulatedRig> rig_;
  std::int64_t now_ = 0;
  std::uint16_t seq_ = 0;
};

/// The true state of `plant` driven as the emulator drove its own: from config.initial at t = 0,
/// each 1-ms piece ending at a trace row under that row's ESC output (zero-order hold).
std::vector<PlantState> simulate(const ExperimentConfig& config,
                                 const std::vector<EmulatorSample>& trace) {
  auto plant = make_plant(config.plant, Disturbance(config.disturbance), config.integrator);
  PlantState initial = config.initial;
  initial.t_s = 0.0;
  plant->reset(initial);
  std::vector<PlantState> out;
  for (const EmulatorSample& s : trace) {
    plant->advance_to(s.t_s, s.esc_pwm_us);
    out.push_back(plant->state());
  }
  return out;
}

TEST(EmulatorEffects, TrueStateIsTheSimulationOfTheSameConfigWithEveryEffectOn) {
  // Quadratic thrust, motor lag, drag and ground effect on the paper's plant (its friction, its
  // stops, eq. (29)'s disturbance, CVODE), flown open loop: lift-off at full throttle, a climb,
  // near-hover, a descent. The emulator's plant is the config's: its trace equals the
  // simulation of the same config under the ESC output it recorded, to 1e-9 mm (the same
  // integrator on the same pieces; only the order of the calls differs).
  const char* yaml =
      "controller: {type: pid}\n"
      "plant:\n"
      "  effects:\n"
      "    thrust_map: {model: quadratic, curvature_mm_s2_per_us2: 2.0e-5}\n"
      "    motor_lag: {time_constant_s: 0.05}\n"
      "    drag: {linear_per_s: 0.05, quadratic_per_mm: 1.0e-4}\n"
      "    ground_effect: {rotor_height_at_z0_mm: 3000}\n"
      "disturbance:\n"
      "  - {type: sine, amplitude_mm_s2: 0.5, frequency_rad_s: 1.0, phase_rad: 0.0}\n";
  const ExperimentConfig config = parse_config(yaml, "effects.yaml", {});
  ASSERT_TRUE(config.plant.effects.any());
  Host host(config);
  host.hold(1000, 0.3);
  host.hold(2000, 2.0);
  host.hold(1700, 1.0);
  host.hold(1560, 1.0);
  const std::vector<EmulatorSample>& trace = host.trace();
  ASSERT_EQ(trace.size(), 4300u);  // one ADC sample per ms
  const std::vector<PlantState> sim = simulate(config, trace);
  double worst_z = 0.0, worst_v = 0.0;
  for (std::size_t k = 0; k < trace.size(); ++k) {
    worst_z = std::max(worst_z, std::abs(trace[k].z_true_mm - sim[k].z_mm));
    worst_v = std::max(worst_v, std::abs(trace[k].zdot_true_mm_s - sim[k].zdot_mm_s));
  }
  EXPECT_LT(worst_z, 1e-9);
  EXPECT_LT(worst_v, 1e-9);

  // The effects move this flight: eq. (1) alone under the same ESC output ends elsewhere, by far
  // more than the tolerance above.
  ExperimentConfig linear = config;
  linear.plant.effects = RigEffects{};
  const std::vector<PlantState> eq1 = simulate(linear, trace);
  EXPECT_GT(trace.back().z_true_mm, 20.0);  // it flew
  EXPECT_GT(std::abs(trace.back().z_true_mm - eq1.back().z_mm), 1.0);

  // The load cell's thrust on the flight: m G(z) (1 + A(p_m) / g) by hand, with the quadratic
  // map A = c + b x + a_2 x^2 (x = p_m - 1580) at the motor lag's output p_m and the
  // Cheeseman-Bennett G = 1 / (1 - (R / 4h)^2), h = z + 3000 mm, R = 205 mm (Table 5).
  const PlantParams& p = config.plant;
  for (std::size_t k = 0; k < trace.size(); k += 97) {
    const double x = sim[k].applied_pwm_us - 1580.0, z = sim[k].z_mm;
    const double A = p.c_mm_s2 + p.b_mm_s2_per_us * x + 2.0e-5 * x * x;
    const double r = 205.0 / (4.0 * (z + 3000.0));
    const double T = 2.39 / (1.0 - r * r) * (1.0 + A / kG);
    EXPECT_NEAR(load_cell_thrust_kgf(p, sim[k].applied_pwm_us, z), T, 1e-12) << k;
    EXPECT_EQ(trace[k].load_adc, calibration().load_code(T)) << k;
  }
}

TEST(EmulatorEffects, LoadCellReadsTheTableThroughTheMotorLagAndTheGroundEffect) {
  // A load-cell table with the authority of a real fan (0.4-5 kgf over the ESC range, the
  // vehicle weighs 2.39 kgf), a 50-ms motor lag and a strong ground effect (rotor 300 mm above
  // the ground at z = 0: G(0) = 1.030, three ADC codes at 2 kgf). On the ground, a lift-off to
  // the top stop and back: every ADC sample's load code is that of G(z) T(p_m) by hand, with
  // T the table interpolated linearly and p_m the exact response of T_m p_m' = u - p_m to the
  // ESC output held over each 1-ms sample, from p_m(0) = initial.pwm_us = 1580 us.
  const char* yaml =
      "controller: {type: pid}\n"
      "plant:\n"
      "  effects:\n"
      "    thrust_map:\n"
      "      model: table\n"
      "      pwm_us: [1000, 1300, 1600, 2000]\n"
      "      thrust_kgf: [0.4, 1.6, 3.2, 5.0]\n"
      "    motor_lag: {time_constant_s: 0.05}\n"
      "    ground_effect: {rotor_height_at_z0_mm: 300}\n";
  const ExperimentConfig config = parse_config(yaml, "table.yaml", {});
  Host host(config);
  host.hold(1000, 0.3);
  host.hold(1400, 0.3);  // T(1400) G(0) = 2.197 kgf: below the weight, it stays down
  host.hold(1700, 0.6);  // 3.65 kgf: up to the top stop
  host.hold(1450, 0.5);
  const std::vector<EmulatorSample>& trace = host.trace();
  const std::vector<double> pwm = {1000, 1300, 1600, 2000}, kgf = {0.4, 1.6, 3.2, 5.0};
  auto table = [&](double u) {
    std::size_t i = 1;
    while (i + 1 < pwm.size() && u > pwm[i]) ++i;
    return kgf[i - 1] + (kgf[i] - kgf[i - 1]) * (u - pwm[i - 1]) / (pwm[i] - pwm[i - 1]);
  };
  double pm = 1580.0, t = 0.0, lag_gap = 0.0, ge_kgf = 0.0, top = 0.0;
  int checked = 0;
  for (const EmulatorSample& s : trace) {
    const double u = s.esc_pwm_us;
    pm = u + (pm - u) * std::exp(-(s.t_s - t) / 0.05);
    t = s.t_s;
    const double r = 205.0 / (4.0 * (s.z_true_mm + 300.0));
    const double G = 1.0 / (1.0 - r * r);
    ASSERT_TRUE(s.esc_armed);
    ASSERT_EQ(s.load_adc, calibration().load_code(G * table(pm))) << "t = " << s.t_s;
    lag_gap = std::max(lag_gap, std::abs(table(u) - table(pm)));
    ge_kgf = std::max(ge_kgf, (G - 1.0) * table(pm));
    top = std::max(top, s.z_true_mm);
    ++checked;
  }
  EXPECT_EQ(checked, 1700);
  // What the codes resolve (0.0195 kgf each): the lag and the ground effect each move the
  // reading by several codes, and the vehicle flew through the range of G.
  EXPECT_GT(lag_gap, 1.0);
  EXPECT_GT(ge_kgf, 0.05);
  EXPECT_DOUBLE_EQ(top, 1000.0);
}

TEST(EmulatorEffects, DragGivesTheTerminalVelocity) {
  // Falling from 900 mm under a constant command whose net thrust a_0 = b (1300 - 1580) + c is
  // negative, against D(v) = k_1 v + k_2 v |v| (no friction): the emulated vehicle reaches
  // v = -w, w = (-k_1 + sqrt(k_1^2 - 4 k_2 a_0)) / (2 k_2), in the air (20 s: 17 of the time
  // constants 1 / (k_1 + 2 k_2 w) = 1.2 s).
  const char* yaml =
      "controller: {type: pid}\n"
      "plant:\n"
      "  friction_force_N: 0\n"
      "  initial: {z_mm: 900}\n"
      "  effects:\n"
      "    drag: {linear_per_s: 0.5, quadratic_per_mm: 0.01}\n"
      "disturbance: []\n";
  const ExperimentConfig config = parse_config(yaml, "drag.yaml", {});
  Host host(config);
  host.hold(1000, 0.01);  // the ESC arms on an idle pulse first
  host.hold(1300, 20.0);
  const PlantParams& p = config.plant;
  const double a0 = p.b_mm_s2_per_us * (1300.0 - 1580.0) + p.c_mm_s2, k1 = 0.5, k2 = 0.01;
  const double w = (-k1 + std::sqrt(k1 * k1 - 4.0 * k2 * a0)) / (2.0 * k2);
  const EmulatorSample& s = host.trace().back();
  EXPECT_NEAR(s.zdot_true_mm_s, -w, 1e-6 * w);
  EXPECT_GT(w, 10.0);
  EXPECT_GT(s.z_true_mm, 500.0);  // still falling, far from the ground
}

}  // namespace
}  // namespace duav
