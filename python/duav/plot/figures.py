"""The figures of Tran et al. 2021 (Figs. 6-7, 9-16 simulation, 18-26 experiment) from duav runs.

Every function takes the runs (duav.plot.runs.Run), PlotOptions and a list for notes, and returns
matplotlib Figures by file stem, built with the object-oriented API (no pyplot state), so that tests can inspect
their axes and lines. A figure that does not apply (k_2 without an F-SMFC run) is left out, and so
is a panel the runs are too short for (a corner window whose corner, its midpoint, comes after
the last sample; the control zoom past the end): make_figures() says so in Figures.notes.

| stem | paper | axes | lines per axes |
| --- | --- | --- | --- |
| tracking | Fig. 9 / 18 | 1 | z_d, z_cmd (if prefiltered), one per run |
| corners | Fig. 10 / 19 | one per window (A-D) the runs reach | as tracking |
| error | Fig. 11 / 20 | 1 | one per run |
| rms_error | Fig. 12 / 21 | 1 | one per run |
| control | Fig. 22 | 2 (whole run, zoom window if the runs reach it) | one per run |
| delta2, k2 | Figs. 13-14 / 23-24 | 1 | one per F-SMFC run |
| phase_<run> (SMC) | Fig. 15 / 25 | 1 | trajectory, sliding line e' = -k_1 e |
| phase_<run> (F-SMFC) | Fig. 16 / 26 | 2 | (e, e'): trajectory; (int e, e'): trajectory, and |
|  |  |  | the surface e' = -k_2 int e at k_2min and k_2max |
| membership | Figs. 6-7 | 2 | one per membership function |
| gain_schedule | (gensurf) | 2 | the scheduled k_2(e), delta_2(e) (logged samples as points) |
| command_surface | (gensurf) | 1 (3-D) | none: the surface tau_u(e, e') |
"""

from __future__ import annotations

import hashlib
import re
from dataclasses import dataclass, field
from typing import Callable, Dict, List, Optional, Sequence, Tuple

import matplotlib

matplotlib.use("Agg")
import numpy as np  # noqa: E402
from matplotlib.figure import Figure  # noqa: E402

from . import laws  # noqa: E402
from .runs import Run  # noqa: E402

# The corners of eq. (31) where the paper's Fig. 10 looks: the ends of the two ascents, the start
# and the end of the first descent.
DEFAULT_WINDOWS: Dict[str, Tuple[float, float]] = {
    "A": (25.0, 45.0),
    "B": (85.0, 105.0),
    "C": (125.0, 145.0),
    "D": (155.0, 175.0),
}
DEFAULT_CONTROL_WINDOW = (100.0, 102.0)

_COLORS = {"pid": "tab:blue", "smc": "tab:orange", "fsmfc": "tab:green"}
_CYCLE = ["tab:red", "tab:purple", "tab:brown", "tab:pink", "tab:olive", "tab:cyan", "tab:gray"]


@dataclass
class PlotOptions:
    windows: Dict[str, Tuple[float, float]] = field(default_factory=lambda: dict(DEFAULT_WINDOWS))
    control_window: Tuple[float, float] = DEFAULT_CONTROL_WINDOW
    width_in: float = 9.0


def _colors(runs: Sequence[Run]) -> List[str]:
    """The paper's three controllers keep their colour in every figure; other runs cycle."""
    used, colors, spare = set(), [], iter(_CYCLE * 4)
    for run in runs:
        color = _COLORS.get(run.controller)
        if color is None or color in used:
            color = next(spare)
        used.add(color)
        colors.append(color)
    return colors


def _new(rows: int = 1, cols: int = 1, height_in: float = 4.5, width_in: float = 9.0, **kw):
    fig = Figure(figsize=(width_in, height_in), layout="constrained")
    axes = fig.subplots(rows, cols, squeeze=False, **kw)
    return fig, [ax for row in axes for ax in row]


def _prefiltered(run: Run) -> bool:
    """The controller tracked a prefiltered reference (plant.lag.placement: reference)."""
    if "z_cmd_mm" not in run:
        return False
    diff = np.abs(run["z_cmd_mm"] - run["z_d_mm"])
    return bool(np.nanmax(diff) > 1e-9) if diff.size else False


def _reference_lines(ax, run: Run, mask=None) -> None:
    m = slice(None) if mask is None else mask
    ax.plot(run["t_s"][m], run["z_d_mm"][m], color="black", lw=1.2, ls="--",
            label="z_d (eq. 31)")
    if _prefiltered(run):
        # On top of the runs (zorder): a controller that tracks it well would hide it.
        ax.plot(run["t_s"][m], run["z_cmd_mm"][m], color="black", lw=0.9, ls=":", zorder=4,
                label="z_d through 1/(s+1) (tracked)")


def _rmse_label(run: Run) -> str:
    if run.summary and "metrics" in run.summary:
        return f"{run.label} (RMSE {run.summary['metrics']['rmse_mm']:.3f} mm)"
    return run.label


def fig_tracking(runs: Sequence[Run], opts: PlotOptions) -> Dict[str, Figure]:
    fig, (ax,) = _new(width_in=opts.width_in)
    _reference_lines(ax, runs[0])
    for run, color in zip(runs, _colors(runs)):
        ax.plot(run["t_s"], run["z_mm"], color=color, lw=1.0, label=run.label)
    ax.set(xlabel="t [s]", ylabel="z [mm]", title="Altitude tracking (cf. Fig. 9 / 18)")
    ax.grid(alpha=0.3)
    ax.legend(loc="upper right")
    return {"tracking": fig}


def _run_end_s(runs: Sequence[Run]) -> float:
    """The last logged time of the longest run."""
    ends = [float(np.nanmax(r["t_s"])) for r in runs if len(r["t_s"])]
    return max(ends) if ends else 0.0


def fig_corners(runs: Sequence[Run], opts: PlotOptions,
                notes: Optional[List[str]] = None) -> Dict[str, Figure]:
    end = _run_end_s(runs)
    # A window is centred on its corner of eq. (31): without the corner it shows nothing of it.
    windows = {k: w for k, w in opts.windows.items() if end >= 0.5 * (w[0] + w[1])}
    left_out = [f"{k} ({a:g}-{b:g} s)" for k, (a, b) in opts.windows.items() if k not in windows]
    if left_out and notes is not None:
        what = "the corners figure" if not windows else "corner panel(s) " + ", ".join(left_out)
        notes.append(f"corners: left out {what}: the runs end at {end:g} s, before the middle "
                     f"of {'every window' if not windows else 'those windows'} "
                     f"({', '.join(left_out)})")
    if not windows:
        return {}
    n = len(windows)
    cols = 2 if n > 1 else 1
    rows = (n + cols - 1) // cols
    fig, axes = _new(rows, cols, height_in=3.2 * rows, width_in=opts.width_in)
    colors = _colors(runs)
    for ax, (name, (t0, t1)) in zip(axes, windows.items()):
        base = runs[0]
        mask = (base["t_s"] >= t0) & (base["t_s"] <= t1)
        _reference_lines(ax, base, mask)
        for run, color in zip(runs, colors):
            m = (run["t_s"] >= t0) & (run["t_s"] <= t1)
            ax.plot(run["t_s"][m], run["z_mm"][m], color=color, lw=1.0, label=run.label)
        ax.set(xlabel="t [s]", ylabel="z [mm]", title=f"{name}: {t0:g}-{t1:g} s", xlim=(t0, t1))
        ax.grid(alpha=0.3)
    for ax in axes[n:]:
        fig.delaxes(ax)
    axes[0].legend(loc="best", fontsize="small")
    fig.suptitle("Detail at the corners of eq. (31) (cf. Fig. 10 / 19)")
    return {"corners": fig}


def fig_error(runs: Sequence[Run], opts: PlotOptions) -> Dict[str, Figure]:
    fig, (ax,) = _new(width_in=opts.width_in)
    for run, color in zip(runs, _colors(runs)):
        ax.plot(run["t_s"], run["error_mm"], color=color, lw=0.8, label=run.label)
    ax.set(xlabel="t [s]", ylabel="e = z - z_d [mm]",
           title="Tracking error against eq. (31) (cf. Fig. 11 / 20)")
    ax.grid(alpha=0.3)
    ax.legend(loc="upper right")
    return {"error": fig}


def running_rms(e_mm: np.ndarray) -> np.ndarray:
    """sqrt of the mean of e^2 over the samples so far: the RMSE of Table 4 as it accumulates."""
    return np.sqrt(np.cumsum(np.square(e_mm)) / np.arange(1, len(e_mm) + 1))


def fig_rms_error(runs: Sequence[Run], opts: PlotOptions) -> Dict[str, Figure]:
    fig, (ax,) = _new(width_in=opts.width_in)
    for run, color in zip(runs, _colors(runs)):
        ax.plot(run["t_s"], running_rms(run["error_mm"]), color=color, lw=1.2,
                label=_rmse_label(run))
    ax.set(xlabel="t [s]", ylabel="running RMS of e [mm]",
           title="RMS error as it accumulates (cf. Fig. 12 / 21)")
    ax.grid(alpha=0.3)
    ax.legend(loc="lower right", title="final RMSE from summary.json (every sample)")
    return {"rms_error": fig}


def fig_control(runs: Sequence[Run], opts: PlotOptions,
                notes: Optional[List[str]] = None) -> Dict[str, Figure]:
    t0, t1 = opts.control_window
    end = _run_end_s(runs)
    zoom = end >= t1
    if not zoom and notes is not None:
        notes.append(f"control: left out the {t0:g}-{t1:g} s zoom panel: the runs end at "
                     f"{end:g} s (choose another with --control-window)")
    fig, axes = _new(2 if zoom else 1, 1, height_in=6.5 if zoom else 4.0, width_in=opts.width_in)
    for run, color in zip(runs, _colors(runs)):
        axes[0].plot(run["t_s"], run["tau_u_applied_us"], color=color, lw=0.6, label=run.label)
        if zoom:
            m = (run["t_s"] >= t0) & (run["t_s"] <= t1)
            axes[1].plot(run["t_s"][m], run["tau_u_applied_us"][m], color=color, lw=0.8,
                         marker=".", ms=2, label=run.label)
    axes[0].set(xlabel="t [s]", ylabel="tau_u [us]  (PWM = 1580 + tau_u)",
                title="Control signal after saturation (cf. Fig. 22)")
    if zoom:
        axes[1].set(xlabel="t [s]", ylabel="tau_u [us]", xlim=(t0, t1),
                    title=f"{t0:g}-{t1:g} s, every logged sample: where chattering shows")
    for ax in axes:
        ax.grid(alpha=0.3)
    axes[0].legend(loc="upper right")
    return {"control": fig}


def _fsmfc_runs(runs: Sequence[Run]) -> List[Tuple[Run, str]]:
    return [(r, c) for r, c in zip(runs, _colors(runs)) if r.controller == "fsmfc"]


def _gain_figure(runs, opts, column, stem, symbol, bounds_key, title) -> Dict[str, Figure]:
    chosen = _fsmfc_runs(runs)
    if not chosen:
        return {}
    fig, (ax,) = _new(height_in=3.8, width_in=opts.width_in)
    for run, color in chosen:
        ax.plot(run["t_s"], run[column], color=color, lw=0.8, label=run.label)
    lo, hi = getattr(laws.fsmfc_from_config(chosen[0][0].config), bounds_key)
    ax.axhspan(lo, hi, color="0.9", zorder=0, label=f"bounds {lo:g}-{hi:g}")
    ax.set(xlabel="t [s]", ylabel=symbol, title=title)
    ax.grid(alpha=0.3)
    ax.legend(loc="upper right")
    return {stem: fig}


def fig_delta2(runs: Sequence[Run], opts: PlotOptions) -> Dict[str, Figure]:
    return _gain_figure(runs, opts, "delta", "delta2", "delta_2 [1/s]",
                        "delta2_bounds", "delta_2 scheduled by eq. (27) (cf. Fig. 13 / 23)")


def fig_k2(runs: Sequence[Run], opts: PlotOptions) -> Dict[str, Figure]:
    return _gain_figure(runs, opts, "k", "k2", "k_2 [1/s^2]", "k2_bounds",
                        "k_2 scheduled by eq. (28) (cf. Fig. 14 / 24)")


def _slug(text: str) -> str:
    return re.sub(r"[^a-z0-9]+", "_", text.lower()).strip("_")


def controller_error(run: Run) -> Tuple[np.ndarray, np.ndarray]:
    """(e, e') as the controller sees them: measured z minus the tracked reference, and the
    velocity estimate minus the tracked reference's velocity (the inputs of eq. 5 and 16)."""
    return run["control_error_mm"], run["zdot_estimate_mm_s"] - run["zdot_cmd_mm_s"]


def _frame(ax, x: np.ndarray, y: np.ndarray, margin: float = 0.08) -> None:
    """Limits around the trajectory, so that a sliding line drawn across its x-range does not
    squash it when the line is far steeper than the motion."""
    for setter, v in ((ax.set_xlim, x), (ax.set_ylim, y)):
        v = v[np.isfinite(v)]
        if v.size:
            lo, hi = float(v.min()), float(v.max())
            pad = margin * (hi - lo) if hi > lo else max(abs(lo), 1e-9) * margin
            setter(lo - pad, hi + pad)


def fig_phase(runs: Sequence[Run], opts: PlotOptions) -> Dict[str, Figure]:
    figures: Dict[str, Figure] = {}
    eligible = [(r, c) for r, c in zip(runs, _colors(runs)) if r.controller in ("smc", "fsmfc")]
    kinds = [r.controller for r, _ in eligible]
    for run, color in eligible:
        stem = "phase_" + (run.controller if kinds.count(run.controller) == 1 else _slug(run.label))
        running = run["phase"] == "running"
        e, edot = (a[running] for a in controller_error(run))
        if run.controller == "smc":
            fig, (ax,) = _new(height_in=5.0, width_in=min(opts.width_in, 6.5))
            ax.plot(e, edot, color=color, lw=0.6, label=f"{run.label} trajectory")
            k1 = laws.smc_k1_from_config(run.config)
            span = np.array([np.nanmin(e), np.nanmax(e)])
            ax.plot(span, -k1 * span, color="black", lw=1.0, ls="--",
                    label=f"sliding line sigma_1 = e' + {k1:g} e = 0 (eq. 5)")
            ax.scatter(e[:1], edot[:1], color="black", marker="o", s=15, zorder=3, label="start")
            _frame(ax, e, edot)
            ax.set(xlabel="e [mm]", ylabel="e' [mm/s]",
                   title=f"Phase portrait, {run.label} (cf. Fig. 15 / 25)")
            ax.grid(alpha=0.3)
            ax.legend(loc="best", fontsize="small")
        else:
            fig, axes = _new(1, 2, height_in=4.6, width_in=opts.width_in)
            axes[0].plot(e, edot, color=color, lw=0.6, label=f"{run.label} trajectory")
            axes[0].scatter(e[:1], edot[:1], color="black", marker="o", s=15, zorder=3,
                            label="start")
            axes[0].set(xlabel="e [mm]", ylabel="e' [mm/s]",
                        title=f"Phase portrait, {run.label} (cf. Fig. 16 / 26)")
            integral = run["integral"][running]
            law = laws.fsmfc_from_config(run.config)
            span = np.array([np.nanmin(integral), np.nanmax(integral)])
            if law.surface == "damped":
                # sigma_2 = e' + lambda e + k2 int e: a line in (int e, e' + lambda e).
                y = edot + law.damping_lambda(run["k"][running]) * e
                ylabel, what = "e' + lambda e [mm/s]", "damped surface (docs/controllers.md)"
                line = "sigma_2 = e' + lambda e + {k2:g} int e = 0"
            else:
                y, ylabel, what = edot, "e' [mm/s]", "integral sliding surface of eq. (16)"
                line = "sigma_2 = e' + {k2:g} int e = 0 (eq. 16)"
            axes[1].plot(integral, y, color=color, lw=0.6, label=f"{run.label} trajectory")
            for k2, style in zip(law.k2_bounds, ("--", ":")):
                axes[1].plot(span, -k2 * span, color="black", lw=1.0, ls=style,
                             label=line.format(k2=k2))
            _frame(axes[1], integral, y)
            axes[1].set(xlabel="int e dt [mm s]", ylabel=ylabel, title=what[0].upper() + what[1:])
            for ax in axes:
                ax.grid(alpha=0.3)
                ax.legend(loc="best", fontsize="small")
        figures[stem] = fig
    return figures


def _fsmfc_law(runs: Sequence[Run]) -> Optional[laws.FsmfcLaw]:
    chosen = _fsmfc_runs(runs)
    return laws.fsmfc_from_config(chosen[0][0].config) if chosen else None


def fig_membership(runs: Sequence[Run], opts: PlotOptions) -> Dict[str, Figure]:
    law = _fsmfc_law(runs)
    if law is None:
        return {}
    x = np.linspace(0.0, 60.0, 1201)
    fig, axes = _new(2, 1, height_in=6.0, width_in=min(opts.width_in, 7.5))
    for ax, schedule, what, fig_no in ((axes[0], law.k_schedule, "k_2", 6),
                                       (axes[1], law.delta_schedule, "delta_2", 7)):
        mu = schedule.degrees(x)
        for n, (name, tri, y) in enumerate(zip("LMH", schedule.triangles, schedule.outputs)):
            ax.plot(x, mu[n], lw=1.5,
                    label=f"{name}{n + 1} {list(tri)} -> {what} = {y:g}")
        ax.set(xlabel="|e| [mm]" if law.fuzzy_input == "abs_error" else "e [mm]",
               ylabel="membership mu", ylim=(-0.05, 1.1),
               title=f"Membership functions for {what} (cf. Fig. {fig_no}, Table 3)")
        ax.grid(alpha=0.3)
        ax.legend(loc="center right", fontsize="small")
    return {"membership": fig}


def fig_gain_schedule(runs: Sequence[Run], opts: PlotOptions) -> Dict[str, Figure]:
    chosen = _fsmfc_runs(runs)
    if not chosen:
        return {}
    law = laws.fsmfc_from_config(chosen[0][0].config)
    x = np.linspace(0.0, 60.0, 1201)
    k2, delta2 = law.gains(x)
    fig, axes = _new(1, 2, height_in=3.8, width_in=opts.width_in)
    run = chosen[0][0]
    logged_e = run["control_error_mm"]
    if law.fuzzy_input == "abs_error":
        logged_e = np.abs(logged_e)
    inside = logged_e <= x[-1]
    for ax, curve, column, what in ((axes[0], k2, "k", "k_2 [1/s^2]"),
                                    (axes[1], delta2, "delta", "delta_2 [1/s]")):
        ax.plot(x, curve, color="black", lw=1.5, label="eq. (27)-(28) with the eq. (25)-(26) clamp")
        ax.scatter(logged_e[inside], run[column][inside], s=4, color=chosen[0][1], alpha=0.4,
                   label=f"{run.label}: logged samples")
        ax.set(xlabel="|e| [mm]" if law.fuzzy_input == "abs_error" else "e [mm]", ylabel=what,
               title=f"Scheduled {what.split()[0]}")
        ax.grid(alpha=0.3)
        ax.legend(loc="lower right", fontsize="small")
    fig.suptitle("Gain schedule of the F-SMFC (the 1-input analogue of MATLAB's gensurf)")
    return {"gain_schedule": fig}


def command_limits_us(config) -> Tuple[float, float]:
    """tau_u range the actuator chain lets through: the PWM limits minus tau_ESC0 (eq. 30)."""
    act = config.get("actuator", {}) or {}
    esc0 = float(act.get("tau_esc0_us", 1580.0))
    return float(act.get("pwm_min_us", 1000.0)) - esc0, float(act.get("pwm_max_us", 2000.0)) - esc0


def command_surface(law: laws.FsmfcLaw, limits_us: Tuple[float, float], e_max_mm: float = 3.0,
                    edot_max_mm_s: float = 60.0,
                    n: int = 61) -> Tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Applied tau_u over (e, e') on a hold (z_d' = z_d'' = 0, so z' = e') at int e = 0: the law
    of eq. (24) through the inverse-dynamics mapping, then the PWM saturation."""
    e = np.linspace(-e_max_mm, e_max_mm, n)
    edot = np.linspace(-edot_max_mm_s, edot_max_mm_s, n)
    E, ED = np.meshgrid(e, edot)
    return E, ED, np.clip(law.command(E, ED, 0.0, ED, 0.0), *limits_us)


def fig_command_surface(runs: Sequence[Run], opts: PlotOptions) -> Dict[str, Figure]:
    chosen = _fsmfc_runs(runs)
    if not chosen:
        return {}
    config = chosen[0][0].config
    law = laws.fsmfc_from_config(config)
    lo, hi = command_limits_us(config)
    E, ED, TAU = command_surface(law, (lo, hi))
    fig = Figure(figsize=(7.5, 5.5), layout="constrained")
    ax = fig.add_subplot(projection="3d")
    ax.plot_surface(E, ED, TAU, cmap="viridis", linewidth=0, antialiased=True)
    ax.set(xlabel="e [mm]", ylabel="e' [mm/s]", zlabel="tau_u [us]",
           title="F-SMFC command on a hold at int e = 0, after saturation\n"
                 f"(eq. 24, inverse dynamics; tau_u limited to {lo:g}..{hi:g} us: "
                 "linear only within about 1 mm)")
    ax.view_init(elev=25, azim=-130)
    fig.duav_arrays = [E, ED, TAU]  # what the fingerprint hashes (a surface has no lines)
    return {"command_surface": fig}


FIGURE_FUNCTIONS: List[Callable[[Sequence[Run], PlotOptions], Dict[str, Figure]]] = [
    fig_tracking, fig_corners, fig_error, fig_rms_error, fig_control, fig_delta2, fig_k2,
    fig_phase, fig_membership, fig_gain_schedule, fig_command_surface,
]


class Figures(dict):
    """Figures by file stem, and `notes`: what was left out for the runs being too short."""

    def __init__(self) -> None:
        super().__init__()
        self.notes: List[str] = []


# The figures that drop panels the runs do not reach, and say so.
_NOTING = {fig_corners, fig_control}


def make_figures(runs: Sequence[Run], opts: Optional[PlotOptions] = None) -> Figures:
    """Every applicable figure, by file stem, in FIGURE_FUNCTIONS order."""
    if not runs:
        raise ValueError("no runs to plot")
    opts = opts or PlotOptions()
    figures = Figures()
    for function in FIGURE_FUNCTIONS:
        if function in _NOTING:
            figures.update(function(runs, opts, figures.notes))
        else:
            figures.update(function(runs, opts))
    return figures


def fingerprint(fig: Figure) -> str:
    """SHA-256 of what a figure shows: titles, labels and the data of every line, scatter and
    surface, at float32 precision. Unlike the PNG bytes it does not change with the matplotlib
    version, fonts or antialiasing, so it says whether a committed figure still shows the data
    that the command regenerates."""
    h = hashlib.sha256()

    def text(s: str) -> None:
        h.update(s.encode() + b"\0")

    def array(a) -> None:
        a = np.ascontiguousarray(np.asarray(a, dtype=np.float64).astype(np.float32))
        h.update(str(a.shape).encode())
        h.update(a.tobytes())

    text(fig.get_suptitle() if hasattr(fig, "get_suptitle") else "")
    for ax in fig.axes:
        text(ax.get_title())
        text(ax.get_xlabel())
        text(ax.get_ylabel())
        for line in ax.get_lines():
            text(str(line.get_label()))
            array(line.get_xdata())
            array(line.get_ydata())
        for collection in ax.collections:
            if hasattr(collection, "get_offsets") and not hasattr(collection, "do_3d_projection"):
                array(collection.get_offsets())
    for a in getattr(fig, "duav_arrays", []):
        array(a)
    return h.hexdigest()
