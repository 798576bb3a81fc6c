"""How the controller reads the battery it is told about, when its model may not be the car.

A BMS reports the SOE of the real battery and its energy E_s. A controller whose model has
another capacity than the car tracks SOE_ref in the SOE it is told, so it takes
E_s' = SOE * E_cap,model; with equal capacities it takes E_s as it is (bit for bit):
(M4) of docs/model_mismatch.md.
"""

from __future__ import annotations


def controller_e_s_j(e_s_j: float, soe: float, e_cap_j: float, model_e_cap_j: float) -> float:
    """E_s' [J] in the controller's model (M4), from a reading (E_s [J], SOE [-]) of a battery
    of E_cap [J]."""
    return e_s_j if e_cap_j == model_e_cap_j else soe * model_e_cap_j
