"""Where a sweep's tasks run: a local process pool (all cores) or Ray (a local instance kept
on loopback, or a cluster by address).

Every task gives exactly one row, in the product's order: simulate's fields, or, when its
worker raised or died, the task's labels with ``error`` saying what happened. A progress bar
(tqdm) counts finished tasks on stderr.
"""

from __future__ import annotations

import multiprocessing
import os
import sys
from collections.abc import Callable, Iterator, Sequence
from concurrent.futures import Future, ProcessPoolExecutor, as_completed
from contextlib import contextmanager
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
    bar = tqdm(total=len(tasks), desc="sweep", unit="run", file=sys.stderr, disable=not progress)
    with bar:
        if engine == "local":
            if address is not None:
                raise SweepError("--address applies to --engine ray only")
            results = _run_local(tasks, worker, workers, bar.update)
        elif engine == "ray":
            results = _run_ray(tasks, worker, address, bar.update)
        else:
            raise SweepError(f"unknown engine '{engine}': choose one of {', '.join(ENGINES)}")
    return [task_row(t, *results[t.index]) for t in tasks]


Outcome = tuple[dict[str, Any] | None, str | None]  # (simulate's fields, error)


def _failed(exc: BaseException) -> Outcome:
    text = " ".join(str(exc).split()) or "(no message)"
    return None, f"{type(exc).__name__}: {text}"


def _run_local(
    tasks: Sequence[SweepTask], worker: Worker, workers: int | None, tick: Callable[[], Any]
) -> dict[int, Outcome]:
    n = min(len(tasks), workers or os.cpu_count() or 1)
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
    tasks: Sequence[SweepTask], worker: Worker, address: str | None, tick: Callable[[], Any]
) -> dict[int, Outcome]:
    with ray_session(address) as ray:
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
    running = sys.modules.get("ray")  # not imported here: start_local_ray must come first
    if running is not None and running.is_initialized():
        yield running
        return
    if address is None:
        ray = start_local_ray()
    else:
        ray = _import_ray()
        try:
            ray.init(address=address, log_to_driver=False, logging_level="WARNING")
        except (ConnectionError, ValueError, RuntimeError) as exc:
            raise SweepError(f"--address {address}: no Ray cluster there ({exc})") from None
    try:
        yield ray
    finally:
        ray.shutdown()


def start_local_ray(num_cpus: int | None = None) -> Any:
    """Start a Ray instance on this host only: every server on 127.0.0.1, no dashboard, no
    usage statistics; the workers inherit the same environment. Returns the ray module."""
    before = {k: os.environ.get(k) for k in LOCAL_RAY_ENV}
    os.environ.update(LOCAL_RAY_ENV)  # before Ray is imported: it reads them then
    try:
        ray = _import_ray()
        ray.init(
            _node_ip_address=LOOPBACK,
            include_dashboard=False,
            num_cpus=num_cpus,
            log_to_driver=False,
            logging_level="WARNING",
        )
    finally:  # Ray's own processes have their environment now; this one gets its own back
        for k, v in before.items():
            if v is None:
                os.environ.pop(k, None)
            else:
                os.environ[k] = v
    gcs = ray.get_runtime_context().gcs_address
    if not gcs.startswith(f"{LOOPBACK}:"):  # Ray was imported before the flag was set
        ray.shutdown()
        raise SweepError(
            f"the local Ray instance listens on {gcs}, not on {LOOPBACK}: set "
            "RAY_ENABLE_WINDOWS_OR_OSX_CLUSTER=0 before Ray is imported"
        )
    return ray


def _import_ray() -> Any:
    try:
        import ray
    except ImportError:
        raise SweepError(
            "--engine ray needs Ray: pip install -r requirements/ray.txt (ray==2.60.1)"
        ) from None
    return ray
