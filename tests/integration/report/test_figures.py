"""The plotting tool on short generated runs: every figure file, non-empty, and figures with the
expected axes and lines, checked on the matplotlib Figure objects themselves."""
from __future__ import annotations

import json
import pathlib

import numpy as np
import pytest
from PIL import Image

from conftest import CONFIGS, SOURCE_DIR, run, sets
from duavplot import cli, figures
from duavplot.figures import PlotOptions, make_figures
from duavplot.runs import load_run

ALL_STEMS = {"tracking", "corners", "error", "rms_error", "control", "delta2", "k2", "phase_smc",
             "phase_fsmfc", "membership", "gain_schedule", "command_surface"}
# Windows inside the 40-s runs: around the corner at 30 s, and on the ramp before it.
WINDOWS = {"A": (25.0, 35.0), "B": (5.0, 15.0)}


@pytest.fixture(scope="module")
def runs(short_compare):
    return [load_run(short_compare / f"sim_{c}") for c in ("pid", "smc", "fsmfc")]


@pytest.fixture(scope="module")
def figs(runs):
    return make_figures(runs, PlotOptions(windows=dict(WINDOWS), control_window=(30.0, 31.0)))


def lines(fig):
    return [len(ax.get_lines()) for ax in fig.axes]


def test_compare_writes_every_figure_file(short_compare):
    folder = short_compare / "figures"
    manifest = json.loads((folder / "manifest.json").read_text())
    assert set(manifest) == ALL_STEMS
    for stem, info in manifest.items():
        png = folder / info["file"]
        assert png.stat().st_size > 10_000, f"{png} is suspiciously small"
        with Image.open(png) as im:
            assert im.size[0] > 500 and im.size[1] > 300
            # The PNG says which data it shows (what the reproduction check compares).
            assert im.text[cli.PNG_KEY] == info["data_sha256"]


def test_runs_are_read_from_the_lcm_log_with_their_config(runs):
    for r, c in zip(runs, ("pid", "smc", "fsmfc")):
        assert r.source.name == "run.lcmlog"
        assert r.controller == c
        assert r.config["controller"]["type"] == c
        assert r.label == {"pid": "PID", "smc": "SMC", "fsmfc": "F-SMFC"}[c]
        # 40 s at telemetry.rate_hz = 100: 4000 logged ticks, 10 ms apart.
        assert len(r["t_s"]) == 4000
        assert np.allclose(np.diff(r["t_s"]), 0.01)


def test_every_figure_has_its_axes_and_lines(figs):
    assert set(figs) == ALL_STEMS
    # Reference (eq. 31) and one line per run: the committed configs have no prefilter
    # (plant.lag.placement: none), so there is no tracked reference to draw (see below).
    assert lines(figs["tracking"]) == [4]
    assert lines(figs["corners"]) == [4, 4]
    assert lines(figs["error"]) == [3]
    assert lines(figs["rms_error"]) == [3]
    assert lines(figs["control"]) == [3, 3]
    assert lines(figs["delta2"]) == [1]
    assert lines(figs["k2"]) == [1]
    assert lines(figs["phase_smc"]) == [2]  # trajectory, sliding line
    assert lines(figs["phase_fsmfc"]) == [1, 3]  # trajectory | trajectory, surface at k2 bounds
    assert lines(figs["membership"]) == [3, 3]
    assert lines(figs["gain_schedule"]) == [1, 1]
    assert lines(figs["command_surface"]) == [0]
    assert len(figs["command_surface"].axes[0].collections) == 1  # the surface


def test_a_prefiltered_run_adds_the_tracked_reference(duav_run, tmp_path):
    # The alternative reading of the 1/(s+1), a prefilter on z_d, said explicitly: the figures
    # then draw what the controllers tracked, dotted, beside eq. (31).
    out = tmp_path / "cmp"
    r = run([duav_run, "--compare", *CONFIGS, "--output", out, "--duration", "40", "--no-plots",
             *sets("plant.lag.placement=reference")])
    assert r.returncode == 0, r.stderr
    runs = [load_run(out / f"sim_{c}") for c in ("pid", "smc", "fsmfc")]
    figs = make_figures(runs, PlotOptions(windows=dict(WINDOWS)))
    assert lines(figs["tracking"]) == [5]
    assert lines(figs["corners"]) == [5, 5]
    (ax,) = figs["tracking"].axes
    by_label = {line.get_label(): line for line in ax.get_lines()}
    tracked = by_label["z_d through 1/(s+1) (tracked)"].get_ydata()
    assert np.array_equal(tracked, runs[0]["z_cmd_mm"])
    # The filtered ramp 10 t through 1/(s+1) from rest: 10 (t - 1 + e^-t), 10 mm behind.
    t = runs[0]["t_s"]
    ramp = t < 30
    np.testing.assert_allclose(tracked[ramp], 10 * (t[ramp] - 1 + np.exp(-t[ramp])), atol=1e-6)


def test_every_axes_is_labelled_with_units_and_every_line_has_data(figs):
    for stem, fig in figs.items():
        for ax in fig.axes:
            assert "[" in ax.get_xlabel() and "]" in ax.get_xlabel(), (stem, ax.get_xlabel())
            if stem != "membership":  # membership degrees have no unit
                assert "[" in ax.get_ylabel(), (stem, ax.get_ylabel())
            assert ax.get_title(), stem
            for line in ax.get_lines():
                y = np.asarray(line.get_ydata(), dtype=float)
                assert y.size > 0 and np.isfinite(y).any(), (stem, line.get_label())
        if stem != "command_surface":
            assert any(ax.get_legend() is not None for ax in fig.axes), f"{stem}: no legend"


def test_lines_carry_the_logged_data(runs, figs):
    pid, smc, fsmfc = runs
    (ax,) = figs["tracking"].axes
    by_label = {line.get_label(): line for line in ax.get_lines()}
    assert np.array_equal(by_label["PID"].get_ydata(), pid["z_mm"])
    assert np.array_equal(by_label["z_d (eq. 31)"].get_ydata(), pid["z_d_mm"])
    # The eq. (31) ramp: z_d = 10 t up to 30 s, 300 after.
    t = pid["t_s"]
    assert np.allclose(pid["z_d_mm"], np.where(t < 30, 10 * t, 300), atol=1e-9)
    # Corner window A holds exactly its samples.
    a = figs["corners"].axes[0]
    xs = np.concatenate([line.get_xdata() for line in a.get_lines()])
    assert xs.min() >= 25.0 and xs.max() <= 35.0
    # The SMC's sliding line has slope -k_1 (Table 3).
    line = figs["phase_smc"].axes[0].get_lines()[1]
    x, y = line.get_xdata(), line.get_ydata()
    assert (y[1] - y[0]) / (x[1] - x[0]) == pytest.approx(-0.126)
    # k_2 over time is the logged k_2.
    assert np.array_equal(figs["k2"].axes[0].get_lines()[0].get_ydata(), fsmfc["k"])
    # The running RMS ends at the RMS of the plotted error.
    rms = figs["rms_error"].axes[0].get_lines()[0].get_ydata()
    assert rms[-1] == pytest.approx(np.sqrt(np.mean(pid["e_mm"] ** 2)), rel=1e-12)


def test_csv_and_lcm_log_give_the_same_figures(short_compare, figs):
    from_csv = [load_run(short_compare / f"sim_{c}", prefer="csv") for c in ("pid", "smc", "fsmfc")]
    assert all(r.source.name == "timeseries.csv" for r in from_csv)
    again = make_figures(from_csv, PlotOptions(windows=dict(WINDOWS), control_window=(30.0, 31.0)))
    for stem in figs:
        assert figures.fingerprint(again[stem]) == figures.fingerprint(figs[stem]), stem


def test_fingerprint_sees_a_change_of_data(runs):
    fig_a = make_figures(runs)["error"]
    runs[0].data["e_mm"] = runs[0]["e_mm"] + 1e-3
    fig_b = make_figures(runs)["error"]
    runs[0].data["e_mm"] = runs[0]["e_mm"] - 1e-3
    assert figures.fingerprint(fig_a) != figures.fingerprint(fig_b)


def test_plot_cli_pdf_only_and_inapplicable_figures(duav_run, tmp_path):
    out = tmp_path / "pid"
    r = run([duav_run, "--config", CONFIGS[0], "--output", out, "--duration", "5", *sets()])
    assert r.returncode == 0, r.stderr
    figs_dir = tmp_path / "figs"
    assert cli.main([str(out), "--output", str(figs_dir), "--quiet"]) == 0
    written = {p.stem for p in figs_dir.glob("*.png")}
    # A PID run alone: no F-SMFC gains, schedule or surface, no phase portrait of a sliding law.
    assert written == {"tracking", "corners", "error", "rms_error", "control"}
    pdf_dir = tmp_path / "pdf"
    assert cli.main([str(out / "timeseries.csv"), "--output", str(pdf_dir), "--only", "tracking",
                     "--pdf", "--label", "mine", "--quiet"]) == 0
    assert {p.name for p in pdf_dir.iterdir()} == {"tracking.png", "tracking.pdf", "manifest.json"}
    assert (pdf_dir / "tracking.pdf").read_bytes().startswith(b"%PDF")
    assert cli.main([str(tmp_path / "nothing-here"), "--output", str(tmp_path / "x"),
                     "--quiet"]) == 2
    with pytest.raises(SystemExit):
        cli.main([str(out), "--window", "A=5", "--quiet"])


def test_plot_script_runs_as_a_program(short_compare, tmp_path):
    import sys

    r = run([sys.executable, pathlib.Path(cli.__file__).parents[1] / "duav_plot.py",
             short_compare / "sim_fsmfc", "--output", tmp_path, "--window", "A=28:32",
             "--only", "corners"])
    assert r.returncode == 0, r.stderr
    assert (tmp_path / "corners.png").stat().st_size > 0
    manifest = json.loads((tmp_path / "manifest.json").read_text())
    assert manifest["corners"]["axes"] == 1


def test_printed_and_damped_fsmfc_side_by_side(duav_run, tmp_path):
    """Two F-SMFC runs in one set of figures (the reproduction's "damped" showcase): each its
    own label and phase portrait, the damped one in the coordinates of its surface
    (docs/controllers.md, "Readings of the F-SMFC surface"): sigma_2 = (e' + lambda e) +
    k_2 int e, so (int e, e' + lambda e) puts sigma_2 = 0 on the line -k_2 int e."""
    folders = []
    for name in ("sim_fsmfc", "sim_fsmfc_damped"):
        out = tmp_path / name
        r = run([duav_run, "--config", SOURCE_DIR / "configs" / f"{name}.yaml", "--output", out,
                 "--duration", "5", "--quiet", *sets("telemetry.rate_hz=0")])
        assert r.returncode == 0, r.stderr
        folders.append(out)
    printed, damped = (load_run(f) for f in folders)
    assert (printed.label, damped.label) == ("F-SMFC", "F-SMFC damped")
    figs = make_figures([printed, damped])
    assert {"phase_f_smfc", "phase_f_smfc_damped"} <= set(figs)
    e, edot = figures.controller_error(damped)
    running = damped["phase"] == "running"
    lam = np.maximum(2 * np.sqrt(damped["k"]), 2 * 1.0 * damped["k"])  # T_L = 1 s
    y = figs["phase_f_smfc_damped"].axes[1].get_lines()[0].get_ydata()
    np.testing.assert_allclose(y, (edot + lam * e)[running])
    # On the logged samples sigma_2 itself is (e' + lambda e) + k_2 int e.
    np.testing.assert_allclose((edot + lam * e + damped["k"] * damped["integral"])[running],
                               damped["sigma"][running], rtol=1e-9, atol=1e-6)
