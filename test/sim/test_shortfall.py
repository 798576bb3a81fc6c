"""Trace shortfall of a run (docs/shortfall.md, (S1)-(S3))."""

from __future__ import annotations

import math

import numpy as np
import pytest

from hev_em.sim.run import speed_deficit_mps


def test_speed_deficit_accumulates_over_consecutive_short_steps() -> None:
    """(S3): E restarts after a served step; dv = v - sqrt(v^2 - 2E/m)."""
    p = np.array([0.0, 1000.0, 2000.0, 0.0, 500.0])
    v = np.array([10.0, 10.0, 10.0, 10.0, 1.0])
    dv = speed_deficit_mps(p, v, np.ones(5), 1000.0)
    assert dv[0] == 0.0 and dv[3] == 0.0
    assert dv[1] == pytest.approx(10.0 - math.sqrt(100.0 - 2.0))
    assert dv[2] == pytest.approx(10.0 - math.sqrt(100.0 - 6.0))  # 3 kJ since step 1
    assert dv[4] == pytest.approx(1.0)  # 0.5 kJ is more than 0.5 kJ of kinetic energy at 1 m/s
