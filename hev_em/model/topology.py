"""What a drive-train topology offers the law, the plant and the DP.

Every topology (P-HEV, S-HEV, S/P-HEV) is decided through one variable, the
internal battery power P_s, and the engine-on signal S (paper, sec. V): with
the engine on the fuel is convex and piecewise linear in P_s between known
kinks, with the engine off P_s ranges over an interval at zero fuel. The law
(51)-(61), the PI lambda, the plant and the DP only use this protocol, so a
topology is added by implementing it once. The engine-on fuel of a tick is an
EngineOnTick (`Topology.engine_on_context(d)`): what the tick's limits, kinks
and fuel share (engine line, split, envelope) is computed once per tick.

Sign conventions of the paper: MG powers + = generator, battery + = charging.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import NamedTuple, Protocol

from hev_em.model.battery import Battery
from hev_em.model.demand import Demand
from hev_em.model.params import VehicleParams

#: Commands closer than this to a bound are taken as on it (rounding, not a clamp).
BOUND_TOL_W = 1e-6

#: A step short by less than this (W) of its demand is served (rounding, not a shortfall).
SHORTFALL_TOL_W = 1e-3


@dataclass(slots=True)
class PowerFlow:
    """Every power of one step, as the plant applies it (SI units). A record, not changed
    once built; not frozen because a frozen construction costs several times more per tick."""

    engine_on: bool
    omega_ice_radps: float  # 0 when off
    p_m_w: float  # ICE crankshaft power
    p_em_w: float  # MG mechanical, + = generator
    p_e_w: float  # MG electric
    p_b_w: float  # battery terminals, + = charging
    p_s_w: float  # internal battery power, dE_s/dt
    p_brake_w: float  # dissipated in the friction brakes (>= 0)
    p_slip_w: float  # dissipated in the slipping clutch (>= 0)
    fuel_rate_gps: float
    p_em1_w: float = 0.0  # two-MG topologies: MG1 (S/P-HEV) or generator (S-HEV)
    p_em2_w: float = 0.0  # two-MG topologies: MG2 (S/P-HEV) or traction motor (S-HEV)


class Actuators(NamedTuple):
    """MG set-points of a command (EmCommand p_em_w, p_em1_w, p_em2_w).

    p_em_w is the sum of the MG mechanical powers; p_em1_w/p_em2_w name the
    machines of two-MG topologies (S/P-HEV: MG1, MG2; S-HEV: generator,
    traction motor) and are 0 for the P-HEV.
    """

    p_em_w: float
    p_em1_w: float = 0.0
    p_em2_w: float = 0.0


class EngineOnTick(Protocol):
    """The engine-on fuel phi(P_s) of one tick (44), (51): convex and piecewise linear
    in P_s between known kinks, on an interval set by (38)-(40) and the SOE window."""

    def limits_w(self, e_s_j: float) -> tuple[float, float] | None:
        """P_s interval with the engine on at stored energy E_s: bounds (38)-(40) and the
        SOE window; None if S = 1 is infeasible."""
        ...

    def kinks_w(self) -> tuple[float, ...]:
        """P_s where phi changes slope (the law's candidates besides the bounds, (53))."""
        ...

    def fuel_gps(self, p_s_w: float) -> float:
        """phi(P_s), the fuel rate with the engine on."""
        ...

    def zero_fuel_limit_w(self) -> float:
        """Largest P_s reached at zero fuel with the engine on (braking); -inf if none."""
        ...


class Topology(Protocol):
    """The interface of a drive train (see module doc)."""

    vehicle: VehicleParams
    battery: Battery

    def engine_on_context(self, d: Demand) -> EngineOnTick:
        """The engine-on fuel of this tick (engine line, split, ... computed once)."""
        ...

    def engine_off_limits_w(self, d: Demand, e_s_j: float) -> tuple[float, float] | None:
        """P_s interval with the engine off (54)-(58), or None when MO is infeasible."""
        ...

    def actuators(self, d: Demand, engine_on: bool, p_s_w: float) -> Actuators:
        """The MG set-points that realise P_s."""
        ...

    def apply(
        self, d: Demand, e_s_j: float, engine_on: bool, act: Actuators
    ) -> tuple[PowerFlow, bool, str] | None:
        """(PowerFlow, clamped, reason) of a command, clamped onto its bounds; None if it
        cannot be made feasible (the plant then falls back)."""
        ...

    def flow_of(self, d: Demand, engine_on: bool, act: Actuators) -> PowerFlow:
        """The PowerFlow of set-points taken as they are (no bounds check)."""
        ...

    def safe_actuators(self, d: Demand, e_s_j: float) -> tuple[Actuators, bool]:
        """The fallback, engine on with the battery idle; True if even that had to be
        clamped (demand beyond the drive train)."""
        ...

    def shortfall_w(self, d: Demand, flow: PowerFlow) -> float:
        """Drive-train power of P_d (13) that `flow` does not really deliver: the unmet
        demand its books show (negative p_brake_w) plus what it books beyond the engine's
        full load (38) or the battery's power bound (40); 0 for a step within the limits
        (docs/shortfall.md)."""
        ...


def battery_excess_w(battery: Battery, flow: PowerFlow) -> float:
    """Terminal power a flow draws or feeds beyond the battery's bounds (40), W."""
    return max(0.0, battery.p_b_min_w - flow.p_b_w) + max(0.0, flow.p_b_w - battery.p_b_max_w)


def shortfall_of(d: Demand, unmet_w: float) -> float:
    """Shortfall of a step from the power its flow cannot deliver: only while driving
    (P_d > 0; braking is always served, the friction brakes take the rest), at most P_d,
    and 0 below SHORTFALL_TOL_W."""
    if d.p_d_w <= 0.0:
        return 0.0
    short = min(unmet_w, d.p_d_w)
    return short if short > SHORTFALL_TOL_W else 0.0
