"""Manual gearbox and clutch of the P-HEV: eq. (11)-(12), and its losses (I5)-(I6).

The clutch sits between the power split and the drive train (paper, sec.
VI). It is open at standstill and in neutral (engine at idle), slips at
launch while the drive-train speed is below idle, and is closed otherwise.
"""

from __future__ import annotations

import numpy as np
import numpy.typing as npt

from hev_em.model.params import TransmissionParams

FloatArray = npt.NDArray[np.float64]
IntArray = npt.NDArray[np.int64]


def gear_ratio(trans: TransmissionParams, gear: IntArray) -> FloatArray:
    """g_r(t) for each step; 0 for neutral (gear 0)."""
    table = np.concatenate([[0.0], np.asarray(trans.gear_ratios, dtype=np.float64)])
    if np.any((gear < 0) | (gear >= table.size)):
        raise ValueError(f"gear outside 0..{table.size - 1}")
    return table[gear]


def drivetrain_speed_radps(
    trans: TransmissionParams, wheel_radius_m: float, ratio: FloatArray, speed_mps: FloatArray
) -> FloatArray:
    """omega_d = (f_r / w_r) * g_r * v, eq. (12)."""
    return trans.final_drive / wheel_radius_m * ratio * speed_mps


def clutch_side_w(trans: TransmissionParams, p_wheel_w: FloatArray) -> FloatArray:
    """Power at the clutch for a wheel power, gearbox and final drive of efficiency eta_t
    in both directions (docs/idealisations.md (I5)): P_w / eta_t driving, P_w * eta_t
    braking. eta_t = 1 (the paper's lossless gearbox) returns P_w itself."""
    eta = trans.efficiency
    return np.where(p_wheel_w > 0.0, p_wheel_w / eta, p_wheel_w * eta)


def drivetrain_torque_nm(
    trans: TransmissionParams, wheel_radius_m: float, ratio: FloatArray, force_n: FloatArray
) -> FloatArray:
    """tau_d = (w_r / f_r) * F_w / g_r, eq. (12), at the clutch: with the losses of
    clutch_side_w (I6); zero in neutral."""
    safe = np.where(ratio > 0.0, ratio, 1.0)
    tau_wheel_side = wheel_radius_m / trans.final_drive * force_n / safe
    return np.where(ratio > 0.0, clutch_side_w(trans, tau_wheel_side), 0.0)
