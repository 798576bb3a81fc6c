"""The BMS reading: exact without error, biased and seeded-noisy per step otherwise."""

from __future__ import annotations

import numpy as np
import pytest

from hev_em.sim.sensor import SoeSensor

E_CAP = 2.0e6


def test_no_error_is_the_true_energy_bit_for_bit() -> None:
    e_s = 0.1 + 1.5e6 / 3.0
    assert SoeSensor().read_e_s_j(5, e_s, E_CAP) == e_s


def test_bias_shifts_the_soe_and_clips_to_the_unit_interval() -> None:
    s = SoeSensor(bias=0.02)
    assert s.read_e_s_j(0, 0.75 * E_CAP, E_CAP) / E_CAP == pytest.approx(0.77, abs=1e-12)
    assert s.read_e_s_j(0, 0.99 * E_CAP, E_CAP) == E_CAP
    assert SoeSensor(bias=-0.05).read_e_s_j(0, 0.01 * E_CAP, E_CAP) == 0.0


def test_noise_depends_on_the_step_only_and_has_its_sigma() -> None:
    s = SoeSensor(0.0, 0.005, 11)
    steps = np.arange(4000)
    first = np.array([s.read_e_s_j(int(k), 0.6 * E_CAP, E_CAP) for k in steps])
    again = np.array([s.read_e_s_j(int(k), 0.6 * E_CAP, E_CAP) for k in steps[::-1]])[::-1]
    np.testing.assert_array_equal(first, again)  # order of reading does not matter
    err = first / E_CAP - 0.6
    assert abs(err.mean()) < 3 * 0.005 / np.sqrt(err.size)
    assert err.std() == pytest.approx(0.005, rel=0.05)
    other = SoeSensor(0.0, 0.005, 12).read_e_s_j(0, 0.6 * E_CAP, E_CAP)
    assert other != first[0]


@pytest.mark.parametrize(
    ("kwargs", "named"),
    [
        ({"bias": 0.5}, "soe_bias"),
        ({"bias": float("nan")}, "soe_bias"),
        ({"sigma": -0.01}, "soe_noise_sigma"),
        ({"sigma": 0.2}, "soe_noise_sigma"),
        ({"seed": -1}, "soe_noise_seed"),
    ],
)
def test_out_of_range_parameters_are_named(kwargs: dict[str, float], named: str) -> None:
    with pytest.raises(ValueError, match=named):
        SoeSensor(**kwargs)  # type: ignore[arg-type]
