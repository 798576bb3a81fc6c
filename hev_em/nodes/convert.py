"""Message <-> core conversion: the one module that knows both hev_em_msgs and the core types.

Every float crosses unchanged (float64 in, float64 out), so a ROS closed loop computes on the
very numbers the offline runner does. The checks here say why an incoming message cannot be
used; the nodes count such messages and answer with a safe command instead of raising.
"""

from __future__ import annotations

import math

from builtin_interfaces.msg import Time

from hev_em.model.battery import Battery
from hev_em.model.demand import Demand
from hev_em.model.topology import PowerFlow
from hev_em.sim.plant import PlantStep
from hev_em.strategy.controller import Command
from hev_em.strategy.modes import Mode
from hev_em_msgs.msg import DriveDemand, EmCommand, PlantState, StorageState

_NS_PER_S = 1_000_000_000

#: DriveDemand fields that must be finite floats for the law to use them.
_DEMAND_FLOATS = (
    "speed_mps",
    "accel_mps2",
    "grade",
    "omega_d_radps",
    "tau_d_nm",
    "p_d_w",
    "p_l_w",
    "omega_ice_radps",
    "dt_s",
)
#: Longest step a demand may have [s]. Cycles are on a 1 s grid; one step of, say, 1e300 s
#: would wind the PI lambda's integrator up so far that lambda stays at its limit for the
#: rest of the run, so such a demand is refused like a non-finite one.
MAX_DT_S = 60.0


# -- time -------------------------------------------------------------------------------------
def stamp_from_s(t_s: float) -> Time:
    """Simulation time [s] as a header stamp (nearest ns; negative or non-finite -> 0)."""
    if not math.isfinite(t_s) or t_s <= 0.0:
        return Time()
    ns = round(t_s * _NS_PER_S)
    return Time(sec=ns // _NS_PER_S, nanosec=ns % _NS_PER_S)


def s_from_stamp(stamp: Time) -> float:
    """Header stamp as seconds (exact for whole seconds, the bundled cycles' grid)."""
    return stamp.sec + stamp.nanosec / _NS_PER_S


# -- DriveDemand --------------------------------------------------------------------------------
def demand_to_msg(d: Demand) -> DriveDemand:
    """A step's demand; the stamp is the start of the step (the /clock of step k)."""
    msg = DriveDemand()
    msg.header.stamp = stamp_from_s(d.t_s)
    msg.step = d.step
    msg.speed_mps = d.speed_mps
    msg.accel_mps2 = d.accel_mps2
    msg.grade = d.grade
    msg.gear = d.gear
    msg.omega_d_radps = d.omega_d_radps
    msg.tau_d_nm = d.tau_d_nm
    msg.p_d_w = d.p_d_w
    msg.p_l_w = d.p_l_w
    msg.omega_ice_radps = d.omega_ice_radps
    msg.dt_s = d.dt_s
    msg.clutch_slipping = d.clutch_slipping
    return msg  # omega_ring / tau_ring stay 0: the core Demand has no S/P-HEV fields yet


def demand_from_msg(msg: DriveDemand) -> Demand:
    """The core Demand; t_s comes from the stamp (the law does not use it)."""
    return Demand(
        int(msg.step),
        s_from_stamp(msg.header.stamp),
        msg.dt_s,
        msg.speed_mps,
        msg.accel_mps2,
        msg.grade,
        int(msg.gear),
        msg.omega_d_radps,
        msg.tau_d_nm,
        msg.p_d_w,
        msg.p_l_w,
        msg.omega_ice_radps,
        bool(msg.clutch_slipping),
    )


def demand_problem(msg: DriveDemand, n_gears: int) -> str:
    """Why the demand cannot be used ('' if it can): non-finite or impossible fields."""
    bad = [name for name in _DEMAND_FLOATS if not math.isfinite(getattr(msg, name))]
    if bad:
        return f"non-finite {', '.join(bad)}"
    if not 0.0 < msg.dt_s <= MAX_DT_S:
        return f"dt_s {msg.dt_s!r} outside (0, {MAX_DT_S:g}] s"
    if msg.speed_mps < 0.0:
        return f"speed_mps {msg.speed_mps!r} < 0"
    if msg.omega_ice_radps < 0.0 or msg.omega_d_radps < 0.0:
        return "negative shaft speed"
    if msg.p_l_w < 0.0:
        return f"p_l_w {msg.p_l_w!r} < 0"
    if msg.gear > n_gears:
        return f"gear {msg.gear} > {n_gears}"
    return ""


# -- StorageState -------------------------------------------------------------------------------
def storage_to_msg(step: int, t_s: float, e_s_j: float, battery: Battery) -> StorageState:
    """The battery at the start of step k (what the offline runner hands the strategy)."""
    msg = StorageState()
    msg.header.stamp = stamp_from_s(t_s)
    msg.step = step
    msg.e_s_j = e_s_j
    msg.soe = battery.soe(e_s_j)
    msg.e_cap_j = battery.e_cap_j
    msg.p_b_min_w = battery.p_b_min_w
    msg.p_b_max_w = battery.p_b_max_w
    msg.soe_min = battery.soe_min
    msg.soe_max = battery.soe_max
    return msg


def e_s_from_msg(msg: StorageState) -> float:
    """E_s [J], the one field the strategy reads (float64 unchanged)."""
    return msg.e_s_j


def storage_problem(msg: StorageState, battery: Battery) -> str:
    """Why the state cannot be used ('' if it can): non-finite, or SOE outside [0, 1]."""
    if not (math.isfinite(msg.e_s_j) and math.isfinite(msg.soe)):
        return "non-finite e_s_j or soe"
    if not 0.0 <= msg.soe <= 1.0:
        return f"soe {msg.soe!r} outside [0, 1]"
    if not 0.0 <= battery.soe(msg.e_s_j) <= 1.0:
        return f"e_s_j {msg.e_s_j!r} outside [0, E_cap]"
    return ""


# -- EmCommand ----------------------------------------------------------------------------------
def command_to_msg(cmd: Command, stamp: Time) -> EmCommand:
    """The set-points; the stamp is copied from the demand it answers."""
    msg = EmCommand()
    msg.header.stamp = stamp
    msg.step = cmd.step
    msg.p_em_w = cmd.p_em_w
    msg.engine_on = cmd.engine_on
    msg.p_s_w = cmd.p_s_w
    msg.lambda_gpj = cmd.lambda_gpj
    msg.mode = int(cmd.mode)
    msg.cost_gps = cmd.cost_gps
    msg.p_em1_w = cmd.p_em1_w
    msg.p_em2_w = cmd.p_em2_w
    return msg


def command_from_msg(msg: EmCommand) -> Command:
    """The core Command; an unknown mode number reads as FALLBACK."""
    try:
        mode = Mode(msg.mode)
    except ValueError:
        mode = Mode.FALLBACK
    return Command(
        int(msg.step),
        bool(msg.engine_on),
        msg.p_em_w,
        msg.p_s_w,
        msg.lambda_gpj,
        mode,
        msg.cost_gps,
        msg.p_em1_w,
        msg.p_em2_w,
    )


def command_problem(msg: EmCommand) -> str:
    """Why the plant must not apply the command ('' if it may): non-finite set-points."""
    if not all(math.isfinite(x) for x in (msg.p_em_w, msg.p_em1_w, msg.p_em2_w, msg.p_s_w)):
        return "non-finite command"
    return ""


# -- PlantState ---------------------------------------------------------------------------------
def plant_step_to_msg(s: PlantStep) -> PlantState:
    """What step k did; the stamp is the end of the step (the next /clock)."""
    f = s.flow
    msg = PlantState()
    msg.header.stamp = stamp_from_s(s.t_s)
    msg.step = s.step
    msg.t_s = s.t_s
    msg.fuel_rate_gps = f.fuel_rate_gps
    msg.fuel_total_g = s.fuel_total_g
    msg.p_m_w = f.p_m_w
    msg.p_em_w = f.p_em_w
    msg.p_e_w = f.p_e_w
    msg.p_b_w = f.p_b_w
    msg.p_s_w = f.p_s_w
    msg.p_brake_w = f.p_brake_w
    msg.soe = s.soe
    msg.e_s_j = s.e_s_j
    msg.omega_ice_radps = f.omega_ice_radps
    msg.engine_on = f.engine_on
    msg.mode = int(s.mode)
    msg.command_clamped = s.clamped
    msg.fallback_used = s.fallback
    msg.fallback_reason = s.reason
    msg.distance_m = s.distance_m
    return msg


def plant_step_from_msg(msg: PlantState) -> PlantStep:
    """The core PlantStep. PlantState has no slip power, so flow.p_slip_w is NaN."""
    try:
        mode = Mode(msg.mode)
    except ValueError:
        mode = Mode.FALLBACK
    flow = PowerFlow(
        bool(msg.engine_on),
        msg.omega_ice_radps,
        msg.p_m_w,
        msg.p_em_w,
        msg.p_e_w,
        msg.p_b_w,
        msg.p_s_w,
        msg.p_brake_w,
        math.nan,
        msg.fuel_rate_gps,
    )
    return PlantStep(
        int(msg.step),
        msg.t_s,
        flow,
        msg.e_s_j,
        msg.soe,
        msg.fuel_total_g,
        msg.distance_m,
        mode,
        bool(msg.command_clamped),
        bool(msg.fallback_used),
        msg.fallback_reason,
    )
