"""duav_run --identify and --tune-zn through real processes on the simulated plant: the shipped
experiment files recover the plant, fail cleanly without excitation, and write configs that run;
the figures hold what they should."""
import json
import pathlib
import subprocess
import sys

import pytest
import yaml

HERE = pathlib.Path(__file__).resolve().parent
SOURCE_DIR = HERE.parents[2]
EXPERIMENTS = SOURCE_DIR / "configs" / "experiments"
sys.path.insert(0, str(SOURCE_DIR / "scripts"))


def run(cmd):
    return subprocess.run([str(c) for c in cmd], capture_output=True, text=True, timeout=600)


def test_identification_recovers_the_simulated_plant(duav_run, tmp_path):
    out = tmp_path / "id"
    r = run([duav_run, f"--identify={EXPERIMENTS / 'identify_sim.yaml'}", "--output", out])
    assert r.returncode == 0, r.stderr
    summary = json.loads((out / "identification.json").read_text())
    # sim_fsmfc.yaml's plant, which the fit has not seen: within four standard errors.
    for key, true in (("b_mm_s2_per_us", 0.024674), ("c_mm_s2", -0.442705),
                      ("friction_accel_mm_s2", 1000 * 0.0005 / 2.39)):
        est = summary[key]
        assert summary["truth"][key]["true"] == pytest.approx(true)
        assert abs(est["value"] - true) < 4 * est["std_error"], (key, est)
    # ... and the paper's d_sys = 0.5 sin t of that config, fitted alongside.
    (dist,) = summary["disturbance"]
    assert dist["frequency_rad_s"] == 1.0
    assert abs(dist["sine_mm_s2"]["value"] - 0.5) < 4 * dist["sine_mm_s2"]["std_error"]
    assert abs(dist["cosine_mm_s2"]["value"]) < 4 * dist["cosine_mm_s2"]["std_error"]
    assert summary["b_mm_s2_per_us"]["std_error"] < 0.005 * 0.024674
    assert summary["residual_std_mm"] == pytest.approx(0.5, rel=0.05)  # the configured noise
    assert summary["stretches_up"] > 0 and summary["stretches_down"] > 0
    assert "+-" in r.stdout and "sigma" in r.stdout

    # The plant section loads as a config and carries the estimates.
    section = yaml.safe_load((out / "plant_identified.yaml").read_text())["plant"]
    assert section["b_mm_s2_per_us"] == pytest.approx(summary["b_mm_s2_per_us"]["value"], rel=1e-8)
    sets = [f"plant.{k}={v}" for k, v in section.items()]
    r = run([duav_run, "--config", SOURCE_DIR / "configs/sim_fsmfc.yaml", "--duration", 2,
             "--output", tmp_path / "fly", "--quiet", "--lcm-url", "memq://"]
            + [a for s in sets for a in ("--set", s)])
    assert r.returncode == 0, r.stderr

    # The fit-quality figure: altitude with fit, command, residuals, their histogram.
    assert (out / "identification.png").stat().st_size > 20000
    import plot_identification

    data, summ = plot_identification.load(out)
    fig = plot_identification.make_figure(data, summ)
    assert len(fig.axes) == 4
    assert len(fig.axes[0].lines) == 2
    assert "±" in fig.axes[0].texts[0].get_text()


def test_identification_recovers_the_ground_effect_and_its_plant_file_flies(duav_run, tmp_path):
    # identify_sim_ground.yaml's simulated rig: R = 60 mm, h_0 = 400 mm, fitted by Gauss-Newton
    # from four heights; within four standard errors, each small enough that 0 would fail.
    out = tmp_path / "ground"
    r = run([duav_run, f"--identify={EXPERIMENTS / 'identify_sim_ground.yaml'}", "--output", out])
    assert r.returncode == 0, r.stderr
    summary = json.loads((out / "identification.json").read_text())
    assert summary["refused_terms"] == []
    assert summary["gauss_newton_iterations"] > 0
    terms = {t["name"]: t for t in summary["effect_terms"]}
    for name, true in (("rotor_radius_mm", 60.0), ("rotor_height_at_z0_mm", 400.0)):
        t = terms[name]
        assert t["true"] == true and t["term"] == "ground_effect"
        assert abs(t["value"] - true) < 4 * t["std_error"] < true, t
        assert t["significant_at_5_percent"]
    # plant_identified.yaml is a plant: section, effects included: fly it as a config.
    config = yaml.safe_load((SOURCE_DIR / "configs/sim_fsmfc.yaml").read_text())
    config["plant"] = yaml.safe_load((out / "plant_identified.yaml").read_text())["plant"]
    assert config["plant"]["effects"]["ground_effect"]["rotor_radius_mm"] == pytest.approx(
        terms["rotor_radius_mm"]["value"], rel=1e-8)
    flown = tmp_path / "identified.yaml"
    flown.write_text(yaml.safe_dump(config))
    r = run([duav_run, "--config", flown, "--duration", 2, "--output", tmp_path / "fly", "--quiet",
             "--lcm-url", "memq://"])
    assert r.returncode == 0, r.stderr


@pytest.mark.parametrize("experiment, truth", [
    ("identify_sim_drag.yaml", {"linear_per_s": 0.05, "quadratic_per_mm": 1e-3}),
    ("identify_sim_motor_lag.yaml", {"time_constant_s": 0.05}),
])
def test_identification_recovers_each_named_term(duav_run, tmp_path, experiment, truth):
    out = tmp_path / "id"
    r = run([duav_run, f"--identify={EXPERIMENTS / experiment}", "--output", out])
    assert r.returncode == 0, r.stderr
    summary = json.loads((out / "identification.json").read_text())
    assert summary["refused_terms"] == []
    terms = {t["name"]: t for t in summary["effect_terms"]}
    assert set(terms) == set(truth)
    for name, true in truth.items():
        t = terms[name]
        assert t["true"] == pytest.approx(true)
        assert abs(t["value"] - true) < 4 * t["std_error"] < true, t
    section = yaml.safe_load((out / "plant_identified.yaml").read_text())["plant"]
    assert section["effects"]


def test_identification_refuses_a_term_the_data_cannot_identify(duav_run, tmp_path):
    # identify_sim.yaml's plant has no motor lag: named, the lag is fitted and refused from the
    # data (its standard error), with the reason; b, c and fbar_b are still identified.
    spec = yaml.safe_load((EXPERIMENTS / "identify_sim.yaml").read_text())
    spec["config"] = str(SOURCE_DIR / "configs/sim_fsmfc.yaml")
    spec["fit"]["terms"] = ["motor_lag"]
    path = tmp_path / "lag.yaml"
    path.write_text(yaml.safe_dump(spec))
    out = tmp_path / "lag"
    r = run([duav_run, f"--identify={path}", "--output", out])
    assert r.returncode == 0, r.stderr
    assert "motor_lag cannot be identified from these data: time_constant_s = " in r.stderr
    summary = json.loads((out / "identification.json").read_text())
    (refused,) = summary["refused_terms"]
    assert refused["term"] == "motor_lag" and "standard error" in refused["reason"]
    assert summary["effect_terms"] == []
    assert "# REFUSED fit.terms: motor_lag" in (out / "plant_identified.yaml").read_text()
    est = summary["b_mm_s2_per_us"]
    assert abs(est["value"] - 0.024674) < 4 * est["std_error"]


def test_identification_without_excitation_fails_cleanly(duav_run, tmp_path):
    # Open loop with a constant command a little above hover: the vehicle rises, tau_u never
    # changes, and b cannot be told from c.
    spec = tmp_path / "flat.yaml"
    spec.write_text(yaml.safe_dump({
        "config": str(SOURCE_DIR / "configs/sim_fsmfc.yaml"),
        "set": ["disturbance=[]", "integrator.method=rk4", "run.sample_time_s=0.005"],
        "experiment": {"duration_s": 80,
                       "prior": {"b_mm_s2_per_us": 0.024674, "c_mm_s2": -0.7},
                       "stabiliser": {"kp_us_per_mm": 0, "kd_us_s_per_mm": 0, "lift_time_s": 1},
                       "excitation": {"prbs": {"amplitude_us": 0}}}}))
    out = tmp_path / "flat"
    r = run([duav_run, f"--identify={spec}", "--output", out])
    assert r.returncode == 1, r.stdout
    assert "no excitation: tau_u is constant" in r.stderr
    assert "b and c of eq. (1) cannot be separated" in r.stderr
    assert (out / "identification.csv").exists()  # the data, for inspection
    assert not (out / "plant_identified.yaml").exists()


def test_identify_needs_a_config(duav_run):
    r = run([duav_run, "--identify"])
    assert r.returncode == 2
    assert "--identify needs an experiment config" in r.stderr


def test_tune_zn_writes_pid_configs_that_fly(duav_run, tmp_path):
    out = tmp_path / "zn"
    r = run([duav_run, f"--tune-zn={EXPERIMENTS / 'tune_zn_sim.yaml'}", "--output", out])
    assert r.returncode == 0, r.stderr
    summary = json.loads((out / "tune_zn.json").read_text())
    lsq = summary["least_squares"]
    # The stabilised vehicle's static gain is 1/kp = 1 mm/us (Coulomb friction leaves the
    # vehicle short of it by at most fbar_b / (m b kp) = 8.5 mm of the 40 mm step).
    assert lsq["gain_K_mm_per_us"] == pytest.approx(1.0, abs=8.5 / 40 + 0.01)
    assert lsq["delay_L_s"] > 0 and lsq["time_constant_T_s"] > lsq["delay_L_s"]
    L, T = lsq["delay_L_s"], lsq["time_constant_T_s"]
    assert summary["table1"]["kp_us_per_mm"] == pytest.approx(0.3053 * T / L, rel=1e-9)
    K = lsq["gain_K_mm_per_us"]
    assert summary["classic_zn_pid_total"]["kp_us_per_mm"] == pytest.approx(1.2 * T / (K * L) + 1.0, rel=1e-9)
    for name in ("pid_table1.yaml", "pid_zn_classic.yaml"):
        cfg = yaml.safe_load((out / name).read_text())
        assert cfg["controller"]["type"] == "pid"
        r = run([duav_run, "--config", out / name, "--duration", 20, "--output", tmp_path / name,
                 "--quiet", "--lcm-url", "memq://"])
        assert r.returncode == 0, r.stderr
        flown = json.loads((tmp_path / name / "summary.json").read_text())
        assert flown["outcome"] == "completed"
    table1 = yaml.safe_load((out / "pid_table1.yaml").read_text())["controller"]["pid"]
    assert table1["ziegler_nichols"]["delay_L_s"] == pytest.approx(L, rel=1e-9)
    assert (out / "step_response.png").stat().st_size > 20000
    import plot_step_response

    data, summ = plot_step_response.load(out)
    fig = plot_step_response.make_figure(data, summ)
    assert len(fig.axes) == 1
    assert len(fig.axes[0].lines) >= 4  # data, two fits, tangent (+ markers)
