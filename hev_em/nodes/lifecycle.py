"""Managed (lifecycle) nodes: the guard of a node's change_state service, and the client
behind ``hev-em lifecycle NODE get|configure|activate|deactivate|cleanup|shutdown``.

The client speaks the lifecycle_msgs services every managed node offers (NODE/get_state,
NODE/get_available_transitions, NODE/change_state), so it drives any ROS 2 lifecycle node,
not only em_node. A transition that is unknown, or not available from the node's current
state, is refused with the reason before anything is sent.
"""

from __future__ import annotations

import argparse
import sys
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

#: What the client may ask for; 'get' only reads the state.
VERBS = ("get", "configure", "activate", "deactivate", "cleanup", "shutdown")
#: Exit codes: refused by the node or not available from its state; no such node.
EXIT_REFUSED = 1
EXIT_NO_NODE = 3


def state_label(node: Any) -> str:
    """The current state of a LifecycleNode: unconfigured | inactive | active | finalized."""
    return str(node._state_machine.current_state[1])


def guard_change_state(node: Any, on_refused: Callable[[str], None]) -> None:
    """Refuse, with the reason passed to `on_refused`, a change_state request whose
    transition is not available from the current state (rclpy's own handler raises inside
    the executor on an unknown id, which would end the node's spin)."""
    service = node._service_change_state
    serve = service.callback

    def change_state(req: Any, resp: Any) -> Any:  # lifecycle_msgs/srv/ChangeState
        available = {label: tid for tid, label, *_ in node._state_machine.available_transitions}
        label, tid = req.transition.label, req.transition.id
        known = label in available if label else tid in available.values()
        if not known:
            what = repr(label) if label else f"id {tid}"
            on_refused(
                f"transition {what} refused: not available from state '{state_label(node)}' "
                f"(available: {', '.join(sorted(available))})"
            )
            resp.success = False
            return resp
        return serve(req, resp)

    service.callback = change_state


@dataclass(frozen=True)
class Outcome:
    """What the client did: its exit code and one line to print."""

    code: int
    text: str


def run(node_name: str, verb: str, timeout_s: float = 10.0, context: Any = None) -> Outcome:
    """Ask `node_name` (e.g. em_node, /car1/em_node) for its state or a transition.

    `context`: an initialised rclpy context (tests); None initialises and shuts down the
    default one."""
    import rclpy
    from rclpy.node import Node

    if verb not in VERBS:
        return Outcome(2, f"unknown transition {verb!r}: one of {', '.join(VERBS)}")
    target = node_name if node_name.startswith("/") else "/" + node_name
    own = context is None
    if own:
        rclpy.init()
    client_node = Node("hev_em_lifecycle_client", context=context)
    try:
        return _ask(client_node, target, verb, timeout_s)
    finally:
        client_node.destroy_node()
        if own:
            rclpy.try_shutdown()


def _call(node: Any, target: str, service: str, timeout_s: float, request: Any = None) -> Any:
    """One call of `target`'s lifecycle service (get_state, ...; the lifecycle_msgs type of
    the same name); None if the service is not there or does not answer in time."""
    import lifecycle_msgs.srv

    srv_type = getattr(lifecycle_msgs.srv, "".join(w.title() for w in service.split("_")))
    request = srv_type.Request() if request is None else request
    from rclpy.executors import SingleThreadedExecutor

    client = node.create_client(srv_type, f"{target}/{service}")
    exe = SingleThreadedExecutor(context=node.context)
    try:
        if not client.wait_for_service(timeout_sec=timeout_s):
            return None
        future = client.call_async(request)
        exe.add_node(node)
        exe.spin_until_future_complete(future, timeout_sec=timeout_s)
        return future.result() if future.done() else None
    finally:
        exe.shutdown()
        node.destroy_client(client)


def _ask(node: Any, target: str, verb: str, timeout_s: float) -> Outcome:
    import lifecycle_msgs.srv
    from lifecycle_msgs.msg import Transition

    got = _call(node, target, "get_state", timeout_s)
    if got is None:
        return Outcome(EXIT_NO_NODE, f"{target}: no lifecycle node answers (is it running?)")
    state = got.current_state.label
    if verb == "get":
        return Outcome(0, f"{target}: {state}")
    listed = _call(node, target, "get_available_transitions", timeout_s)
    available = (
        {t.transition.label: t.transition.id for t in listed.available_transitions}
        if listed is not None
        else {}
    )
    label = verb  # the state machine's transition labels are the verbs
    if label not in available:
        names = ", ".join(sorted(available)) or "none"
        return Outcome(
            EXIT_REFUSED,
            f"{target}: {verb} refused: not available from state '{state}' (available: {names})",
        )
    req = lifecycle_msgs.srv.ChangeState.Request(
        transition=Transition(id=available[label], label=label)
    )
    done = _call(node, target, "change_state", timeout_s, req)
    after = _call(node, target, "get_state", timeout_s)
    now = after.current_state.label if after is not None else "unknown"
    if done is None or not done.success:
        return Outcome(
            EXIT_REFUSED,
            f"{target}: {verb} failed in state '{state}', now '{now}' (its log and "
            "/diagnostics say why)",
        )
    return Outcome(0, f"{target}: {verb}: {state} -> {now}")


def add_cli(sub: Any) -> None:
    """The ``hev-em lifecycle NODE VERB`` subcommand (ROS is imported only when it runs)."""
    text = "get or change the lifecycle state of a managed node (em_node)"
    p = sub.add_parser("lifecycle", help=text, description=text)
    p.add_argument("node", metavar="NODE", help="node name, e.g. em_node or /car1/em_node")
    p.add_argument("verb", metavar="VERB", help=" | ".join(VERBS))
    p.add_argument("--timeout", type=float, default=10.0, help="seconds to wait for the node")
    p.set_defaults(func=_cmd)


def _cmd(args: argparse.Namespace) -> int:
    out = run(args.node, args.verb, args.timeout)
    print(
        out.text if out.code == 0 else f"hev-em lifecycle: {out.text}",
        file=sys.stdout if out.code == 0 else sys.stderr,
    )
    return out.code
