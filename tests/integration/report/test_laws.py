"""The numpy side of the figures (duav.plot.laws, the report's scenario numbers) against hand
computation and against what the C++ controllers logged tick by tick: a surface or schedule in a
figure is the law duav flies."""
from __future__ import annotations

import json
import math

import numpy as np
import pytest

from conftest import CONFIGS, run, sets
from duav.plot import laws
from duav.plot.figures import controller_error, running_rms
from duav.plot.runs import load_run
from reproduction import report

PAPER = laws.fsmfc_from_config({})  # Table 3 with delta_M of docs/controllers.md


@pytest.mark.parametrize("e, k2, delta2", [
    (0.0, 12.65, 0.003),            # left shoulder of L
    (2.0, 12.65, 0.003),
    # |e| = 6: mu_k = (8-6)/5 = 0.4, (6-5)/5 = 0.2, 0; mu_delta = (10-6)/7 = 4/7, (6-4)/6 = 1/3, 0
    (6.0, (0.4 * 12.65 + 0.2 * 12.92) / 0.6, (4 / 7 * 0.003 + 1 / 3 * 0.0035) / (4 / 7 + 1 / 3)),
    # |e| = 15: mu_k = 0, (20-15)/10 = 0.5, (15-14)/6; mu_delta = 0, (16-15)/6, (15-14)/6
    (15.0, (0.5 * 12.92 + 1 / 6 * 13.15) / (0.5 + 1 / 6), (0.0035 + 0.004) / 2),
    (20.0, 13.15, 0.004),           # right shoulder of H from its peak on
    (60.0, 13.15, 0.004),           # beyond the last breakpoint
    (-6.0, (0.4 * 12.65 + 0.2 * 12.92) / 0.6, (4 / 7 * 0.003 + 1 / 3 * 0.0035) / (4 / 7 + 1 / 3)),
])
def test_schedule_at_hand_computed_errors(e, k2, delta2):
    got_k2, got_delta2 = PAPER.gains(np.array([e]))
    assert got_k2[0] == pytest.approx(k2, rel=1e-12)
    assert got_delta2[0] == pytest.approx(delta2, rel=1e-12)


def test_worked_values_of_docs_controllers_md():
    k2, delta2 = PAPER.gains(np.array([6.0, 15.0]))
    assert k2 == pytest.approx([12.74, 12.9775], rel=1e-12)
    assert delta2 == pytest.approx([121 / 38 * 1e-3, 0.00375], rel=1e-12)


def test_without_shoulders_no_rule_fires_at_zero():
    s = laws.Sugeno(((0, 3, 8), (5, 10, 20), (14, 20, 50)), (12.65, 12.92, 13.15), shoulders=False)
    assert math.isnan(s.evaluate(np.array([0.0]))[0])
    assert math.isnan(s.evaluate(np.array([50.0]))[0])
    assert s.evaluate(np.array([3.0]))[0] == pytest.approx(12.65)


@pytest.fixture(scope="module")
def step_runs(duav_run, tmp_path_factory):
    """F-SMFC on a 40-mm step without the prefilter, every tick logged: errors from 0 to 40 mm
    sweep every rule of the scheduler."""
    base = tmp_path_factory.mktemp("step")
    out = {}
    for name, extra in (("paper", []), ("direct", ["controller.fsmfc.mapping=direct"]),
                        ("signed", ["controller.fsmfc.fuzzy_input=error"]),
                        ("damped", ["controller.fsmfc.surface=damped"]),
                        ("damped_critical", ["controller.fsmfc.surface=damped",
                                             "controller.fsmfc.tolerated_lag_s=0"]),
                        ("derivative", ["controller.fsmfc.surface=derivative"])):
        folder = base / name
        r = run([duav_run, "--config", CONFIGS[2], "--output", folder, "--duration", "3",
                 "--quiet", *sets("reference.type=step", "reference.height_mm=40",
                                  "reference.t_step_s=0.5", "reference.end_s=3",
                                  "plant.lag.placement=none", "telemetry.rate_hz=0",
                                  "output.csv_decimation=1", *extra)])
        assert r.returncode == 0, r.stderr
        out[name] = load_run(folder, prefer="csv")
    return out


@pytest.mark.parametrize("name", ["paper", "direct", "signed", "damped", "damped_critical",
                                  "derivative"])
def test_fsmfc_law_reproduces_the_logged_commands(step_runs, name):
    r = step_runs[name]
    law = laws.fsmfc_from_config(r.config)
    e, edot = controller_error(r)
    assert np.abs(e).max() > 35.0  # every rule was exercised
    k2, delta2 = law.gains(e)
    np.testing.assert_allclose(k2, r["k"], rtol=1e-13)
    np.testing.assert_allclose(delta2, r["delta"], rtol=1e-13)
    tau = law.command(e, edot, r["integral"], r["zdot_estimate_mm_s"], r["zddot_cmd_mm_s2"])
    np.testing.assert_allclose(tau, r["tau_u_requested_us"], rtol=1e-10, atol=1e-9)
    if law.surface == "damped":  # docs/controllers.md, "Readings of the F-SMFC surface"
        sigma = edot + law.damping_lambda(r["k"]) * e + r["k"] * r["integral"]
    elif law.surface == "derivative":  # eq. (17)
        sigma = edot + r["k"] * e
    else:
        sigma = edot + r["k"] * r["integral"]  # eq. (16), the phase portrait's surface
    np.testing.assert_allclose(sigma, r["sigma"], rtol=1e-12, atol=1e-9)


def test_signed_input_schedules_negative_errors_on_the_low_shoulder(step_runs):
    r = step_runs["signed"]
    below = r["control_error_mm"] < -5.0  # the vehicle below the step
    assert below.any()
    assert np.all(r["k"][below] == 12.65)


@pytest.fixture(scope="module")
def every_tick(duav_run, tmp_path_factory):
    """SMC and F-SMFC for 35 s, every tick logged, behind the prefilter (the alternative
    reading of the 1/(s+1), said explicitly: the committed configs have none), so that the
    tracked reference differs from z_d."""
    base = tmp_path_factory.mktemp("ticks")
    out = {}
    for c, cfg in zip(("smc", "fsmfc"), CONFIGS[1:]):
        r = run([duav_run, "--config", cfg, "--output", base / c, "--duration", "35", "--quiet",
                 *sets("telemetry.rate_hz=0", "output.csv_decimation=1",
                       "plant.lag.placement=reference")])
        assert r.returncode == 0, r.stderr
        out[c] = load_run(base / c, prefer="csv")
    return out


def test_smc_phase_portrait_coordinates_are_those_of_eq5(every_tick):
    r = every_tick["smc"]
    e, edot = controller_error(r)
    np.testing.assert_allclose(edot + laws.smc_k1_from_config(r.config) * e, r["sigma"],
                               rtol=1e-12, atol=1e-12)


def test_running_rms_ends_at_the_summary_rmse(every_tick):
    for r in every_tick.values():
        # Every tick logged: the running RMS of the figure is Table 4's RMSE at its end.
        assert len(r["t_s"]) == r.summary["metrics"]["samples"] == 35000
        assert running_rms(r["error_mm"])[-1] == pytest.approx(r.summary["metrics"]["rmse_mm"],
                                                           rel=1e-12)


def test_prefilter_matches_the_logged_tracked_reference(every_tick):
    r = every_tick["fsmfc"]
    assert np.abs(r["z_cmd_mm"] - r["z_d_mm"]).max() > 9.0  # the filter is on: 10 mm behind
    np.testing.assert_allclose(laws.prefilter_response(r["t_s"], r["z_d_mm"], 1.0),
                               r["z_cmd_mm"], rtol=0, atol=1e-9)


def test_prefilter_on_a_ramp_and_after_its_corner():
    t = np.arange(0, 35001) * 1e-3
    x = laws.prefilter_response(t, np.where(t < 30, 10 * t, 300.0), 1.0)
    # A ramp of 10 mm/s through 1/(s+1) from rest: lag 10 (1 - exp(-t)); after the corner the
    # lag decays as exp(-(t - 30)).
    assert x[29000] == pytest.approx(290 - 10 * (1 - math.exp(-29)), abs=1e-9)
    assert x[31000] == pytest.approx(300 - 10 * (1 - math.exp(-30)) * math.exp(-1), abs=1e-9)


def _prefilter_rmse_continuous() -> float:
    """The 1/(s+1) lag behind eq. (31) in closed form: on a segment of slope v the lag obeys
    e' = v - e, e(s) = v + (e0 - v) exp(-s), and int e^2 over the segment is elementary."""
    corners = [(0, 0), (30, 300), (60, 300), (90, 600), (130, 600), (160, 400), (190, 400),
               (220, 200), (250, 200), (280, 0)]
    e0, total = 0.0, 0.0
    for (t0, z0), (t1, z1) in zip(corners, corners[1:]):
        v, length = (z1 - z0) / (t1 - t0), t1 - t0
        a, b = v, e0 - v
        total += (a * a * length + 2 * a * b * (1 - math.exp(-length))
                  + b * b * (1 - math.exp(-2 * length)) / 2)
        e0 = a + b * math.exp(-length)
    return math.sqrt(total / 280.0)


def test_scenario_numbers_against_closed_forms():
    n = report.scenario_numbers()
    # RMS of eq. (31): int z_d^2 dt = 41.1e6 mm^2 s over 280 s, segment by segment.
    assert n["rms_z_d_mm"] == pytest.approx(math.sqrt(41.1e6 / 280.0), abs=0.02)
    assert n["prefilter_rmse_mm"] == pytest.approx(_prefilter_rmse_continuous(), rel=1e-3)
    # Full PWM (2000 us) against static friction: (b 420 + c) m / 1000.
    assert n["liftoff_friction_N"] == pytest.approx((0.024674 * 420 - 0.442705) * 2.39e-3,
                                                    rel=1e-12)
    assert n["liftoff_friction_N"] == pytest.approx(0.02371, abs=1e-5)


def test_liftoff_threshold_is_physical(duav_run, tmp_path):
    """Just below the threshold a saturated PID lifts the vehicle, just above it cannot."""
    limit = report.scenario_numbers()["liftoff_friction_N"]
    heights = []
    for factor in (0.9, 1.1):
        out = tmp_path / f"f{factor}"
        r = run([duav_run, "--config", CONFIGS[0], "--output", out, "--duration", "30", "--quiet",
                 *sets(f"plant.friction_force_N={limit * factor}", "output.csv_decimation=1")])
        assert r.returncode == 0, r.stderr
        heights.append(load_run(out, prefer="csv")["z_mm"].max())
    assert heights[0] > 1.0 and heights[1] == 0.0
