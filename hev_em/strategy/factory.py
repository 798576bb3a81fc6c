"""A strategy by name: what `hev-em simulate --strategy`, em_node and the studies share."""

from __future__ import annotations

from hev_em.model.topology import Topology
from hev_em.strategy.controller import (
    BaselineStrategy,
    EcmsStrategy,
    Strategy,
    adaptive_strategy_from_config,
    pi_lambda_from_config,
)
from hev_em.strategy.lambda_control import ConstantLambda
from hev_em.strategy.modes import ModeSet

STRATEGIES = ("baseline", "ecms", "ecms-pi", "ecms-api")


def make_strategy(
    model: Topology, name: str, lambda_gpj: float | None = None, modes: ModeSet | None = None
) -> Strategy:
    """baseline | ecms (constant lambda; default lambda0 of the config) | ecms-pi (the
    paper's PI (71)) | ecms-api (the adaptive PI, docs/lambda_adaptation.md)."""
    if name == "baseline":
        return BaselineStrategy(model)
    if name == "ecms":
        lam = model.vehicle.strategy.lambda0_gpj if lambda_gpj is None else lambda_gpj
        return EcmsStrategy(model, ConstantLambda(lam), modes)
    if name == "ecms-pi":
        return EcmsStrategy(model, pi_lambda_from_config(model), modes)
    if name == "ecms-api":
        return adaptive_strategy_from_config(model, modes)
    raise ValueError(f"unknown strategy '{name}': choose one of {', '.join(STRATEGIES)}")
