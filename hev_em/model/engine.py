"""ICE fuel map in the piecewise-affine form of eq. (33).

At a fixed speed omega the fuel rate is convex and piecewise affine in the
crankshaft power P_m (Fig. 3 of the paper):

    f = 0                              for P_m <  P_m1 = -f_1/alpha_1 (fuel cut-off)
    f = f_1 + alpha_1 * P_m            for P_m1 <= P_m < P_m2
    f = f_2 + alpha_2 * (P_m - P_m2)   for P_m >= P_m2,  f_2 = f_1 + alpha_1 * P_m2

f_1, alpha_1, alpha_2 and P_m2 depend on omega; they are tabulated on a speed
grid and interpolated linearly. Below P_m1 the engine is motored at fuel
cut-off and absorbs its drag power -P_m1.
"""

from __future__ import annotations

from bisect import bisect_right
from dataclasses import dataclass

import numpy as np
import numpy.typing as npt

from hev_em.model.params import EngineParams

FloatArray = npt.NDArray[np.float64]


@dataclass(slots=True)
class FuelLine:
    """The fuel map (33) at one engine speed (a record, not changed once built; not frozen
    because a frozen construction costs several times more in the per-tick path)."""

    omega_radps: float
    f1_gps: float  # fuel offset at P_m = 0
    alpha1_gpj: float
    alpha2_gpj: float
    p_m2_w: float  # start of the enrichment segment
    p_max_w: float  # full-load power at this speed, bound (38)

    @property
    def p_m1_w(self) -> float:
        """Fuel cut-off point P_m1 = -f_1 / alpha_1 (< 0): the drag power."""
        return -self.f1_gps / self.alpha1_gpj

    def fuel_rate_gps(self, p_m_w: float) -> float:
        """f(P_m | omega) of eq. (33), g/s."""
        if p_m_w < self.p_m2_w:
            f = self.f1_gps + self.alpha1_gpj * p_m_w
            return f if f > 0.0 else 0.0  # max(0, f) without the builtin's call cost
        return self.f1_gps + self.alpha1_gpj * self.p_m2_w + self.alpha2_gpj * (p_m_w - self.p_m2_w)


class FuelMap:
    """Speed-dependent coefficients of eq. (33) and the full-load curve."""

    def __init__(self, p: EngineParams) -> None:
        self.h_f_jpg = p.h_f_jpg
        self.idle_speed_radps = p.idle_speed_radps
        self._w = list(p.speed_radps)
        self._f1 = list(p.f1_gps)
        self._a1 = [a / p.h_f_jpg for a in p.alpha1_hf]
        self._a2 = [a / p.h_f_jpg for a in p.alpha2_hf]
        self._pmax = [t * w for t, w in zip(p.torque_max_nm, p.speed_radps, strict=True)]
        self._pm2 = [r * pm for r, pm in zip(p.p_m2_fraction, self._pmax, strict=True)]
        #: The table by speed: (f_1, alpha_1, alpha_2, P_m2, P_max) at each grid speed.
        self._rows = list(zip(self._f1, self._a1, self._a2, self._pm2, self._pmax, strict=True))

    @property
    def speed_range_radps(self) -> tuple[float, float]:
        return self._w[0], self._w[-1]

    def line_at(self, omega_radps: float) -> FuelLine:
        """Interpolate the coefficients at omega (clamped to the table's ends)."""
        w = self._w
        if omega_radps <= w[0]:
            i, t = 0, 0.0
        elif omega_radps >= w[-1]:
            i, t = len(w) - 2, 1.0
        else:
            i = bisect_right(w, omega_radps) - 1
            t = (omega_radps - w[i]) / (w[i + 1] - w[i])
        (f1, a1, a2, pm2, pmax), (f1b, a1b, a2b, pm2b, pmaxb) = self._rows[i], self._rows[i + 1]
        return FuelLine(  # each coefficient c_i + t * (c_{i+1} - c_i)
            omega_radps,
            f1 + t * (f1b - f1),
            a1 + t * (a1b - a1),
            a2 + t * (a2b - a2),
            pm2 + t * (pm2b - pm2),
            pmax + t * (pmaxb - pmax),
        )

    def fuel_rate_gps(self, p_m_w: FloatArray, omega_radps: float) -> FloatArray:
        """Vectorised eq. (33) at one speed, for plots and tests."""
        line = self.line_at(omega_radps)
        low = np.maximum(0.0, line.f1_gps + line.alpha1_gpj * p_m_w)
        f2 = line.f1_gps + line.alpha1_gpj * line.p_m2_w
        high = f2 + line.alpha2_gpj * (p_m_w - line.p_m2_w)
        return np.where(p_m_w < line.p_m2_w, low, high)
