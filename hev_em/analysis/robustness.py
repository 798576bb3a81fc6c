"""Robustness study: the controller drives a car its model is not (docs/model_mismatch.md).

One row per perturbation of the car (mass, each efficiency, battery capacity, P_L, the fuel
map's slopes) or of the battery reading (SOE bias, noise), and their worst combination. For
each row and cycle, the nominal controller (its model: the vehicle file as given) drives the
perturbed car; it is compared with the controller that knows the car (model = car, exact
reading) and with DP on the true car. SOE-corrected fuel is Run.fuel_corrected_g() of each
run with its own mean lambda; DP ends at SOE_ref (corrected = fuel).
"""

from __future__ import annotations

import math
from collections.abc import Callable, Iterable
from dataclasses import dataclass, field
from typing import Any

from hev_em.cycles import load_cycle
from hev_em.dp import solve_dp
from hev_em.model.demand import DemandSeries, demand_series
from hev_em.model.factory import make_topology
from hev_em.model.overrides import get_value, with_overrides
from hev_em.model.params import VehicleParams
from hev_em.model.topology import Topology
from hev_em.sim.run import Run
from hev_em.sim.sensor import SoeSensor
from hev_em.sim.simulate import simulate
from hev_em.strategy.factory import make_strategy

DEFAULT_CYCLES = ("nedc", "wltc3b", "ftp75")
#: Targets of a single perturbation (issue 16): corrected fuel within 2 % of the controller
#: that knows the car, end SOE within 0.03 of SOE_ref.
FUEL_GAP_TARGET = 0.02
SOE_TARGET = 0.03
NOISE_SEED = 2026
_MG_SECTIONS = ("motor_generator", "generator", "mg2")


@dataclass(frozen=True)
class Perturbation:
    """A change of the car (dotted-key overrides) and/or of the battery reading."""

    label: str
    group: str  # the two directions of one quantity share a group (worst combination)
    overrides: dict[str, Any] = field(default_factory=dict)
    sensor: SoeSensor = field(default_factory=SoeSensor)


def _scaled_slopes(v: VehicleParams, k: float) -> dict[str, Any]:
    """The fuel map's slopes times k: eq. (33)'s alpha_1 h_f, alpha_2 h_f, or for a 2-D map
    the fuel above its lowest-torque column (f(tau) = f(tau_0) + k (f(tau) - f(tau_0)))."""
    if v.engine_map is not None:
        rows = [[r[0] + k * (f - r[0]) for f in r] for r in v.engine_map.fuel_gps]
        return {"engine_map.fuel_gps": rows}
    return {
        "engine.alpha1_hf": [a * k for a in v.engine.alpha1_hf],
        "engine.alpha2_hf": [a * k for a in v.engine.alpha2_hf],
    }


def perturbations(v: VehicleParams) -> list[Perturbation]:
    """The study's single perturbations of vehicle ``v`` (issue 16's list)."""
    mass = v.chassis.mass_kg
    rows = [
        Perturbation("mass -15 %", "mass", {"chassis.mass_kg": 0.85 * mass}),
        Perturbation("mass +20 %", "mass", {"chassis.mass_kg": 1.20 * mass}),
    ]
    keys = [
        f"{s}.{k}" for s in _MG_SECTIONS if getattr(v, s) is not None for k in ("eta_mm", "eta_gm")
    ]
    for key in [*keys, "battery.eta_bat"]:
        rows.append(Perturbation(f"{key} -5 points", key, {key: get_value(v, key) - 0.05}))
    rows.append(
        Perturbation(
            "battery capacity -20 %", "e_cap", {"battery.e_cap_j": 0.8 * v.battery.e_cap_j}
        )
    )
    for dp in (200.0, -200.0):
        rows.append(Perturbation(f"P_L {dp:+.0f} W", "p_l", {"p_aux_w": max(0.0, v.p_aux_w + dp)}))
    for k in (1.05, 0.95):
        rows.append(
            Perturbation(f"fuel-map slopes {100 * (k - 1):+.0f} %", "slopes", _scaled_slopes(v, k))
        )
    for b in (0.02, -0.02):
        rows.append(Perturbation(f"SOE bias {b:+.2f}", "bias", sensor=SoeSensor(bias=b)))
    rows.append(
        Perturbation("SOE noise sigma 0.005", "noise", sensor=SoeSensor(0.0, 0.005, NOISE_SEED))
    )
    return rows


def combine(label: str, parts: Iterable[Perturbation]) -> Perturbation:
    """All of ``parts`` at once (one sensor: the biased one plus the noise)."""
    overrides: dict[str, Any] = {}
    bias, sigma = 0.0, 0.0
    for p in parts:
        overrides.update(p.overrides)
        bias, sigma = bias + p.sensor.bias, max(sigma, p.sensor.sigma)
    return Perturbation(label, "combination", overrides, SoeSensor(bias, sigma, NOISE_SEED))


@dataclass
class Cell:
    """One perturbation on one cycle: the mismatched run, its references, the gaps."""

    cycle: str
    fuel_g: float
    corrected_g: float
    known_corrected_g: float
    dp_fuel_g: float | None
    soe_end: float
    soe_ref: float
    clamps: int
    fallbacks: int
    known_fallbacks: int  # of the controller that knows the car: demands beyond the car
    moved_j: float

    @property
    def gap_known(self) -> float:
        return self.corrected_g / self.known_corrected_g - 1.0

    @property
    def gap_dp(self) -> float:
        return math.nan if self.dp_fuel_g is None else self.corrected_g / self.dp_fuel_g - 1.0

    def meets(self) -> bool:
        """Issue 16's targets: fuel within 2 %, end SOE within 0.03, no fallback of its own."""
        fuel_ok = abs(self.gap_known) <= FUEL_GAP_TARGET
        soe_ok = abs(self.soe_end - self.soe_ref) <= SOE_TARGET
        return fuel_ok and soe_ok and self.fallbacks <= self.known_fallbacks

    def as_dict(self) -> dict[str, Any]:
        out = dict(self.__dict__)
        out.update(gap_known=self.gap_known, gap_dp=self.gap_dp, meets_targets=self.meets())
        return out


def _run(car: Topology, demand: DemandSeries, controller: Topology, sensor: SoeSensor) -> Run:
    """ecms-pi on `controller`'s model driving `car`, told the SOE through `sensor`."""
    law = make_strategy(controller, "ecms-pi")
    return simulate(car, demand, law, sensor=sensor, controller_e_cap_j=controller.battery.e_cap_j)


class Study:
    """Runs the rows of one vehicle, caching what several rows share (DP of a car)."""

    def __init__(
        self,
        vehicle: VehicleParams,
        cycles: Iterable[str] = DEFAULT_CYCLES,
        dp: bool = True,
        progress: Callable[[str], None] | None = None,
    ) -> None:
        self.vehicle, self.cycles, self.dp = vehicle, list(cycles), dp
        self._cycles = {c: load_cycle(c) for c in self.cycles}  # read once, every row
        self._nominal = make_topology(vehicle)
        self._dp: dict[tuple[str, str], float | None] = {}
        self._progress = progress

    def _dp_fuel(self, car: Topology, demand: DemandSeries, key: str, cycle: str) -> float | None:
        if not self.dp:
            return None
        if (key, cycle) not in self._dp:
            res = solve_dp(car, demand, relax=True, progress=False)
            self._dp[(key, cycle)] = None if res.violations else res.fuel_g
        return self._dp[(key, cycle)]

    def cells(self, p: Perturbation) -> list[Cell]:
        """The row of perturbation ``p`` over the study's cycles."""
        if self._progress is not None:
            self._progress(p.label)
        vehicle = with_overrides(self.vehicle, p.overrides, f"{self.vehicle.name} ({p.label})")
        car = make_topology(vehicle)
        key = repr(sorted(p.overrides.items()))
        out = []
        for cycle in self.cycles:
            demand = demand_series(vehicle, self._cycles[cycle])
            run = _run(car, demand, self._nominal, p.sensor)
            known = _run(car, demand, car, SoeSensor())
            s = run.summary()
            out.append(
                Cell(
                    cycle,
                    run.fuel_g,
                    run.fuel_corrected_g(),
                    known.fuel_corrected_g(),
                    self._dp_fuel(car, demand, key, cycle),
                    s["soe_end"],
                    vehicle.strategy.soe_ref,
                    s["clamped_steps"],
                    s["fallback_steps"],
                    known.summary()["fallback_steps"],
                    s["clamp_moved_energy_j"],
                )
            )
        return out

    def rows(self) -> list[tuple[Perturbation, list[Cell]]]:
        """Every single perturbation, then their worst combination (per group, the direction
        with the larger mean corrected-fuel gap to the controller that knows the car)."""
        rows = [(p, self.cells(p)) for p in perturbations(self.vehicle)]
        worst: dict[str, tuple[float, Perturbation]] = {}
        for p, cells in rows:
            gap = sum(c.gap_known for c in cells) / len(cells)
            if p.group not in worst or gap > worst[p.group][0]:
                worst[p.group] = (gap, p)
        combo = combine("worst combination", [p for _, p in worst.values()])
        rows.append((combo, self.cells(combo)))
        return rows


def markdown(vehicle: str, rows: list[tuple[Perturbation, list[Cell]]]) -> str:
    """The README tables: one per cycle, a line per perturbation. Fallbacks read "n (k)":
    n of this run, k of the controller that knows the car (demands beyond the car)."""
    out = []
    for i, cycle in enumerate(c.cycle for c in rows[0][1]):
        out += [
            f"{vehicle}, {cycle}:",
            "",
            "| perturbation | fuel g | corrected g | vs knows the car | vs DP | SOE end "
            "| clamps | fallbacks | targets |",
            "|---|---|---|---|---|---|---|---|---|",
        ]
        for p, cells in rows:
            c = cells[i]
            dp = "n/a" if math.isnan(c.gap_dp) else f"{100 * c.gap_dp:+.2f} %"
            met = "(combination)" if p.group == "combination" else "met" if c.meets() else "missed"
            out.append(
                f"| {p.label} | {c.fuel_g:.1f} | {c.corrected_g:.1f} | {100 * c.gap_known:+.2f} % "
                f"| {dp} | {c.soe_end:.3f} | {c.clamps} | {c.fallbacks} ({c.known_fallbacks}) "
                f"| {met} |"
            )
        out.append("")
    return "\n".join(out).rstrip("\n")


def cells_from_json(obj: dict[str, Any]) -> list[tuple[Perturbation, list[Cell]]]:
    """The rows of a result.json written by ``hev-em robustness --out`` (for tables)."""
    fields = Cell.__dataclass_fields__
    rows = []
    for r in obj["rows"]:
        group = "combination" if r["perturbation"] == "worst combination" else r["perturbation"]
        p = Perturbation(r["perturbation"], group, r["overrides"])
        rows.append((p, [Cell(**{k: v for k, v in c.items() if k in fields}) for c in r["cells"]]))
    return rows
