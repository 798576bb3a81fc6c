"""Drive cycles as MCAP bags: one CycleSample per sample on /hev/cycle.

So a cycle can travel as a rosbag2 file like everything else the project
records, and the plant simulator can drive one (`cycle:=path.mcap`).
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np

from hev_em.bag import BagError, BagReader, BagWriter
from hev_em.cycles.cycle import Cycle, CycleError

CYCLE_TOPIC = "/hev/cycle"
CYCLE_TYPE = "hev_em_msgs/msg/CycleSample"


def write_cycle_bag(cycle: Cycle, path: Path) -> Path:
    """Write `cycle` to an MCAP file (atomically; an existing file is replaced)."""
    # One chunk per hour of cycle: a cycle bag is read whole, never streamed.
    with BagWriter(path, overwrite=True, chunk_duration_ns=3_600_000_000_000) as w:
        w.add_topic(CYCLE_TOPIC, CYCLE_TYPE)
        has_gear = cycle.gear is not None
        for k, t in enumerate(cycle.time_s.tolist()):
            sec = math.floor(t)
            w.write_dict(
                CYCLE_TOPIC,
                {
                    "header": {
                        "stamp": {"sec": sec, "nanosec": round((t - sec) * 1e9)},
                        "frame_id": cycle.name,
                    },
                    "step": k,
                    "time_s": t,
                    "speed_mps": float(cycle.speed_mps[k]),
                    "grade": float(cycle.grade[k]),
                    "has_gear": has_gear,
                    "gear": int(cycle.gear[k]) if cycle.gear is not None else 0,
                },
                round(t * 1e9),
            )
    return path


def read_cycle_bag(path: Path) -> Cycle:
    """The Cycle held by a cycle bag; a bag without /hev/cycle is a CycleError."""
    try:
        reader = BagReader(path)
        if CYCLE_TOPIC not in reader.topics():
            raise CycleError(f"{path}: no {CYCLE_TOPIC} topic: not a cycle bag")
        a = reader.to_arrays(
            CYCLE_TOPIC,
            ("step", "time_s", "speed_mps", "grade", "has_gear", "gear", "header.frame_id"),
        )
    except BagError as exc:
        raise CycleError(str(exc)) from None
    order = np.argsort(a["step"], kind="stable")
    if a["step"].size < 2:
        raise CycleError(f"{path}: a cycle needs at least two samples")
    if reader.truncated:
        raise CycleError(f"{path}: truncated cycle bag ({reader.problems[0]})")
    name = str(a["header.frame_id"][order[0]]) or path.stem
    gear = a["gear"][order].astype(np.int64) if bool(a["has_gear"][order[0]]) else None
    return Cycle(
        name,
        a["time_s"][order].astype(np.float64),
        a["speed_mps"][order].astype(np.float64),
        a["grade"][order].astype(np.float64),
        gear,
    )
