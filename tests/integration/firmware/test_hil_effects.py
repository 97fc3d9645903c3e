"""duav_hil flies the rig effects of the config's plant (docs/model.md, "Rig effects"): a short
hop with every effect on (rigtest.EFFECTS) through the firmware in simavr, against the
simulation of the same config, with the harness's load cell against the closed form of the
thrust; and a bad plant.effects section refused as duav_run refuses it."""
from __future__ import annotations

import math

from conftest import CONFIG, run_duav
from rigtest import (EFFECTS, HOP, assert_flies_the_effects, assert_refuses_like_duav_run,
                     assert_rmse_close)
from test_hil import RMSE_ABS_TOL_MM, RMSE_REL_TOL

G_MM_S2 = 9806.65
MASS_KG = 2.39  # hw_fsmfc.yaml's plant
B, C, A2 = 0.024674, -0.442705, 2.0e-5  # eq. (1)'s b, c and EFFECTS' curvature
MOTOR_LAG_S = 0.1
R_MM, H0_MM = 205.0, 3000.0  # ground effect: Table 5's duct radius, EFFECTS' rotor height


def load_pin_volts(pwm_us: float, z_mm: float) -> float:
    """The load cell's ADC pin under the thrust m G(z) (1 + A(p)/g), by hand: the quadratic map
    A = c + b x + a_2 x^2 (x = p - 1580 us), Cheeseman-Bennett G = 1 / (1 - (R / 4h)^2),
    h = z + h_0, through hw_fsmfc.yaml's load cell (2 kgf/V) and its 1:2 divider."""
    x = pwm_us - 1580.0
    a = C + B * x + A2 * x * x
    g = 1.0 / (1.0 - (R_MM / (4.0 * (z_mm + H0_MM))) ** 2)
    return MASS_KG * g * (1.0 + a / G_MM_S2) / 2.0 * 0.5


def test_flight_with_every_effect_matches_simulation(duav_run, hil, tmp_path):
    sets = EFFECTS + HOP
    board = hil(sets=sets)
    hw = run_duav(duav_run, tmp_path / "hw", "--hw", board.device, sets=sets)
    trace = board.stop()
    sim = run_duav(duav_run, tmp_path / "sim", sets=sets)
    eq1 = run_duav(duav_run, tmp_path / "eq1", sets=HOP)
    # The same tolerance as test_hil.test_flight_matches_simulation, for the same reasons.
    rmse_hw, rmse_sim = assert_rmse_close(hw, sim, RMSE_REL_TOL, RMSE_ABS_TOL_MM)
    print(f"RMSE with every effect: firmware in simavr {rmse_hw:.3f} mm, simulation "
          f"{rmse_sim:.3f} mm")
    # The damped F-SMFC keeps its RMSE under the effects; where it holds shows them.
    hold = assert_flies_the_effects(hw, sim, eq1)
    print("mean command in the hold: firmware in simavr %.1f us, simulation %.1f us, eq. (1) "
          "alone simulated %.1f us" % hold)
    assert max(r["z_mm"] for r in trace) > 30.0

    # The load cell on every armed plant step: the closed form at the motor lag's output p_m,
    # T_m p_m' = u - p_m solved exactly over each 1-ms step under the ESC output held over it
    # (the harness advances the plant to the row's time under the previous row's ESC output),
    # from initial.pwm_us = 1580 us at t = 0. Printed to 1e-5 V.
    pm, t, u = 1580.0, 0.0, 1000.0
    worst, lag_moves = 0.0, 0.0
    for r in trace:
        pm = u + (pm - u) * math.exp(-(r["t_s"] - t) / MOTOR_LAG_S)
        if r["esc_armed"]:
            worst = max(worst, abs(r["load_v"] - load_pin_volts(pm, r["z_mm"])))
            lag_moves = max(lag_moves, abs(load_pin_volts(u, r["z_mm"]) -
                                           load_pin_volts(pm, r["z_mm"])))
        t, u = r["t_s"], r["esc_us"]
    print(f"load cell: worst {worst * 1e6:.1f} uV from the closed form; the motor lag moves it "
          f"by up to {lag_moves * 1e6:.0f} uV")
    assert worst <= 1.1e-5
    assert lag_moves > 1e-4  # ten times the resolution: a load cell ignoring the lag would fail


def test_bad_effects_section_exits_2_naming_key_and_line(duav_run, duav_hil_exe, tmp_path):
    # A negative motor time constant, refused by duav_hil with duav_run's own message.
    assert_refuses_like_duav_run(duav_hil_exe, duav_run, CONFIG, tmp_path,
                                 "  effects:\n    motor_lag:\n      time_constant_s: -0.05\n",
                                 "plant.effects.motor_lag.time_constant_s")
