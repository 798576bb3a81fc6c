"""The public API: four verbs on three nouns (vehicle, cycle, run), as FASTSim's Python API.

    import hev_em
    v = hev_em.load_vehicle("config/p_hev_midsize.yaml")
    c = hev_em.load_cycle("nedc")
    run = hev_em.simulate(v, c, strategy="ecms-pi")
    opt = hev_em.solve_dp(v, c)

Everything here is a thin composition of the layers below (cycles, model, strategy, sim, dp):
the CLI, the nodes and the tests call the same functions.
"""

from __future__ import annotations

from pathlib import Path

from hev_em.analysis.simulate_report import reported_run
from hev_em.cycles import Cycle
from hev_em.cycles import load_cycle as _load_cycle
from hev_em.dp import DEFAULT_SOE_RES, DpResult
from hev_em.dp import solve_dp as _solve_dp
from hev_em.dp.result import Terminal
from hev_em.model.demand import demand_series
from hev_em.model.factory import make_topology
from hev_em.model.params import ConfigError, VehicleParams
from hev_em.model.params import load_vehicle as _load_vehicle
from hev_em.share import default_vehicle_path
from hev_em.sim.batch import BatchResult, BatchRun
from hev_em.sim.batch import simulate_batch as _simulate_batch
from hev_em.sim.run import Run
from hev_em.sim.sensor import SoeSensor
from hev_em.strategy.modes import ModeSet


def load_vehicle(path: str | Path | None = None) -> VehicleParams:
    """A vehicle YAML file, validated (ConfigError names a bad key); None: the default P-HEV."""
    return _load_vehicle(default_vehicle_path() if path is None else path)


def load_cycle(name_or_path: str | Path) -> Cycle:
    """A bundled cycle by name, a cycle CSV or a cycle bag (CycleError names the problem)."""
    return _load_cycle(name_or_path)


def simulate(
    vehicle: VehicleParams,
    cycle: Cycle,
    strategy: str = "ecms-pi",
    *,
    lambda_gpj: float | None = None,
    modes: str | None = None,
    soe0: float | None = None,
    controller: VehicleParams | None = None,
    sensor: SoeSensor | None = None,
) -> Run:
    """Drive `cycle` with `strategy` (baseline | ecms | ecms-pi) in the plant; every signal.

    lambda_gpj fixes the equivalence factor of "ecms"; modes limits the law to some of
    MA, C, MO, R (e.g. "MO,C"); soe0 defaults to the vehicle's battery.soe0. `controller` is
    the strategy's model of the car (default: `vehicle` itself), `sensor` the bias and noise
    of the SOE it is told (docs/model_mismatch.md). run.extra holds the fields of
    `hev-em simulate --json` (analysis.simulate_report), wall_s the run itself.
    """
    model = make_topology(vehicle)
    ctrl = model if controller is None else make_topology(controller)
    if ctrl.vehicle.topology != vehicle.topology:
        raise ConfigError(f"controller {ctrl.vehicle.name}: not a {vehicle.topology} vehicle")
    mode_set = ModeSet.parse(modes) if modes is not None else None
    demand = demand_series(vehicle, cycle)
    return reported_run(
        model, demand, strategy, lambda_gpj=lambda_gpj, modes=mode_set, soe0=soe0,
        controller=ctrl, sensor=sensor,
    )  # fmt: skip


def solve_dp(
    vehicle: VehicleParams,
    cycle: Cycle,
    soe_res: float = DEFAULT_SOE_RES,
    *,
    soe0: float | None = None,
    soe_ref: float | None = None,
    terminal: Terminal = "equal",
    progress: bool | None = None,
) -> DpResult:
    """The fuel optimum over `cycle` on an SOE grid of soe_res * E_cap (the Sim2 benchmark).

    terminal "equal" ends at soe_ref (default: the vehicle's strategy.soe_ref), "at_least"
    at or above it; DpInfeasibleError says why when no decision sequence meets them.
    """
    model = make_topology(vehicle)
    demand = demand_series(vehicle, cycle)
    return _solve_dp(
        model, demand, soe_res, soe0=soe0, soe_ref=soe_ref, terminal=terminal, progress=progress
    )


def simulate_batch(
    vehicles: VehicleParams | list[VehicleParams],
    cycle: Cycle,
    runs: list[BatchRun],
    *,
    soe0: float | None = None,
) -> BatchResult:
    """Many ecms/ecms-pi runs of `cycle` at once (lambda or PI-gain sweeps; BatchRun.vehicle
    indexes `vehicles`, on the first one's drive), each equal to its simulate() (docs/batch.md)."""
    vs = [vehicles] if isinstance(vehicles, VehicleParams) else list(vehicles)
    if not vs:
        raise ValueError("simulate_batch: no vehicle")
    return _simulate_batch([make_topology(v) for v in vs], demand_series(vs[0], cycle), runs, soe0)


__all__ = [
    "BatchResult",
    "BatchRun",
    "Cycle",
    "DpResult",
    "Run",
    "VehicleParams",
    "load_cycle",
    "load_vehicle",
    "simulate",
    "simulate_batch",
    "solve_dp",
]
