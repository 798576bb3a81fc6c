"""Horizon estimate of lambda (A7): the constant lambda that would have kept the battery
charge-neutral over the recent past (Sim3 on a causal, exponentially forgotten window).

The paper finds the optimal constant lambda of a cycle by bisection over the whole cycle
(Sim3); online the future is unknown, so the recent past stands in for it. For a grid of
candidate lambdas lambda_j = r_j * lambda0 the law's battery power P_s,k(lambda_j) is
evaluated at every step (from one set of candidates of (51)-(59), shared by all lambda_j),
and forgotten with time constant T_h:

    B_j,k+1 = B_j,k * (1 - dt_k / T_h) + P_s,k(lambda_j) * dt_k          (A7a)
    W_k+1   = W_k   * (1 - dt_k / T_h) + dt_k                            (A7b)

P_s is the power into the store, so B_j is non-decreasing in lambda (a dearer stored
energy never charges less);
lambda_hat_k is its root (the window's charge-neutral lambda), interpolated linearly in
lambda between grid points, clamped to the grid, and blended with lambda0 while the window
is young (W < T_0):

    lambda_hat_k = (W_k * root(B_k) + T_0 * lambda0) / (W_k + T_0)      (A7c)
"""

from __future__ import annotations

from dataclasses import dataclass, field

from hev_em.model.demand import Demand
from hev_em.strategy.ecms import EcmsLaw, _candidates


@dataclass
class HorizonLambda:
    """lambda_hat of (A7) from the demand seen so far."""

    law: EcmsLaw
    lambda0_gpj: float
    horizon_s: float  # T_h
    prior_s: float  # T_0
    ratios: tuple[float, ...] = (0.4, 0.5, 0.6, 0.7, 0.8, 0.9, 1.0, 1.1, 1.2, 1.35, 1.5, 1.7, 2.0)
    b_j: list[float] = field(default_factory=list)  # B_j, J
    w_s: float = 0.0  # W, s

    def __post_init__(self) -> None:
        self.lams_gpj = [r * self.lambda0_gpj for r in self.ratios]
        self.reset()

    def reset(self) -> None:
        self.b_j = [0.0] * len(self.ratios)
        self.w_s = 0.0

    def p_s_w(self, d: Demand, e_s_j: float) -> list[float]:
        """P_s of the law (61) at every lambda_j (ties resolved by the smaller |P_s|)."""
        law = self.law
        tick = law.plant.engine_on_context(d)
        on_iv = law._interval(d, e_s_j, tick)
        on = [(tick.fuel_gps(p), p) for p in _candidates(on_iv[0], on_iv[1], tick)] if on_iv else []
        off_iv = law.engine_off_interval_w(d, e_s_j)
        out = []
        for lam in self.lams_gpj:
            best_c, best_p = float("inf"), 0.0
            for fuel, p in on:
                c = fuel - lam * p
                if c < best_c - 1e-12 or (c <= best_c + 1e-12 and abs(p) < abs(best_p)):
                    best_c, best_p = c, p
            if off_iv is not None:
                p_off = off_iv[1] if lam >= 0.0 else off_iv[0]
                if -lam * p_off < best_c:
                    best_p = p_off
            out.append(best_p)
        return out

    def observe(self, d: Demand, e_s_j: float, p_s_w: list[float] | None = None) -> None:
        """(A7a), (A7b) for one step (`p_s_w`: this step's map, if already computed)."""
        f = max(0.0, 1.0 - d.dt_s / self.horizon_s)
        for j, p in enumerate(self.p_s_w(d, e_s_j) if p_s_w is None else p_s_w):
            self.b_j[j] = self.b_j[j] * f + p * d.dt_s
        self.w_s = self.w_s * f + d.dt_s

    def estimate_gpj(self) -> float:
        """(A7c): lambda_hat, the charge-neutral lambda of the window, blended with lambda0
        while the window is young."""
        lams, b = self.lams_gpj, self.b_j
        if self.w_s <= 0.0:
            return self.lambda0_gpj
        if b[0] >= 0.0:  # even the cheapest lambda charges: surplus energy
            root = lams[0]
        elif b[-1] <= 0.0:  # even the dearest lambda discharges: deficit
            root = lams[-1]
        else:
            root = lams[-1]
            for j in range(len(b) - 1):
                if b[j] < 0.0 <= b[j + 1]:
                    root = lams[j] + (lams[j + 1] - lams[j]) * -b[j] / (b[j + 1] - b[j])
                    break
        return (self.w_s * root + self.prior_s * self.lambda0_gpj) / (self.w_s + self.prior_s)


def deadband_gpj(
    lams_gpj: list[float], p_s_w: list[float], lambda_gpj: float, tol_w: float
) -> tuple[float, float]:
    """(A8): the lambdas below and above `lambda_gpj` where this step's law leaves the
    battery power it has at `lambda_gpj` by more than tol_w (each the midpoint between the
    last grid lambda inside and the first outside; the grid's end if it never leaves).

    A law with a continuous optimum moves P_s with every lambda and has no band; a
    bang-bang law (the P-HEV's: -5 kW, 0, +4.3 kW) keeps P_s over a wide lambda interval.
    """
    n = len(lams_gpj)
    k = min(range(n), key=lambda j: abs(lams_gpj[j] - lambda_gpj))
    p0 = p_s_w[k]
    hi = lams_gpj[-1]
    for j in range(k, n - 1):
        if abs(p_s_w[j + 1] - p0) > tol_w:
            hi = 0.5 * (lams_gpj[j] + lams_gpj[j + 1])
            break
    lo = lams_gpj[0]
    for j in range(k, 0, -1):
        if abs(p_s_w[j - 1] - p0) > tol_w:
            lo = 0.5 * (lams_gpj[j] + lams_gpj[j - 1])
            break
    return min(lo, lambda_gpj), max(hi, lambda_gpj)
