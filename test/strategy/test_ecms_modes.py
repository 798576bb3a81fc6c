"""The law on the P-HEV: its tie rule and its mode exclusion.

Exactness and bounds on every car: test/topologies/test_ecms_law.py.
"""

from __future__ import annotations

from hev_em.model.demand import Demand
from hev_em.model.parallel_hybrid import ParallelHybrid
from hev_em.model.params import load_vehicle
from hev_em.share import default_vehicle_path
from hev_em.strategy.ecms import EcmsLaw
from hev_em.strategy.modes import Mode, ModeSet

VEHICLE = load_vehicle(default_vehicle_path())
MODEL = ParallelHybrid(VEHICLE)
LAW = EcmsLaw(MODEL)


def test_tie_prefers_the_idle_battery() -> None:
    """At lambda equal to the charging break-even, BL and C cost the same: BL wins."""
    d = Demand(0, 0.0, 1.0, 10.0, 0.0, 0.0, 3, 172.9, 20.0, 3458.0, 300.0, 172.9, False)
    line = MODEL.engine_line(d)
    # Charging 1 W of P_s costs alpha_1 * dP_em/dP_s of fuel; that ratio is lambda's tie.
    dp_em = MODEL.p_em_from_p_s(1.0, d.p_l_w) - MODEL.p_em_from_p_s(0.0, d.p_l_w)
    lam = line.alpha1_gpj * dp_em
    dec = LAW.solve_engine_on(d, 0.75 * MODEL.battery.e_cap_j, lam)
    assert dec is not None and dec.p_s_w == 0.0 and dec.mode == Mode.BL


def test_mode_exclusion_bounds() -> None:
    e_s = 0.75 * MODEL.battery.e_cap_j
    cruise = Demand(0, 0.0, 1.0, 20.0, 0.0, 0.0, 5, 186.0, 30.0, 5600.0, 300.0, 186.0, False)
    brake = Demand(0, 0.0, 1.0, 15.0, -1.0, 0.0, 4, 188.0, -80.0, -15000.0, 300.0, 188.0, False)
    none = EcmsLaw(MODEL, ModeSet.parse("none"))
    for d in (cruise, brake):
        for lam in (0.0, 5e-5, 1.5e-4):
            dec = none.decide(d, e_s, lam)
            assert dec.engine_on and dec.p_s_w == 0.0  # BL only
    no_r = EcmsLaw(MODEL, ModeSet.parse("MO,C"))
    assert no_r.decide(brake, e_s, 1.5e-4).p_s_w <= 0.0
    with_r = EcmsLaw(MODEL, ModeSet.parse("MO,R"))
    assert with_r.decide(brake, e_s, 1.5e-4).mode == Mode.R
    no_c = with_r.solve_engine_on(cruise, e_s, 1.5e-4)
    assert no_c is not None and no_c.p_s_w <= 0.0
