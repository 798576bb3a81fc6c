"""Write an offline run as a recording with the ROS graph's topics and messages.

So a run made without ROS (`hev-em simulate --record`) can be compared, replayed and opened
in Foxglove exactly like one recorded by mcap_logger_node: the closed-loop topics of
hev_em.messages.topics, filled through the field tables of hev_em.messages.fields (the ones
the nodes use), stamped with simulation time, and carrying the vehicle in its metadata
(hev_em.model.identity), as the logger's recordings do.
"""

from __future__ import annotations

from pathlib import Path

from hev_em.bag import BagWriter, qos_profiles_yaml
from hev_em.messages import fields, topics
from hev_em.messages.fields import COMMAND, DEMAND, PLANT, STORAGE, Storage
from hev_em.model import identity
from hev_em.model.demand import DemandSeries
from hev_em.model.engine_state import StartRules
from hev_em.model.topology import PowerFlow, Topology
from hev_em.sim.plant import PlantStep
from hev_em.sim.run import Run
from hev_em.strategy.controller import Command
from hev_em.strategy.modes import Mode

#: The channels of a recording: the graph's names in the root namespace.
_DRIVE_DEMAND, _BATTERY, _EM_COMMAND, _PLANT_STATE = map(topics.resolved, topics.CLOSED_LOOP)


def _ns(t_s: float) -> int:
    return round(t_s * 1e9)


def record_run(
    path: Path, run: Run, demand: DemandSeries, model: Topology, vehicle_source: str = ""
) -> Path:
    """Write `run` (over `demand`) to an MCAP file at `path`, atomically, with the model's
    vehicle as metadata (`vehicle_source`: the file it came from, if known)."""
    bat = model.battery
    with BagWriter(path, overwrite=True) as w:
        w.add_metadata(identity.METADATA_NAME, identity.to_metadata(model.vehicle, vehicle_source))
        for name in topics.CLOSED_LOOP:
            t = topics.GRAPH[name]
            q = t.offered
            qos = qos_profiles_yaml(
                q.depth, reliability=q.reliability, durability=q.durability, history=q.history
            )
            w.add_topic(topics.resolved(name), t.type, qos)
        e_prev = run.e_s0_j
        rules = StartRules.of(model.vehicle.engine)
        engine = rules.initial()  # the plant's, replayed from the run's engine_on
        starts = 0
        held = run.signals.get("engine_held")
        sig = {k: v.tolist() for k, v in run.signals.items()}  # plain floats, unchanged
        for k in range(run.n_steps):
            d = demand.at(k)
            t1 = sig["t_s"][k]
            mode = Mode(int(sig["mode"][k]))
            engine_on = bool(sig["engine_on"][k])
            engine_before = engine
            starts += engine_on and not engine.on
            engine = rules.advance(engine, engine_on, d.dt_s)
            cmd = Command(
                k, engine_on, sig["p_em_w"][k], sig["p_s_w"][k], sig["lambda_gpj"][k], mode, 0.0
            )
            flow = PowerFlow(
                engine_on,
                *(sig[n][k] for n in ("omega_ice_radps", "p_m_w", "p_em_w", "p_e_w", "p_b_w")),
                *(sig[n][k] for n in ("p_s_w", "p_brake_w", "p_slip_w", "fuel_rate_gps")),
            )
            step = PlantStep(
                k,
                t1,
                flow,
                sig["e_s_j"][k],
                sig["soe"][k],
                sig["fuel_total_g"][k],
                float(sum(demand.speed_mps[: k + 1] * demand.dt_s[: k + 1])),
                mode,
                bool(sig["clamped"][k]),
                bool(sig["fallback"][k]),
                "",
                engine_held=held is not None and bool(held[k]),
                engine_starts=starts,
            )
            t0_ns = _ns(d.t_s)
            w.write_dict(_DRIVE_DEMAND, fields.message_dict(DEMAND, d), t0_ns)
            storage = Storage.of(k, d.t_s, e_prev, bat, engine_before)
            w.write_dict(_BATTERY, fields.message_dict(STORAGE, storage), t0_ns)
            w.write_dict(_EM_COMMAND, fields.message_dict(COMMAND, cmd, d.t_s), t0_ns)
            w.write_dict(_PLANT_STATE, fields.message_dict(PLANT, step), _ns(t1))
            e_prev = sig["e_s_j"][k]
    return path
