"""Figures in the style of the paper: Fig. 3 (fuel map) and Fig. 5 (runs over a cycle).

Fit for print: each figure is a 300-dpi PNG with a PDF beside it (vector, TrueType fonts);
each run has its own colour, line style and marker (colour-blind-safe, and readable in grey),
so a run that lies on another stays visible; the title names the vehicle and the cycle.
"""

from __future__ import annotations

import textwrap
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from hev_em.model.engine import FuelMap  # noqa: E402
from hev_em.sim.run import Run  # noqa: E402

#: Resolution of the PNGs [dots per inch].
PNG_DPI = 300
#: The vector file written beside each PNG.
VECTOR_SUFFIX = ".pdf"
#: Figure width: an IEEE two-column figure [in].
WIDTH_IN = 7.16
#: Markers per trace, spread along it (staggered per run, so they do not sit on each other).
MARKS_PER_TRACE = 14
#: The lambda axis ends at this multiple of the 90th percentile of all runs' lambda.
LAMBDA_SCALE = 2.0
#: rcParams of every figure: TrueType fonts in the PDF (editable, accepted by journals).
_RC: Any = {"pdf.fonttype": 42, "ps.fonttype": 42, "font.size": 8, "axes.titlesize": 9}


@dataclass(frozen=True)
class Style:
    """How one run is drawn."""

    color: str
    linestyle: str | tuple[float, tuple[float, ...]]
    marker: str


#: One per run, in order (Okabe-Ito colours; distinct dashes and markers for grey print).
STYLES = (
    Style("#0072B2", "-", "o"),
    Style("#D55E00", (0, (5, 2)), "s"),
    Style("#009E73", (0, (1, 1.5)), "^"),
    Style("#CC79A7", (0, (6, 2, 1, 2)), "D"),
    Style("#E69F00", (0, (3, 1, 1, 1, 1, 1)), "v"),
    Style("#56B4E9", (0, (8, 3)), "P"),
)


def style(i: int) -> Style:
    """The style of the i-th run of a figure."""
    return STYLES[i % len(STYLES)]


def vector_path(png: Path) -> Path:
    """The vector file written beside `png`."""
    return png.with_suffix(VECTOR_SUFFIX)


def save_figure(fig: plt.Figure, path: Path) -> Path:
    """Write `path` (PNG, 300 dpi) and its PDF beside it, each by a temporary name and a
    rename, so no file is ever half-written; close the figure. Returns `path`."""
    targets = [path, vector_path(path)]
    tmps = [p.with_name(f".{p.stem}.tmp{p.suffix}") for p in targets]
    try:
        with plt.rc_context(_RC):
            for tmp in tmps:
                fig.savefig(tmp, dpi=PNG_DPI)
    except BaseException:
        for tmp in tmps:
            tmp.unlink(missing_ok=True)
        raise
    finally:
        plt.close(fig)
    for tmp, target in zip(tmps, targets, strict=True):
        tmp.replace(target)
    return path


def plot_fuel_map(fuel_map: FuelMap, speeds_radps: Sequence[float], path: Path) -> Path:
    """Fig. 3: f(P_m | omega) against P_m for several speeds, with P_m1 and P_m2 marked."""
    with plt.rc_context(_RC):
        fig, ax = plt.subplots(figsize=(WIDTH_IN / 2 + 1.0, 3.2))
        for i, w in enumerate(speeds_radps):
            s = style(i)
            line = fuel_map.line_at(w)
            p = np.linspace(line.p_m1_w * 1.3, line.p_max_w, 400)
            ax.plot(
                p / 1e3,
                fuel_map.fuel_rate_gps(p, w),
                color=s.color,
                ls=s.linestyle,
                lw=1.0,
                label=f"{w * 30 / np.pi:.0f} rpm",
            )
            ax.plot(
                [line.p_m1_w / 1e3, line.p_m2_w / 1e3],
                [0.0, line.fuel_rate_gps(line.p_m2_w)],
                ls="none",
                marker=s.marker,
                color=s.color,
                ms=3.5,
            )
        ax.set_xlabel("engine power $P_m$ [kW]")
        ax.set_ylabel("fuel rate $f(P_m|\\omega)$ [g/s]")
        ax.set_title("ICE fuel map, piecewise affine (33); marks: $P_{m1}$ (cut-off), $P_{m2}$")
        ax.grid(True, alpha=0.3)
        ax.legend(fontsize=7)
        fig.tight_layout()
    return save_figure(fig, path)


def run_figure(runs: Sequence[Run], title: str = "", labels: Sequence[str] = ()) -> plt.Figure:
    """Fig. 5 as a Figure: speed, P_em, engine on, SOE, cumulative fuel and lambda over time,
    one style per run. `labels` name the runs in the legend (default: their strategy); the
    title is "<vehicle> on <cycle>: <title>"."""
    names = list(labels) if labels else [r.strategy for r in runs]
    if len(names) != len(runs):
        raise ValueError(f"{len(names)} labels for {len(runs)} runs")
    with plt.rc_context(_RC):
        fig, axes = plt.subplots(
            6,
            1,
            figsize=(WIDTH_IN, 9.2),
            sharex=True,
            gridspec_kw={"height_ratios": [1.0, 1.2, 0.3 * len(runs) + 0.2, 1.2, 1.2, 1.2]},
        )
        first = runs[0]
        axes[0].plot(first["t_s"], first["v_mps"] * 3.6, "k", lw=0.8)
        axes[0].set_ylabel("v [km/h]")
        for i, (r, name) in enumerate(zip(runs, names, strict=True)):
            s, t = style(i), r["t_s"]
            every = (
                i * max(1, t.size // MARKS_PER_TRACE) // max(1, len(runs)),
                max(1, t.size // MARKS_PER_TRACE),
            )
            kw = {
                "color": s.color,
                "ls": s.linestyle,
                "marker": s.marker,
                "ms": 3.0,
                "markevery": every,
                "lw": 0.9,
                "mfc": "white",
                "mew": 0.8,
            }
            axes[1].plot(t, r["p_em_w"] / 1e3, **{**kw, "lw": 0.7}, label=name)
            _engine_on_row(axes[2], t, r["engine_on"], len(runs) - 1 - i, s, name)
            axes[3].plot(t, r["soe"] * 100.0, **kw, label=name)
            axes[4].plot(t, r["fuel_total_g"], **kw, label=f"{name}: {r.fuel_g:.1f} g")
            axes[5].plot(t, r["lambda_gpj"] * 1e5, **kw, label=name)
        axes[1].set_ylabel("$P_{em}$ [kW]")
        axes[2].set_yticks([])
        axes[2].set_ylim(-0.3, len(runs) - 0.1)
        axes[2].set_ylabel("engine on")
        axes[3].set_ylabel("SOE [%]")
        axes[4].set_ylabel("fuel used [g]")
        axes[5].set_ylabel("$\\lambda$ [1e-5 g/J]")
        _lambda_on_scale(axes[5], runs)
        axes[5].set_xlabel("time [s]")
        for ax in axes:
            ax.grid(True, alpha=0.3)
        axes[3].legend(fontsize=7, loc="best")
        axes[4].legend(fontsize=7, loc="upper left")
        head = f"{first.vehicle} on {first.cycle}"
        axes[0].set_title(textwrap.fill(f"{head}: {title}" if title else head, 100))
        fig.tight_layout()
    return fig


def _engine_on_row(
    ax: plt.Axes, t: np.ndarray, on: np.ndarray, row: int, s: Style, name: str
) -> None:
    """The run's engine-on time as bars in its own row, named above it (0/1 steps of
    several runs would hide each other)."""
    dt = np.diff(t, append=t[-1] + (t[-1] - t[-2] if t.size > 1 else 1.0))
    starts = np.flatnonzero(np.diff(np.concatenate(([0], (on > 0.5).astype(int), [0]))) == 1)
    ends = np.flatnonzero(np.diff(np.concatenate(([0], (on > 0.5).astype(int), [0]))) == -1)
    spans = [(t[a], t[b - 1] + dt[b - 1] - t[a]) for a, b in zip(starts, ends, strict=True)]
    ax.broken_barh(spans, (row - 0.2, 0.45), facecolors=s.color, edgecolor="none")
    where = matplotlib.transforms.blended_transform_factory(ax.transAxes, ax.transData)
    ax.text(0.003, row + 0.3, name, transform=where, fontsize=6.5, color=s.color, va="bottom")


def _lambda_on_scale(ax: plt.Axes, runs: Sequence[Run]) -> None:
    """Keep the online laws' lambda readable: the axis ends at LAMBDA_SCALE x the 90th
    percentile, and values beyond it (DP's costate spikes where its end constraint binds)
    are marked at the edge, with the largest value written."""
    lam = np.concatenate([r["lambda_gpj"] for r in runs]) * 1e5
    lam = lam[np.isfinite(lam) & (lam > 0)]
    if not lam.size:
        return
    top = LAMBDA_SCALE * float(np.percentile(lam, 90))
    ax.set_ylim(0.0, top)
    for i, r in enumerate(runs):
        y = r["lambda_gpj"] * 1e5
        over = np.isfinite(y) & (y > top)
        if over.any():
            s = style(i)
            t_over = r["t_s"][over]
            ax.plot(  # one arrow head per off-scale stretch's start, and a few along it
                t_over,
                np.full(t_over.size, 0.96 * top),
                ls="none",
                marker="^",
                ms=3.5,
                color=s.color,
                markevery=max(1, t_over.size // 6),
            )
            k = int(np.flatnonzero(over)[np.argmax(y[over])])
            ax.annotate(
                f"off scale, max {y[k]:.3g}",
                (r["t_s"][k], 0.96 * top),
                xytext=(-4, -10),
                textcoords="offset points",
                ha="right",
                fontsize=7,
                color=s.color,
            )


def plot_run(runs: Sequence[Run], path: Path, title: str = "", labels: Sequence[str] = ()) -> Path:
    """Fig. 5 to `path` (PNG) and its PDF: see run_figure."""
    return save_figure(run_figure(runs, title, labels), path)
