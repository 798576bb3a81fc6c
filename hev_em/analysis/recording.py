"""Write an offline run as a recording with the ROS graph's topics and messages.

So a run made without ROS (`hev-em simulate --record`) can be compared,
replayed and opened in Foxglove exactly like one recorded by
mcap_logger_node: /hev/drive_demand, /hev/battery, /hev/em_command and
/hev/plant_state, stamped with simulation time.
"""

from __future__ import annotations

import math
from pathlib import Path
from typing import Any

from hev_em.bag import BagWriter, qos_profiles_yaml
from hev_em.model.demand import DemandSeries
from hev_em.model.topology import Topology
from hev_em.sim.run import Run

TOPICS = {
    "/hev/drive_demand": "hev_em_msgs/msg/DriveDemand",
    "/hev/battery": "hev_em_msgs/msg/StorageState",
    "/hev/em_command": "hev_em_msgs/msg/EmCommand",
    "/hev/plant_state": "hev_em_msgs/msg/PlantState",
}


def _header(t_s: float) -> dict[str, Any]:
    sec = math.floor(t_s)
    return {"stamp": {"sec": int(sec), "nanosec": round((t_s - sec) * 1e9)}, "frame_id": ""}


def _f(x: Any) -> float:
    return float(x)


def record_run(path: Path, run: Run, demand: DemandSeries, model: Topology) -> Path:
    """Write `run` (over `demand`) to an MCAP file at `path`, atomically."""
    bat = model.battery
    qos = qos_profiles_yaml(100)
    with BagWriter(path, overwrite=True) as w:
        for topic, type_name in TOPICS.items():
            w.add_topic(topic, type_name, qos)
        e_prev = run.e_s0_j
        sig = run.signals
        for k in range(run.n_steps):
            t0 = float(demand.t_s[k])
            t0_ns = round(t0 * 1e9)
            t1 = float(sig["t_s"][k])
            w.write_dict(
                "/hev/drive_demand",
                {
                    "header": _header(t0),
                    "step": k,
                    "speed_mps": _f(demand.speed_mps[k]),
                    "accel_mps2": _f(demand.accel_mps2[k]),
                    "grade": _f(demand.grade[k]),
                    "gear": int(demand.gear[k]),
                    "omega_d_radps": _f(demand.omega_d_radps[k]),
                    "tau_d_nm": _f(demand.tau_d_nm[k]),
                    "p_d_w": _f(demand.p_d_w[k]),
                    "p_l_w": _f(demand.p_l_w[k]),
                    "omega_ice_radps": _f(demand.omega_ice_radps[k]),
                    "dt_s": _f(demand.dt_s[k]),
                    "clutch_slipping": bool(demand.clutch_slipping[k]),
                },
                t0_ns,
            )
            w.write_dict(
                "/hev/battery",
                {
                    "header": _header(t0),
                    "step": k,
                    "e_s_j": e_prev,
                    "soe": e_prev / bat.e_cap_j,
                    "e_cap_j": bat.e_cap_j,
                    "p_b_min_w": bat.p_b_min_w,
                    "p_b_max_w": bat.p_b_max_w,
                    "soe_min": bat.soe_min,
                    "soe_max": bat.soe_max,
                },
                t0_ns,
            )
            w.write_dict(
                "/hev/em_command",
                {
                    "header": _header(t0),
                    "step": k,
                    "p_em_w": _f(sig["p_em_w"][k]),
                    "engine_on": bool(sig["engine_on"][k]),
                    "p_s_w": _f(sig["p_s_w"][k]),
                    "lambda_gpj": _f(sig["lambda_gpj"][k]),
                    "mode": int(sig["mode"][k]),
                },
                t0_ns,
            )
            w.write_dict(
                "/hev/plant_state",
                {
                    "header": _header(t1),
                    "step": k,
                    "t_s": t1,
                    "fuel_rate_gps": _f(sig["fuel_rate_gps"][k]),
                    "fuel_total_g": _f(sig["fuel_total_g"][k]),
                    "p_m_w": _f(sig["p_m_w"][k]),
                    "p_em_w": _f(sig["p_em_w"][k]),
                    "p_e_w": _f(sig["p_e_w"][k]),
                    "p_b_w": _f(sig["p_b_w"][k]),
                    "p_s_w": _f(sig["p_s_w"][k]),
                    "p_brake_w": _f(sig["p_brake_w"][k]),
                    "soe": _f(sig["soe"][k]),
                    "e_s_j": _f(sig["e_s_j"][k]),
                    "omega_ice_radps": _f(sig["omega_ice_radps"][k]),
                    "engine_on": bool(sig["engine_on"][k]),
                    "mode": int(sig["mode"][k]),
                    "command_clamped": bool(sig["clamped"][k]),
                    "fallback_used": bool(sig["fallback"][k]),
                    "distance_m": float(sum(demand.speed_mps[: k + 1] * demand.dt_s[: k + 1])),
                },
                round(t1 * 1e9),
            )
            e_prev = float(sig["e_s_j"][k])
    return path
