"""em_node as a lifecycle node: every transition over the lifecycle_msgs services (with
`hev-em lifecycle`'s logic, hev_em.nodes.lifecycle), the refused ones and an unknown one
included; deactivation hands control back (the plant falls back and says why); a failed
configure leaves the node unconfigured with the reason on /diagnostics."""

from __future__ import annotations

import threading
from collections.abc import Iterator
from typing import Any

import lifecycle_msgs.srv
import pytest
from diagnostic_msgs.msg import DiagnosticStatus
from lifecycle_msgs.msg import Transition
from rclpy.lifecycle import TransitionCallbackReturn
from rclpy.node import Node
from rclpy.parameter import Parameter

from hev_em.nodes import lifecycle


def _em(context: Any, **params: Any) -> Any:
    from hev_em.nodes.em_node import EmNode

    overrides = {"autostart": False, **params}
    return EmNode(
        context=context, parameter_overrides=[Parameter(k, value=v) for k, v in overrides.items()]
    )


@pytest.fixture
def spun_em(rclpy_context: Any, executor: Any) -> Iterator[Any]:
    """An em_node (autostart false) spun in a thread, as a separate process would be."""
    em = _em(rclpy_context)
    executor.add_node(em)
    thread = threading.Thread(target=executor.spin, daemon=True)
    thread.start()
    yield em
    executor.shutdown()
    thread.join(10.0)


def test_every_transition_over_the_services(rclpy_context: Any, spun_em: Any) -> None:
    def ask(verb: str) -> lifecycle.Outcome:
        return lifecycle.run("em_node", verb, timeout_s=20.0, context=rclpy_context)

    steps = [
        ("get", 0, "/em_node: unconfigured"),
        ("activate", 1, "activate refused: not available from state 'unconfigured'"),
        ("deactivate", 1, "(available: configure, shutdown)"),
        ("configure", 0, "configure: unconfigured -> inactive"),
        ("configure", 1, "configure refused: not available from state 'inactive'"),
        ("activate", 0, "activate: inactive -> active"),
        ("cleanup", 1, "cleanup refused: not available from state 'active'"),
        ("deactivate", 0, "deactivate: active -> inactive"),
        ("cleanup", 0, "cleanup: inactive -> unconfigured"),
        ("fly", 2, "unknown transition 'fly': one of get, configure, activate"),
    ]
    for verb, code, text in steps:
        out = ask(verb)
        assert (out.code, text in out.text) == (code, True), (verb, out)
    assert spun_em.model is None and spun_em.strategy is None  # cleanup released them

    # A third party asking the service directly for an unknown transition is refused (and
    # the node keeps serving), by label and by id.
    client_node = Node("raw_lifecycle_client", context=rclpy_context)
    try:
        for transition in (Transition(label="fly"), Transition(id=99)):
            req = lifecycle_msgs.srv.ChangeState.Request(transition=transition)
            resp = lifecycle._call(client_node, "/em_node", "change_state", 20.0, req)
            assert resp is not None and not resp.success
    finally:
        client_node.destroy_node()
    assert spun_em.refused_transitions == 2
    assert ask("get").text == "/em_node: unconfigured"
    out = ask("shutdown")
    assert out.code == 0 and out.text.endswith("unconfigured -> finalized"), out


def test_deactivate_hands_control_back_and_activate_resumes(
    rclpy_context: Any, executor: Any, spin_until: Any, short_cycle_csv: Any
) -> None:
    from hev_em_sim.plant_sim_node import PlantSimNode

    em = _em(rclpy_context)
    assert em.trigger_configure() == TransitionCallbackReturn.SUCCESS
    assert em.trigger_activate() == TransitionCallbackReturn.SUCCESS
    plant = PlantSimNode(
        context=rclpy_context,
        parameter_overrides=[
            Parameter("cycle", value=str(short_cycle_csv)),
            Parameter("command_timeout_s", value=0.05),
        ],
    )
    executor.add_node(em)
    executor.add_node(plant)
    assert spin_until(executor, lambda: len(plant.states) >= 10, 30.0)
    em.trigger_deactivate()
    n_off = len(plant.states)
    assert spin_until(executor, lambda: len(plant.states) >= n_off + 5, 30.0)
    em.trigger_activate()
    n_on = len(plant.states)
    executor.spin_until_future_complete(plant.finished, timeout_sec=30.0)
    assert plant.finished.done()
    fell = [s.fallback for s in plant.states]
    assert not any(fell[: n_off - 1])  # commanded while active
    assert all(fell[n_off + 1 : n_on])  # inactive: every step fell back ...
    off = plant.states[n_off + 1]
    assert "timeout" in off.reason  # ... and the plant says why
    assert not any(fell[n_on + 1 :])  # commanded again
    assert em.ignored_inactive >= n_on - n_off - 2


def test_a_failed_configure_stays_unconfigured_with_the_reason(rclpy_context: Any) -> None:
    em = _em(rclpy_context, vehicle="/nonexistent/vehicle.yaml")
    try:
        assert em.lifecycle_state == "unconfigured"
        assert em.trigger_configure() == TransitionCallbackReturn.FAILURE
        assert em.lifecycle_state == "unconfigured"
        st = em.diagnostic_status()
        assert st.level == DiagnosticStatus.ERROR and "vehicle" in st.message, st.message
    finally:
        em.destroy_node()
    em = _em(rclpy_context, autostart=True)  # the one-step start
    try:
        assert em.lifecycle_state == "active"
    finally:
        em.destroy_node()


def test_the_cli_refuses_an_unknown_transition_in_one_line(capsys: Any) -> None:
    from hev_em.cli import main

    assert main(["lifecycle", "em_node", "fly"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert err == [
        "hev-em lifecycle: unknown transition 'fly': one of get, configure, activate, "
        "deactivate, cleanup, shutdown"
    ]
