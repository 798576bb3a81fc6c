"""Sim3: the constant lambda that ends the cycle at SOE_ref, found by bisection.

The end SOE is non-decreasing in lambda (a dearer stored energy never makes
the law discharge more), but the exact law is bang-bang: at the critical
lambda many ticks flip together, so the end SOE can jump across SOE_ref.
The search brackets that jump to a width of `tol_gpj`, returns the side
whose end SOE is closer, and states the residual; the caller corrects the
fuel with lambda * (E_s(t_e) - E_s(0)).
"""

from __future__ import annotations

from dataclasses import dataclass

from hev_em.model.demand import DemandSeries
from hev_em.model.topology import Topology
from hev_em.sim.run import Run
from hev_em.sim.simulate import simulate
from hev_em.strategy.controller import EcmsStrategy
from hev_em.strategy.lambda_control import ConstantLambda
from hev_em.strategy.modes import ModeSet

#: Upper end of the search: lambda * h_f ~ 400, far beyond any engine's fuel slope.
MAX_LAMBDA_GPJ = 1e-2


@dataclass(frozen=True)
class LambdaSearch:
    """The outcome of the search: the run at the chosen lambda and the bracket."""

    lambda_gpj: float
    run: Run
    bracket_gpj: tuple[float, float]
    soe_bracket: tuple[float, float]  # end SOE at the bracket ends
    residual_soe: float  # soe_end - soe_ref of the chosen run
    evaluations: int


def find_lambda(
    model: Topology,
    demand: DemandSeries,
    soe_ref: float,
    modes: ModeSet | None = None,
    lo_gpj: float = 0.0,
    hi_gpj: float = 2.0e-4,
    tol_gpj: float = 1e-12,
    max_evals: int = 80,
) -> LambdaSearch:
    """Bisection on lambda for end SOE = soe_ref (Sim3 and its mode-excluding variants)."""
    evals = 0

    def run_at(lam: float) -> Run:
        nonlocal evals
        evals += 1
        return simulate(model, demand, EcmsStrategy(model, ConstantLambda(lam), modes))

    def soe_end(r: Run) -> float:
        return r.e_s_end_j / r.e_cap_j

    r_lo, r_hi = run_at(lo_gpj), run_at(hi_gpj)
    while soe_end(r_hi) < soe_ref and hi_gpj < MAX_LAMBDA_GPJ:  # widen: charging pays late
        lo_gpj, r_lo = hi_gpj, r_hi
        hi_gpj *= 2.0
        r_hi = run_at(hi_gpj)
    if soe_end(r_lo) > soe_ref or soe_end(r_hi) < soe_ref:
        raise ValueError(
            f"lambda search: SOE_ref {soe_ref} is not bracketed by lambda in "
            f"[{lo_gpj:g}, {hi_gpj:g}] g/J (end SOE {soe_end(r_lo):.4f} .. {soe_end(r_hi):.4f})"
        )
    while hi_gpj - lo_gpj > tol_gpj and evals < max_evals:
        mid = 0.5 * (lo_gpj + hi_gpj)
        r_mid = run_at(mid)
        if soe_end(r_mid) < soe_ref:
            lo_gpj, r_lo = mid, r_mid
        else:
            hi_gpj, r_hi = mid, r_mid
        if soe_end(r_mid) == soe_ref:
            break
    lam, best = min(((lo_gpj, r_lo), (hi_gpj, r_hi)), key=lambda x: abs(soe_end(x[1]) - soe_ref))
    return LambdaSearch(
        lam,
        best,
        (lo_gpj, hi_gpj),
        (soe_end(r_lo), soe_end(r_hi)),
        soe_end(best) - soe_ref,
        evals,
    )
