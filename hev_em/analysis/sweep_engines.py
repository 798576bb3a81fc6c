"""Where a sweep's tasks run: a local process pool (all cores) or Ray (a local instance kept
on loopback, or a cluster by address).

Every task gives exactly one row, in the product's order: simulate's fields, or, when its
worker raised or died, the task's labels with ``error`` saying what happened. A progress bar
(tqdm) counts finished tasks on stderr.
"""

from __future__ import annotations

import ipaddress
import multiprocessing
import os
import socket
import sys
from collections.abc import Callable, Iterator, Sequence
from concurrent.futures import Future, ProcessPoolExecutor, as_completed
from contextlib import ExitStack, contextmanager
from typing import Any, Literal

from tqdm import tqdm

from hev_em.analysis.sweep import SweepError, SweepTask, run_task, task_row

Engine = Literal["local", "ray"]
ENGINES: tuple[Engine, ...] = ("local", "ray")
Worker = Callable[[SweepTask], dict[str, Any]]

#: What a local Ray instance is started with: this host only (every server on 127.0.0.1;
#: Ray reads the flag when it is imported), no dashboard, no usage statistics.
LOCAL_RAY_ENV = {"RAY_ENABLE_WINDOWS_OR_OSX_CLUSTER": "0", "RAY_USAGE_STATS_ENABLED": "0"}
LOOPBACK = "127.0.0.1"


def run_sweep(
    tasks: Sequence[SweepTask],
    engine: Engine = "local",
    *,
    address: str | None = None,
    workers: int | None = None,
    progress: bool = True,
    worker: Worker = run_task,
) -> list[dict[str, Any]]:
    """One row per task, in task order. ``worker`` runs one task (run_task: simulate)."""
    if engine not in ENGINES:
        raise SweepError(f"unknown engine '{engine}': choose one of {', '.join(ENGINES)}")
    if engine == "local" and address is not None:
        raise SweepError("--address applies to --engine ray only")
    with ExitStack() as stack:
        ray = stack.enter_context(ray_session(address)) if engine == "ray" else None
        bar = stack.enter_context(
            tqdm(total=len(tasks), desc="sweep", unit="run", file=sys.stderr, disable=not progress)
        )
        if ray is None:
            results = _run_local(tasks, worker, workers, bar.update)
        else:
            results = _run_ray(ray, tasks, worker, bar.update)
    return [task_row(t, *results[t.index]) for t in tasks]


Outcome = tuple[dict[str, Any] | None, str | None]  # (simulate's fields, error)


def _failed(exc: BaseException) -> Outcome:
    text = " ".join(str(exc).split()) or "(no message)"
    return None, f"{type(exc).__name__}: {text}"


def _run_local(
    tasks: Sequence[SweepTask], worker: Worker, workers: int | None, tick: Callable[[], Any]
) -> dict[int, Outcome]:
    n = min(len(tasks), workers or len(os.sched_getaffinity(0)))  # the cores this may use
    results: dict[int, Outcome] = {}
    if not tasks:
        return results
    # forkserver: the workers do not inherit this process's threads (a progress bar's, a
    # ROS executor's, Ray's), which a plain fork could leave holding a lock.
    context = multiprocessing.get_context("forkserver")
    with ProcessPoolExecutor(max_workers=n, mp_context=context) as pool:
        futures: dict[Future[dict[str, Any]], SweepTask] = {
            pool.submit(worker, t): t for t in tasks
        }
        for future in as_completed(futures):
            task = futures[future]
            try:
                results[task.index] = (future.result(), None)
            except Exception as exc:  # the worker raised, or its process died
                results[task.index] = _failed(exc)
            tick()
    return results


def _run_ray(
    ray: Any, tasks: Sequence[SweepTask], worker: Worker, tick: Callable[[], Any]
) -> dict[int, Outcome]:
    remote = ray.remote(num_cpus=1)(worker)
    refs = {remote.remote(t): t for t in tasks}
    results: dict[int, Outcome] = {}
    pending = list(refs)
    while pending:
        done, pending = ray.wait(pending, num_returns=1)
        for ref in done:
            task = refs[ref]
            try:
                results[task.index] = (ray.get(ref), None)
            except Exception as exc:  # RayTaskError (the worker raised), a lost worker
                results[task.index] = _failed(getattr(exc, "cause", None) or exc)
            tick()
    return results


@contextmanager
def ray_session(address: str | None) -> Iterator[Any]:
    """Ray, connected: the running session if this process has one (left running), else the
    cluster at ``address``, else a new local instance on loopback (both shut down after)."""
    running = sys.modules.get("ray")  # not imported here: the local flags must come first
    if running is not None and running.is_initialized():
        yield running
        return
    if address is None:
        ray = start_local_ray()
    else:
        host = _reachable(address)
        # a head on this host's loopback is reached as 127.0.0.1, not as the host's own IP
        ray = _import_ray(local=ipaddress.ip_address(host).is_loopback)
        try:
            ray.init(address=address, log_to_driver=False, logging_level="WARNING")
        except (ConnectionError, RuntimeError, ValueError) as exc:  # not a Ray head, or not ours
            raise SweepError(f"--address {address}: {' '.join(str(exc).split())}") from None
    try:
        yield ray
    finally:
        ray.shutdown()


def _reachable(address: str) -> str:
    """The IP of ``address`` (host:port) if something listens there, else SweepError."""
    host, sep, port = address.rpartition(":")
    if not sep or not host or not port.isdigit():
        raise SweepError(f"--address {address}: expected host:port, e.g. 10.0.0.5:6379")
    try:
        ip = socket.gethostbyname(host.strip("[]"))
        socket.create_connection((ip, int(port)), timeout=5.0).close()
    except OSError as exc:
        raise SweepError(f"--address {address}: no Ray head there ({exc})") from None
    return ip


def start_local_ray(num_cpus: int | None = None) -> Any:
    """Start a Ray instance on this host only: every server on 127.0.0.1, no dashboard, no
    usage statistics; the workers inherit the same environment. Returns the ray module."""
    ray = _import_ray(local=True)
    ray.init(
        _node_ip_address=LOOPBACK,
        include_dashboard=False,
        num_cpus=num_cpus,
        log_to_driver=False,
        logging_level="WARNING",
    )
    gcs = ray.get_runtime_context().gcs_address
    if not gcs.startswith(f"{LOOPBACK}:"):  # Ray was imported before the flags were set
        ray.shutdown()
        raise SweepError(
            f"the local Ray instance listens on {gcs}, not on {LOOPBACK}: set "
            "RAY_ENABLE_WINDOWS_OR_OSX_CLUSTER=0 before Ray is imported"
        )
    return ray


def _import_ray(local: bool) -> Any:
    """The ray module; ``local``: imported (or started) with LOCAL_RAY_ENV, so that this
    process and the Ray processes it starts take 127.0.0.1 for this node's address."""
    if local:
        os.environ.update(LOCAL_RAY_ENV)
    try:
        import ray
    except ImportError:
        raise SweepError(
            "--engine ray needs Ray: pip install -r requirements/ray.txt (ray==2.60.1)"
        ) from None
    return ray
