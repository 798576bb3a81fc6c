"""The plant: apply a command to the vehicle for one step, never refusing.

A command that is missing, non-finite or infeasible gets the safe fallback
(engine on, battery idle); one slightly outside its bounds is clamped. Both
are reported, so the record says what really happened.

The plant owns the engine's state (hev_em.model.engine_state): it charges the start fuel
and keeps the minimum run and stop times. A command (or the fallback) that would switch
the engine inside a minimum time is held to the engine's present state, counted and
flagged (engine_held); only when the held state cannot serve the step does the switch go
through, and that is counted as a broken minimum time (docs/engine_starts.md).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from hev_em.model.demand import Demand
from hev_em.model.engine_state import EngineState, StartRules
from hev_em.model.topology import Actuators, PowerFlow, Topology
from hev_em.strategy.modes import Mode, classify


@dataclass(frozen=True, slots=True)
class PlantStep:
    """What one step did (the PlantState message in core form)."""

    step: int
    t_s: float  # end of the step
    flow: PowerFlow
    e_s_j: float  # after the step
    soe: float
    fuel_total_g: float
    distance_m: float
    mode: Mode
    clamped: bool
    fallback: bool
    reason: str  # why the fallback or the clamp, '' if neither
    shortfall_w: float = 0.0  # drive-train power of P_d not delivered (docs/shortfall.md)
    engine_held: bool = False  # the engine was held in its state for a minimum time
    engine_starts: int = 0  # starts so far, this step's included


class Plant:
    """State (E_s, fuel, distance, time) of one vehicle and its step function."""

    def __init__(self, model: Topology, soe0: float | None = None) -> None:
        self.model = model
        bat = model.battery
        self.e_s_j = (model.vehicle.battery.soe0 if soe0 is None else soe0) * bat.e_cap_j
        self.e_s0_j = self.e_s_j
        self.fuel_total_g = 0.0
        self.distance_m = 0.0
        self.t_s = 0.0
        self.rules = StartRules.of(model.vehicle.engine)
        self.engine: EngineState = self.rules.initial()  # at the start of the next step
        self.engine_starts = 0
        self.held_steps = 0  # commands held to keep a minimum time
        self.broken_steps = 0  # minimum times broken because the held state was infeasible

    @property
    def soe(self) -> float:
        return self.model.battery.soe(self.e_s_j)

    def step(
        self,
        d: Demand,
        engine_on: bool | None,
        p_em_w: float | None,
        p_em1_w: float = 0.0,
        p_em2_w: float = 0.0,
    ) -> PlantStep:
        """Advance one step under the command (None = no command arrived)."""
        m = self.model
        reason = ""
        fallback = False
        clamped = False
        held = False
        applied = None
        if engine_on is None or p_em_w is None:
            reason, fallback = "no command", True
        elif not all(math.isfinite(x) for x in (p_em_w, p_em1_w, p_em2_w)):
            reason, fallback = "non-finite MG power", True
        else:
            act = Actuators(p_em_w, p_em1_w, p_em2_w)
            if not self.rules.allowed(self.engine, engine_on):
                applied = m.apply(d, self.e_s_j, self.engine.on, act)
                if applied is not None:
                    held, engine_on = True, self.engine.on
                    reason = _held_reason(self.engine.on)
                else:
                    self.broken_steps += 1
                    reason = "minimum time broken: the held engine state cannot serve the step"
            if applied is None:
                applied = m.apply(d, self.e_s_j, engine_on, act)
            if applied is None:
                state = "on" if engine_on else "off"
                reason, fallback = f"engine-{state} command infeasible", True
        if applied is None:
            act, clamped = m.safe_actuators(d, self.e_s_j)
            engine_on = True
            flow = m.flow_of(d, True, act)
            if not self.rules.allowed(self.engine, True):  # a stopped engine inside min_off_s
                off = m.apply(d, self.e_s_j, False, Actuators(0.0))
                if off is not None:
                    flow, clamped, _ = off
                    engine_on, held = False, True
                    reason += "; " + _held_reason(False)
                else:
                    self.broken_steps += 1
        else:
            flow, clamped, clamp_reason = applied
            reason = reason or clamp_reason
        start_fuel_g = self.rules.start_fuel_of(self.engine, bool(engine_on))
        if not self.engine.on and engine_on:
            self.engine_starts += 1
        self.held_steps += held
        self.engine = self.rules.advance(self.engine, bool(engine_on), d.dt_s)
        self.e_s_j += flow.p_s_w * d.dt_s  # eq. (25)
        self.fuel_total_g += flow.fuel_rate_gps * d.dt_s
        if start_fuel_g:
            self.fuel_total_g += start_fuel_g
        self.distance_m += d.speed_mps * d.dt_s
        self.t_s = d.t_s + d.dt_s
        mode = (
            Mode.FALLBACK
            if fallback
            else classify(bool(engine_on), d.p_d_w, flow.p_s_w, flow.fuel_rate_gps)
        )
        return PlantStep(
            d.step,
            self.t_s,
            flow,
            self.e_s_j,
            self.soe,
            self.fuel_total_g,
            self.distance_m,
            mode,
            clamped,
            fallback,
            reason,
            m.shortfall_w(d, flow),
            held,
            self.engine_starts,
        )


def _held_reason(on: bool) -> str:
    return "engine held on: minimum on-time" if on else "engine held off: minimum off-time"
