"""The plotting tool on short generated runs: every figure file, non-empty, and figures with the
expected axes and lines, checked on the matplotlib Figure objects themselves."""
from __future__ import annotations

import json
import pathlib

import numpy as np
import pytest
from PIL import Image

from conftest import CONFIGS, SOURCE_DIR, run, sets
from duav.plot import cli, figures
from duav.plot.columns import plot_columns
from duav.plot.figures import PlotOptions, make_figures
from duav.plot.runs import load_run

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
    assert rms[-1] == pytest.approx(np.sqrt(np.mean(pid["error_mm"] ** 2)), rel=1e-12)


def test_csv_and_lcm_log_give_the_same_figures(short_compare, figs):
    from_csv = [load_run(short_compare / f"sim_{c}", prefer="csv") for c in ("pid", "smc", "fsmfc")]
    assert all(r.source.name == "timeseries.csv" for r in from_csv)
    again = make_figures(from_csv, PlotOptions(windows=dict(WINDOWS), control_window=(30.0, 31.0)))
    for stem in figs:
        assert figures.fingerprint(again[stem]) == figures.fingerprint(figs[stem]), stem


def test_fingerprint_sees_a_change_of_data(runs):
    fig_a = make_figures(runs)["error"]
    runs[0].data["error_mm"] = runs[0]["error_mm"] + 1e-3
    fig_b = make_figures(runs)["error"]
    runs[0].data["error_mm"] = runs[0]["error_mm"] - 1e-3
    assert figures.fingerprint(fig_a) != figures.fingerprint(fig_b)


def test_plot_cli_pdf_only_and_inapplicable_figures(duav_run, tmp_path, capsys):
    out = tmp_path / "pid"
    r = run([duav_run, "--config", CONFIGS[0], "--output", out, "--duration", "5", *sets()])
    assert r.returncode == 0, r.stderr
    figs_dir = tmp_path / "figs"
    assert cli.main([str(out), "--output", str(figs_dir), "--quiet"]) == 0
    written = {p.stem for p in figs_dir.glob("*.png")}
    # A PID run alone: no F-SMFC gains, schedule or surface, no phase portrait of a sliding law;
    # 5 s end before every default corner window (A is 25-45 s) and the 100-102 s control zoom,
    # and the tool says so.
    assert written == {"tracking", "error", "rms_error", "control"}
    err = capsys.readouterr().err
    assert ("corners: left out the corners figure: the runs end at 4.99 s, before the middle of "
            "every window (A (25-45 s), B (85-105 s), C (125-145 s), D (155-175 s))") in err
    assert "control: left out the 100-102 s zoom panel: the runs end at 4.99 s" in err
    assert json.loads((figs_dir / "manifest.json").read_text())["control"]["axes"] == 1
    pdf_dir = tmp_path / "pdf"
    assert cli.main([str(out / "timeseries.csv"), "--output", str(pdf_dir), "--only", "tracking",
                     "--pdf", "--label", "mine", "--quiet"]) == 0
    assert {p.name for p in pdf_dir.iterdir()} == {"tracking.png", "tracking.pdf", "manifest.json"}
    assert (pdf_dir / "tracking.pdf").read_bytes().startswith(b"%PDF")
    assert cli.main([str(tmp_path / "nothing-here"), "--output", str(tmp_path / "x"),
                     "--quiet"]) == 2
    with pytest.raises(SystemExit):
        cli.main([str(out), "--window", "A=5", "--quiet"])


def test_plot_command_runs_as_a_program(short_compare, tmp_path):
    import sys

    # duav-plot, the console script the package installs beside this Python.
    r = run([pathlib.Path(sys.executable).parent / "duav-plot",
             short_compare / "sim_fsmfc", "--output", tmp_path, "--window", "A=28:32",
             "--only", "corners"])
    assert r.returncode == 0, r.stderr
    assert (tmp_path / "corners.png").stat().st_size > 0
    manifest = json.loads((tmp_path / "manifest.json").read_text())
    assert manifest["corners"]["axes"] == 1


def test_short_runs_keep_the_corner_panels_they_reach(runs):
    # The 40-s runs reach the middle of A (35 s) and not that of B (95 s).
    figs = make_figures(runs, PlotOptions(windows={"A": (25.0, 45.0), "B": (85.0, 105.0)},
                                          control_window=(30.0, 31.0)))
    assert [ax.get_title() for ax in figs["corners"].axes] == ["A: 25-45 s"]
    assert figs.notes == ["corners: left out corner panel(s) B (85-105 s): the runs end at "
                          "39.99 s, before the middle of those windows (B (85-105 s))"]
    assert len(figs["control"].axes) == 2


def test_columns_of_several_runs_overlay_with_units(short_compare, tmp_path):
    pid = load_run(short_compare / "sim_pid")  # from run.lcmlog
    fsmfc = load_run(short_compare / "sim_fsmfc" / "timeseries.csv")
    fig = plot_columns([pid, fsmfc], ["z_mm", "z_d_mm", "tau_u_applied_us"])
    mm, us = fig.axes
    assert mm.get_ylabel() == "z_mm, z_d_mm [mm]" and us.get_ylabel() == "tau_u_applied_us [us]"
    assert mm.get_xlabel() == "" and us.get_xlabel() == "t [s]"  # one shared time axis
    labels = [line.get_label() for line in mm.get_lines()]
    assert labels == ["PID: z_mm", "F-SMFC: z_mm", "PID: z_d_mm", "F-SMFC: z_d_mm"]
    for line, (run_, column) in zip(mm.get_lines() + us.get_lines(),
                                    [(pid, "z_mm"), (fsmfc, "z_mm"), (pid, "z_d_mm"),
                                     (fsmfc, "z_d_mm"), (pid, "tau_u_applied_us"),
                                     (fsmfc, "tau_u_applied_us")]):
        assert np.array_equal(line.get_xdata(), run_["t_s"])
        assert np.array_equal(line.get_ydata(), run_[column], equal_nan=True)


def test_columns_of_one_run_from_its_log_and_its_csv_coincide(short_compare):
    log = load_run(short_compare / "sim_smc")
    table = load_run(short_compare / "sim_smc" / "timeseries.csv")
    (ax,) = plot_columns([log, table], ["error_mm"]).axes
    a, b = ax.get_lines()
    assert (a.get_label(), b.get_label()) == ("SMC (sim_smc/run.lcmlog): error_mm",
                                              "SMC (sim_smc/timeseries.csv): error_mm")
    assert np.array_equal(a.get_ydata(), b.get_ydata())  # the CSV round-trips the log's doubles


def test_columns_whose_unit_depends_on_the_controller_get_an_axes_each(runs):
    pid, smc, fsmfc = runs
    fig = plot_columns([smc, fsmfc], ["k", "mu_k_1"], span=(10.0, 20.0))
    assert [ax.get_ylabel() for ax in fig.axes] == ["k [1/s]", "k [1/s^2]",
                                                    "mu_k_1 [dimensionless]"]
    t = fig.axes[0].get_lines()[0].get_xdata()
    assert t.min() >= 10.0 and t.max() <= 20.0 and len(t) == 1001
    # A PID run has no k (NaN throughout): its unit is every controller's.
    assert plot_columns([pid], ["k"]).axes[0].get_ylabel() == "k [SMC: 1/s, F-SMFC: 1/s^2]"


def test_columns_cli(short_compare, tmp_path, capsys):
    out = tmp_path / "cols"
    runs_ = [str(short_compare / f"sim_{c}") for c in ("pid", "smc")]
    assert cli.main(runs_ + ["--columns", "z_mm,error_mm,tau_u_applied_us", "-o", str(out),
                             "--quiet"]) == 0
    manifest = json.loads((out / "manifest.json").read_text())
    assert set(manifest) == {"columns"} and manifest["columns"]["lines"] == [4, 2]
    assert (out / "columns.png").stat().st_size > 10_000
    assert cli.main(runs_ + ["--columns", "z_mm,nope", "-o", str(out)]) == 2
    assert "no column 'nope'" in capsys.readouterr().err
    assert cli.main(runs_ + ["--columns", "phase", "-o", str(out)]) == 2
    assert "column 'phase' is text" in capsys.readouterr().err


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
