"""Motor/generator (MG) of eq. (5)-(8): mechanical <-> electric power.

Sign convention of the paper: P_em and P_e are positive in generator mode.
"""

from __future__ import annotations

from dataclasses import dataclass

from hev_em.model.params import MotorGeneratorParams


@dataclass(frozen=True, slots=True)
class MotorGenerator:
    """Constant-efficiency MG with electric-side power limits."""

    eta_mm: float  # motor mode, eq. (5)
    eta_gm: float  # generator mode, eq. (6)
    p_e_max_w: float  # |P_e| limit

    @classmethod
    def from_params(cls, p: MotorGeneratorParams) -> MotorGenerator:
        return cls(p.eta_mm, p.eta_gm, p.p_e_max_w)

    @property
    def p_em_min_w(self) -> float:
        """Lower bound of eq. (8): full motor mode, -eta_mm * P_e_max."""
        return -self.eta_mm * self.p_e_max_w

    @property
    def p_em_max_w(self) -> float:
        """Upper bound of eq. (8): full generator mode, P_e_max / eta_gm."""
        return self.p_e_max_w / self.eta_gm

    def mech_from_elec(self, p_e_w: float) -> float:
        """P_em = max(eta_mm * P_e, P_e / eta_gm), eq. (7)."""
        a, b = self.eta_mm * p_e_w, p_e_w / self.eta_gm
        return b if b > a else a  # max(a, b), as the builtin picks (hot path: no call)

    def elec_from_mech(self, p_em_w: float) -> float:
        """Inverse of eq. (7), as in eq. (55): min(P_em / eta_mm, eta_gm * P_em)."""
        a, b = p_em_w / self.eta_mm, self.eta_gm * p_em_w
        return b if b < a else a  # min(a, b)
