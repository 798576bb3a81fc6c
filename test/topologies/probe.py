"""The tests' only door to the Topology per-tick protocol (hev_em.model.topology).

The law, the plant and the DP reach a drive train through engine_on_context and the
calls that take its result; tests that look beneath the law (its raw intervals, phi,
the kinks) call these functions instead, so that the protocol's signatures live in
this one file. Everything else in the tests goes through the public API.
"""

from __future__ import annotations

from collections.abc import Iterable

import numpy as np
import numpy.typing as npt

from hev_em.model.demand import Demand
from hev_em.model.topology import EngineOnTick, Topology

FloatArray = npt.NDArray[np.float64]


def engine_on_context(model: Topology, d: Demand) -> EngineOnTick:
    """The tick's engine-on fuel phi(P_s), computed once."""
    return model.engine_on_context(d)


def engine_on_interval(model: Topology, d: Demand, e_s_j: float) -> tuple[float, float] | None:
    """P_s with the engine on, before any mode exclusion of the law."""
    return model.engine_on_context(d).limits_w(e_s_j)


def engine_off_interval(model: Topology, d: Demand, e_s_j: float) -> tuple[float, float] | None:
    """P_s with the engine off (MO, R), before any mode exclusion of the law."""
    return model.engine_off_limits_w(d, e_s_j)


def kinks(model: Topology, d: Demand) -> tuple[float, ...]:
    """P_s where phi, the engine-on fuel, changes slope."""
    return model.engine_on_context(d).kinks_w()


def engine_on_fuel_gps(model: Topology, d: Demand, p_s_w: float) -> float:
    """phi(P_s): the fuel rate with the engine on."""
    return model.engine_on_context(d).fuel_gps(p_s_w)


def engine_on_fuel_array(model: Topology, d: Demand, p_s_w: Iterable[float]) -> FloatArray:
    """phi at many P_s of one tick (the tick computed once)."""
    tick = model.engine_on_context(d)
    return np.array([tick.fuel_gps(float(p)) for p in p_s_w])


def zero_fuel_limit(model: Topology, d: Demand) -> float:
    """The largest P_s the running engine reaches at zero fuel; -inf if it always burns."""
    return model.engine_on_context(d).zero_fuel_limit_w()
