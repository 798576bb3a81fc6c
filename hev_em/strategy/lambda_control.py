"""Lagrange multiplier lambda: constant (Sim3) or the PI law (71) (Sim4).

Discrete form at step k with length dt_k, error e_k = SOE_ref - SOE_k:

    lambda_k  = sat(lambda_0 + K_P * e_k + K_I * I_k)
    I_{k+1}   = I_k + e_k * dt_k   unless lambda_k is saturated and e_k
                                   pushes it further out (anti-windup,
                                   conditional integration)

A low SOE (e > 0) raises lambda, making stored energy dearer, so the law
charges more: the loop is charge-sustaining with a small bandwidth.

Extension (off with kinetic_share = 0): the reference is lowered by the share
of the vehicle's kinetic energy that braking will give back,

    SOE_ref,eff(v) = SOE_ref - kinetic_share * (m v^2 / 2) / E_cap,

so a causal controller does not fight energy that regeneration will return
at the next stop (every cycle ends with one). The paper's (71) uses a fixed
SOE_ref; the end SOE of a cycle, at v = 0, is judged against SOE_ref itself.
"""

from __future__ import annotations

from dataclasses import dataclass


@dataclass
class ConstantLambda:
    """Zero-bandwidth lambda, as in Sim3."""

    lambda_gpj: float

    def update(self, soe: float, dt_s: float, speed_mps: float = 0.0) -> float:
        return self.lambda_gpj

    def reset(self) -> None:
        """Nothing to forget."""


@dataclass
class PiLambda:
    """The PI law (71) with saturation and conditional-integration anti-windup."""

    lambda0_gpj: float
    k_p_gpj: float  # per unit SOE error
    k_i_gpjs: float  # per unit SOE error and second
    soe_ref: float
    lambda_min_gpj: float
    lambda_max_gpj: float
    kinetic_soe_per_v2: float = 0.0  # kinetic_share * m / (2 E_cap), unit SOE per (m/s)^2
    integral_s: float = 0.0  # I_k, unit SOE * s

    def update(self, soe: float, dt_s: float, speed_mps: float = 0.0) -> float:
        """lambda_k for the current SOE; advances the integrator by one step."""
        e = self.soe_ref - self.kinetic_soe_per_v2 * speed_mps * speed_mps - soe
        raw = self.lambda0_gpj + self.k_p_gpj * e + self.k_i_gpjs * self.integral_s
        lo, hi = self.lambda_min_gpj, self.lambda_max_gpj
        lam = lo if lo > raw else raw  # min(max(raw, lo), hi), as the builtins pick
        lam = hi if hi < lam else lam
        winding_up = (raw > hi and e > 0.0) or (raw < lo and e < 0.0)
        if not winding_up:
            self.integral_s += e * dt_s
        return lam

    def reset(self) -> None:
        self.integral_s = 0.0

    def set_gains(self, k_p_gpj: float, k_i_gpjs: float) -> None:
        """Change gains bumplessly: keep lambda continuous at the current integral."""
        if self.k_i_gpjs > 0.0 and k_i_gpjs > 0.0:
            self.integral_s *= self.k_i_gpjs / k_i_gpjs
        elif k_i_gpjs > 0.0:
            self.integral_s = 0.0
        self.k_p_gpj, self.k_i_gpjs = k_p_gpj, k_i_gpjs


@dataclass
class AdaptivePiLambda:
    """The SOE loop of `ecms-api` (docs/lambda_adaptation.md, eq. (A1)-(A6), (A8)).

    Beside the paper's (71) it changes four things, each for a reason a new drive needs:
    the reference accounts for the kinetic energy braking will give back (A1)-(A3) (the
    potential term (A2) is there but off in the vehicles); the PI trims the horizon estimate
    lambda_hat (A7) instead of a fixed lambda0, with a gain set by a time constant made
    dimensionless by the pack's T_b = E_cap / P_b,max (A5), so one setting fits every car;
    beyond an error band_soe the P term starts from the edge of the law's own deadband
    (A8), so an error the law would swallow still moves the battery; and the integral is
    clamped (A6) so a long climb or a full pack cannot wind it up.
    """

    lambda0_gpj: float
    soe_ref: float
    soe_lo: float  # reference floor, soe_min + guard
    soe_hi: float  # reference ceiling, soe_max - guard
    lambda_min_gpj: float
    lambda_max_gpj: float
    e_cap_j: float
    k_p: float  # (A5): d(lambda/lambda_hat) per unit SOE error, = T_b / tau
    t_i_s: float  # (A5): integral time; 0 = no integral
    i_max: float  # (A6): |I / t_i| <= i_max, unit SOE
    share_mass_kg: float  # (A1): s * m, the mass whose mechanical energy comes back
    p_b_max_w: float  # (A1): regeneration cannot charge faster than the pack takes
    decel_mps2: float  # (A1): deceleration of a typical stop
    g_mps2: float
    height_tau_s: float  # (A2): the valley follows the road up with this time constant
    pot_mass_kg: float = 0.0  # (A2): s_p * m, the mass whose potential energy comes back; 0 = off
    band_soe: float = 0.0  # (A8): |e| beyond which the P term acts from the law's band edge
    height_m: float = 0.0  # h_k from grade and speed, relative to the start
    valley_m: float = 0.0  # h_v,k: the low point the road is expected to come back to
    integral_s: float = 0.0  # I_k, unit SOE * s

    def reference(self, speed_mps: float) -> float:
        """(A3): SOE_ref lowered by the mechanical energy that regeneration may return."""
        e_rec_j = self.kinetic_return_j(speed_mps) + self.pot_mass_kg * self.g_mps2 * (
            self.height_m - self.valley_m
        )
        return min(max(self.soe_ref - e_rec_j / self.e_cap_j, self.soe_lo), self.soe_hi)

    def kinetic_return_j(self, speed_mps: float) -> float:
        """(A1): what a stop from speed_mps at decel_mps2 returns, capped at P_b,max.

        Braking power s m a u falls with the speed u; above u* = P_b,max / (s m a) the pack
        takes only P_b,max, for (v - u*) / a seconds.
        """
        if self.share_mass_kg <= 0.0:
            return 0.0
        u_star = self.p_b_max_w / (self.share_mass_kg * self.decel_mps2)
        v = abs(speed_mps)
        if v <= u_star:
            return 0.5 * self.share_mass_kg * v * v
        return (
            0.5 * self.share_mass_kg * u_star * u_star
            + self.p_b_max_w * (v - u_star) / self.decel_mps2
        )

    def update(
        self,
        soe: float,
        dt_s: float,
        speed_mps: float = 0.0,
        grade: float = 0.0,
        lambda_hat_gpj: float | None = None,
        band_gpj: tuple[float, float] | None = None,
    ) -> float:
        """lambda_k (A4)-(A6) around lambda_hat (A7; lambda0 if None); then advances the
        integrator, the height and the valley by one step."""
        e = self.reference(speed_mps) - soe
        i_term = self.integral_s / self.t_i_s if self.t_i_s > 0.0 else 0.0
        base = self.lambda0_gpj if lambda_hat_gpj is None else lambda_hat_gpj
        raw = base * (1.0 + self.k_p * (e + i_term))
        if band_gpj is not None and self.band_soe > 0.0:
            # (A8): beyond +-band_soe the P term acts from the band's edge, so an error the
            # law's deadband would swallow still moves the battery.
            if e > self.band_soe:
                raw = max(raw, band_gpj[1] * (1.0 + self.k_p * (e - self.band_soe)))
            elif e < -self.band_soe:
                raw = min(raw, band_gpj[0] * (1.0 + self.k_p * (e + self.band_soe)))
        lam = min(max(raw, self.lambda_min_gpj), self.lambda_max_gpj)
        winding_up = (raw > self.lambda_max_gpj and e > 0.0) or (
            raw < self.lambda_min_gpj and e < 0.0
        )
        if self.t_i_s > 0.0 and not winding_up:
            lim = self.i_max * self.t_i_s
            self.integral_s = min(max(self.integral_s + e * dt_s, -lim), lim)
        # (A2): height from grade (rise/run) and speed; the valley follows it down at once
        # and up with height_tau_s (0: never), so a climb's energy is expected back for
        # about that long.
        self.height_m += speed_mps * grade / (1.0 + grade * grade) ** 0.5 * dt_s
        if self.height_tau_s > 0.0:
            self.valley_m += (self.height_m - self.valley_m) * min(dt_s / self.height_tau_s, 1.0)
        self.valley_m = min(self.valley_m, self.height_m)
        return lam

    def reset(self) -> None:
        self.height_m = self.valley_m = self.integral_s = 0.0
