"""Reliability under load: mcap_logger_node records 1,000 messages/s of simulated time.

    source env.sh && python bench/bench_logger_load.py --minutes 10     # the full run
    source env.sh && python bench/bench_logger_load.py --seconds 30 --no-write

A publisher in this process sends the four /hev topics round-robin (DriveDemand,
StorageState, EmCommand, PlantState; 250 Hz each, so 1,000 messages per simulated second),
stamped with simulation time, over the graph's QoS (reliable, keep-last 100,
transient-local), to an mcap_logger_node subprocess started as ``ros2 run`` would. ``--speed``
compresses time: simulated seconds per wall second (1 = the stated load in real time).
After the last message the logger is given time to drain (its CPU time stops growing),
then SIGINT; the bag is read back with hev_em.bag.BagReader and every topic's steps must be
0, 1, ..., n-1: zero loss, counted per topic. The logger's resident memory is sampled during
the run (VmRSS) and its peak read at the end (VmHWM).

Writes bench/results/reliability.md (unless --no-write); test/reliability runs a 30 s
variant of the same function in CI.
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import signal
import subprocess
import sys
import tempfile
import time
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
RESULTS = ROOT / "bench" / "results" / "reliability.md"
RATE_HZ = 1000.0  # messages per simulated second, all topics
#: Limits the run is judged against.
MAX_PEAK_RSS_MB = 300.0
MAX_RSS_GROWTH_MB = 50.0  # from a quarter of the run to its end


# -- the logger process, seen from /proc ------------------------------------------------------
def proc_status_kb(pid: int, key: str) -> int:
    """A VmRSS/VmHWM-style line of /proc/<pid>/status, in kB (0 if gone)."""
    try:
        with open(f"/proc/{pid}/status", encoding="ascii") as fh:
            for line in fh:
                if line.startswith(key + ":"):
                    return int(line.split()[1])
    except OSError:
        pass
    return 0


def proc_cpu_ticks(pid: int) -> int:
    """User + system CPU time of a process, in clock ticks."""
    try:
        with open(f"/proc/{pid}/stat", encoding="ascii") as fh:
            fields = fh.read().rsplit(")", 1)[1].split()
        return int(fields[11]) + int(fields[12])
    except (OSError, IndexError, ValueError):
        return 0


def wait_quiescent(pid: int, idle_s: float = 0.5, timeout_s: float = 60.0) -> float:
    """Wait until the process's CPU time stops growing for ``idle_s`` (its queues are empty);
    return the seconds waited."""
    t0 = time.monotonic()
    last, since = proc_cpu_ticks(pid), time.monotonic()
    while time.monotonic() - t0 < timeout_s:
        time.sleep(0.05)
        now = proc_cpu_ticks(pid)
        if now > last + 1:  # a tick or so is DDS housekeeping
            last, since = now, time.monotonic()
        elif time.monotonic() - since >= idle_s:
            break
    return time.monotonic() - t0


# -- the load ---------------------------------------------------------------------------------
def _templates() -> list[tuple[str, Any]]:
    """One message per topic with realistic field values; step and stamp change per send."""
    from hev_em.nodes import topics
    from hev_em_msgs.msg import DriveDemand, EmCommand, PlantState, StorageState

    demand = DriveDemand(speed_mps=13.9, accel_mps2=0.5, gear=3, p_d_w=12_000.0, dt_s=1.0)
    demand.omega_d_radps = demand.omega_ice_radps = 210.0
    demand.tau_d_nm, demand.p_l_w = 57.0, 300.0
    storage = StorageState(e_s_j=1.5e6, soe=0.75, e_cap_j=2e6, p_b_min_w=-5e3, p_b_max_w=5e3)
    storage.soe_min, storage.soe_max = 0.2, 0.9
    command = EmCommand(p_em_w=-2_000.0, engine_on=True, p_s_w=-2_700.0, lambda_gpj=7.7e-5)
    state = PlantState(t_s=1.0, fuel_rate_gps=0.9, fuel_total_g=100.0, p_m_w=10_000.0, soe=0.75)
    # By their names in the root namespace: what the bag's channels are called.
    return [
        (topics.resolved(topics.DRIVE_DEMAND), demand),
        (topics.resolved(topics.BATTERY), storage),
        (topics.resolved(topics.EM_COMMAND), command),
        (topics.resolved(topics.PLANT_STATE), state),
    ]


class LoadPublisher:
    """The four /hev topics round-robin at ``rate_hz`` messages per simulated second.

    Message i goes to topic i % 4 with the topic's next step number and the stamp
    i / rate_hz (simulation time, which the logger uses as log time).
    """

    def __init__(self, context: Any, rate_hz: float = RATE_HZ) -> None:
        from rclpy.node import Node

        from hev_em.nodes import topics

        self.rate_hz = rate_hz
        self.node = Node("load_publisher", context=context)
        self.templates = _templates()
        self.topics = [t for t, _ in self.templates]
        self.pubs = [
            self.node.create_publisher(type(m), t, topics.HEV_QOS) for t, m in self.templates
        ]
        self.sent = 0
        self.published = [0] * len(self.pubs)
        self._dt_ns = round(1e9 / rate_hz)

    def wait_matched(
        self, ready: Callable[[], bool], timeout_s: float = 60.0, settle_s: float = 1.0
    ) -> None:
        """Until a reader is matched on every topic and ``ready()`` (e.g. the bag exists),
        then ``settle_s`` more: this side sees the match before the reader's side does, and
        Fast DDS does not always hand a late-matching transient-local reader what was sent
        in between (eProsima/Fast-DDS#3822; under load the first 6-8 steps were lost)."""
        deadline = time.monotonic() + timeout_s
        while not (all(p.get_subscription_count() >= 1 for p in self.pubs) and ready()):
            if time.monotonic() > deadline:
                raise RuntimeError("no reader matched the load topics")
            time.sleep(0.05)
        time.sleep(settle_s)

    def stamp_s(self, i: int) -> float:
        """Simulation time of message i [s]."""
        return i * self._dt_ns / 1e9

    def publish_paced(
        self, total: int, speed: float, tick: Callable[[], None] | None = None
    ) -> float:
        """Send messages up to index ``total``, ``speed`` simulated s per wall s; ``tick()``
        runs every few ms. Returns the wall time it took."""
        from builtin_interfaces.msg import Time

        t0 = time.monotonic()
        first = self.sent
        n = len(self.pubs)
        while self.sent < total:
            due = min(total, first + int((time.monotonic() - t0) * self.rate_hz * speed) + 1)
            while self.sent < due:
                i = self.sent
                j = i % n
                msg = self.templates[j][1]
                t_ns = i * self._dt_ns
                msg.header.stamp = Time(sec=t_ns // 1_000_000_000, nanosec=t_ns % 1_000_000_000)
                msg.step = self.published[j]
                self.pubs[j].publish(msg)
                self.published[j] += 1
                self.sent += 1
            if tick is not None:
                tick()
            time.sleep(0.002)
        return time.monotonic() - t0

    def wait_acked(self, timeout_s: float = 30.0) -> bool:
        """Every reliable reader acknowledged every message (it is in the reader's queue)."""
        from rclpy.duration import Duration

        return all(p.wait_for_all_acked(Duration(seconds=timeout_s)) for p in self.pubs)

    def destroy(self) -> None:
        self.node.destroy_node()


def logger_command(path: Path, *extra: str) -> list[str]:
    """mcap_logger_node as ``ros2 run`` finds it, recording the load topics to ``path``."""
    from ament_index_python.packages import get_package_prefix

    exe = Path(get_package_prefix("hev_em")) / "lib" / "hev_em" / "mcap_logger_node"
    wanted = [t for t, _ in _templates()]
    return [str(exe), "--ros-args", "-p", f"path:={path}", "-p", f"topics:={wanted!r}", *extra]


def run_load(
    context: Any,
    sim_s: float,
    workdir: Path,
    *,
    speed: float = 1.0,
    rate_hz: float = RATE_HZ,
    progress: Callable[[str], None] | None = None,
) -> dict[str, Any]:
    """Record ``sim_s`` simulated seconds at ``rate_hz`` messages/s; return the figures.

    ``context`` is an initialised rclpy context; the logger subprocess inherits this
    process's environment (ROS_DOMAIN_ID, loopback discovery).
    """
    from hev_em.bag import BagReader

    say = progress or (lambda _text: None)
    bag = workdir / "load.mcap"
    err_path = workdir / "logger.err"
    with open(err_path, "wb") as err:
        logger = subprocess.Popen(
            logger_command(bag), stdout=subprocess.DEVNULL, stderr=err, stdin=subprocess.DEVNULL
        )
    load = LoadPublisher(context, rate_hz)
    try:

        def logger_up() -> bool:
            if logger.poll() is not None:
                raise RuntimeError(f"the logger exited:\n{err_path.read_text()}")
            return bag.exists()

        load.wait_matched(logger_up)
        total = round(sim_s * rate_hz)
        rss: list[tuple[float, float]] = []  # (simulated s, MB)
        next_sample = [time.monotonic()]

        def sample() -> None:
            if time.monotonic() < next_sample[0]:
                return
            next_sample[0] += 0.5
            rss.append((load.stamp_s(load.sent), proc_status_kb(logger.pid, "VmRSS") / 1024))
            if len(rss) % 60 == 0:
                say(f"  {rss[-1][0]:7.1f} s simulated, logger RSS {rss[-1][1]:.1f} MB")
            if logger.poll() is not None:
                raise RuntimeError(f"the logger died:\n{err_path.read_text()}")

        say(f"publishing {total} messages ({sim_s:g} s simulated at x{speed:g})")
        publish_wall_s = load.publish_paced(total, speed, sample)
        acked = load.wait_acked()
        drain_s = wait_quiescent(logger.pid)
        rss.append((sim_s, proc_status_kb(logger.pid, "VmRSS") / 1024))
        peak_rss_mb = proc_status_kb(logger.pid, "VmHWM") / 1024
        templates, published = load.templates, load.published
    finally:
        load.destroy()
        if logger.poll() is None:
            logger.send_signal(signal.SIGINT)
    try:
        rc = logger.wait(timeout=60)
    except subprocess.TimeoutExpired:
        logger.kill()
        rc = logger.wait()
    stderr = err_path.read_text(encoding="utf-8", errors="replace")

    t_read = time.monotonic()
    reader = BagReader(bag)
    counts = reader.counts()
    result_topics = {}
    for (topic, _), n_pub in zip(templates, published, strict=True):
        steps = reader.to_arrays(topic, ["step"])["step"] if counts.get(topic) else []
        in_order = bool(np.array_equal(steps, np.arange(n_pub)))
        result_topics[topic] = {
            "published": n_pub,
            "recorded": int(counts.get(topic, 0)),
            "lost": n_pub - int(counts.get(topic, 0)),
            "steps_complete_in_order": bool(in_order),
        }
    quarter = [mb for t, mb in rss if t >= sim_s / 4] or [rss[-1][1]]
    return {
        "sim_s": sim_s,
        "rate_hz": rate_hz,
        "speed": speed,
        "messages": total,
        "topics": result_topics,
        "lost_total": sum(r["lost"] for r in result_topics.values()),
        "publish_wall_s": publish_wall_s,
        "acked": acked,
        "drain_s": drain_s,
        "logger_exit_code": rc,
        "traceback": "Traceback" in stderr,
        "truncated": reader.truncated,
        "bag_mb": bag.stat().st_size / 1e6,
        "read_back_s": time.monotonic() - t_read,
        "peak_rss_mb": peak_rss_mb,
        "rss_first_quarter_mb": quarter[0],
        "rss_end_mb": rss[-1][1],
        "rss_growth_mb": rss[-1][1] - quarter[0],
        "rss_samples": rss,
    }


def passed(r: dict[str, Any]) -> bool:
    """Zero loss per topic, a clean close, memory within its bounds."""
    return (
        r["lost_total"] == 0
        and all(t["steps_complete_in_order"] for t in r["topics"].values())
        and r["logger_exit_code"] == 0
        and not r["traceback"]
        and not r["truncated"]
        and r["peak_rss_mb"] <= MAX_PEAK_RSS_MB
        and r["rss_growth_mb"] <= MAX_RSS_GROWTH_MB
    )


def report(r: dict[str, Any], command: str) -> str:
    """The markdown of bench/results/reliability.md."""
    lines = [
        "# Reliability: mcap_logger_node under load",
        "",
        f"`{command}`: {r['messages']:,} messages, {r['sim_s']:g} s of simulated time at "
        f"{r['rate_hz']:g} messages/s over four /hev topics (reliable, keep-last 100, "
        f"transient-local), published at x{r['speed']:g} "
        f"({r['publish_wall_s']:.1f} s wall); the logger, a subprocess, stopped by SIGINT.",
        "",
        "| topic | published | recorded | lost | steps 0..n-1 in order |",
        "|---|---|---|---|---|",
    ]
    for topic, t in r["topics"].items():
        lines.append(
            f"| {topic} | {t['published']:,} | {t['recorded']:,} | {t['lost']} | "
            f"{'yes' if t['steps_complete_in_order'] else 'NO'} |"
        )
    marks = [s for s in r["rss_samples"] if s[0] > 0]
    picks = [marks[round(f * (len(marks) - 1))] for f in (0.0, 0.25, 0.5, 0.75, 1.0)]
    lines += [
        "",
        f"- Logger memory: peak RSS (VmHWM) {r['peak_rss_mb']:.1f} MB (bound "
        f"{MAX_PEAK_RSS_MB:g} MB); RSS "
        + ", ".join(f"{mb:.1f} MB at {t:.0f} s" for t, mb in picks)
        + f"; growth after the first quarter {r['rss_growth_mb']:+.1f} MB (bound "
        f"{MAX_RSS_GROWTH_MB:g} MB).",
        f"- Close: exit code {r['logger_exit_code']}, "
        f"{'a traceback' if r['traceback'] else 'no traceback'}, "
        f"{'TRUNCATED' if r['truncated'] else 'complete (summary and footer)'}; "
        f"bag {r['bag_mb']:.1f} MB (zstd), read back and checked in {r['read_back_s']:.1f} s; "
        f"drain after the last message {r['drain_s']:.1f} s.",
        f"- Verdict: {'PASS' if passed(r) else 'FAIL'} (zero loss per topic, clean close, "
        "bounded memory).",
        "",
        f"Machine: {platform.machine()}, {os.cpu_count()} CPUs (shared), Python "
        f"{platform.python_version()}, {os.environ.get('RMW_IMPLEMENTATION', 'default rmw')}, "
        "ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST.",
        "",
    ]
    return "\n".join(lines)


def main(argv: list[str] | None = None) -> int:
    """Run the load once, print and write the report; exit 1 if it did not hold."""
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--minutes", type=float, default=10.0, help="simulated minutes (default 10)")
    p.add_argument("--seconds", type=float, default=None, help="simulated seconds (overrides)")
    p.add_argument("--speed", type=float, default=1.0, help="simulated s per wall s (default 1)")
    p.add_argument("--domain-id", type=int, default=101 + os.getpid() % 100)
    p.add_argument("--out", type=Path, default=RESULTS)
    p.add_argument("--no-write", action="store_true", help="do not write the report")
    p.add_argument("--json", action="store_true", help="print the figures as JSON")
    args = p.parse_args(argv)
    sim_s = args.seconds if args.seconds is not None else 60.0 * args.minutes
    if not sim_s > 0 or not args.speed > 0:
        p.error("--minutes/--seconds and --speed must be > 0")
    os.environ["ROS_AUTOMATIC_DISCOVERY_RANGE"] = "LOCALHOST"
    os.environ["ROS_DOMAIN_ID"] = str(args.domain_id)  # the logger inherits it

    import rclpy
    import rclpy.context

    context = rclpy.context.Context()
    rclpy.init(context=context, domain_id=args.domain_id)
    try:
        with tempfile.TemporaryDirectory(prefix="hev_em_load_") as tmp:
            r = run_load(context, sim_s, Path(tmp), speed=args.speed, progress=print)
    finally:
        rclpy.try_shutdown(context=context)
    shown = " ".join(["python bench/bench_logger_load.py", *(argv or sys.argv[1:])]).strip()
    text = report(r, shown)
    if args.json:
        print(json.dumps({k: v for k, v in r.items() if k != "rss_samples"}, indent=2))
    print(text)
    if not args.no_write:
        args.out.parent.mkdir(parents=True, exist_ok=True)
        args.out.write_text(text, encoding="utf-8")
    return 0 if passed(r) else 1


if __name__ == "__main__":
    sys.exit(main())
