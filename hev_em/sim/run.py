"""A finished run: one row per step, and the figures users compare.

The SOE correction follows the paper (sec. VI, Sim4): the fuel a run would
have used to end at its initial stored energy is

    fuel_corrected = fuel - lambda_mean * (E_s(t_e) - E_s(0))

with lambda_mean the mean multiplier of the run (g/J).
"""

from __future__ import annotations

import csv
import json
import math
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
import numpy.typing as npt

from hev_em.strategy.modes import Mode

FloatArray = npt.NDArray[np.float64]

#: timeseries.csv columns, in order (SI units; names carry the unit).
COLUMNS = (
    "step",
    "t_s",
    "v_mps",
    "a_mps2",
    "gear",
    "p_d_w",
    "p_em_w",
    "p_m_w",
    "p_e_w",
    "p_b_w",
    "p_s_w",
    "p_brake_w",
    "p_slip_w",
    "omega_ice_radps",
    "soe",
    "e_s_j",
    "engine_on",
    "mode",
    "fuel_rate_gps",
    "fuel_total_g",
    "lambda_gpj",
    "clamped",
    "fallback",
)


@dataclass
class Run:
    """Signals of a run as arrays keyed by COLUMNS, plus its identity."""

    cycle: str
    strategy: str
    vehicle: str
    e_cap_j: float
    e_s0_j: float
    fuel_density_gpl: float
    signals: dict[str, FloatArray]
    extra: dict[str, Any] = field(default_factory=dict)

    def __getitem__(self, key: str) -> FloatArray:
        return self.signals[key]

    @property
    def n_steps(self) -> int:
        return int(self.signals["t_s"].size)

    @property
    def fuel_g(self) -> float:
        return float(self.signals["fuel_total_g"][-1]) if self.n_steps else 0.0

    @property
    def e_s_end_j(self) -> float:
        return float(self.signals["e_s_j"][-1]) if self.n_steps else self.e_s0_j

    @property
    def distance_m(self) -> float:
        return float(np.sum(self.signals["v_mps"] * self.dt_s()))

    def dt_s(self) -> FloatArray:
        t = self.signals["t_s"]
        return np.diff(np.concatenate([[0.0], t]))

    @property
    def lambda_mean_gpj(self) -> float:
        lam = self.signals["lambda_gpj"]
        return float(np.mean(lam)) if lam.size else 0.0

    def fuel_corrected_g(self, lambda_gpj: float | None = None) -> float:
        """SOE-corrected fuel, with the run's mean lambda unless given."""
        lam = self.lambda_mean_gpj if lambda_gpj is None else lambda_gpj
        return self.fuel_g - lam * (self.e_s_end_j - self.e_s0_j)

    def shortfall(self) -> dict[str, Any]:
        """Trace shortfall (docs/shortfall.md): steps short of P_d, energy short (J), largest
        power deficit (W), largest speed deficit (m/s); zeros for a run without the signals."""
        p = self.signals.get("p_short_w")
        v = self.signals.get("v_short_mps")
        if p is None or p.size == 0:
            return {
                "shortfall_steps": 0,
                "shortfall_energy_j": 0.0,
                "shortfall_max_power_w": 0.0,
                "shortfall_max_speed_mps": 0.0,
            }
        return {
            "shortfall_steps": int(np.count_nonzero(p > 0.0)),
            "shortfall_energy_j": float(np.sum(p * self.dt_s())),
            "shortfall_max_power_w": float(np.max(p)),
            "shortfall_max_speed_mps": float(np.max(v)) if v is not None and v.size else 0.0,
        }

    def clamp_moved(self) -> dict[str, float]:
        """MG power the plant's clamps moved to the engine or the brakes: energy (J) and the
        largest power (W); zeros for a run without the signal (a recording)."""
        p = self.signals.get("p_moved_w")
        if p is None or p.size == 0:
            return {"clamp_moved_energy_j": 0.0, "clamp_moved_max_w": 0.0}
        return {
            "clamp_moved_energy_j": float(np.sum(p * self.dt_s())),
            "clamp_moved_max_w": float(np.max(p)),
        }

    def engine_periods(self) -> dict[str, Any]:
        """Engine starts (off -> on, the engine off before step 0) and the shortest whole on-
        and off-period, s (one that begins and ends inside the run; None if there is none),
        and the steps the plant held the engine for a minimum time (docs/engine_starts.md)."""
        on = self.signals["engine_on"] > 0.5
        dt = self.dt_s()
        held = self.signals.get("engine_held")
        out: dict[str, Any] = {
            "engine_starts": int(np.count_nonzero(on & ~np.concatenate([[False], on[:-1]]))),
            "engine_on_min_s": None,
            "engine_off_min_s": None,
            "engine_held_steps": 0 if held is None else int(np.count_nonzero(held)),
        }
        edges = np.flatnonzero(on[1:] != on[:-1]) + 1  # first step of each new period
        if on.size and on[0]:  # the first run begins with a start at step 0
            edges = np.concatenate([[0], edges])
        t0 = np.concatenate([[0.0], np.cumsum(dt)])  # start time of each step
        for a, b in zip(edges[:-1], edges[1:], strict=True):
            key = "engine_on_min_s" if on[a] else "engine_off_min_s"
            length = float(t0[b] - t0[a])
            if out[key] is None or length < out[key]:
                out[key] = length
        return out

    def summary(self) -> dict[str, Any]:
        """result.json: the figures of the run."""
        dt = self.dt_s()
        modes: dict[str, float] = {}
        for m, w in zip(self.signals["mode"].astype(int), dt, strict=True):
            modes[Mode(int(m)).name] = modes.get(Mode(int(m)).name, 0.0) + float(w)
        dist = self.distance_m
        fuel_l = self.fuel_g / self.fuel_density_gpl
        out: dict[str, Any] = {
            "cycle": self.cycle,
            "strategy": self.strategy,
            "vehicle": self.vehicle,
            "duration_s": float(np.sum(dt)),
            "distance_m": dist,
            "fuel_g": self.fuel_g,
            "fuel_l_per_100km": fuel_l / (dist / 1e5) if dist > 0 else math.nan,
            "fuel_corrected_g": self.fuel_corrected_g(),
            "lambda_mean_gpj": self.lambda_mean_gpj,
            "soe_start": self.e_s0_j / self.e_cap_j,
            "soe_end": self.e_s_end_j / self.e_cap_j,
            "time_per_mode_s": {m.name: modes.get(m.name, 0.0) for m in Mode},
            "engine_on_s": float(np.sum(self.signals["engine_on"] * dt)),
            "clamped_steps": int(np.sum(self.signals["clamped"])),
            "fallback_steps": int(np.sum(self.signals["fallback"])),
            **self.clamp_moved(),
            **self.engine_periods(),
            **self.shortfall(),
        }
        out.update(self.extra)
        return out

    def write(self, out_dir: Path) -> None:
        """result.json and timeseries.csv, each written whole or not at all."""
        out_dir.mkdir(parents=True, exist_ok=True)
        write_text_atomic(out_dir / "result.json", json.dumps(self.summary(), indent=2) + "\n")
        tmp = out_dir / ".timeseries.csv.tmp"
        cols = [c for c in COLUMNS if c in self.signals]
        with tmp.open("w", newline="") as fh:
            w = csv.writer(fh)
            w.writerow(cols)
            arrays = [self.signals[c] for c in cols]
            ints = {"step", "gear", "engine_on", "mode", "clamped", "fallback"}
            fmt = [(lambda x: str(int(x))) if c in ints else repr for c in cols]
            for row in zip(*arrays, strict=True):
                w.writerow([f(float(x)) for f, x in zip(fmt, row, strict=True)])
        tmp.replace(out_dir / "timeseries.csv")


def speed_deficit_mps(
    p_short_w: FloatArray, v_mps: FloatArray, dt_s: FloatArray, mass_kg: float
) -> FloatArray:
    """Speed the car would lose if the energy short on consecutive steps came out of its
    kinetic energy (docs/shortfall.md, eq. (S3)): with E_k the energy short since the last
    step that was served, dv_k = v_k - sqrt(max(0, v_k^2 - 2 E_k / m)); 0 on served steps."""
    out = np.zeros(p_short_w.size)
    e_j = 0.0
    for k in range(p_short_w.size):
        if p_short_w[k] <= 0.0:
            e_j = 0.0
            continue
        e_j += float(p_short_w[k] * dt_s[k])
        v = float(v_mps[k])
        out[k] = v - math.sqrt(max(0.0, v * v - 2.0 * e_j / mass_kg))
    return out


def json_safe(obj: Any) -> Any:
    """JSON has no NaN or inf: null instead, in nested dicts, lists and tuples."""
    if isinstance(obj, float) and not math.isfinite(obj):
        return None
    if isinstance(obj, dict):
        return {k: json_safe(v) for k, v in obj.items()}
    if isinstance(obj, list | tuple):
        return [json_safe(v) for v in obj]
    return obj


def write_text_atomic(path: Path, text: str) -> None:
    """Write through a temporary name and rename, so no reader sees a half-written file."""
    tmp = path.with_name(f".{path.name}.tmp")
    tmp.write_text(text, encoding="utf-8")
    tmp.replace(path)
