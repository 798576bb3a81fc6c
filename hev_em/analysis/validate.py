"""Validation over a corpus of drives: baseline, an online strategy and DP per vehicle.

Why: the online law must stay charge-sustaining and near the DP optimum on drives it was
not tuned on (issue 12). One row per drive x vehicle, one summary per vehicle; a drive
that is not a cycle gets its error in its row and the run goes on. The strategy is any
name of hev_em.strategy.factory (default DEFAULT_STRATEGY, the adaptive lambda of
docs/lambda_adaptation.md; `ecms-pi` is the paper's PI (71)); its figures are the `em_*`
keys of a row.

SOE-corrected fuel is Run.fuel_corrected_g(lambda) as Table III computes it, with the
strategy run's mean lambda (g/J) for both it and DP, so the two are corrected alike.
"""

from __future__ import annotations

import json
import math
import os
import sys
from collections.abc import Callable, Iterable, Iterator, Sequence
from concurrent.futures import ProcessPoolExecutor, as_completed
from contextlib import contextmanager
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from hev_em.cycles import load_cycle
from hev_em.dp import solve_dp
from hev_em.model.demand import demand_series
from hev_em.model.factory import make_topology
from hev_em.model.params import load_vehicle
from hev_em.share import config_path
from hev_em.sim.run import json_safe, write_text_atomic
from hev_em.sim.simulate import simulate
from hev_em.strategy.factory import STRATEGIES, make_strategy

#: Drives at least this long are judged (end SOE, window, gap to DP).
JUDGED_MIN_S = 600.0

#: End-SOE error within which a drive counts as charge-sustaining.
SOE_TOL = 0.02

#: DP end SOE this close to SOE_ref counts as "DP ends at SOE_ref".
DP_AT_REF_TOL = 1e-3

#: Node-stages above which the DP grid is coarsened for a long drive (memory, time).
MAX_NODE_STAGES = 3e7

#: The online strategy validated by default: the adaptation docs/lambda_adaptation.md
#: recommends (the paper's PI (71) stays selectable as `ecms-pi`).
DEFAULT_STRATEGY = "ecms-api"

#: The vehicles validated by default (config/).
DEFAULT_VEHICLES = ("p_hev_midsize.yaml", "s_hev.yaml", "sp_hev.yaml")


class ValidateError(ValueError):
    """A bad argument of a validation (a path, a count): the user's to fix, in one line."""


def default_vehicle_paths() -> list[Path]:
    """The three bundled vehicles of config/, beside the default P-HEV."""
    return [config_path(name) for name in DEFAULT_VEHICLES]


def collect_drives(paths: Iterable[str | Path]) -> list[Path]:
    """Each CSV given, and every *.csv under each directory given (recursively, sorted)."""
    out: list[Path] = []
    for p in paths:
        path = Path(p)
        if path.is_dir():
            out.extend(sorted(path.rglob("*.csv")))
        else:
            out.append(path)
    return out


def _label(drive: Path, roots: Sequence[Path]) -> str:
    for r in roots:
        if r.is_dir():
            try:
                return str(drive.relative_to(r))
            except ValueError:
                continue
    return drive.name


def validate_one(
    drive: str, vehicle: str, dp_soe_res: float, strategy: str = DEFAULT_STRATEGY
) -> dict[str, Any]:
    """The row of one drive x vehicle; an error (a bad file, a failed run) goes in the row."""
    row: dict[str, Any] = {
        "drive": drive,
        "vehicle": Path(vehicle).stem,
        "strategy": strategy,
        "error": None,
    }
    try:
        v = load_vehicle(vehicle)
        row["vehicle"] = v.name
        cycle = load_cycle(Path(drive))
        model = make_topology(v)
        demand = demand_series(v, cycle)
        base = simulate(model, demand, make_strategy(model, "baseline"))
        em = simulate(model, demand, make_strategy(model, strategy))
        bat = model.battery
        res = max(dp_soe_res, (bat.soe_max - bat.soe_min) * (base.n_steps + 1) / MAX_NODE_STAGES)
        dp = solve_dp(model, demand, res, progress=False, relax=True)
    except Exception as exc:  # noqa: BLE001 - a bad drive is reported in its row, not raised
        row["error"] = f"{type(exc).__name__}: {exc}".splitlines()[0]
        return row
    soe_ref = v.strategy.soe_ref
    lam = em.lambda_mean_gpj
    soe = em["soe"]
    em_corr = em.fuel_corrected_g(lam)
    dp_corr = dp.run.fuel_corrected_g(lam)
    s = em.summary()
    row.update(
        {
            "duration_s": s["duration_s"],
            "distance_km": s["distance_m"] / 1e3,
            "soe_ref": soe_ref,
            "em_soe_end": em.e_s_end_j / em.e_cap_j,
            "em_soe_err": abs(em.e_s_end_j / em.e_cap_j - soe_ref),
            "em_soe_min": float(soe.min()),
            "em_soe_max": float(soe.max()),
            "em_in_window": bool(
                soe.min() >= bat.soe_min - 1e-9 and soe.max() <= bat.soe_max + 1e-9
            ),
            "em_lambda_mean_gpj": lam,
            "baseline_fuel_g": base.fuel_g,
            "em_fuel_g": em.fuel_g,
            "em_fuel_corrected_g": em_corr,
            "dp_fuel_g": dp.fuel_g,
            "dp_fuel_corrected_g": dp_corr,
            "gap_pct": 100.0 * (em_corr / dp_corr - 1.0) if dp_corr > 0 else math.nan,
            "dp_soe_end": dp.soe_end,
            "dp_soe_res": res,
            "dp_at_ref": bool(abs(dp.soe_end - soe_ref) <= DP_AT_REF_TOL and not dp.violations),
            "dp_violations": [x["message"] for x in dp.violations],
            "shortfall_steps": s["shortfall_steps"],
            "shortfall_energy_j": s["shortfall_energy_j"],
            "shortfall_max_speed_mps": s["shortfall_max_speed_mps"],
            "dp_shortfall_steps": dp.run.shortfall()["shortfall_steps"],
        }
    )
    return row


@dataclass
class Validation:
    """Rows (drive x vehicle) and the summary per vehicle."""

    rows: list[dict[str, Any]]
    summary: dict[str, dict[str, Any]] = field(default_factory=dict)
    strategy: str = DEFAULT_STRATEGY

    def to_json(self) -> dict[str, Any]:
        return {"strategy": self.strategy, "rows": self.rows, "summary": self.summary}


def summarise(rows: Sequence[dict[str, Any]]) -> dict[str, dict[str, Any]]:
    """Per vehicle, over drives of JUDGED_MIN_S or more where DP ends at SOE_ref: worst
    end-SOE error, worst gap to DP, share within SOE_TOL; and how many rows ran at all."""
    out: dict[str, dict[str, Any]] = {}
    for veh in dict.fromkeys(r["vehicle"] for r in rows):
        mine = [r for r in rows if r["vehicle"] == veh]
        ok = [r for r in mine if r["error"] is None]
        judged = [r for r in ok if r["duration_s"] >= JUDGED_MIN_S and r["dp_at_ref"]]
        within = [r for r in judged if r["em_soe_err"] <= SOE_TOL]
        out[veh] = {
            "drives": len(mine),
            "errors": len(mine) - len(ok),
            "dp_answered": len(ok),
            "dp_with_violations": sum(1 for r in ok if r["dp_violations"]),
            "judged": len(judged),
            "worst_soe_err": max((r["em_soe_err"] for r in judged), default=math.nan),
            "worst_gap_pct": max((r["gap_pct"] for r in judged), default=math.nan),
            "share_within_0p02": len(within) / len(judged) if judged else math.nan,
            "in_window": sum(1 for r in judged if r["em_in_window"]),
        }
    return out


def run_validation(
    drives: Sequence[Path],
    vehicles: Sequence[Path],
    *,
    roots: Sequence[Path] = (),
    dp_soe_res: float = 5e-4,
    strategy: str = DEFAULT_STRATEGY,
    jobs: int | None = None,
    progress: Callable[[int], None] | None = None,
) -> Validation:
    """Every drive x vehicle (rows in that order); `progress(n)` after each finished row."""
    tasks = [(str(d), str(v)) for d in drives for v in vehicles]
    if jobs is None:
        jobs = os.cpu_count() or 1
    results: dict[int, dict[str, Any]] = {}
    if jobs <= 1 or len(tasks) <= 1:
        for i, (d, v) in enumerate(tasks):
            results[i] = validate_one(d, v, dp_soe_res, strategy)
            if progress is not None:
                progress(1)
    else:
        with ProcessPoolExecutor(max_workers=jobs) as pool:
            futs = {
                pool.submit(validate_one, d, v, dp_soe_res, strategy): i
                for i, (d, v) in enumerate(tasks)
            }
            for fut in as_completed(futs):
                i = futs[fut]
                try:
                    results[i] = fut.result()
                except Exception as exc:  # noqa: BLE001 - a worker that died: its row says so
                    d, v = tasks[i]
                    results[i] = {
                        "drive": d,
                        "vehicle": Path(v).stem,
                        "strategy": strategy,
                        "error": repr(exc),
                    }
                if progress is not None:
                    progress(1)
    rows = [results[i] for i in range(len(tasks))]
    for r in rows:
        r["drive"] = _label(Path(r["drive"]), roots)
    return Validation(rows, summarise(rows), strategy)


def _f(x: Any, fmt: str) -> str:
    return "n/a" if x is None or (isinstance(x, float) and not math.isfinite(x)) else format(x, fmt)


def markdown(val: Validation) -> str:
    """The rows and the per-vehicle summary as markdown tables."""
    head = (
        "| drive | vehicle | duration [s] | km | SOE end EM | abs(SOE end - ref) | SOE min | "
        "SOE max | in window | fuel EM [g] | corr. EM [g] | fuel DP [g] | corr. DP [g] | "
        "gap EM-DP [%] | shortfall steps | note |\n|---|---|---|---|---|---|---|---|---|---|"
        "---|---|---|---|---|---|\n"
    )
    lines = []
    for r in val.rows:
        if r["error"] is not None:
            lines.append(f"| {r['drive']} | {r['vehicle']} |" + " |" * 13 + f" {r['error']} |")
            continue
        note = "; ".join(r["dp_violations"]) if r["dp_violations"] else ""
        lines.append(
            f"| {r['drive']} | {r['vehicle']} | {r['duration_s']:.0f} | {r['distance_km']:.2f} | "
            f"{r['em_soe_end']:.4f} | {r['em_soe_err']:.4f} | {r['em_soe_min']:.4f} | "
            f"{r['em_soe_max']:.4f} | {'yes' if r['em_in_window'] else 'no'} | "
            f"{r['em_fuel_g']:.2f} | {r['em_fuel_corrected_g']:.2f} | {r['dp_fuel_g']:.2f} | "
            f"{r['dp_fuel_corrected_g']:.2f} | {_f(r['gap_pct'], '+.2f')} | "
            f"{r['shortfall_steps']} | {note} |"
        )
    summ = [
        "",
        f"Summary over drives of {JUDGED_MIN_S / 60:.0f} min or more where DP ends at SOE_ref "
        f"(EM: {val.strategy}; corrected fuel with the EM run's mean lambda for EM and DP):",
        "",
        "| vehicle | drives | errors | DP answered | judged | worst abs(SOE end - ref) | "
        "worst gap [%] | within 0.02 | in window |",
        "|---|---|---|---|---|---|---|---|---|",
    ]
    for veh, s in val.summary.items():
        summ.append(
            f"| {veh} | {s['drives']} | {s['errors']} | {s['dp_answered']} | {s['judged']} | "
            f"{_f(s['worst_soe_err'], '.4f')} | {_f(s['worst_gap_pct'], '+.2f')} | "
            f"{_f(s['share_within_0p02'], '.0%')} | {s['in_window']}/{s['judged']} |"
        )
    return head + "\n".join(lines) + "\n" + "\n".join(summ) + "\n"


def validate_command(
    paths: Sequence[str],
    vehicles: Sequence[str] | None,
    out: Path | None,
    jobs: int | None,
    dp_soe_res: float,
    strategy: str = DEFAULT_STRATEGY,
) -> tuple[Validation, str]:
    """`hev-em validate`: check the arguments, run with a tqdm bar on stderr, write the
    files to `out` (validate.md, result.json, validate.png); the result and its markdown."""
    if jobs is not None and jobs < 1:
        raise ValidateError(f"--jobs {jobs}: must be at least 1")
    if strategy not in STRATEGIES or strategy == "baseline":
        online = ", ".join(n for n in STRATEGIES if n != "baseline")
        raise ValidateError(f"--strategy {strategy}: choose one of {online}")
    if not 0.0 < dp_soe_res < 0.1:
        raise ValidateError(f"--dp-resolution {dp_soe_res}: must lie in (0, 0.1)")
    roots = [Path(p) for p in paths]
    for p in roots:
        if not p.exists():
            raise ValidateError(f"{p}: no such file or directory")
    drives = collect_drives(roots)
    if not drives:
        raise ValidateError(f"no *.csv drives in {', '.join(paths)}")
    veh = [Path(v) for v in vehicles] if vehicles else default_vehicle_paths()
    for v in veh:
        load_vehicle(v)  # a bad vehicle file: ConfigError, one line, before any run
    with _bar(len(drives) * len(veh)) as tick:
        val = run_validation(
            drives,
            veh,
            roots=roots,
            dp_soe_res=dp_soe_res,
            strategy=strategy,
            jobs=jobs,
            progress=tick,
        )
    md = markdown(val)
    if out is not None:
        write_text_atomic(out / "validate.md", md)
        text = json.dumps(json_safe(val.to_json()), indent=2) + "\n"
        write_text_atomic(out / "result.json", text)
        plot_validation(val, out / "validate.png")
    return val, md


@contextmanager
def _bar(total: int) -> Iterator[Callable[[int], None] | None]:
    """A tqdm bar on stderr, one tick per drive x vehicle."""
    try:
        from tqdm import tqdm
    except ImportError:  # pinned; a bare checkout still runs
        yield None
        return
    bar = tqdm(total=total, desc="validate", unit="run", file=sys.stderr, leave=False)
    try:
        yield bar.update
    finally:
        bar.close()


def plot_validation(val: Validation, path: Path) -> Path:
    """End-SOE error and gap to DP per drive, one marker series per vehicle."""
    # matplotlib (which hev_em.analysis.plots imports) loads only when a plot is drawn
    import matplotlib.pyplot as plt

    from hev_em.analysis.plots import save_figure, style

    drives = list(dict.fromkeys(r["drive"] for r in val.rows))
    x = {d: i for i, d in enumerate(drives)}
    fig, (ax1, ax2) = plt.subplots(2, 1, figsize=(max(7.0, 0.18 * len(drives) + 3), 6.5))
    for i, veh in enumerate(val.summary):
        ok = [r for r in val.rows if r["vehicle"] == veh and r["error"] is None]
        xs = [x[r["drive"]] for r in ok]
        kw = {"ls": "none", "marker": style(i).marker, "color": style(i).color, "ms": 4}
        ax1.plot(xs, [r["em_soe_end"] - r["soe_ref"] for r in ok], **kw, label=veh)
        ax2.plot(xs, [r["gap_pct"] for r in ok], **kw, label=veh)
    for y in (-SOE_TOL, SOE_TOL):
        ax1.axhline(y, color="k", lw=0.6, ls="--")
    ax2.axhline(1.0, color="k", lw=0.6, ls="--")
    ax1.set_ylabel(f"SOE end - SOE_ref ({val.strategy})")
    ax2.set_ylabel(f"gap {val.strategy} to DP [%]")
    ax2.set_xticks(range(len(drives)))
    ax2.set_xticklabels(drives, rotation=90, fontsize=5)
    ax1.set_xticks(range(len(drives)))
    ax1.set_xticklabels([])
    ax1.legend(fontsize=7)
    fig.tight_layout()
    return save_figure(fig, path)
