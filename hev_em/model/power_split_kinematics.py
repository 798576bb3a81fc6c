"""The S/P-HEV planetary set (15)-(23) and Table II: engine point <-> MG set-points.

Layout (paper, Fig. 2): engine on the carrier c, MG1 on the sun s, MG2 and the
drive train on the ring r. Kinematics (17)-(18): omega_s + Z omega_r =
(Z + 1) omega_c with Z = R_r / R_s; the ring turns at the drive-train speed
omega_d of (11). Lossless and inertia-free (19)-(21), the torques the engine,
MG1 and the ring side exert on the set obey (22)-(23): tau_r = Z tau_s,
tau_c = -(Z + 1) tau_s, so tau_s omega_s + tau_c omega_c + tau_r omega_r =
tau_s (omega_s + Z omega_r - (Z + 1) omega_c) = 0 by (17).

Table II, derived (docs/topologies.md). Powers are + out of the set for MG1
and the ring (MG + = generator), + into it for the engine: P_em1 =
-tau_s omega_s, P_r = -tau_r omega_r = P_split + P_em2 (16), P_m = tau_c omega_c.
Given omega_d > 0, the drive train's ring power P_split and (P_em1, P_em2):

    1. omega_r = omega_d                                    (11)
    2. P_r = P_split + P_em2                                (16)
    3. tau_c = (Z + 1) / Z * P_r / omega_r                  (22)-(23), tau_r = -P_r / omega_r
    4. P_m = P_r + P_em1 = P_split + P_em1 + P_em2          (15), (19)
    5. omega_c = P_m / tau_c = Z omega_r (P_r + P_em1) / ((Z + 1) P_r)
    6. omega_s = (Z + 1) omega_c - Z omega_r                (17)

and back, from an engine point: P_em1 = tau_c omega_s / (Z + 1), P_em2 =
Z tau_c omega_r / (Z + 1) - P_split. At P_r = 0 the engine gives no torque and
step 5 leaves its speed free: the engine then idles at the least-fuel
feasible speed (`zero_torque_speed`). Step 3 needs omega_d != 0 (the paper
notes Table II holds only then); omega_d = 0 implies S = 0 in the law.

Drive-train power at the ring: P_split = P_d when propelling. Braking with the
engine on, the front-axle share r_b P_d reaches the ring and the friction
brakes take the rest; when MG2 takes less than that share the engine cannot
absorb it (its least torque is 0: no fuel cut-off in the 2-D map), so the
engine idles (tau_c = 0) and the brakes take the surplus: P_split = -P_em2.
With the engine off (MO, R; (54)-(60), (69)-(70)) tau_c = 0, so MG1 carries
no torque (P_em1 = 0) and spins at -Z omega_d.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from hev_em.model.demand import Demand
from hev_em.model.engine_map import EngineMap
from hev_em.model.power_split_polylines import zero_torque_point
from hev_em.model.topology import Actuators

#: |P_r| below this (W) is zero engine torque: its speed is then the idle choice.
ZERO_RING_W = 1e-7


@dataclass(frozen=True, slots=True)
class GearState:
    """Speeds and the torques the engine, MG1 and the ring side exert on the set (Fig. 2)."""

    omega_c_radps: float
    tau_c_nm: float
    omega_s_radps: float
    tau_s_nm: float
    omega_r_radps: float
    tau_r_nm: float
    p_split_w: float  # drive-train power at the ring (+ = drawn by the wheels)


def engine_point_from_powers(
    z: float, omega_r_radps: float, p_split_w: float, p_em1_w: float, p_em2_w: float
) -> tuple[float, float]:
    """Table II (module doc, steps 2-5): (omega_c, tau_c) of MG set-points, omega_r != 0.

    Returns omega_c = nan when P_r = 0 (zero torque: the speed is not fixed by powers).
    """
    p_r = p_split_w + p_em2_w
    if abs(p_r) <= ZERO_RING_W:
        return math.nan, 0.0
    tau_c = (z + 1.0) / z * p_r / omega_r_radps
    return (p_r + p_em1_w) / tau_c, tau_c


def powers_from_engine_point(
    z: float, omega_r_radps: float, p_split_w: float, omega_c_radps: float, tau_c_nm: float
) -> tuple[float, float]:
    """Table II backwards: (P_em1, P_em2) that hold the engine at (omega_c, tau_c)."""
    omega_s = (z + 1.0) * omega_c_radps - z * omega_r_radps  # (17)
    p_em1 = tau_c_nm * omega_s / (z + 1.0)
    p_em2 = z * tau_c_nm * omega_r_radps / (z + 1.0) - p_split_w
    return p_em1, p_em2


class SplitKinematics:
    """The planetary set between engine, MG1 and the ring, with its speed limits (64)."""

    def __init__(
        self,
        engine: EngineMap,
        z: float,
        r_b: float,
        omega_mg1_max_radps: float,
        omega_mg2_max_radps: float,
    ) -> None:
        self.engine = engine
        self.z = z
        self.r_b = r_b
        self.omega_mg1_max_radps = omega_mg1_max_radps
        self.omega_mg2_max_radps = omega_mg2_max_radps

    def p_split_w(self, p_d_w: float) -> float:
        """Ring power the drive train draws with the engine on and torque > 0 (module doc)."""
        return p_d_w if p_d_w >= 0.0 else self.r_b * p_d_w

    def engine_speed_range(self, omega_r_radps: float) -> tuple[float, float] | None:
        """Engine-on speeds (64) allowed by the engine and by MG1's speed limit via (17)."""
        lo, hi = self.engine.speed_range_radps
        z, w1 = self.z, self.omega_mg1_max_radps
        lo = max(lo, (z * omega_r_radps - w1) / (z + 1.0))
        hi = min(hi, (z * omega_r_radps + w1) / (z + 1.0))
        return (lo, hi) if lo <= hi else None

    def zero_torque_point(self, omega_r_radps: float) -> tuple[float, float]:
        """(speed, fuel) of the least fuel at zero torque: f(0, omega) is linear between
        map nodes, so the nodes within the tick's speed range and its ends decide."""
        e = self.engine
        rng = self.engine_speed_range(omega_r_radps)
        if rng is None:
            w = e.speed_range_radps[0]
            return w, float(e.fuel_rate_gps(0.0, w))
        return zero_torque_point(e.speed_radps, e.torque_nm, e.fuel_table_gps, rng[0], rng[1])

    def zero_torque_speed(self, omega_r_radps: float) -> float:
        """Least-fuel engine speed at zero torque (zero_torque_point)."""
        return self.zero_torque_point(omega_r_radps)[0]

    def engine_point(self, d: Demand, act: Actuators) -> tuple[float, float, float]:
        """(omega_c, tau_c, P_split) of an engine-on command: Table II with the braking rule."""
        if d.omega_d_radps <= 0.0:  # standstill, ring held: P_em1 = tau_c omega_c at idle (17)
            w = self.engine.speed_range_radps[0]
            return w, act.p_em1_w / w, 0.0
        p_split = self.p_split_w(d.p_d_w)
        if d.p_d_w < 0.0 and p_split + act.p_em2_w < 0.0:  # MG2 below the share: brakes
            p_split = -act.p_em2_w
        omega_c, tau_c = engine_point_from_powers(
            self.z, d.omega_d_radps, p_split, act.p_em1_w, act.p_em2_w
        )
        if math.isnan(omega_c):
            omega_c = self.zero_torque_speed(d.omega_d_radps)
        return omega_c, tau_c, p_split

    def gear_state(self, d: Demand, engine_on: bool, act: Actuators) -> GearState:
        """The planetary's speeds and torques under a command (Table II, module doc)."""
        z, w_r = self.z, d.omega_d_radps
        if not engine_on:
            return GearState(0.0, 0.0, -z * w_r, 0.0, w_r, 0.0, -act.p_em2_w)
        omega_c, tau_c, p_split = self.engine_point(d, act)
        tau_s = -tau_c / (z + 1.0)
        return GearState(
            omega_c, tau_c, (z + 1.0) * omega_c - z * w_r, tau_s, w_r, z * tau_s, p_split
        )
