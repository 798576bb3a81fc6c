"""The energy manager of one tick: lambda update, then the law.

This is what em_node calls and what the offline runner calls, so both give
the same command for the same demand and state.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Protocol

from hev_em.model.demand import Demand
from hev_em.model.engine_state import EngineState
from hev_em.model.topology import Topology
from hev_em.strategy.ecms import Decision, EcmsLaw
from hev_em.strategy.horizon import HorizonLambda, deadband_gpj
from hev_em.strategy.lambda_control import AdaptivePiLambda, ConstantLambda, PiLambda
from hev_em.strategy.modes import Mode, ModeSet
from hev_em.strategy.starts import StartAwareLaw


@dataclass(slots=True)
class Command:
    """An EmCommand in core form (a record, not changed once built; not frozen because a
    frozen construction costs several times more per tick)."""

    step: int
    engine_on: bool  # S
    p_em_w: float  # MG mechanical power, + = generator
    p_s_w: float  # battery internal power set-point
    lambda_gpj: float
    mode: Mode
    cost_gps: float
    p_em1_w: float = 0.0  # two-MG topologies (see hev_em.model.topology.Actuators)
    p_em2_w: float = 0.0


class Strategy(Protocol):
    """Anything that turns a demand, the stored energy and the engine's real state (None:
    unknown, the paper's free starts) into a command."""

    name: str

    def step(self, d: Demand, e_s_j: float, engine: EngineState | None = None) -> Command: ...

    def reset(self) -> None: ...


class BaselineStrategy:
    """Sim1: engine always on, battery idle, the ISG feeding P_L."""

    name = "baseline"

    def __init__(self, plant: Topology) -> None:
        self.plant = plant

    def step(self, d: Demand, e_s_j: float, engine: EngineState | None = None) -> Command:
        act = self.plant.actuators(d, True, 0.0)  # P_s = 0: P_b = 0, the MG feeds P_L
        return Command(
            d.step, True, act.p_em_w, 0.0, 0.0, Mode.BL, float("nan"), act.p_em1_w, act.p_em2_w
        )

    def reset(self) -> None:
        """Stateless."""


class EcmsStrategy:
    """The law (61) with a constant or PI-adapted lambda."""

    def __init__(
        self,
        plant: Topology,
        lam: ConstantLambda | PiLambda,
        modes: ModeSet | None = None,
    ) -> None:
        self.plant = plant
        self.law = EcmsLaw(plant, modes)
        self.starts = _start_law(self.law)
        self.lam = lam
        self.name = "ecms-pi" if isinstance(lam, PiLambda) else "ecms"

    def step(self, d: Demand, e_s_j: float, engine: EngineState | None = None) -> Command:
        lam = self.lam.update(self.plant.battery.soe(e_s_j), d.dt_s, d.speed_mps)
        dec: Decision = self.starts.decide(d, e_s_j, lam, engine)
        return _command(d, dec, lam)

    def reset(self) -> None:
        self.lam.reset()


class AdaptiveEcmsStrategy:
    """ecms-api: the law (61) with the adaptive PI (A1)-(A6), (A8) around the horizon estimate
    lambda_hat (A7) (docs/lambda_adaptation.md)."""

    name = "ecms-api"

    def __init__(
        self,
        plant: Topology,
        loop: AdaptivePiLambda,
        horizon: HorizonLambda,
        modes: ModeSet | None = None,
    ) -> None:
        self.plant = plant
        self.law = EcmsLaw(plant, modes)
        self.starts = _start_law(self.law)
        self.lam = loop
        self.horizon = horizon
        horizon.law = self.law  # the estimate sees the same mode set as the law
        st, bat = plant.vehicle.strategy, plant.vehicle.battery
        self.band_tol_w = st.api_band_tol * bat.p_b_max_w  # (A8)

    def step(self, d: Demand, e_s_j: float, engine: EngineState | None = None) -> Command:
        soe = self.plant.battery.soe(e_s_j)
        lam_hat = self.horizon.estimate_gpj()
        band, p_map = None, None
        if self.lam.band_soe > 0.0:  # (A8): this step's map, shared with (A7a)
            p_map = self.horizon.p_s_w(d, e_s_j)
            band = deadband_gpj(self.horizon.lams_gpj, p_map, lam_hat, self.band_tol_w)
        lam = self.lam.update(soe, d.dt_s, d.speed_mps, d.grade, lam_hat, band)
        dec: Decision = self.starts.decide(d, e_s_j, lam, engine)
        self.horizon.observe(d, e_s_j, p_map)
        return _command(d, dec, lam)

    def reset(self) -> None:
        self.lam.reset()
        self.horizon.reset()


def _command(d: Demand, dec: Decision, lam: float) -> Command:
    """The law's decision of step k as the set-points the plant applies."""
    a1, a2 = (dec.actuators.p_em1_w, dec.actuators.p_em2_w) if dec.actuators else (0.0, 0.0)
    return Command(
        d.step, dec.engine_on, dec.p_em_w, dec.p_s_w, lam, dec.mode, dec.cost_gps, a1, a2
    )


def _start_law(law: EcmsLaw) -> StartAwareLaw:
    """(E4)-(E6) around the law, with the settings of the vehicle's strategy section."""
    st = law.plant.vehicle.strategy
    return StartAwareLaw(law, st.start_horizon_s, st.start_share)


def adaptive_strategy_from_config(
    plant: Topology, modes: ModeSet | None = None
) -> AdaptiveEcmsStrategy:
    """ecms-api with the settings of the vehicle's strategy section."""
    st = plant.vehicle.strategy
    horizon = HorizonLambda(EcmsLaw(plant, modes), st.lambda0_gpj, st.api_horizon_s, st.api_prior_s)
    return AdaptiveEcmsStrategy(plant, adaptive_lambda_from_config(plant), horizon, modes)


def pi_lambda_from_config(plant: Topology) -> PiLambda:
    """The PI law (71) with the gains and limits of the vehicle's strategy section."""
    v = plant.vehicle
    st = v.strategy
    kin = st.kinetic_share * v.chassis.mass_kg / (2.0 * v.battery.e_cap_j)
    return PiLambda(
        st.lambda0_gpj,
        st.k_p_gpj,
        st.k_i_gpjs,
        st.soe_ref,
        st.lambda_min_gpj,
        st.lambda_max_gpj,
        kin,
    )


def adaptive_lambda_from_config(plant: Topology) -> AdaptivePiLambda:
    """The SOE loop (A1)-(A6), (A8) from the vehicle's strategy section, its pack and chassis.

    K_P = T_b / tau with T_b = E_cap / P_b,max (A5): the same tau serves every car.
    """
    v = plant.vehicle
    st, bat = v.strategy, v.battery
    return AdaptivePiLambda(
        lambda0_gpj=st.lambda0_gpj,
        soe_ref=st.soe_ref,
        soe_lo=min(bat.soe_min + st.api_guard, st.soe_ref),
        soe_hi=max(bat.soe_max - st.api_guard, st.soe_ref),
        lambda_min_gpj=st.lambda_min_gpj,
        lambda_max_gpj=st.lambda_max_gpj,
        e_cap_j=bat.e_cap_j,
        k_p=bat.e_cap_j / bat.p_b_max_w / st.api_tau_s,
        t_i_s=st.api_ti_s,
        i_max=st.api_i_max,
        share_mass_kg=st.api_mech_share * v.chassis.mass_kg,
        p_b_max_w=bat.p_b_max_w,
        decel_mps2=st.api_decel_mps2,
        g_mps2=v.chassis.g_mps2,
        height_tau_s=st.api_height_tau_s,
        pot_mass_kg=st.api_pot_share * v.chassis.mass_kg,
        band_soe=st.api_band_soe,
    )
