"""The F-SMFC scheduler and laws of section 3 in numpy, for the figures that show them over a grid
(Figs. 6-7 membership functions, the gensurf-like schedule and command surface).

They mirror src/core/fuzzy/sugeno.cpp and src/core/control/{fsmfc,smc}.cpp term by term; the
integration tests check them against the commands the C++ controllers logged, so a figure of a
surface is the surface duav flies, not a second opinion.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Dict, List, Sequence, Tuple

import numpy as np

# Defaults of include/duav/controller.hpp and plant.hpp, used when a config omits a key.
_B = 0.024674
_C = -0.442705
_MASS_KG = 2.39
_FRICTION_N = 0.0005


@dataclass(frozen=True)
class Sugeno:
    """Zero-order Sugeno system of eq. (27)-(28): triangles [left, peak, right], one rule each."""

    triangles: Tuple[Tuple[float, float, float], ...]
    outputs: Tuple[float, ...]
    shoulders: bool = True

    def degrees(self, x: np.ndarray) -> np.ndarray:
        """mu_n(x) for every rule, shape (rules,) + x.shape."""
        x = np.asarray(x, dtype=float)
        mus = []
        last = len(self.triangles) - 1
        for n, (left, peak, right) in enumerate(self.triangles):
            # As TriangularMf::degree: the peak first, so that a right-angled side reaches 1.
            with np.errstate(divide="ignore", invalid="ignore"):
                rising = np.where(x <= left, 0.0, (x - left) / (peak - left))
                falling = np.where(x >= right, 0.0, (right - x) / (right - peak))
            mu = np.where(x == peak, 1.0, np.where(x < peak, rising, falling))
            if self.shoulders and n == 0:
                mu = np.where(x <= peak, 1.0, mu)
            if self.shoulders and n == last:
                mu = np.where(x >= peak, 1.0, mu)
            mus.append(mu)
        return np.array(mus)

    def evaluate(self, x: np.ndarray) -> np.ndarray:
        """Weighted average of eq. (27)-(28); NaN where no rule fires (0/0)."""
        mu = self.degrees(x)
        total = mu.sum(axis=0)
        weighted = np.tensordot(np.asarray(self.outputs), mu, axes=1)
        with np.errstate(divide="ignore", invalid="ignore"):
            return np.where(total > 0.0, weighted / np.where(total > 0.0, total, 1.0), np.nan)


@dataclass(frozen=True)
class FsmfcLaw:
    """F-SMFC of eq. (14)-(28) with the readings of docs/controllers.md."""

    k_schedule: Sugeno
    delta_schedule: Sugeno
    k2_bounds: Tuple[float, float]
    delta2_bounds: Tuple[float, float]
    xi2_mm_s: float
    fuzzy_input: str  # "abs_error" or "error"
    mapping: str  # "inverse_dynamics" or "direct"
    b: float
    c: float
    friction_accel_mm_s2: float  # 0 when not compensated
    surface: str = "printed"  # "printed", "derivative" or "damped" (controller.fsmfc.surface)
    tolerated_lag_s: float = 1.0  # T_L of the damped surface

    def damping_lambda(self, k2):
        """lambda of the damped surface, as fsmfc_damping_lambda(): max(2 sqrt(k2), 2 T_L k2)."""
        k2 = np.asarray(k2, dtype=float)
        return np.maximum(2.0 * np.sqrt(k2), 2.0 * self.tolerated_lag_s * k2)

    def gains(self, e_mm: np.ndarray) -> Tuple[np.ndarray, np.ndarray]:
        """Scheduled (k_2, delta_2) of eq. (25)-(28) at error e_2."""
        e_mm = np.asarray(e_mm, dtype=float)
        x = np.abs(e_mm) if self.fuzzy_input == "abs_error" else e_mm
        k2 = np.clip(self.k_schedule.evaluate(x), *self.k2_bounds)
        delta2 = np.clip(self.delta_schedule.evaluate(x), *self.delta2_bounds)
        return k2, delta2

    def command(self, e_mm, edot_mm_s, integral_mm_s, zdot_mm_s, zddot_ref_mm_s2=0.0):
        """tau_u [us] of eq. (16), (19), (24) and the mapping; `integral_mm_s` is the int e dt of
        eq. (16) including this sample."""
        e_mm = np.asarray(e_mm, dtype=float)
        k2, delta2 = self.gains(e_mm)
        edot = np.asarray(edot_mm_s, dtype=float)
        integral = np.asarray(integral_mm_s, dtype=float)
        if self.surface == "derivative":  # eq. (17)
            sigma, equivalent = edot + k2 * e_mm, k2 * edot
        elif self.surface == "damped":  # Remark 3 Hurwitz, eq. (16)'s integral kept
            lam = self.damping_lambda(k2)
            sigma, equivalent = edot + lam * e_mm + k2 * integral, lam * edot + k2 * e_mm
        else:  # eq. (16), (24)
            sigma, equivalent = edot + k2 * integral, k2 * e_mm
        smooth_sign = sigma / (np.abs(sigma) + self.xi2_mm_s)
        tau_v = np.asarray(zddot_ref_mm_s2) - delta2 * np.abs(sigma) * smooth_sign - equivalent
        if self.mapping == "direct":
            return tau_v
        fb = -self.friction_accel_mm_s2 * np.sign(np.asarray(zdot_mm_s, dtype=float))
        return (tau_v - self.c - fb) / self.b


def _model(config: Dict) -> Tuple[float, float, float]:
    plant = config.get("plant", {}) or {}
    model = (config.get("controller", {}) or {}).get("model", {}) or {}
    b = float(model.get("b_mm_s2_per_us", plant.get("b_mm_s2_per_us", _B)))
    c = float(model.get("c_mm_s2", plant.get("c_mm_s2", _C)))
    mass = float(model.get("mass_kg", plant.get("mass_kg", _MASS_KG)))
    friction = float(model.get("friction_force_N", plant.get("friction_force_N", _FRICTION_N)))
    return b, c, 1000.0 * friction / mass


# Table 3 (and delta_M of docs/controllers.md), as src/core/control/paper_fsmfc_params.cpp.
_PAPER_FSMFC = {
    "xi2_mm_s": 360.0,
    "k2_bounds": [12.5, 13.2],
    "delta2_bounds": [0.003, 0.004],
    "k2_membership": [[0, 3, 8], [5, 10, 20], [14, 20, 50]],
    "k2_outputs": [12.65, 12.92, 13.15],
    "delta2_membership": [[0, 3, 10], [4, 10, 16], [14, 20, 50]],
    "delta2_outputs": [0.003, 0.0035, 0.004],
    "shoulders": True,
    "fuzzy_input": "abs_error",
    "mapping": "inverse_dynamics",
    "compensate_friction": True,
    "surface": "printed",
    "tolerated_lag_s": 1.0,
}


def fsmfc_from_config(config: Dict) -> FsmfcLaw:
    """The F-SMFC law of an effective config (summary.json "config", parsed)."""
    section = dict(_PAPER_FSMFC)
    section.update(((config.get("controller", {}) or {}).get("fsmfc", {}) or {}))
    b, c, friction = _model(config)
    shoulders = bool(section["shoulders"])

    def schedule(memberships: Sequence[Sequence[float]], outputs: Sequence[float]) -> Sugeno:
        return Sugeno(tuple(tuple(float(v) for v in tri) for tri in memberships),
                      tuple(float(v) for v in outputs), shoulders)

    return FsmfcLaw(
        k_schedule=schedule(section["k2_membership"], section["k2_outputs"]),
        delta_schedule=schedule(section["delta2_membership"], section["delta2_outputs"]),
        k2_bounds=tuple(float(v) for v in section["k2_bounds"]),
        delta2_bounds=tuple(float(v) for v in section["delta2_bounds"]),
        xi2_mm_s=float(section["xi2_mm_s"]),
        fuzzy_input=str(section["fuzzy_input"]),
        mapping=str(section["mapping"]),
        b=b,
        c=c,
        friction_accel_mm_s2=friction if section["compensate_friction"] else 0.0,
        surface=str(section["surface"]),
        tolerated_lag_s=float(section["tolerated_lag_s"]),
    )


def smc_k1_from_config(config: Dict) -> float:
    """k_1 of eq. (5), Table 3 unless the config says otherwise."""
    smc = ((config.get("controller", {}) or {}).get("smc", {}) or {})
    return float(smc.get("k1_per_s", 0.126))


def prefilter_response(t_s: np.ndarray, z_d_mm: np.ndarray, time_constant_s: float) -> np.ndarray:
    """Output of T x' = r - x (x(0) = r(0)) for a reference linear between the samples, the exact
    first-order-hold update of duav::ReferencePrefilter."""
    x = np.empty_like(z_d_mm, dtype=float)
    x[0] = z_d_mm[0]
    dt = np.diff(t_s)
    a = np.exp(-dt / time_constant_s)
    # x_{k+1} = r_{k+1} - T m + a (x_k - r_k + T m), m the slope over the sample.
    slope = np.diff(z_d_mm) / dt
    for k in range(len(dt)):
        x[k + 1] = z_d_mm[k + 1] - time_constant_s * slope[k] + a[k] * (
            x[k] - z_d_mm[k] + time_constant_s * slope[k])
    return x


def membership_breakpoints(law: FsmfcLaw) -> List[float]:
    """Every breakpoint of both schedules (for axis ranges)."""
    pts = [v for tri in law.k_schedule.triangles + law.delta_schedule.triangles for v in tri]
    return sorted(set(pts))
