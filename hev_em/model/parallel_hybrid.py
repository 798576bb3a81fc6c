"""The P-HEV drive train: power split (14), MG (7)-(8), battery (24), net (28).

The ISG sits on the crankshaft, the clutch between the power split and the
drive train (paper, sec. VI). Power the drive train draws at the split:

* engine running, clutch closed: P_d; while slipping at launch the engine
  turns at idle and delivers tau_d * omega_idle (the excess is slip loss);
* engine running, clutch open (neutral, standstill, braking below idle): 0;
* braking with the clutch closed: only the share r_b of P_d (front axle) can
  reach the crankshaft, the friction brakes take the rest;
* engine off (MO, R): the ISG drives or brakes through the closed clutch, the
  engine turning with it; its drag -P_m1 loads the crank only with
  `engine.drag_when_off` (the paper neglects it; docs/idealisations.md (I1)-(I4)).

With the engine on, P_m = P_split + P_em of eq. (14); below the fuel cut-off
P_m1 the engine absorbs only its drag and the friction brakes the excess. How
P_m and the slip follow from P_em in a tick is a Coupling, so that another
layout (hev_em.model.p2_layout) changes only that.
"""

from __future__ import annotations

from typing import NamedTuple

from hev_em.model.battery import Battery
from hev_em.model.demand import Demand
from hev_em.model.engine import FuelLine, FuelMap
from hev_em.model.motor_generator import MotorGenerator
from hev_em.model.params import VehicleParams
from hev_em.model.topology import (
    BOUND_TOL_W,
    Actuators,
    PowerFlow,
    battery_excess_w,
    shortfall_of,
)


class Coupling(NamedTuple):
    """Engine on, one tick: P_m = base_w + gain * P_em (before the drag floor P_m1), the
    clutch slip p_slip = slip_base_w + slip_gain * P_em, and the P_em the layout allows
    (before the MG's own bounds (39)). P1: gain 1, eq. (14)."""

    base_w: float
    gain: float
    p_em_lo_w: float
    p_em_hi_w: float
    slip_base_w: float = 0.0
    slip_gain: float = 0.0

    def p_m_w(self, p_em_w: float) -> float:
        return self.base_w + self.gain * p_em_w

    def p_em_at_w(self, p_m_w: float) -> float | None:
        """The P_em that puts the engine at P_m; None if P_m does not depend on P_em."""
        return (p_m_w - self.base_w) / self.gain if self.gain > 0.0 else None


class ParallelHybrid:
    """P-HEV topology; every other module (law, plant, DP) calls into this one."""

    def __init__(self, vehicle: VehicleParams, r_b: float | None = None) -> None:
        self.vehicle = vehicle
        self.fuel_map = FuelMap(vehicle.engine)
        self.mg = MotorGenerator.from_params(vehicle.motor_generator)
        self.battery = Battery.from_params(vehicle.battery)
        self.r_b = vehicle.chassis.r_b if r_b is None else r_b
        self.drag_when_off = vehicle.engine.drag_when_off
        self._tick: ParallelEngineOn | None = None  # the last tick's, see engine_on_context
        #: (eta_minus, eta_plus, eta_mm, eta_gm) of (24) and (7), for ParallelEngineOn.fuel_gps.
        self.etas = (self.battery.eta_minus, self.battery.eta_plus, self.mg.eta_mm, self.mg.eta_gm)
        #: (P_L, p_s_at_load_w(P_L)) of the last P_L asked (one attribute: one assignment).
        self._at_load: tuple[float, tuple[float, float, float]] | None = None

    # -- the drive train ---------------------------------------------------------
    def split_power_w(self, d: Demand, engine_on: bool) -> float:
        """Power the drive train draws at the power split (see module doc)."""
        if d.gear == 0:
            return 0.0
        if d.p_d_w >= 0.0:
            if engine_on and d.clutch_slipping:
                return d.tau_d_nm * d.omega_ice_radps
            return d.p_d_w
        if engine_on and d.clutch_slipping:
            return 0.0  # clutch opened while braking below idle
        return self.r_b * d.p_d_w

    def slip_power_w(self, d: Demand, engine_on: bool) -> float:
        if engine_on and d.clutch_slipping and d.gear > 0 and d.p_d_w > 0.0:
            return d.tau_d_nm * (d.omega_ice_radps - d.omega_d_radps)
        return 0.0

    def engine_line(self, d: Demand) -> FuelLine:
        """The fuel map (33) at the speed the ICE runs at in this step."""
        return self.fuel_map.line_at(d.omega_ice_radps)

    def coupling(self, d: Demand, line: FuelLine) -> Coupling:
        """P1, engine on: P_m = P_split + P_em (14). The engine cannot exceed full load; it
        may be motored down to its drag P_m1, and while braking the MG may not motor."""
        p_split = self.split_power_w(d, True)
        lo = line.p_m1_w - p_split
        lo = 0.0 if lo > 0.0 else lo  # min(lo, 0)
        return Coupling(p_split, 1.0, lo, line.p_max_w - p_split, self.slip_power_w(d, True))

    def drag_off_w(self, d: Demand) -> float:
        """Drag power of the engine while off but turning with the closed clutch (I1):
        T_drag(omega_d) * omega_d, T_drag = -P_m1 / omega from the map (33), held at the
        map's end torques outside it; 0 unless `engine.drag_when_off`, in neutral or at rest."""
        if not self.drag_when_off or d.gear == 0 or d.omega_d_radps <= 0.0:
            return 0.0
        w_lo, w_hi = self.fuel_map.speed_range_radps
        w_map = min(max(d.omega_d_radps, w_lo), w_hi)
        tau_drag = -self.fuel_map.line_at(w_map).p_m1_w / w_map
        return tau_drag * d.omega_d_radps

    # -- the electric path, P_s <-> P_em -------------------------------------------
    def p_em_from_p_s(self, p_s_w: float, p_l_w: float) -> float:
        """Chain (24), (28), (7): internal battery power to MG mechanical power."""
        return self.mg.mech_from_elec(self.battery.terminal_from_internal(p_s_w) + p_l_w)

    def p_s_from_p_em(self, p_em_w: float, p_l_w: float) -> float:
        """Inverse chain (55), (58), (57)."""
        return self.battery.internal_from_terminal(self.mg.elec_from_mech(p_em_w) - p_l_w)

    def p_s_at_load_w(self, p_l_w: float) -> tuple[float, float, float]:
        """P_s at the MG's bounds (39) and at P_e = 0 (the MG kink (7)) for the load P_L."""
        kept = self._at_load
        if kept is not None and kept[0] == p_l_w and p_l_w != 0.0:  # 0: keep a zero's sign
            return kept[1]
        lo = self.p_s_from_p_em(self.mg.p_em_min_w, p_l_w)
        hi = self.p_s_from_p_em(self.mg.p_em_max_w, p_l_w)
        out = (lo, hi, self.battery.internal_from_terminal(-p_l_w))
        self._at_load = (p_l_w, out)
        return out

    def tick(self, d: Demand) -> ParallelEngineOn:
        """What this demand fixes for the tick (engine line, coupling, MG bounds in P_s, the
        engine-off interval), built once: the law, the plant and shortfall_w of one tick
        ask about the same Demand (a frozen record), so the last one is kept."""
        t = self._tick
        if t is None or t.demand is not d:
            t = self._tick = ParallelEngineOn(self, d)
        return t

    # -- bounds (38)-(40) and the SOE window ---------------------------------------
    def p_s_battery_limits_w(self, d: Demand, e_s_j: float) -> tuple[float, float]:
        """P_s bounds from the battery (40), the MG (39) and the SOE window."""
        return self.tick(d).battery_limits_w(e_s_j)

    def p_em_limits_engine_on(self, c: Coupling) -> tuple[float, float]:
        """P_em bounds with the engine running: MG (39) and the layout's, ICE (38)."""
        lo, hi = self.mg.p_em_min_w, self.mg.p_em_max_w
        return (c.p_em_lo_w if c.p_em_lo_w > lo else lo), (c.p_em_hi_w if c.p_em_hi_w < hi else hi)

    def p_em_interval_engine_off(self, d: Demand) -> tuple[float, float]:
        """P_em the MG must take with the engine off: -P_d when driving, a
        share up to r_b of braking (eq. (56)); the rest goes to the brakes. With the
        drag D (I2)-(I3): -(P_d + D) driving; braking, the front share first carries D."""
        p_split = self.split_power_w(d, engine_on=False)
        drag = self.drag_off_w(d)
        if drag == 0.0:
            if p_split >= 0.0:
                return -p_split, -p_split
            return 0.0, -p_split
        if p_split >= 0.0:
            return -(p_split + drag), -(p_split + drag)
        lo = min(0.0, -d.p_d_w - drag)  # the brakes never drive: the MG motors what is missing
        return lo, max(lo, -p_split - drag)

    # -- physics of a command --------------------------------------------------------
    def flow(self, d: Demand, engine_on: bool, p_em_w: float) -> PowerFlow:
        """The powers that result from a feasible command (P_em, S)."""
        p_e = self.mg.elec_from_mech(p_em_w)
        p_b = p_e - d.p_l_w  # eq. (28)
        p_s = self.battery.internal_from_terminal(p_b)
        tick = self.tick(d)
        if engine_on:
            c = tick.coupling
            p_m = tick.p_m_w(p_em_w)  # eq. (14), drag floor
            fuel = tick.line.fuel_rate_gps(p_m)
            omega = d.omega_ice_radps
            p_slip = c.slip_base_w + c.slip_gain * p_em_w if c.slip_gain else c.slip_base_w
        else:  # the crank absorbs the drag (I1) while it turns, 0 without it
            drag = tick.drag_w
            p_m, fuel, omega, p_slip = (-drag if drag else 0.0), 0.0, 0.0, 0.0
        p_brake = p_m - d.p_d_w - p_em_w - p_slip
        return PowerFlow(engine_on, omega, p_m, p_em_w, p_e, p_b, p_s, p_brake, p_slip, fuel)

    def feasible_p_em_w(
        self, d: Demand, e_s_j: float, engine_on: bool
    ) -> tuple[float, float] | None:
        """The interval of feasible P_em for (d, E_s, S), or None if empty."""
        tick = self.tick(d)
        lo, hi = tick.battery_p_em_w(e_s_j)
        e_lo, e_hi = tick.on_p_em_w if engine_on else tick.off_p_em_w
        lo = e_lo if e_lo > lo else lo  # max(lo, e_lo)
        hi = e_hi if e_hi < hi else hi  # min(hi, e_hi)
        if lo > hi + BOUND_TOL_W:
            return None
        return lo, (hi if hi > lo else lo)

    # -- the Topology protocol (hev_em.model.topology) ------------------------------
    def engine_on_context(self, d: Demand) -> ParallelEngineOn:
        return self.tick(d)

    def engine_off_limits_w(self, d: Demand, e_s_j: float) -> tuple[float, float] | None:
        em = self.feasible_p_em_w(d, e_s_j, engine_on=False)
        if em is None:
            return None
        s_lo = self.p_s_from_p_em(em[0], d.p_l_w)
        s_hi = s_lo if em[1] == em[0] else self.p_s_from_p_em(em[1], d.p_l_w)
        return s_lo, (s_hi if s_hi > s_lo else s_lo)

    def actuators(self, d: Demand, engine_on: bool, p_s_w: float) -> Actuators:
        if not engine_on:
            lo, hi = self.tick(d).off_p_em_w
            if lo == hi:  # driving with the engine off: the MG's own point, no round trip
                return Actuators(lo)
        return Actuators(self.p_em_from_p_s(p_s_w, d.p_l_w))

    def apply(
        self, d: Demand, e_s_j: float, engine_on: bool, act: Actuators
    ) -> tuple[PowerFlow, bool, str] | None:
        interval = self.feasible_p_em_w(d, e_s_j, engine_on)
        if interval is None:
            return None
        lo, hi = interval
        p_em = act.p_em_w
        clamped, reason = False, ""
        if p_em < lo - BOUND_TOL_W or p_em > hi + BOUND_TOL_W:
            clamped, reason = True, f"P_em {p_em:.1f} W outside [{lo:.1f}, {hi:.1f}]"
        p_em = min(max(p_em, lo), hi)
        return self.flow(d, engine_on, p_em), clamped, reason

    def flow_of(self, d: Demand, engine_on: bool, act: Actuators) -> PowerFlow:
        return self.flow(d, engine_on, act.p_em_w)

    def safe_actuators(self, d: Demand, e_s_j: float) -> tuple[Actuators, bool]:
        p_em = self.mg.mech_from_elec(d.p_l_w)  # P_b = 0 in eq. (28)
        interval = self.feasible_p_em_w(d, e_s_j, True)
        if interval is None:
            return Actuators(min(max(p_em, self.mg.p_em_min_w), self.mg.p_em_max_w)), True
        lo, hi = interval
        return Actuators(min(max(p_em, lo), hi)), not (lo <= p_em <= hi)

    def shortfall_w(self, d: Demand, flow: PowerFlow) -> float:
        # The fallback books P_m = P_split + P_em (14) even beyond full load (38).
        beyond = max(0.0, flow.p_m_w - self.tick(d).line.p_max_w) if flow.engine_on else 0.0
        unmet = max(0.0, -flow.p_brake_w) + beyond + battery_excess_w(self.battery, flow)
        return shortfall_of(d, unmet)


class ParallelEngineOn:
    """One tick of the P-HEV (EngineOnTick, and what the plant's calls share): phi(P_s) is
    the fuel line (33) at the tick's engine speed, P_m = P_split + P_em (14), P_em from P_s
    through (24), (28), (7). What the Demand alone fixes is computed once, here."""

    __slots__ = (
        "_m", "demand", "line", "coupling", "p_m1_w", "drag_w", "on_p_em_w", "off_p_em_w",
        "_s_mg_w", "_s_pe0_w", "_s_on_w", "_bat",
    )  # fmt: skip

    def __init__(self, model: ParallelHybrid, d: Demand) -> None:
        self._m, self.demand = model, d
        line = self.line = model.engine_line(d)
        self.coupling = model.coupling(d, line)
        self.p_m1_w = line.p_m1_w
        self.drag_w = model.drag_off_w(d)  # (I1)
        self.on_p_em_w = model.p_em_limits_engine_on(self.coupling)  # (38), (39)
        self.off_p_em_w = model.p_em_interval_engine_off(d)  # (56)
        p_s_of, p_l = model.p_s_from_p_em, d.p_l_w
        s_lo, s_hi, self._s_pe0_w = model.p_s_at_load_w(p_l)
        self._s_mg_w = (s_lo, s_hi)
        self._s_on_w = (p_s_of(self.on_p_em_w[0], p_l), p_s_of(self.on_p_em_w[1], p_l))
        #: (E_s, battery_limits_w(E_s), the same as P_em once asked) of the last E_s asked.
        self._bat: tuple[float, tuple[float, float], tuple[float, float] | None] | None = None

    def battery_limits_w(self, e_s_j: float) -> tuple[float, float]:
        """P_s bounds from the battery (40), the MG (39) and the SOE window at E_s."""
        kept = self._bat
        if kept is not None and kept[0] == e_s_j:  # the law and the plant ask at the same E_s
            return kept[1]
        lo, hi = self._m.battery.p_s_limits_w(e_s_j, self.demand.dt_s)
        m_lo, m_hi = self._s_mg_w
        out = (m_lo if m_lo > lo else lo), (m_hi if m_hi < hi else hi)
        self._bat = (e_s_j, out, None)
        return out

    def battery_p_em_w(self, e_s_j: float) -> tuple[float, float]:
        """battery_limits_w as P_em, (24), (28), (7): the law's engine-off interval and the
        plant's bounds check of one tick both ask."""
        lo, hi = self.battery_limits_w(e_s_j)
        kept = self._bat
        if kept is not None and kept[0] == e_s_j and kept[2] is not None:
            return kept[2]
        p_em_of, p_l = self._m.p_em_from_p_s, self.demand.p_l_w
        out = (p_em_of(lo, p_l), p_em_of(hi, p_l))
        self._bat = (e_s_j, (lo, hi), out)
        return out

    def p_m_w(self, p_em_w: float) -> float:
        """P_m of (14) at P_em, floored at the drag P_m1 (fuel cut-off, (33))."""
        c = self.coupling
        p_m = c.base_w + c.gain * p_em_w
        return p_m if p_m > self.p_m1_w else self.p_m1_w  # max(P_m1, P_m)

    def limits_w(self, e_s_j: float) -> tuple[float, float] | None:
        lo, hi = self.battery_limits_w(e_s_j)
        on_lo, on_hi = self._s_on_w
        lo = on_lo if on_lo > lo else lo
        hi = on_hi if on_hi < hi else hi
        if lo > hi + BOUND_TOL_W:
            return None
        return lo, (hi if hi > lo else lo)

    def kinks_w(self) -> tuple[float, ...]:
        m, d, line, c = self._m, self.demand, self.line, self.coupling
        fixed = (
            0.0,  # battery, eq. (24)
            self._s_pe0_w,  # P_e = 0, eq. (7)
        )
        em_m1, em_m2 = c.p_em_at_w(self.p_m1_w), c.p_em_at_w(line.p_m2_w)
        if em_m1 is None or em_m2 is None:  # P_m does not depend on P_em: no engine kinks
            return fixed
        return (
            *fixed,
            m.p_s_from_p_em(em_m1, d.p_l_w),  # fuel cut-off, eq. (33)
            m.p_s_from_p_em(em_m2, d.p_l_w),  # enrichment, eq. (33)
        )

    def fuel_gps(self, p_s_w: float) -> float:
        # The law's most frequent call: p_em_from_p_s and p_m_w written out, the same
        # operations in the same order, (24), (28), (7), (14).
        eta_minus, eta_plus, eta_mm, eta_gm = self._m.etas
        a, b = eta_minus * p_s_w, p_s_w / eta_plus
        p_e = (b if b > a else a) + self.demand.p_l_w
        a, b = eta_mm * p_e, p_e / eta_gm
        c = self.coupling
        p_m = c.base_w + c.gain * (b if b > a else a)
        return self.line.fuel_rate_gps(p_m if p_m > self.p_m1_w else self.p_m1_w)

    def zero_fuel_limit_w(self) -> float:
        em = self.coupling.p_em_at_w(self.p_m1_w)
        if em is None:  # P_m whatever the MG does: zero fuel nowhere or everywhere
            burns = self.line.fuel_rate_gps(max(self.p_m1_w, self.coupling.base_w)) > 0.0
            return float("-inf") if burns else float("inf")
        return self._m.p_s_from_p_em(em, self.demand.p_l_w)
