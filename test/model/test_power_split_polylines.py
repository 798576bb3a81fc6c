"""The compiled S/P-HEV polylines and hulls equal, bit for bit, their numpy statement.

The references below are the interpreted numpy code the compiled kernels replaced
(power_split_polylines, rising_hull; the chain is convex.lower_hull): the same points,
the same phi, the same best point,
on the ticks of a bundled cycle and on random point clouds with ties and collinear runs.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import numpy.typing as npt
import pytest

from hev_em.cycles import load_cycle
from hev_em.model.convex import lower_hull
from hev_em.model.demand import demand_series
from hev_em.model.params import load_vehicle
from hev_em.model.power_split import PowerSplitHybrid, interp_list
from hev_em.model.power_split_envelope import MERGE_W, SplitEnvelope, SplitEnvelopes
from hev_em.model.rising_hull import _chain, rising_lower_hull
from hev_em.model.topology import BOUND_TOL_W

F = npt.NDArray[np.float64]
VEHICLE = load_vehicle(Path(__file__).resolve().parents[2] / "config" / "sp_hev.yaml")
MODEL = PowerSplitHybrid(VEHICLE)


def rising_ref(x: F, y: F, merge_w: float) -> tuple[F, F]:
    order = np.lexsort((y, -x))
    p, f = x[order], y[order]
    best_right = np.minimum.accumulate(f)
    keep = np.empty(p.size, dtype=np.bool_)
    keep[0] = True
    keep[1:] = f[1:] < best_right[:-1]
    p, f = p[keep][::-1], f[keep][::-1]
    idx = lower_hull(p, f, merge_w)
    return p[idx], f[idx]


def polylines_ref(
    env: SplitEnvelopes, omega_r: float, p_split: float, p_l: float, rows: F, lo: float, hi: float
) -> tuple[F, F, F, npt.NDArray[np.bool_]]:
    z, mg1, mg2, bat = env.kin.z, env.mg1, env.mg2, env.battery
    w = rows[:, None]
    k1 = ((z + 1.0) * w - z * omega_r) / (z + 1.0)
    k2 = z * omega_r / (z + 1.0)
    t_max = env.engine.torque_max_nm(w)
    with np.errstate(all="ignore"):
        a = np.where(k1 != 0.0, mg1.p_em_min_w / k1, -np.inf)
        b = np.where(k1 != 0.0, mg1.p_em_max_w / k1, np.inf)
    t_lo = np.maximum(np.maximum(0.0, np.minimum(a, b)), (mg2.p_em_min_w + p_split) / k2)
    t_hi = np.minimum(np.minimum(t_max, np.maximum(a, b)), (mg2.p_em_max_w + p_split) / k2)
    row_ok = t_lo <= t_hi
    t_hi = np.where(row_ok, t_hi, t_lo)
    n = rows.size
    nodes = env.engine.torque_nm
    extra = np.hstack([np.zeros((n, 1)), t_max, np.full((n, 1), p_split / k2), t_lo, t_hi])
    cand = np.hstack([np.broadcast_to(nodes, (n, nodes.size)), extra])
    tau = np.sort(np.clip(cand, t_lo, t_hi), axis=1)

    def elec(mg: object, p: F) -> F:
        return np.minimum(p / mg.eta_mm, mg.eta_gm * p)  # type: ignore[attr-defined]

    def p_b(t: F) -> F:
        return elec(mg1, k1 * t) + elec(mg2, k2 * t - p_split) - p_l

    pb = p_b(tau)
    b0, b1, t0, t1 = pb[:, :-1], pb[:, 1:], tau[:, :-1], tau[:, 1:]
    cross = []
    for level in (lo, 0.0, hi):
        hit = (b0 - level) * (b1 - level) < 0.0
        with np.errstate(all="ignore"):
            s = np.where(hit, (level - b0) / (b1 - b0), 0.0)
        cross.append(t0 + s * (t1 - t0))
    tau = np.sort(np.hstack([tau, *cross]), axis=1)
    pb = p_b(tau)
    fuel = env.engine.fuel_rate_gps(tau, w)
    p_s = np.minimum(pb / bat.eta_minus, bat.eta_plus * pb)
    ok = row_ok & (pb >= lo - BOUND_TOL_W) & (pb <= hi + BOUND_TOL_W)
    return tau, p_s, fuel, ok


def point_ref(env: SplitEnvelope, p: float) -> tuple[float, float, float] | None:
    tol = BOUND_TOL_W
    p0, p1 = env.p_s_w[:, :-1], env.p_s_w[:, 1:]
    seg = env.ok[:, :-1] & env.ok[:, 1:]
    inside = seg & (np.minimum(p0, p1) <= p + tol) & (np.maximum(p0, p1) >= p - tol)
    if not np.any(inside):
        return None
    f0, f1 = env.fuel_gps[:, :-1], env.fuel_gps[:, 1:]
    dp = p1 - p0
    with np.errstate(all="ignore"):
        s = np.where(np.abs(dp) <= tol, np.where(f1 < f0, 1.0, 0.0), (p - p0) / dp)
    s = np.clip(s, 0.0, 1.0)
    f = np.where(inside, f0 + s * (f1 - f0), np.inf)
    i, j = np.unravel_index(int(np.argmin(f)), f.shape)
    tau = float(env.tau_nm[i, j] + s[i, j] * (env.tau_nm[i, j + 1] - env.tau_nm[i, j]))
    return float(env.rows_radps[i]), tau, float(f[i, j])


def _ticks(cycle: str, every: int) -> list[tuple[float, float, float]]:
    steps = demand_series(VEHICLE, load_cycle(cycle)).steps()
    return [(d.omega_d_radps, d.p_d_w, d.p_l_w) for d in steps[::every] if d.omega_d_radps > 0.0]


@pytest.mark.parametrize("cycle", ["udds", "us06"])
def test_polylines_phi_and_points_equal_the_numpy_statement(cycle: str) -> None:
    env = MODEL.envelopes
    lo, hi = MODEL.battery.p_b_min_w, MODEL.battery.p_b_max_w
    checked = 0
    for omega_r, p_d, p_l in _ticks(cycle, 7):
        got = env.build(omega_r, p_d, p_l)
        if got is None:
            continue
        p_split = env.kin.p_split_w(p_d)
        ref = polylines_ref(env, omega_r, p_split, p_l, got.rows_radps, lo, hi)
        for a, b in zip((got.tau_nm, got.p_s_w, got.fuel_gps, got.ok), ref, strict=True):
            assert np.array_equal(a, b)
        if got.hull_p_s_w is None or got.hull_fuel_gps is None:
            continue
        pts_p, pts_f = ref[1][ref[3]], ref[2][ref[3]]
        if got.idle is not None:
            pts_p = np.append(pts_p, got.idle.p_s_hi_w)
            pts_f = np.append(pts_f, got.idle.fuel_gps)
        hp, hf = rising_ref(pts_p, pts_f, MERGE_W)
        k = got.hull_p_s_w.size - hp.size  # the idle band's flat start, if any
        assert k in (0, 1)
        assert np.array_equal(got.hull_p_s_w[k:], hp) and np.array_equal(got.hull_fuel_gps[k:], hf)
        probes = np.concatenate([hp, 0.5 * (hp[1:] + hp[:-1]), [hp[0] - 50.0, hp[-1] + 50.0]])
        for p in probes:
            pt = got.point(float(p))
            if pt is not None and pt[3]:
                continue  # the idle band: no polyline point asked
            want = point_ref(got, float(p))
            assert (pt is None) == (want is None)
            if pt is not None and want is not None:
                assert pt[:3] == want
        checked += 1
    assert checked > 20


def _cloud(rng: np.random.Generator, n: int) -> tuple[F, F]:
    """Points with repeated x, repeated points and collinear runs, as the polylines give."""
    x = np.round(rng.uniform(-3e4, 3e4, n), int(rng.integers(-2, 3)))
    y = 1.0 + 1e-9 * (x + 3e4) ** 2 + rng.exponential(0.3, n) * (rng.random(n) < 0.7)
    line = rng.random(n) < 0.2  # on one chord
    y[line] = 0.5 + 2e-5 * (x[line] + 3e4)
    dup = rng.integers(0, n, n // 5)
    return np.concatenate([x, x[dup]]), np.concatenate([y, y[dup]])


@pytest.mark.parametrize("seed", range(40))
def test_rising_lower_hull_equals_the_plain_sort_and_chain(seed: int) -> None:
    rng = np.random.default_rng(seed)
    x, y = _cloud(rng, int(rng.integers(1, 3000)))
    got, want = rising_lower_hull(x, y, MERGE_W), rising_ref(x, y, MERGE_W)
    assert np.array_equal(got[0], want[0]) and np.array_equal(got[1], want[1])


def test_the_compiled_chain_is_convex_lower_hull_with_and_without_merging() -> None:
    rng = np.random.default_rng(3)
    x = np.sort(np.round(rng.uniform(0.0, 1e5, 4001), 1))
    y = 1e-10 * x**2 + rng.uniform(0.0, 1e-3, x.size)
    for merge in (None, 0.0, 0.5):
        got = _chain(x, y, merge is not None, 0.0 if merge is None else merge)
        assert np.array_equal(got, lower_hull(x, y, merge))


def test_rising_lower_hull_refuses_no_points() -> None:
    with pytest.raises(ValueError, match="one or more points"):
        rising_lower_hull(np.empty(0), np.empty(0), MERGE_W)


def test_phi_read_from_lists_is_np_interp() -> None:
    """SplitEngineOn reads phi with interp_list: the very float np.interp gives."""
    rng = np.random.default_rng(5)
    for _ in range(2000):
        xp = np.unique(rng.uniform(-3e4, 3e4, int(rng.integers(1, 30))))
        fp = np.cumsum(rng.uniform(0.0, 2.0, xp.size))
        for x in [*rng.uniform(-4e4, 4e4, 5), *xp[:3], xp[-1]]:
            assert interp_list(float(x), xp.tolist(), fp.tolist()) == float(np.interp(x, xp, fp))
