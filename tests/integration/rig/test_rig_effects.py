"""duav_emulator flies the rig effects of the config's plant (docs/model.md, "Rig effects"): one
short hop with every effect on (rigtest.EFFECTS) through the pty against the simulation of the
same config, and a bad plant.effects section refused as duav_run refuses it. The effects
themselves are checked against closed forms in virtual time (tests/unit/
test_emulator_effects.cpp)."""
from __future__ import annotations

import pytest

from conftest import CONFIGS, run_duav
from rigtest import (EFFECTS, HOP, assert_flies_the_effects, assert_refuses_like_duav_run,
                     assert_rmse_close)
from test_rig import RMSE_ABS_TOL_MM, RMSE_REL_TOL


def test_flight_with_every_effect_matches_simulation(duav_run, emulator, tmp_path):
    sets = EFFECTS + HOP
    emu = emulator(sets=sets)
    hw = run_duav(duav_run, tmp_path / "hw", "--hw", emu.device, sets=sets)
    trace = emu.stop()
    assert hw.returncode == 0, hw.stderr
    sim = run_duav(duav_run, tmp_path / "sim", sets=sets)
    eq1 = run_duav(duav_run, tmp_path / "eq1", sets=HOP)
    late_p99_us = hw.counters["rig_tick_late_p99_us"]
    if late_p99_us > 5 * 10000:  # as test_rig.test_flight_matches_simulation
        pytest.skip(f"no real time on this machine: tick lateness p99 {late_p99_us} us")
    # The same tolerance as test_rig.test_flight_matches_simulation, for the same reasons.
    rmse_hw, rmse_sim = assert_rmse_close(hw, sim, RMSE_REL_TOL, RMSE_ABS_TOL_MM)
    print(f"RMSE with every effect: emulator {rmse_hw:.3f} mm, simulation {rmse_sim:.3f} mm")
    # The damped F-SMFC keeps its RMSE under the effects; where it holds shows them.
    hold = assert_flies_the_effects(hw, sim, eq1)
    print("mean command in the hold: emulator %.1f us, simulation %.1f us, eq. (1) alone "
          "simulated %.1f us" % hold)
    assert max(r["z_true_mm"] for r in trace) > 30.0


def test_bad_effects_section_exits_2_naming_key_and_line(duav_run, emulator_exe, tmp_path):
    # An unknown effect, refused by duav_emulator with duav_run's own message.
    assert_refuses_like_duav_run(emulator_exe, duav_run, CONFIGS / "hw_fsmfc.yaml", tmp_path,
                                 "  effects:\n    motor_lga: {time_constant_s: 0.05}\n",
                                 "plant.effects.motor_lga")
