"""The P2 layout of the parallel topology (`layout: p2`, docs/idealisations.md (P1)-(P5)).

A clutch K0 sits between the engine and the MG; the MG sits on the gearbox input and
turns with the drive train (omega_d), with no clutch between it and the gearbox. So:

* engine off (MO, R): K0 is open and the engine stands still: no drag, whatever the
  engine file says (the loader refuses `engine.drag_when_off` here);
* standstill and neutral: the MG stands still, P_em = 0, with the engine on or off: the
  idling engine cannot charge the battery, which feeds P_L;
* launch (omega_d below idle), engine on: the engine idles and K0 slips. It passes a
  torque tau_K0 >= 0 to the MG shaft at omega_d, so P_d + P_em = tau_K0 omega_d and
  P_m = (omega_idle / omega_d)(P_d + P_em) (P3); the slip is P_m - (P_d + P_em). While
  braking at launch speeds K0 is open: the engine idles at P_m = 0, the MG recovers up
  to r_b of P_d;
* everywhere else (K0 closed) it is the P1 of hev_em.model.parallel_hybrid.

P_m stays affine and nondecreasing in P_em, so phi(P_s) keeps the convex piecewise-linear
form the exact law and the DP rely on.
"""

from __future__ import annotations

from hev_em.model.demand import Demand
from hev_em.model.engine import FuelLine
from hev_em.model.parallel_hybrid import Coupling, ParallelHybrid
from hev_em.model.topology import Actuators


class ParallelP2Hybrid(ParallelHybrid):
    """P-HEV with the clutch K0 between engine and MG (see module doc)."""

    def coupling(self, d: Demand, line: FuelLine) -> Coupling:
        if d.gear == 0:  # the MG stands with the gearbox input; the engine idles alone
            return Coupling(0.0, 0.0, 0.0, 0.0)
        if not d.clutch_slipping:
            return super().coupling(d, line)
        if d.p_d_w < 0.0:  # K0 open, the engine idles; the MG brakes the wheels (P4)
            return Coupling(0.0, 0.0, 0.0, -self.r_b * d.p_d_w)
        k = d.omega_ice_radps / d.omega_d_radps  # (P3): K0 slips, tau_K0 >= 0
        return Coupling(
            k * d.p_d_w,
            k,
            -d.p_d_w,
            line.p_max_w / k - d.p_d_w,
            (k - 1.0) * d.p_d_w,
            k - 1.0,
        )

    def drag_off_w(self, d: Demand) -> float:
        """K0 open: the engine stands still while off (P2)."""
        return 0.0

    def actuators(self, d: Demand, engine_on: bool, p_s_w: float) -> Actuators:
        if d.gear == 0:  # the MG stands still: P_em = 0 is the only set-point (P5)
            return Actuators(0.0)
        return super().actuators(d, engine_on, p_s_w)

    def safe_actuators(self, d: Demand, e_s_j: float) -> tuple[Actuators, bool]:
        if d.gear == 0:  # battery idle is out of reach at rest: it feeds P_L (P5)
            return Actuators(0.0), False
        return super().safe_actuators(d, e_s_j)
