"""Message <-> core conversion for the nodes, on the field tables of hev_em.messages.fields.

The tables say which message field holds which core attribute; this module sets and reads
them on ROS messages. The checks here say why an incoming message cannot be used; the nodes
count such messages and answer with a safe command instead of raising.
"""

from __future__ import annotations

import math
from typing import Any

from builtin_interfaces.msg import Time

from hev_em.messages import fields
from hev_em.messages.fields import COMMAND, DEMAND, FLOAT, PLANT, STORAGE, Fields, Storage
from hev_em.model.battery import Battery
from hev_em.model.demand import Demand
from hev_em.model.engine_state import EngineState
from hev_em.sim.plant import PlantStep
from hev_em.strategy.controller import Command
from hev_em.strategy.soe_reading import controller_e_s_j
from hev_em_msgs.msg import DriveDemand, EmCommand, PlantState, StorageState

#: DriveDemand fields that must be finite floats for the law to use them.
DEMAND_FLOATS = DEMAND.names_of(FLOAT)
#: Longest step a demand may have [s]. Cycles are on a 1 s grid; one step of, say, 1e300 s
#: would wind the PI lambda's integrator up so far that lambda stays at its limit for the
#: rest of the run, so such a demand is refused like a non-finite one.
MAX_DT_S = 60.0


# -- time and the tables ----------------------------------------------------------------------
def stamp_from_s(t_s: float) -> Time:
    """Simulation time [s] as a header stamp (nearest ns; negative or non-finite -> 0)."""
    sec, nanosec = fields.stamp_parts(t_s)
    return Time(sec=sec, nanosec=nanosec)


def s_from_stamp(stamp: Time) -> float:
    """Header stamp as seconds (exact for whole seconds, the bundled cycles' grid)."""
    return fields.seconds(stamp.sec, stamp.nanosec)


def to_msg(table: Fields, msg: Any, obj: Any, stamp: Time | None = None) -> Any:
    """Fill `msg` from the core object `obj`; its stamp is `stamp` or the object's own."""
    msg.header.stamp = stamp_from_s(table.stamp_s(obj)) if stamp is None else stamp
    for name, value in zip(table.names, table.values(obj), strict=True):
        setattr(msg, name, value)
    return msg


def from_msg(table: Fields, msg: Any) -> Any:
    """The core object of a message."""
    return table.make(table.read(msg), s_from_stamp(msg.header.stamp))


# -- DriveDemand --------------------------------------------------------------------------------
def demand_to_msg(d: Demand) -> DriveDemand:
    """A step's demand; the stamp is the start of the step (the /clock of step k)."""
    return to_msg(DEMAND, DriveDemand(), d)


def demand_from_msg(msg: DriveDemand) -> Demand:
    """The core Demand; t_s comes from the stamp (the law does not use it)."""
    return from_msg(DEMAND, msg)


def demand_problem(msg: DriveDemand, n_gears: int) -> str:
    """Why the demand cannot be used ('' if it can): non-finite or impossible fields."""
    bad = [name for name in DEMAND_FLOATS if not math.isfinite(getattr(msg, name))]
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
def storage_to_msg(
    step: int, t_s: float, e_s_j: float, battery: Battery, engine: EngineState | None = None
) -> StorageState:
    """The battery and the engine at the start of step k (what the offline runner hands the
    strategy)."""
    return to_msg(STORAGE, StorageState(), Storage.of(step, t_s, e_s_j, battery, engine))


def engine_from_msg(msg: StorageState) -> EngineState | None:
    """The engine's real state at the start of the step; None if the sender gave none."""
    return EngineState(msg.engine_running, msg.engine_state_s) if msg.engine_state_valid else None


def e_s_from_msg(msg: StorageState, battery: Battery) -> float:
    """E_s [J] in the controller's model of `battery` (hev_em.strategy.soe_reading): the
    message's float64 unchanged when the capacities agree or the message gives none."""
    return controller_e_s_j(msg.e_s_j, msg.soe, _e_cap_j(msg, battery), battery.e_cap_j)


def _e_cap_j(msg: StorageState, battery: Battery) -> float:
    """The capacity the message reports on; the model's if it gives none (0, a bare peer)."""
    return msg.e_cap_j if msg.e_cap_j > 0.0 else battery.e_cap_j


def storage_problem(msg: StorageState, battery: Battery) -> str:
    """Why the state cannot be used ('' if it can): non-finite, SOE outside [0, 1], or E_s
    outside [0, E_cap] of the battery it reports on (or of the model's, if it gives none)."""
    if not all(math.isfinite(x) for x in (msg.e_s_j, msg.soe, msg.e_cap_j)):
        return "non-finite e_s_j, soe or e_cap_j"
    if not 0.0 <= msg.soe <= 1.0:
        return f"soe {msg.soe!r} outside [0, 1]"
    if not 0.0 <= msg.e_s_j <= _e_cap_j(msg, battery):
        return f"e_s_j {msg.e_s_j!r} outside [0, E_cap]"
    if msg.engine_state_valid and not (
        math.isfinite(msg.engine_state_s) and msg.engine_state_s >= 0.0
    ):
        return f"engine_state_s {msg.engine_state_s!r} not a finite time >= 0"
    return ""


# -- EmCommand ----------------------------------------------------------------------------------
def command_to_msg(cmd: Command, stamp: Time) -> EmCommand:
    """The set-points; the stamp is copied from the demand it answers."""
    return to_msg(COMMAND, EmCommand(), cmd, stamp)


def command_from_msg(msg: EmCommand) -> Command:
    """The core Command; an unknown mode number reads as FALLBACK."""
    return from_msg(COMMAND, msg)


def command_problem(msg: EmCommand) -> str:
    """Why the plant must not apply the command ('' if it may): non-finite set-points."""
    if not all(math.isfinite(x) for x in (msg.p_em_w, msg.p_em1_w, msg.p_em2_w, msg.p_s_w)):
        return "non-finite command"
    return ""


# -- PlantState ---------------------------------------------------------------------------------
def plant_step_to_msg(s: PlantStep) -> PlantState:
    """What step k did; the stamp is the end of the step (the next /clock)."""
    return to_msg(PLANT, PlantState(), s)


def plant_step_from_msg(msg: PlantState) -> PlantStep:
    """The core PlantStep. PlantState has no slip power, so flow.p_slip_w is NaN."""
    return from_msg(PLANT, msg)
