"""Shared pytest fixtures for hev_em: ROS isolation and rclpy contexts.

Tests that start nodes use ``rclpy_context`` (or ``ros_domain_id``): each test module gets
its own ``ROS_DOMAIN_ID`` and DDS stays on loopback. These fixtures never skip: if rclpy or
the built workspace is missing, the test fails with a message that says how to fix it.
"""

from __future__ import annotations

import itertools
import os
import time
from collections.abc import Callable, Iterator
from typing import Any

import pytest

# DDS never leaves loopback, for anything this test session starts.
os.environ["ROS_AUTOMATIC_DISCOVERY_RANGE"] = "LOCALHOST"
os.environ.setdefault("RMW_IMPLEMENTATION", "rmw_fastrtps_cpp")

_DOMAIN_IDS = 100  # domains 1..100; 0 (the ROS default) is left to interactive use
# Start at an offset taken from the pid so that concurrent test runs tend to differ, and
# hand out consecutive domains within this run so that its modules never share one.
_domain_counter = itertools.count(os.getpid() % _DOMAIN_IDS)

ROS_FIXTURES = frozenset({"ros_domain_id", "rclpy_context"})


def _import_rclpy() -> Any:
    try:
        import rclpy
        import rclpy.context
    except Exception as exc:  # ImportError, or an OSError from a missing shared library
        pytest.fail(
            f"rclpy cannot be imported ({type(exc).__name__}: {exc}). "
            "Run 'make setup' and 'source ./env.sh' (ROS 2 Jazzy wheels in .venv).",
            pytrace=False,
        )
    return rclpy


def next_domain_id() -> int:
    """A ROS domain id in 1..100, different for each call within this process (mod 100)."""
    return next(_domain_counter) % _DOMAIN_IDS + 1


def pytest_collection_modifyitems(items: list[pytest.Item]) -> None:
    """Mark every test that uses a ROS fixture with ``ros`` (so ``-m 'not ros'`` works)."""
    for item in items:
        if ROS_FIXTURES.intersection(getattr(item, "fixturenames", ())):
            item.add_marker(pytest.mark.ros)


@pytest.fixture(scope="module")
def ros_domain_id() -> Iterator[int]:
    """This module's own ROS_DOMAIN_ID, exported (with LOCALHOST discovery) while it runs.

    Processes the tests start inherit it, so nodes in subprocesses meet the test's nodes.
    """
    domain_id = next_domain_id()
    with pytest.MonkeyPatch.context() as mp:
        mp.setenv("ROS_DOMAIN_ID", str(domain_id))
        mp.setenv("ROS_AUTOMATIC_DISCOVERY_RANGE", "LOCALHOST")
        yield domain_id


@pytest.fixture
def rclpy_context(ros_domain_id: int) -> Iterator[Any]:
    """A fresh, initialised ``rclpy.context.Context`` on this module's domain; shut down after.

    Create nodes with ``Node(name, context=rclpy_context)`` and executors with
    ``SingleThreadedExecutor(context=rclpy_context)``.
    """
    rclpy = _import_rclpy()
    assert os.environ["ROS_AUTOMATIC_DISCOVERY_RANGE"] == "LOCALHOST"
    context = rclpy.context.Context()
    rclpy.init(context=context, domain_id=ros_domain_id)
    try:
        yield context
    finally:
        rclpy.try_shutdown(context=context)


@pytest.fixture
def spin_until() -> Callable[..., bool]:
    """``spin_until(executor, predicate, timeout_s=10.0)``: spin until predicate() is true.

    Returns the final value of ``predicate()``; the caller asserts on it.
    """

    def _spin_until(executor: Any, predicate: Callable[[], bool], timeout_s: float = 10.0) -> bool:
        deadline = time.monotonic() + timeout_s
        while not predicate():
            if time.monotonic() >= deadline:
                return bool(predicate())
            executor.spin_once(timeout_sec=0.05)
        return True

    return _spin_until


# -- the pure model: the default vehicle and its NEDC demand (shared by the core suites) ----------
@pytest.fixture(scope="session")
def vehicle() -> Any:
    from hev_em.model.params import load_vehicle
    from hev_em.share import default_vehicle_path

    return load_vehicle(default_vehicle_path())


@pytest.fixture(scope="session")
def model(vehicle: Any) -> Any:
    from hev_em.model.parallel_hybrid import ParallelHybrid

    return ParallelHybrid(vehicle)


@pytest.fixture(scope="session")
def nedc_demand(vehicle: Any) -> Any:
    from hev_em.cycles import load_cycle
    from hev_em.model.demand import demand_series

    return demand_series(vehicle, load_cycle("nedc"))
