"""The 2-D ICE fuel map f(tau_m, omega) of eq. (1), its e-line (2)-(4) and a convex fit.

The S-HEV decouples the engine from the wheels, so for a crankshaft power P_m
the engine may run at any (tau_m, omega) with tau_m * omega = P_m; the e-line
(2)-(3) is the least-fuel such point, and (4) its fuel f_eline(P_m). The exact
law (51)-(53) needs the fuel convex and piecewise linear in P_m, so the e-line
is replaced by a convex PWL fit: the lower convex hull of (P_m, f_eline)
samples, thinned to a few breakpoints within a stated error. The S/P-HEV uses
the map itself (62)-(63) at the operating point its planetary set imposes.

Interpolation is bilinear on the speed x torque grid; outside the grid the
nearest edge value is held (torque below the grid's first entry burns as at
that entry, i.e. never less than the map shows).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import numpy.typing as npt

from hev_em.model.convex import lower_hull
from hev_em.model.params import EngineMapParams

FloatArray = npt.NDArray[np.float64]

#: Power samples of the e-line (0 .. full-load power), fine enough for a 10 W grid on 100 kW.
DEFAULT_N_POWER = 4001

#: Speed samples of the coarse iso-power search; each minimum is then refined locally.
DEFAULT_N_SPEED = 401

#: Default bound on how far thinning may lift the fit above the convex hull, g/s.
DEFAULT_FIT_TOL_GPS = 2e-3


def _bracket(grid: FloatArray, x: FloatArray) -> tuple[npt.NDArray[np.intp], FloatArray]:
    """Cell index and local coordinate in [0, 1] of each x (clamped to the grid)."""
    xc = np.clip(x, grid[0], grid[-1])
    i = np.clip(np.searchsorted(grid, xc, side="right") - 1, 0, grid.size - 2)
    t = (xc - grid[i]) / (grid[i + 1] - grid[i])
    return i, t


class EngineMap:
    """Fuel rate and full-load torque of a tabulated engine, vectorised over points."""

    def __init__(self, p: EngineMapParams, idle_speed_radps: float | None = None) -> None:
        self.speed_radps = np.asarray(p.speed_radps, dtype=np.float64)
        self.torque_nm = np.asarray(p.torque_nm, dtype=np.float64)
        self.fuel_table_gps = np.asarray(p.fuel_gps, dtype=np.float64)  # [speed, torque]
        self.torque_max_table_nm = np.asarray(p.torque_max_nm, dtype=np.float64)
        lo = float(self.speed_radps[0]) if idle_speed_radps is None else idle_speed_radps
        if not self.speed_radps[0] <= lo < self.speed_radps[-1]:
            raise ValueError("idle speed must lie within the map's speed range")
        self.idle_speed_radps = lo

    @property
    def speed_range_radps(self) -> tuple[float, float]:
        """Speeds the engine may run at: idle to the map's top speed."""
        return self.idle_speed_radps, float(self.speed_radps[-1])

    def fuel_rate_gps(self, tau_nm: npt.ArrayLike, omega_radps: npt.ArrayLike) -> FloatArray:
        """f(tau_m, omega) of eq. (1), bilinear in the map, g/s (broadcasts its inputs)."""
        tau, omega = np.broadcast_arrays(
            np.asarray(tau_nm, dtype=np.float64), np.asarray(omega_radps, dtype=np.float64)
        )
        i, u = _bracket(self.speed_radps, omega)
        j, v = _bracket(self.torque_nm, tau)
        f = self.fuel_table_gps
        low = f[i, j] * (1.0 - v) + f[i, j + 1] * v
        high = f[i + 1, j] * (1.0 - v) + f[i + 1, j + 1] * v
        return np.asarray(low * (1.0 - u) + high * u, dtype=np.float64)

    def torque_max_nm(self, omega_radps: npt.ArrayLike) -> FloatArray:
        """Full-load torque at omega, linear in the table (bound (38), (64)-(65))."""
        w = np.asarray(omega_radps, dtype=np.float64)
        return np.asarray(
            np.interp(w, self.speed_radps, self.torque_max_table_nm), dtype=np.float64
        )

    def power_max_w(self, n_speed: int = DEFAULT_N_SPEED * 10) -> float:
        """Largest full-load power tau_max * omega between idle and top speed."""
        w = np.linspace(*self.speed_range_radps, n_speed)
        return float(np.max(self.torque_max_nm(w) * w))

    def iso_power_fuel_gps(self, p_m_w: float, omega_radps: FloatArray) -> FloatArray:
        """Fuel along the iso-power curve tau = P_m / omega; +inf beyond full load."""
        w = np.asarray(omega_radps, dtype=np.float64)
        tau = p_m_w / w
        f = self.fuel_rate_gps(tau, w)
        return np.where(tau <= self.torque_max_nm(w) * (1.0 + 1e-12), f, np.inf)

    def eline(self, n_power: int = DEFAULT_N_POWER, n_speed: int = DEFAULT_N_SPEED) -> ELine:
        """The e-line (2)-(3) sampled from P_m = 0 to full-load power."""
        w_lo, w_hi = self.speed_range_radps
        w = np.linspace(w_lo, w_hi, n_speed)
        # Full-load power on the search grid itself, so every power sample has a point.
        p_max = float(np.max(self.torque_max_nm(w) * w))
        p = np.linspace(0.0, p_max * (1.0 - 1e-9), n_power)
        tau = p[:, None] / w[None, :]
        fuel = self.fuel_rate_gps(tau, w[None, :])
        fuel = np.where(tau <= self.torque_max_nm(w)[None, :], fuel, np.inf)
        rows = np.arange(p.size)
        k = np.argmin(fuel, axis=1)
        omega, f_best = w[k], fuel[rows, k]
        # Refine each minimum twice within its neighbouring cells (+-h, 200 points, then
        # +-h/100): the map is bilinear, so the iso-power fuel is smooth near a minimum
        # and the speed ends up resolved to ~1e-4 of a coarse cell.
        h = (w_hi - w_lo) / (n_speed - 1)
        sub = np.linspace(-1.0, 1.0, 201)
        for _ in range(2):
            w_fine = np.clip(omega[:, None] + h * sub[None, :], w_lo, w_hi)
            tau_fine = p[:, None] / w_fine
            f_fine = self.fuel_rate_gps(tau_fine, w_fine)
            f_fine = np.where(tau_fine <= self.torque_max_nm(w_fine), f_fine, np.inf)
            m = np.argmin(f_fine, axis=1)
            better = f_fine[rows, m] < f_best
            omega = np.where(better, w_fine[rows, m], omega)
            f_best = np.where(better, f_fine[rows, m], f_best)
            h /= 100.0
        return ELine(p, omega, p / omega, f_best)


@dataclass(frozen=True)
class ELine:
    """The e-line (2)-(4) on a power grid: speed, torque and least fuel per P_m."""

    p_m_w: FloatArray
    omega_radps: FloatArray
    tau_nm: FloatArray
    fuel_gps: FloatArray

    @property
    def p_max_w(self) -> float:
        return float(self.p_m_w[-1])

    def fuel_at(self, p_m_w: npt.ArrayLike) -> FloatArray:
        """f_eline(P_m) of eq. (4), linear between samples."""
        x = np.asarray(p_m_w, dtype=np.float64)
        return np.asarray(np.interp(x, self.p_m_w, self.fuel_gps), dtype=np.float64)

    def speed_at(self, p_m_w: float) -> float:
        """The e-line speed at P_m (nearest sample; the e-line may jump in speed)."""
        k = int(np.clip(np.searchsorted(self.p_m_w, p_m_w), 0, self.p_m_w.size - 1))
        if k > 0 and abs(self.p_m_w[k - 1] - p_m_w) < abs(self.p_m_w[k] - p_m_w):
            k -= 1
        return float(self.omega_radps[k])


@dataclass(frozen=True)
class ConvexFuelFit:
    """Convex PWL fuel of P_m >= 0 (engine on); breakpoints for the exact law."""

    p_m_w: FloatArray  # ascending, first 0, last the e-line's full-load power
    fuel_gps: FloatArray  # fuel at the breakpoints, convex and nondecreasing
    #: max(f_eline - fit) over the e-line samples: where the fit under-states the fuel
    max_below_gps: float
    #: max(fit - f_eline): where thinning lifted the fit above the e-line
    max_above_gps: float

    @property
    def p_max_w(self) -> float:
        return float(self.p_m_w[-1])

    @property
    def slopes_gpj(self) -> FloatArray:
        """Incremental fuel cost (30) of each segment, g/J."""
        return np.asarray(np.diff(self.fuel_gps) / np.diff(self.p_m_w), dtype=np.float64)

    def fuel_rate_gps(self, p_m_w: float) -> float:
        """Fuel at P_m in [0, p_max] (clamped to it), linear between breakpoints."""
        return float(np.interp(p_m_w, self.p_m_w, self.fuel_gps))

    def fuel_rate_array_gps(self, p_m_w: npt.ArrayLike) -> FloatArray:
        x = np.asarray(p_m_w, dtype=np.float64)
        return np.asarray(np.interp(x, self.p_m_w, self.fuel_gps), dtype=np.float64)


def convex_fit(eline: ELine, tol_gps: float = DEFAULT_FIT_TOL_GPS) -> ConvexFuelFit:
    """Lower convex hull of the e-line, thinned while it stays within tol_gps of the hull.

    Thinning keeps a subset of hull vertices (top-down: the worst-fitting hull vertex
    is added until every vertex lies within tol_gps), so the result is convex; its
    chords lie above the hull, by at most tol_gps at the vertices.
    """
    x, y = eline.p_m_w, eline.fuel_gps
    hull = lower_hull(x, y)
    hx, hy = x[hull], y[hull]
    keep = [0, hx.size - 1]
    while True:
        kx, ky = hx[keep], hy[keep]
        err = np.interp(hx, kx, ky) - hy
        worst = int(np.argmax(err))
        if err[worst] <= tol_gps:
            break
        keep = sorted([*keep, worst])
    px, py = hx[keep], hy[keep]
    diff = np.interp(x, px, py) - y
    return ConvexFuelFit(
        np.asarray(px, dtype=np.float64),
        np.asarray(py, dtype=np.float64),
        float(max(0.0, -diff.min())),
        float(max(0.0, diff.max())),
    )
