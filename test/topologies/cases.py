"""What the shared suite varies per car, and random operating points of each car.

``Profile`` holds the per-car numbers of the tests in test/topologies: the range of
random ticks (each car's own limits), the constant lambda of its NEDC runs and the bands
its cycle results are held to.
"""

from __future__ import annotations

import functools
from dataclasses import dataclass
from pathlib import Path

import yaml
from hypothesis import strategies as st

from hev_em.cycles import load_cycle
from hev_em.model.demand import Demand, DemandSeries, demand_series
from hev_em.model.factory import make_topology
from hev_em.model.paper import paper_vehicle
from hev_em.model.params import VehicleParams, load_vehicle, vehicle_from_dict
from hev_em.model.topology import Topology
from hev_em.sim.run import Run
from hev_em.sim.simulate import simulate
from hev_em.strategy.factory import make_strategy

CONFIG = Path(__file__).resolve().parents[2] / "config"

CYCLES = ("nedc", "wltc3b", "ftp75")
#: Charge-sustaining band of the PI lambda (71): |SOE(t_e) - SOE_ref| <= 2 % SOE.
CS_BAND = 0.02


@dataclass(frozen=True)
class Profile:
    """Per-car numbers of the shared suite."""

    vehicle_file: str
    #: Random operating points: speeds (besides standstill) and tractive forces, m/s and N.
    speed_mps: tuple[float, float]
    force_n: tuple[float, float]
    #: Constant lambda of the NEDC 'ecms' run, near the car's Sim3 lambda (g/J).
    nedc_lambda_gpj: float
    #: Baseline (engine on, battery idle) on NEDC, L/100 km.
    baseline_l_per_100km: tuple[float, float]
    #: Largest |SOE - SOE_ref| along a PI run (the end is held to cs_band).
    pi_wander: float
    #: Keys changed from the vehicle file, section -> key -> value ("" = top level): the
    #: switches beyond the paper's idealisations (docs/idealisations.md).
    overrides: tuple[tuple[str, str, object], ...] = ()
    #: The PI lambda's end-SOE band on the cycles (the gains were tuned on the paper's car).
    cs_band: float = CS_BAND
    #: The baseline can keep the battery idle at every step (not the P2 at rest: P_L).
    baseline_idle: bool = True


PROFILES = {
    # 5-speed manual, clutch slip at launch; 2.0 L class.
    # pi_wander 0.16: with the file's engine starts the PI run wanders to 0.151 on NEDC
    # (0.12 held with free starts).
    "p_hev": Profile(
        "p_hev_midsize.yaml", (0.1, 38.0), (-6000.0, 5000.0), 7.76e-5, (6.0, 9.0), 0.16
    ),
    # Range extender: drive beyond the 90 kW motor, hard braking.
    "s_hev": Profile("s_hev.yaml", (0.1, 40.0), (-8000.0, 6000.0), 7.6e-5, (4.5, 7.0), 0.05),
    # Power split: high speeds make MO infeasible (MG1's speed limit).
    "sp_hev": Profile("sp_hev.yaml", (0.2, 45.0), (-6000.0, 4500.0), 6.6e-5, (3.5, 6.0), 0.1),
    # The paper's P-HEV without two idealisations: engine drag while off, a lossy gearbox.
    # Its PI gains are the paper car's, not tuned for it: it ends 0.022-0.065 below SOE_ref
    # (WLTC 3b the worst), a measured limit, not a target.
    "p1_losses": Profile(
        "p_hev_midsize.yaml",
        (0.1, 38.0),
        (-6000.0, 5000.0),
        7.68e-5,
        (6.0, 9.5),
        0.08,
        (("engine", "drag_when_off", True), ("transmission", "efficiency", 0.97)),
        0.07,
    ),
    # The P2 layout (clutch between engine and MG) with the lossy gearbox. pi_wander 0.16 as
    # the P-HEV's: with the file's engine starts the PI run wanders to 0.147 on NEDC.
    "p2_hev": Profile(
        "p_hev_midsize.yaml",
        (0.1, 38.0),
        (-6000.0, 5000.0),
        7.76e-5,
        (6.0, 9.5),
        0.16,
        (("", "layout", "p2"), ("transmission", "efficiency", 0.97)),
        baseline_idle=False,
    ),  # fmt: skip
}


def profile_vehicle(profile: Profile) -> VehicleParams:
    """The profile's vehicle file with its overrides."""
    path = CONFIG / profile.vehicle_file
    if not profile.overrides:
        return load_vehicle(path)
    data = yaml.safe_load(path.read_text(encoding="utf-8"))
    for section, key, value in profile.overrides:
        (data[section] if section else data)[key] = value
    return vehicle_from_dict(data, str(path))


def make_demand(
    vehicle: VehicleParams, v_mps: float, force_n: float, p_l_w: float, gear: int = 1
) -> Demand:
    """One tick as demand_series builds it, eq. (11)-(13), for a speed and a force, with
    the gearbox losses (I5)-(I6)."""
    tr, ch = vehicle.transmission, vehicle.chassis
    idle = vehicle.engine.idle_speed_radps
    if v_mps == 0.0:
        return Demand(0, 0.0, 1.0, 0.0, 0.0, 0.0, 0, 0.0, 0.0, 0.0, p_l_w, idle, False)
    ratio = tr.gear_ratios[gear - 1]
    omega_d = tr.final_drive / ch.wheel_radius_m * ratio * v_mps
    loss = 1.0 / tr.efficiency if force_n > 0.0 else tr.efficiency
    tau = ch.wheel_radius_m / tr.final_drive * force_n / ratio * loss
    return Demand(
        0, 0.0, 1.0, v_mps, 0.0, 0.0, gear, omega_d, tau, tau * omega_d, p_l_w,
        max(idle, omega_d), omega_d < idle,
    )  # fmt: skip


@st.composite
def demands(draw: st.DrawFn, vehicle: VehicleParams, profile: Profile) -> Demand:
    """Physically consistent ticks: standstill, launch, cruise, braking, in any gear."""
    v = draw(st.one_of(st.just(0.0), st.floats(*profile.speed_mps)))
    if v == 0.0:
        return make_demand(vehicle, 0.0, 0.0, draw(st.floats(0.0, 1500.0)))
    gear = draw(st.integers(1, len(vehicle.transmission.gear_ratios)))
    force = draw(st.floats(*profile.force_n))
    return make_demand(vehicle, v, force, draw(st.floats(0.0, 1500.0)), gear)


def soes(vehicle: VehicleParams) -> st.SearchStrategy[float]:
    return st.floats(vehicle.battery.soe_min, vehicle.battery.soe_max)


lambdas = st.floats(0.0, 2.0e-4)


# -- one model per car, and its cycle runs, shared by every test of the session -----------
@functools.cache
def car_model(car: str) -> Topology:
    """The drive train of the car's vehicle file, as make_topology builds it."""
    return make_topology(profile_vehicle(PROFILES[car]))


@functools.cache
def paper_model(car: str) -> Topology:
    """The car as the paper idealises it: free engine starts (hev_em.model.paper)."""
    return make_topology(paper_vehicle(car_model(car).vehicle))


@functools.cache
def car_demand(car: str, cycle: str) -> DemandSeries:
    return demand_series(car_model(car).vehicle, load_cycle(cycle))


@functools.cache
def car_run(car: str, cycle: str, strategy: str, paper: bool = False) -> Run:
    """A whole-cycle run (read-only: tests share it); 'ecms' at the profile's lambda.
    paper: on the paper's free-start vehicle (paper_model)."""
    model = paper_model(car) if paper else car_model(car)
    lam = PROFILES[car].nedc_lambda_gpj if strategy == "ecms" else None
    return simulate(model, car_demand(car, cycle), make_strategy(model, strategy, lam))
