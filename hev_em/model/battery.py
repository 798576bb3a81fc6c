"""Battery of eq. (24)-(26): terminal power, stored energy, SOE.

P_b > 0 charges. Charging P_s >= 0 costs P_s / eta_plus at the terminals;
discharging delivers eta_minus * P_s. The round-trip efficiency eta_bat =
eta_plus * eta_minus is split evenly.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from hev_em.model.params import BatteryParams


@dataclass(frozen=True, slots=True)
class Battery:
    """Constant-efficiency storage with power and SOE limits."""

    e_cap_j: float
    eta_plus: float  # charging
    eta_minus: float  # discharging
    p_b_min_w: float
    p_b_max_w: float
    soe_min: float
    soe_max: float

    @classmethod
    def from_params(cls, p: BatteryParams) -> Battery:
        eta = math.sqrt(p.eta_bat)
        return cls(p.e_cap_j, eta, eta, -p.p_b_max_w, p.p_b_max_w, p.soe_min, p.soe_max)

    def terminal_from_internal(self, p_s_w: float) -> float:
        """P_b = max(eta_minus * P_s, P_s / eta_plus), eq. (24)."""
        a, b = self.eta_minus * p_s_w, p_s_w / self.eta_plus
        return b if b > a else a  # max(a, b), as the builtin picks (hot path: no call)

    def internal_from_terminal(self, p_b_w: float) -> float:
        """Inverse of eq. (24), as in eq. (57): min(P_b / eta_minus, eta_plus * P_b)."""
        a, b = p_b_w / self.eta_minus, self.eta_plus * p_b_w
        return b if b < a else a  # min(a, b)

    def soe(self, e_s_j: float) -> float:
        """SOE = E_s / E_cap, eq. (26), as a fraction (not %)."""
        return e_s_j / self.e_cap_j

    @property
    def e_min_j(self) -> float:
        return self.soe_min * self.e_cap_j

    @property
    def e_max_j(self) -> float:
        return self.soe_max * self.e_cap_j

    def p_s_limits_w(self, e_s_j: float, dt_s: float) -> tuple[float, float]:
        """Bounds on P_s from the terminal limits (40) and the SOE window over one step.

        Inside the window a step may not leave it. Outside it (a step beyond the drive
        train's capability, served as the plant serves it, can leave it) a step may not move
        further out, and may come back at any rate (W1 of docs/shortfall.md): asking for
        the whole way back in one step would leave no feasible command, and a fallback
        that holds the battery idle would hold the SOE outside for good."""
        lo = self.internal_from_terminal(self.p_b_min_w)
        hi = self.internal_from_terminal(self.p_b_max_w)
        w_lo = (self.soe_min * self.e_cap_j - e_s_j) / dt_s  # to e_min_j within the step
        w_hi = (self.soe_max * self.e_cap_j - e_s_j) / dt_s  # to e_max_j
        w_lo = w_lo if w_lo < 0.0 else 0.0  # below the window: no further discharge (W1)
        w_hi = w_hi if w_hi > 0.0 else 0.0  # above it: no further charge (W1)
        return (w_lo if w_lo > lo else lo), (w_hi if w_hi < hi else hi)
