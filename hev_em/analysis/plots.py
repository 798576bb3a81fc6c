"""Figures in the style of the paper: Fig. 3 (fuel map) and Fig. 5 (a run)."""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from hev_em.model.engine import FuelMap  # noqa: E402
from hev_em.sim.run import Run  # noqa: E402


def _save(fig: plt.Figure, path: Path) -> Path:
    tmp = path.with_name(f".{path.stem}.tmp{path.suffix}")
    fig.savefig(tmp, dpi=110)
    plt.close(fig)
    tmp.replace(path)
    return path


def plot_fuel_map(fuel_map: FuelMap, speeds_radps: Sequence[float], path: Path) -> Path:
    """Fig. 3: f(P_m | omega) against P_m for several speeds, with P_m1 and P_m2 marked."""
    fig, ax = plt.subplots(figsize=(7.5, 5.0))
    for w in speeds_radps:
        line = fuel_map.line_at(w)
        p = np.linspace(line.p_m1_w * 1.3, line.p_max_w, 400)
        ax.plot(p / 1e3, fuel_map.fuel_rate_gps(p, w), label=f"{w * 30 / np.pi:.0f} rpm")
        ax.plot(
            [line.p_m1_w / 1e3, line.p_m2_w / 1e3],
            [0.0, line.fuel_rate_gps(line.p_m2_w)],
            "k.",
            ms=5,
        )
    ax.set_xlabel("engine power $P_m$ [kW]")
    ax.set_ylabel("fuel rate $f(P_m|\\omega)$ [g/s]")
    ax.set_title("ICE fuel map, piecewise affine (33); dots: $P_{m1}$ (cut-off), $P_{m2}$")
    ax.grid(True, alpha=0.3)
    ax.legend(fontsize=8)
    fig.tight_layout()
    return _save(fig, path)


def plot_run(runs: Sequence[Run], path: Path, title: str = "") -> Path:
    """Fig. 5: speed, P_em, engine on, SOE and lambda over time; one line per run."""
    fig, axes = plt.subplots(5, 1, figsize=(9.0, 10.0), sharex=True)
    first = runs[0]
    t = first["t_s"]
    axes[0].plot(t, first["v_mps"] * 3.6, "k", lw=0.8)
    axes[0].set_ylabel("v [km/h]")
    for r in runs:
        lbl = r.strategy
        axes[1].plot(r["t_s"], r["p_em_w"] / 1e3, lw=0.7, label=lbl)
        axes[2].step(r["t_s"], r["engine_on"], where="post", lw=0.7, label=lbl)
        axes[3].plot(r["t_s"], r["soe"] * 100.0, lw=0.9, label=lbl)
        axes[4].plot(r["t_s"], r["lambda_gpj"] * 1e5, lw=0.9, label=lbl)
    axes[1].set_ylabel("$P_{em}$ [kW]")
    axes[2].set_ylabel("engine on")
    axes[3].set_ylabel("SOE [%]")
    axes[4].set_ylabel("$\\lambda$ [1e-5 g/J]")
    lam = np.concatenate([r["lambda_gpj"] for r in runs]) * 1e5
    lam = lam[np.isfinite(lam) & (lam > 0)]
    if lam.size:  # a DP costate spikes where its end constraint binds: keep the law readable
        axes[4].set_ylim(0.0, 2.0 * float(np.percentile(lam, 90)))
    axes[4].set_xlabel("time [s]")
    for ax in axes:
        ax.grid(True, alpha=0.3)
    axes[3].legend(fontsize=8, loc="best")
    if title:
        axes[0].set_title(title)
    fig.tight_layout()
    return _save(fig, path)
