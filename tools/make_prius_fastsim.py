"""Build config/prius_2016_fastsim.yaml's engine map from FASTSim 3.1's 2016 Prius inputs.

Run `python tools/make_prius_fastsim.py` to print the `engine` and `engine_map` sections
the YAML holds (docs/idealisations.md, "The Prius of FASTSim", states the construction).

FASTSim's engine has one efficiency curve over its output power, eta(P / P_max) linear
between the listed points, and no speed dependence: its fuel power is P / eta(P), with
no idle fuel (`pwr_idle_fuel_watts: 0`). Our S/P-HEV needs a fuel rate f(tau, omega) on a
speed x torque grid (62); it is that same function of P = tau * omega:

    f(tau, omega) = P / (eta(P / P_max) * h_f),  P = tau * omega,  P_max = 71 kW

Bilinear interpolation (62) between two speeds is exact wherever f is affine in P, so a
coarse speed grid loses nothing away from the curve's kinks; the torque grid is fine
(5 N m, <= 2.9 kW a step) so the chords of P / eta(P) stay close to it. The
full-load torque is the 2ZR-FXE's 142 N m, cut to 71 kW / omega where that is lower
(FASTSim gives only the 71 kW). The (33) form of the `engine` section, which the schema
requires and the S/P-HEV does not use, takes f_1 = f at FASTSim's first positive point
(0.5 % of P_max) and alpha_1 = alpha_2 = the least-squares slope of f over 1.5-80 % of
P_max (within full load) at each speed, held to the schema's [2.4, 4.0].
"""

from __future__ import annotations

import numpy as np
import numpy.typing as npt

FloatArray = npt.NDArray[np.float64]

H_F_JPG = 42600.0  # petrol lower heating value, as the other vehicle files
P_MAX_W = 71000.0  # FASTSim: fc.pwr_out_max_watts
#: FASTSim 3.1, 2016_TOYOTA_Prius_Two.yaml, fc.eff_interp_from_pwr_out (grid, values).
EFF_GRID = np.array([0.0, 0.005, 0.015, 0.04, 0.06, 0.10, 0.14, 0.20, 0.40, 0.60, 0.80, 1.00])
EFF = np.array([0.08, 0.10, 0.26, 0.33, 0.355, 0.37, 0.38, 0.38, 0.35, 0.34, 0.33, 0.32])
TORQUE_PEAK_NM = 142.0  # 2ZR-FXE (1.8 L) peak torque
RPM = np.array([1000.0, 1500.0, 2000.0, 2500.0, 3000.0, 3500.0, 4000.0, 4500.0, 5000.0, 5200.0])
TORQUE_NM = np.arange(0.0, 145.1, 5.0)


def fuel_gps(p_w: FloatArray) -> FloatArray:
    """FASTSim's fuel rate at output power P (g/s): P / eta(P / P_max) / h_f."""
    p = np.clip(p_w, 0.0, P_MAX_W)
    return np.asarray(p / np.interp(p / P_MAX_W, EFF_GRID, EFF) / H_F_JPG, dtype=np.float64)


def torque_max_nm(omega: FloatArray) -> FloatArray:
    return np.minimum(TORQUE_PEAK_NM, P_MAX_W / omega)


def main() -> None:
    omega = RPM * np.pi / 30.0
    table = fuel_gps(omega[:, None] * TORQUE_NM[None, :])
    t_max = torque_max_nm(omega)
    f1, a1 = [], []
    for w in omega:
        p = np.linspace(0.015, 0.80, 200) * P_MAX_W
        p = p[p <= t_max[list(omega).index(w)] * w]
        slope = np.polyfit(p, fuel_gps(p), 1)[0]
        f1.append(float(fuel_gps(np.array([EFF_GRID[1] * P_MAX_W]))[0]))
        a1.append(float(np.clip(slope * H_F_JPG, 2.4, 4.0)))
    fmt = lambda xs, nd: "[" + ", ".join(f"{x:.{nd}f}" for x in xs) + "]"  # noqa: E731
    print("engine:")
    print(f"  speed_radps:   {fmt(omega, 1)}")
    print(f"  f1_gps:        {fmt(f1, 4)}")
    print(f"  alpha1_hf:     {fmt(a1, 2)}")
    print(f"  alpha2_hf:     {fmt(a1, 2)}")
    print(f"  p_m2_fraction: {fmt([0.9] * len(omega), 2)}")
    print(f"  torque_max_nm: {fmt(t_max, 1)}")
    print("engine_map:")
    print(f"  speed_radps: {fmt(omega, 1)}")
    print(f"  torque_nm: {fmt(TORQUE_NM, 1)}")
    print("  fuel_gps:")
    for r, row in zip(RPM, table, strict=True):
        print(f"    - {fmt(row, 4)}   # {r:.0f} rpm")
    print(f"  torque_max_nm: {fmt(t_max, 1)}")
    best = int(np.argmax(EFF))
    print(f"# best efficiency {EFF[best]:.2f} at {EFF_GRID[best] * P_MAX_W / 1e3:.1f} kW")


if __name__ == "__main__":
    main()
