"""`hev-em compare BAG`: a recorded run against the DP optimum on its own demand.

Everything comes from the recording: the demand stream (/hev/drive_demand)
is turned back into the DemandSeries the DP needs, the fuel and SOE come
from /hev/plant_state, lambda from /hev/em_command, and the vehicle the DP
optimises from the recording's metadata (hev_em.model.identity). A --vehicle
must be that vehicle; a recording without one (made before recordings carried
it) takes --vehicle or the bundled P-HEV, with a note.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np

from hev_em.bag import BagError, BagReader
from hev_em.dp import DpInfeasibleError, solve_dp
from hev_em.messages import fields, topics
from hev_em.model import identity
from hev_em.model.demand import DemandSeries
from hev_em.model.factory import make_topology
from hev_em.model.identity import VehicleIdentity
from hev_em.model.params import VehicleParams, load_vehicle
from hev_em.model.topology import Topology
from hev_em.share import default_vehicle_path
from hev_em.sim.run import Run

#: The channels of a recording made in the root namespace (a namespaced one is found by
#: topics.find_recorded).
DEMAND, BATTERY, COMMAND, PLANT = map(topics.resolved, topics.CLOSED_LOOP)


def _ch(reader: BagReader, root_name: str) -> str:
    """The bag's channel of a closed-loop topic: its root name, or the one namespaced name
    that ends in it (a vehicle recorded under /car1: /car1/hev/drive_demand)."""
    return topics.find_recorded(root_name.lstrip("/"), reader.topics()) or root_name


#: The DriveDemand fields, as the field table has them (step first).
_DEMAND_FIELDS = fields.DEMAND.names
#: The PlantState fields a Run has a signal for (all but the text and the distance).
_PLANT_FIELDS = tuple(
    n
    for n in fields.PLANT.names
    if n not in fields.PLANT.names_of(fields.STR) + ("distance_m", *fields.PLANT_ENGINE_FIELDS)
)


class CompareError(ValueError):
    """The recording and the vehicle do not go together, or DP has no answer for them."""


def recorded_vehicle(reader: BagReader) -> tuple[VehicleParams, VehicleIdentity] | None:
    """The vehicle a recording carries in its metadata, or None for one that carries none."""
    data = reader.mcap_metadata().get(identity.METADATA_NAME)
    return None if data is None else identity.from_metadata(data, str(reader.path))


def choose_vehicle(
    reader: BagReader, vehicle_path: str | None
) -> tuple[VehicleParams, str, str | None]:
    """The vehicle to compare with, where it came from ("recording", "--vehicle" or
    "default") and a note for the user when the recording could not confirm it.

    A --vehicle that is not the recorded one (another hash) is a CompareError naming both.
    """
    bag = reader.path
    recorded = recorded_vehicle(reader)
    given = load_vehicle(vehicle_path) if vehicle_path else None
    if recorded is not None:
        vehicle, rec = recorded
        if given is not None:
            mine = VehicleIdentity.of(given)
            if mine.sha256 != rec.sha256:
                raise CompareError(
                    f"{bag}: recorded with vehicle {rec.label()}, not --vehicle {mine.label()} "
                    f"from {vehicle_path}; leave out --vehicle to use the recorded one"
                )
        return vehicle, "recording", None
    if given is not None:
        note = f"{bag} does not say which vehicle made it; using --vehicle {vehicle_path}"
        return given, "--vehicle", note
    path = default_vehicle_path()
    vehicle = load_vehicle(path)
    note = (
        f"{bag} does not say which vehicle made it; using the bundled {vehicle.name} "
        f"({path.name}); pass --vehicle for another"
    )
    return vehicle, "default", note


def _last_per_step(arrays: dict[str, np.ndarray]) -> dict[str, np.ndarray]:
    """One entry per step (the last one recorded), ordered by step."""
    steps = arrays["step"].astype(np.int64)
    order = np.argsort(steps, kind="stable")
    steps_sorted = steps[order]
    last = np.r_[steps_sorted[1:] != steps_sorted[:-1], True]
    idx = order[last]
    return {k: v[idx] for k, v in arrays.items()}


def demand_from_bag(reader: BagReader, name: str) -> DemandSeries:
    """The DemandSeries of a recording, one step per recorded step index."""
    a = _last_per_step(reader.to_arrays(_ch(reader, DEMAND), _DEMAND_FIELDS))
    steps = a["step"]
    if steps.size == 0:
        raise BagError(f"{name}: no {DEMAND} messages")
    if np.any(np.diff(steps) != 1) or steps[0] != 0:
        raise BagError(f"{name}: {DEMAND} steps are not 0..N-1 without gaps")
    # A demand em_node would refuse (non-finite, negative speed, no step length) has no DP
    # answer either: say which step, rather than report a benchmark of garbage.
    for field in _DEMAND_FIELDS[1:]:
        bad = np.flatnonzero(~np.isfinite(a[field].astype(np.float64)))
        if bad.size:
            raise BagError(f"{name}: {DEMAND} step {steps[bad[0]]}: non-finite {field}")
    for field, ok in (("speed_mps", a["speed_mps"] >= 0.0), ("dt_s", a["dt_s"] > 0.0)):
        bad = np.flatnonzero(~ok)
        if bad.size:
            value = a[field][bad[0]]
            raise BagError(f"{name}: {DEMAND} step {steps[bad[0]]}: {field} {value!r} out of range")
    dt = a["dt_s"].astype(np.float64)
    t = np.concatenate([[0.0], np.cumsum(dt)[:-1]])
    v = a["speed_mps"].astype(np.float64)
    dtypes = {fields.INT: np.int64, fields.BOOL: np.bool_}
    series: dict[str, Any] = {
        fields.DEMAND.core_name(n): a[n].astype(dtypes.get(kind, np.float64))
        for n, _, kind in fields.DEMAND.table
        if n != "step"
    }
    return DemandSeries(cycle_name=name, t_s=t, distance_m=float(np.sum(v * dt)), **series)


#: The Run signals taken from PlantState, as the field table names them in the core.
_PLANT_SIGNALS = tuple(fields.PLANT.core_name(n) for n in _PLANT_FIELDS[2:])


def run_from_bag(
    reader: BagReader, demand: DemandSeries, e_s0_j: float, model: Topology, name: str
) -> Run:
    """The recorded closed loop as a Run (what the plant applied, step by step)."""
    p = _last_per_step(reader.to_arrays(_ch(reader, PLANT), _PLANT_FIELDS))
    lam = np.zeros(demand.n_steps)
    if _ch(reader, COMMAND) in reader.topics():
        c = _last_per_step(reader.to_arrays(_ch(reader, COMMAND), ("step", "lambda_gpj")))
        idx = c["step"].astype(np.int64)
        ok = idx < demand.n_steps
        lam[idx[ok]] = c["lambda_gpj"][ok]
    del p["log_time_ns"]  # to_arrays adds it; the field table has no such field
    f = {fields.PLANT.core_name(k): v.astype(np.float64) for k, v in p.items()}
    signals = {
        "step": f["step"],
        "t_s": f["t_s"],
        "v_mps": demand.speed_mps,
        "a_mps2": demand.accel_mps2,
        "gear": demand.gear.astype(np.float64),
        "p_d_w": demand.p_d_w,
        **{k: f[k] for k in _PLANT_SIGNALS},
        "lambda_gpj": lam,
    }
    v = model.vehicle
    return Run(
        demand.cycle_name,
        f"recorded {name}",
        v.name,
        model.battery.e_cap_j,
        e_s0_j,
        v.engine.fuel_density_gpl,
        signals,
    )


def compare_bag(
    bag: Path,
    vehicle_path: str | None = None,
    soe_res: float = 5e-5,
    out_dir: Path | None = None,
) -> tuple[dict[str, Any], str]:
    """The run's fuel, its SOE-corrected fuel, DP on the recorded demand and the gap; with
    out_dir also the recorded run's timeseries.csv, DP's and a Fig.-5 plot of both."""
    reader = BagReader(bag)
    if reader.truncated and reader.message_count == 0:
        raise BagError(f"{bag}: truncated before its first complete chunk; nothing to compare")
    for topic in (DEMAND, PLANT, BATTERY):
        if _ch(reader, topic) not in reader.topics():
            raise BagError(f"{bag}: no {topic} topic; is this a closed-loop recording?")
    vehicle, vehicle_from, note = choose_vehicle(reader, vehicle_path)
    ident = VehicleIdentity.of(vehicle)
    model = make_topology(vehicle)
    demand = demand_from_bag(reader, bag.stem)
    plant = _last_per_step(
        reader.to_arrays(
            _ch(reader, PLANT), ("step", "fuel_total_g", "e_s_j", "soe", "fallback_used")
        )
    )
    battery = _last_per_step(reader.to_arrays(_ch(reader, BATTERY), ("step", "e_s_j")))
    if plant["step"].size != demand.n_steps:
        raise BagError(
            f"{bag}: {plant['step'].size} plant states for {demand.n_steps} demand steps "
            "(truncated recording?)"
        )
    e_s0 = float(battery["e_s_j"][0])
    e_end = float(plant["e_s_j"][-1])
    fuel = float(plant["fuel_total_g"][-1])
    lam_mean = 0.0
    if _ch(reader, COMMAND) in reader.topics():
        lam = reader.to_arrays(_ch(reader, COMMAND), ("lambda_gpj",))["lambda_gpj"].astype(
            np.float64
        )
        lam_mean = float(np.mean(lam[np.isfinite(lam)])) if lam.size else 0.0
    corrected = fuel - lam_mean * (e_end - e_s0)
    soe0 = e_s0 / model.battery.e_cap_j
    try:
        dp = solve_dp(model, demand, soe_res, soe0=soe0, soe_ref=soe0, progress=False)
    except DpInfeasibleError as exc:  # with a note: most likely not the recorded vehicle
        where = f"; {note}" if note else ""
        raise CompareError(
            f"{bag}: no DP answer with vehicle {ident.label()}: {exc}{where}"
        ) from None
    gap = 100.0 * (corrected / dp.fuel_g - 1.0)
    obj: dict[str, Any] = {
        "bag": str(bag),
        "vehicle": vehicle.name,
        "vehicle_sha256": ident.sha256,
        "vehicle_from": vehicle_from,
        "vehicle_note": note,
        "steps": demand.n_steps,
        "distance_m": demand.distance_m,
        "fuel_g": fuel,
        "fuel_corrected_g": corrected,
        "lambda_mean_gpj": lam_mean,
        "soe_start": soe0,
        "soe_end": e_end / model.battery.e_cap_j,
        "fallback_steps": int(np.sum(plant["fallback_used"])),
        "dp_fuel_g": dp.fuel_g,
        "dp_soe_end": dp.soe_end,
        "dp_soe_resolution": soe_res,
        "gap_pct": gap,
        "truncated": reader.truncated,
    }
    if out_dir is not None:
        from hev_em.analysis.plots import plot_run  # matplotlib: loaded only for a plot

        recorded = run_from_bag(reader, demand, e_s0, model, bag.stem)
        recorded.write(out_dir / "run")
        dp_run = dp.to_run()
        dp_run.write(out_dir / "dp")
        names = ["recorded closed loop", "DP on the recorded demand"]
        plot_run([recorded, dp_run], out_dir / "fig5.png", "recorded closed loop and DP", names)
    text = (
        f"{bag}: {demand.n_steps} steps, {demand.distance_m / 1e3:.3f} km\n"
        f"| run | fuel [g] | SOE end | fuel, SOE-corrected [g] |\n|---|---|---|---|\n"
        f"| recorded | {fuel:.2f} | {obj['soe_end']:.4f} | {corrected:.2f} |\n"
        f"| DP on the recorded demand | {dp.fuel_g:.2f} | {dp.soe_end:.4f} | {dp.fuel_g:.2f} |\n"
        f"gap of the recorded run to DP: {gap:+.2f} %"
    )
    return obj, text
