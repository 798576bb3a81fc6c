"""The sweep on a local Ray instance (started once for this module, on loopback): rows equal
the single runs bit for bit, a task whose worker raises is its row's error, and every
listening socket of Ray's processes is on 127.0.0.1."""

from __future__ import annotations

import ipaddress
import json
import os
import subprocess
import sys
from collections.abc import Iterator
from pathlib import Path

import pytest
from test_sweep import K_I, K_P, VEHICLE, assert_rows_equal_single_runs, raises_on_us06

from hev_em.analysis.sweep import sweep_tasks
from hev_em.analysis.sweep_engines import run_sweep, start_local_ray
from hev_em.cli import main

_LISTEN = "0A"  # TCP_LISTEN in /proc/net/tcp*


def _descendants(pid: int) -> set[int]:
    parent: dict[int, int] = {}
    for entry in Path("/proc").iterdir():
        if entry.name.isdigit():
            try:
                stat = (entry / "stat").read_text()
            except OSError:
                continue  # gone meanwhile
            parent[int(entry.name)] = int(stat.rsplit(")", 1)[1].split()[1])
    found, frontier = set(), {pid}
    while frontier:
        frontier = {p for p, pp in parent.items() if pp in frontier} - found
        found |= frontier
    return found


def _socket_inodes(pid: int) -> set[str]:
    out = set()
    try:
        fds = list(Path(f"/proc/{pid}/fd").iterdir())
    except OSError:
        return out
    for fd in fds:
        try:
            target = os.readlink(fd)
        except OSError:
            continue
        if target.startswith("socket:["):
            out.add(target[len("socket:[") : -1])
    return out


def _listening() -> dict[str, ipaddress.IPv4Address | ipaddress.IPv6Address]:
    """inode -> local address of every listening TCP socket on this host."""
    out = {}
    for name in ("tcp", "tcp6"):
        for line in Path(f"/proc/net/{name}").read_text().splitlines()[1:]:
            fields = line.split()
            address, state, inode = fields[1].split(":")[0], fields[3], fields[9]
            if state != _LISTEN:
                continue
            raw = bytes.fromhex(address)
            # the kernel prints each 32-bit word in host (little-endian) order
            raw = b"".join(raw[i : i + 4][::-1] for i in range(0, len(raw), 4))
            ip = ipaddress.ip_address(raw)
            if isinstance(ip, ipaddress.IPv6Address) and ip.ipv4_mapped is not None:
                ip = ip.ipv4_mapped
            out[inode] = ip
    return out


@pytest.fixture(scope="module")
def ray_pids() -> Iterator[set[int]]:
    """A local Ray instance for this module; yields the pids of the processes it started."""
    before = _descendants(os.getpid())
    ray = start_local_ray(num_cpus=2)
    # Ray's workers cannot import a test module: they get its workers (raises_on_us06) whole
    ray.cloudpickle.register_pickle_by_value(sys.modules[raises_on_us06.__module__])
    try:
        yield _descendants(os.getpid()) - before
    finally:
        ray.shutdown()


def test_every_listening_socket_of_ray_is_on_loopback(ray_pids: set[int]) -> None:
    # this process is Ray's driver and listens too; DDS of other tests uses UDP, not TCP
    sockets = {i: os.getpid() for i in _socket_inodes(os.getpid())}
    for pid in ray_pids:
        sockets.update({i: pid for i in _socket_inodes(pid)})
    listening = {i: ip for i, ip in _listening().items() if i in sockets}
    assert len(ray_pids) >= 2 and len(listening) >= 3  # gcs, raylet, the driver at least
    outside = {i: str(ip) for i, ip in listening.items() if not ip.is_loopback}
    assert not outside, f"Ray listens beyond loopback: {outside}"


def test_ray_rows_equal_the_single_runs_and_the_local_rows(ray_pids: set[int]) -> None:
    tasks = sweep_tasks(["us06"], [VEHICLE], ["ecms-pi"], [(K_P, [1e-4, 3e-4]), (K_I, [1e-7])])
    rows = run_sweep(tasks, "ray", progress=False)
    assert_rows_equal_single_runs(tasks, rows)
    local = run_sweep(tasks, "local", workers=2, progress=False)
    assert [r | {"wall_s": 0.0} for r in rows] == [r | {"wall_s": 0.0} for r in local]


def test_ray_a_worker_that_raises_is_its_rows_error(ray_pids: set[int]) -> None:
    tasks = sweep_tasks(["hwfet", "us06"], [VEHICLE], ["baseline"])
    rows = run_sweep(tasks, "ray", progress=False, worker=raises_on_us06)
    assert [r["cycle"] for r in rows] == ["hwfet", "us06"]
    assert_rows_equal_single_runs(tasks[:1], rows[:1])
    assert rows[1]["error"] == "RuntimeError: the worker broke on us06"


def test_the_cli_on_ray(ray_pids: set[int], capsys: pytest.CaptureFixture[str]) -> None:
    argv = ["sweep", "--cycle", "us06", "--strategy", "baseline", "--engine", "ray", "--json"]
    assert main(argv) == 0
    (row,) = json.loads(capsys.readouterr().out)["rows"]
    assert row["error"] is None and row["cycle"] == "us06" and row["fuel_g"] > 0


def test_a_driver_in_another_process_sweeps_on_the_cluster_by_address(ray_pids: set[int]) -> None:
    import ray

    address = ray.get_runtime_context().gcs_address  # this module's instance, as a cluster
    argv = ["sweep", "--cycle", "us06", "--strategy", "baseline", "--engine", "ray"]
    done = subprocess.run(
        [sys.executable, "-m", "hev_em", *argv, "--address", address, "--json"],
        capture_output=True,
        text=True,
        timeout=120,
    )
    assert done.returncode == 0, done.stderr
    (row,) = json.loads(done.stdout)["rows"]
    (task,) = sweep_tasks(["us06"], [VEHICLE], ["baseline"])
    assert_rows_equal_single_runs([task], [json.loads(json.dumps(row))])
