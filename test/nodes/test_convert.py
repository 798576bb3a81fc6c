"""Message <-> core conversion keeps every float64 bit and every flag (no ROS graph needed)."""

from __future__ import annotations

import math
import struct

import pytest

from hev_em.model.parallel_hybrid import ParallelHybrid
from hev_em.nodes import convert
from hev_em.sim.plant import Plant
from hev_em.strategy.controller import Command
from hev_em.strategy.modes import Mode
from hev_em_msgs.msg import EmCommand, StorageState


def _bits(x: float) -> bytes:
    return struct.pack("<d", x)


def _serialized_round_trip(msg: object) -> object:
    """Through CDR, as DDS carries it."""
    from rclpy.serialization import deserialize_message, serialize_message

    return deserialize_message(serialize_message(msg), type(msg))


def test_every_demand_of_nedc_round_trips_bit_exactly(nedc_demand) -> None:
    for d in nedc_demand.steps():
        back = convert.demand_from_msg(_serialized_round_trip(convert.demand_to_msg(d)))
        assert back == d
        for name in ("speed_mps", "accel_mps2", "p_d_w", "tau_d_nm", "omega_ice_radps"):
            assert _bits(getattr(back, name)) == _bits(getattr(d, name)), (d.step, name)


def test_storage_carries_e_s_exactly(model: ParallelHybrid) -> None:
    e_s = 0.1 + 1.5e6 / 3.0  # a value with a full mantissa
    msg = _serialized_round_trip(convert.storage_to_msg(7, 7.0, e_s, model.battery))
    assert isinstance(msg, StorageState)
    assert _bits(convert.e_s_from_msg(msg, model.battery)) == _bits(e_s)
    assert msg.step == 7 and msg.soe == model.battery.soe(e_s)
    assert convert.storage_problem(msg, model.battery) == ""


@pytest.mark.parametrize(
    ("field", "value"),
    [("soe", 1.5), ("soe", -0.1), ("soe", math.nan), ("e_s_j", math.inf), ("e_s_j", 3e6)],
)
def test_storage_problems_are_named(model: ParallelHybrid, field: str, value: float) -> None:
    msg = convert.storage_to_msg(0, 0.0, 1e6, model.battery)
    setattr(msg, field, value)
    assert convert.storage_problem(msg, model.battery) != ""


def test_command_round_trips_with_nan_cost() -> None:
    cmd = Command(3, False, -1234.000000001, -5678.25, 7.0e-5, Mode.MO, math.nan)
    msg = _serialized_round_trip(convert.command_to_msg(cmd, convert.stamp_from_s(3.0)))
    assert isinstance(msg, EmCommand)
    back = convert.command_from_msg(msg)
    assert math.isnan(back.cost_gps)
    assert back.mode is Mode.MO and back.step == 3 and back.engine_on is False
    assert (back.p_em_w, back.p_s_w, back.lambda_gpj) == (cmd.p_em_w, cmd.p_s_w, cmd.lambda_gpj)
    msg.p_em_w = math.inf
    assert convert.command_problem(msg) == "non-finite command"
    msg.mode = 77
    assert convert.command_from_msg(msg).mode is Mode.FALLBACK


def test_plant_step_round_trips(model: ParallelHybrid, nedc_demand) -> None:
    plant = Plant(model)
    d = nedc_demand.at(100)
    s = plant.step(d, True, 12345.678)
    back = convert.plant_step_from_msg(_serialized_round_trip(convert.plant_step_to_msg(s)))
    assert math.isnan(back.flow.p_slip_w)  # PlantState has no slip-power field
    assert back.flow == type(s.flow)(**{**_fields(s.flow), "p_slip_w": back.flow.p_slip_w})
    assert (back.e_s_j, back.fuel_total_g, back.soe, back.t_s) == (
        s.e_s_j,
        s.fuel_total_g,
        s.soe,
        s.t_s,
    )
    assert (back.mode, back.clamped, back.fallback, back.reason) == (
        s.mode,
        s.clamped,
        s.fallback,
        s.reason,
    )


def _fields(obj: object) -> dict[str, object]:
    return {name: getattr(obj, name) for name in obj.__slots__}  # type: ignore[attr-defined]


@pytest.mark.parametrize("t_s", [0.0, 1.0, 1179.0, 0.5, 12.000000001])
def test_stamps(t_s: float) -> None:
    stamp = convert.stamp_from_s(t_s)
    assert abs(convert.s_from_stamp(stamp) - t_s) <= 1e-9
    if t_s == int(t_s):
        assert convert.s_from_stamp(stamp) == t_s
