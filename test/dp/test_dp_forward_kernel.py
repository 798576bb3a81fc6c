"""The DP's compiled step pieces give the numpy code's bits (forward_kernel, stage_kernel)."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from hev_em.dp.forward import TIE_REL, _fold
from hev_em.dp.forward_kernel import best_index, branch_best, interp, landings
from hev_em.dp.grid import SNAP_TOL, Grid, floor_snapped
from hev_em.dp.stage_kernel import check_on_breakpoints
from hev_em.dp.stages import CONVEX_TOL, Stage

FINITE = st.floats(-1e4, 1e4, allow_nan=False)


def _bits(x: np.ndarray) -> bytes:
    return np.ascontiguousarray(x, dtype=np.float64).tobytes()


def _landings_numpy(
    g: Grid, k1: int, e_s_j: float, dt: float, lo: float, hi: float
) -> tuple[int, int, np.ndarray] | None:
    """The numpy statement of the landings (Grid's own methods)."""
    a = max(0, floor_snapped(g.position(k1, e_s_j + lo * dt)))
    b = min(g.n_valid(k1) - 1, floor_snapped(g.position(k1, e_s_j + hi * dt)))
    if a > b:
        return None
    p = np.minimum(np.maximum((g.energy_j(k1, np.arange(a, b + 1)) - e_s_j) / dt, lo), hi)
    return a, b, p


@given(
    st.floats(0.0, 0.999),
    st.floats(0.0, 1.0),
    st.floats(-3e4, 3e4, allow_nan=False),
    st.floats(0.0, 3e4, allow_nan=False),
    st.sampled_from([0.5, 1.0, 2.0]),
    st.booleans(),
)
@settings(max_examples=400, deadline=None)
def test_landings_are_the_grid_arithmetic(
    offset: float, where: float, lo: float, width: float, dt: float, on_node: bool
) -> None:
    g = Grid(4.0e5, 90.0, -200, 401, 3.0e5, 7.9e5, np.array([0.0, offset]))
    e_s = float(g.energy_j(1, round(400 * where)))  # a node: snapping is exercised
    if not on_node:
        e_s += 37.3 * where
    want = _landings_numpy(g, 1, e_s, dt, lo, lo + width)
    grid = (g.e_ref_j, g.de_j, g.n_lo, g.n_nodes, g.e_max_j, float(g.offset[1]))
    a, b, p = landings(grid, e_s, dt, lo, lo + width, SNAP_TOL)
    if want is None:
        assert a > b and p.size == 0
        return
    assert (a, b) == want[:2]
    assert _bits(p) == _bits(want[2])


@given(
    st.lists(FINITE, min_size=1, max_size=8, unique=True),
    st.lists(FINITE, min_size=8, max_size=8),
    st.lists(st.floats(-2e4, 2e4, allow_nan=False), min_size=1, max_size=40),
)
@settings(max_examples=400, deadline=None)
def test_interp_is_numpy_interp(xs: list[float], fs: list[float], x: list[float]) -> None:
    xp = np.sort(np.array(xs))
    fp = np.array(fs[: xp.size])
    pts = np.array(x + [float(v) for v in xp])  # the breakpoints themselves too
    assert _bits(interp(pts, xp, fp)) == _bits(np.interp(pts, xp, fp))


def _best_numpy(val: np.ndarray, p: np.ndarray) -> int:
    """The branch's tie rule with numpy: argmin, then the smallest |P_s| within TIE_REL."""
    i = int(np.argmin(val))
    vmin = float(val[i])
    if not math.isfinite(vmin):
        return -1
    ties = np.flatnonzero(val <= vmin + TIE_REL * max(1.0, abs(vmin)))
    return int(ties[np.argmin(np.abs(p[ties]))]) if ties.size > 1 else i


VALUES = st.lists(
    st.one_of(st.sampled_from([1.0, 1.0 + 1e-13, 2.0, math.inf]), st.floats(0.0, 3.0)),
    min_size=1,
    max_size=30,
)


@given(VALUES, st.lists(st.sampled_from([-2.0, -1.0, 0.0, 1.0, 2.0, 0.5]), min_size=30))
@settings(max_examples=500, deadline=None)
def test_best_index_is_the_tie_rule(values: list[float], ps: list[float]) -> None:
    val = np.array(values)
    p = np.array(ps[: val.size])
    assert best_index(val, p, TIE_REL) == _best_numpy(val, p)


def test_best_index_without_a_finite_value() -> None:
    p = np.zeros(3)
    assert best_index(np.full(3, math.inf), p, TIE_REL) == -1
    assert best_index(np.array([1.0, math.nan, 0.5]), p, TIE_REL) == -1  # as np.argmin: NaN
    assert _fold(math.nan, p, -1, True, 0, None) is None  # a branch without one adds none


@given(
    VALUES,
    st.lists(st.floats(-5e3, 5e3, allow_nan=False), min_size=30),
    st.booleans(),
    st.sampled_from([math.nan, 0.0, 0.35]),
)
@settings(max_examples=300, deadline=None)
def test_branch_best_is_the_numpy_branch(
    values: list[float], ps: list[float], on: bool, start_g: float
) -> None:
    """The free-start step's branch (start_g nan) and the engine-state step's (its start
    fuel added: fuel * dt + start_g + V_next), each against its numpy statement."""
    row = np.array([9.0] + values, dtype=np.float32)  # float32 rows, as stored beyond 32 MB
    p = np.sort(np.array(ps[: len(values)]))
    xp, fp = np.array([-6e3, -1e3, 2e3, 6e3]), np.array([0.1, 0.4, 1.3, 3.3])
    base, dt = 123.25, 1.0
    v_next = row[1:].astype(np.float64) + base
    if not on:
        val = v_next
    elif math.isnan(start_g):
        val = np.interp(p, xp, fp) * dt + v_next
    else:
        val = np.interp(p, xp, fp) * dt + start_g + v_next
    want = _best_numpy(val, p)
    no = np.empty(0)
    i, vmin = branch_best(p, xp if on else no, fp if on else no, dt, start_g, row, 1, base,
                          TIE_REL)  # fmt: skip
    assert i == want
    if want >= 0:
        assert _bits(np.array([vmin])) == _bits(val[want : want + 1])


def _check_numpy(p: np.ndarray, f: np.ndarray) -> int:
    """Stage's engine-on checks as numpy states them: the code of the first that fails."""
    if np.any(np.diff(p) <= 0.0):
        return 1
    if not (np.all(np.isfinite(p)) and np.all(np.isfinite(f))):
        return 2
    if p.size > 1:
        slope = np.diff(f) / np.diff(p)
        scale = CONVEX_TOL * max(1.0, float(np.max(np.abs(slope))))
        if np.any(slope < -scale):
            return 3
        if np.any(np.diff(slope) < -scale):
            return 4
    return 0


@given(
    st.lists(st.one_of(FINITE, st.just(math.inf)), min_size=1, max_size=7),
    st.lists(st.one_of(st.floats(0.0, 5.0), st.just(math.nan)), min_size=7, max_size=7),
    st.booleans(),
)
@settings(max_examples=600, deadline=None)
def test_stage_check_is_the_numpy_check(xs: list[float], fs: list[float], srt: bool) -> None:
    p = np.sort(np.array(xs)) if srt else np.array(xs)
    f = np.sort(np.array(fs[: p.size])) if srt else np.array(fs[: p.size])
    with np.errstate(invalid="ignore"):  # inf - inf in np.diff: the NaN the checks meet
        want = _check_numpy(p, f)
    assert check_on_breakpoints(p, f, CONVEX_TOL) == want


def test_stage_refuses_what_it_refused() -> None:
    p = np.array([0.0, 1.0, 2.0])
    for f, why in ((np.array([0.0, 2.0, 1.0]), "decrease"), (np.array([0.0, 2.0, 2.5]), "convex")):
        with pytest.raises(ValueError, match=why):
            Stage(1.0, p, f, None)
    with pytest.raises(ValueError, match="increase strictly"):
        Stage(1.0, np.array([0.0, 0.0]), np.array([1.0, 1.0]), None)
    with pytest.raises(ValueError, match="finite"):
        Stage(1.0, p, np.array([0.0, math.nan, 1.0]), None)
    assert Stage(1.0, p, np.array([0.0, 1.0, 3.0]), None).on_p_s_w is p
