"""The plant: apply a command to the vehicle for one step, never refusing.

A command outside the car's bounds is clamped onto the nearest one it can follow; an
engine state the car cannot serve the step in (an engine-off command its MG and battery
give less than the drive asks for: a controller whose model is not the car) is projected
onto the engine-on command of the nearest P_s, the engine taking the rest
(docs/model_mismatch.md). Both are clamps, with the MG power they moved. A missing or
non-finite command, or one no engine state can serve, gets the safe fallback (engine on,
battery idle). All are reported, so the record says what really happened.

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


@dataclass(slots=True)
class PlantStep:
    """What one step did (the PlantState message in core form). A record, not changed once
    built; not frozen because a frozen construction costs several times more per tick."""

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
    moved_w: float = 0.0  # MG power a clamp moved to the engine or the brakes (0: none)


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
        m, rules, engine = self.model, self.rules, self.engine
        reason = ""
        fallback = False
        clamped = False
        held = broke = False
        applied = None
        asked: Actuators | None = None
        if engine_on is None or p_em_w is None:
            reason, fallback = "no command", True
        elif not (math.isfinite(p_em_w) and math.isfinite(p_em1_w) and math.isfinite(p_em2_w)):
            reason, fallback = "non-finite MG power", True
        else:
            act = asked = Actuators(p_em_w, p_em1_w, p_em2_w)
            if not rules.allowed(engine, engine_on):
                applied = m.apply(d, self.e_s_j, engine.on, act)
                if applied is not None:
                    held, engine_on = True, engine.on
                    reason = _held_reason(engine.on)
                else:
                    broke = True
                    reason = "minimum time broken: the held engine state cannot serve the step"
            if applied is None:
                applied = m.apply(d, self.e_s_j, engine_on, act)
            if applied is None:  # no command in its state serves the step: start the engine
                broke = broke or not rules.allowed(engine, True)
                applied = self._engine_on_nearest(d, asked, engine_on)
                engine_on = True
            if applied is None:
                reason, fallback = "no engine state can follow the command", True
        if applied is None:
            act, clamped = m.safe_actuators(d, self.e_s_j)
            engine_on = True
            flow = m.flow_of(d, True, act)
            if not rules.allowed(engine, True):  # a stopped engine inside min_off_s
                off = m.apply(d, self.e_s_j, False, Actuators(0.0))
                if off is not None:
                    flow, clamped, _ = off
                    engine_on, held = False, True
                    reason += "; " + _held_reason(False)
                else:
                    broke = True
        else:
            flow, clamped, clamp_reason = applied
            reason = reason or clamp_reason
        on = bool(engine_on)
        start_fuel_g = rules.start_fuel_of(engine, on)
        if not engine.on and on:
            self.engine_starts += 1
        self.held_steps += held
        self.broken_steps += broke
        dt = d.dt_s
        self.engine = rules.advance(engine, on, dt)
        self.e_s_j += flow.p_s_w * dt  # eq. (25)
        self.fuel_total_g += flow.fuel_rate_gps * dt
        if start_fuel_g:
            self.fuel_total_g += start_fuel_g
        self.distance_m += d.speed_mps * dt
        self.t_s = d.t_s + dt
        mode = Mode.FALLBACK if fallback else classify(on, d.p_d_w, flow.p_s_w, flow.fuel_rate_gps)
        return PlantStep(
            d.step,
            self.t_s,
            flow,
            self.e_s_j,
            m.battery.soe(self.e_s_j),
            self.fuel_total_g,
            self.distance_m,
            mode,
            clamped,
            fallback,
            reason,
            m.shortfall_w(d, flow),
            held,
            self.engine_starts,
            0.0 if asked is None or fallback or not clamped else _moved_w(asked, flow),
        )

    def _engine_on_nearest(
        self, d: Demand, asked: Actuators, engine_on: bool
    ) -> tuple[PowerFlow, bool, str] | None:
        """(M1) of docs/model_mismatch.md: the engine-on command of the P_s nearest the one
        asked for, when the car cannot follow the command in its own engine state or near
        its own point: the MG and battery give what they can, the engine the rest (a clamp)."""
        m = self.model
        limits = m.engine_on_context(d).limits_w(self.e_s_j)
        if limits is None:
            return None
        p_s_asked = m.flow_of(d, engine_on, asked).p_s_w
        p_s = min(max(p_s_asked, limits[0]), limits[1])
        applied = m.apply(d, self.e_s_j, True, m.actuators(d, True, p_s))
        if applied is None:
            return None
        state = "off" if not engine_on else "on there"
        why = (
            f"engine {state} infeasible for this car (P_s {p_s_asked:.1f} W): "
            f"engine on at P_s {applied[0].p_s_w:.1f} W"
        )
        return applied[0], True, why


def _moved_w(asked: Actuators, flow: PowerFlow) -> float:
    """Mechanical MG power [W] the plant did not apply as asked, (M2) of
    docs/model_mismatch.md (|dP_em1| + |dP_em2| for two MGs)."""
    two = abs(flow.p_em1_w - asked.p_em1_w) + abs(flow.p_em2_w - asked.p_em2_w)
    return max(abs(flow.p_em_w - asked.p_em_w), two)


def _held_reason(on: bool) -> str:
    return "engine held on: minimum on-time" if on else "engine held off: minimum off-time"
