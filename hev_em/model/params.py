"""Vehicle parameters as data: a YAML file validated once at load.

The schema mirrors the paper's Table I (its values are not in the paper's
text we have: `config/p_hev_midsize.yaml` gives the values used and their
sources) plus the
set-up of section VI. Every field is SI; a bad key is a ConfigError that
names it, never a traceback.
"""

from __future__ import annotations

import math
from pathlib import Path
from typing import Any, Literal

import yaml
from pydantic import BaseModel, ConfigDict, Field, ValidationError, model_validator


class ConfigError(ValueError):
    """A parameter file is missing, unreadable or holds a bad value."""


class _Strict(BaseModel):
    model_config = ConfigDict(extra="forbid", frozen=True)


class ChassisParams(_Strict):
    """Road-load parameters of eq. (10)-(13)."""

    mass_kg: float = Field(gt=100.0, lt=40000.0)
    cd_a_m2: float = Field(gt=0.05, lt=15.0)  # drag coefficient times frontal area
    c_r: float = Field(gt=0.0, lt=0.05)  # rolling-resistance coefficient
    rho_air_kgpm3: float = Field(default=1.2, gt=0.5, lt=2.0)
    g_mps2: float = Field(default=9.81, gt=9.0, lt=10.5)
    wheel_radius_m: float = Field(gt=0.1, lt=1.0)  # w_r
    r_b: float = Field(ge=0.0, le=1.0)  # share of braking power the MG may recover (front axle)


class TransmissionParams(_Strict):
    """Gearbox and clutch of the P-HEV, eq. (12)."""

    final_drive: float = Field(gt=0.5, lt=20.0)  # f_r
    gear_ratios: list[float] = Field(min_length=1, max_length=10)  # g_r(gear), gear 1 first
    upshift_kmh: list[float] = Field(default_factory=list)  # speed rule when a cycle has no gears
    downshift_gap_kmh: float = Field(default=5.0, ge=0.0, lt=50.0)
    # Gearbox and final drive together, both directions (docs/idealisations.md (I5)-(I6));
    # 1.0 = lossless, the paper's idealisation.
    efficiency: float = Field(default=1.0, gt=0.0, le=1.0)

    @model_validator(mode="after")
    def _check(self) -> TransmissionParams:
        if any(not (0.2 < r < 10.0) for r in self.gear_ratios):
            raise ValueError("gear_ratios: each ratio must lie in (0.2, 10)")
        if any(b >= a for a, b in zip(self.gear_ratios, self.gear_ratios[1:], strict=False)):
            raise ValueError("gear_ratios: must decrease from first to top gear")
        if self.upshift_kmh and len(self.upshift_kmh) != len(self.gear_ratios) - 1:
            raise ValueError("upshift_kmh: needs one threshold per upshift (len(gear_ratios) - 1)")
        if any(b <= a for a, b in zip(self.upshift_kmh, self.upshift_kmh[1:], strict=False)):
            raise ValueError("upshift_kmh: thresholds must increase")
        return self


#: alpha h_f >= 2: no engine turns more than half its marginal fuel power into work. The
#: paper's engines lie in [2.4, 4.0] (sec. III); a perturbed or a better engine may lie below.
ALPHA_HF_MIN = 2.0


class EngineParams(_Strict):
    """ICE fuel map in the piecewise-affine form of eq. (33), tabulated over speed.

    Slopes are given as alpha*h_f (dimensionless: fuel power per crankshaft
    power); the paper states 2.4 <= alpha_j*h_f <= 4.0, the schema takes [2.0, 4.0].
    """

    h_f_jpg: float = Field(gt=30000.0, lt=50000.0)  # lower heating value, J/g
    fuel_density_gpl: float = Field(default=745.0, gt=600.0, lt=900.0)
    idle_speed_radps: float = Field(gt=30.0, lt=200.0)
    speed_radps: list[float] = Field(min_length=2)  # grid of the tables below
    f1_gps: list[float]  # fuel offset f_1(omega) at P_m = 0, g/s
    alpha1_hf: list[float]  # alpha_1 * h_f, low/mid-load slope
    alpha2_hf: list[float]  # alpha_2 * h_f, slope above P_m2 (enrichment)
    p_m2_fraction: list[float]  # P_m2 as a fraction of P_max(omega)
    torque_max_nm: list[float]  # full-load torque curve
    # Engine starts (docs/engine_starts.md): fuel of one start, g, and the shortest run and
    # stop the engine keeps, s. 0 turns each off (the paper's idealisation).
    start_fuel_g: float = Field(default=0.0, ge=0.0, lt=100.0, allow_inf_nan=False)
    min_on_s: float = Field(default=0.0, ge=0.0, lt=3600.0, allow_inf_nan=False)
    min_off_s: float = Field(default=0.0, ge=0.0, lt=3600.0, allow_inf_nan=False)
    # The drag torque -P_m1/omega loads the crank while the engine is off but turning with
    # the wheels (P1 layout; docs/idealisations.md (I1)-(I4)); False = neglected, the paper's.
    drag_when_off: bool = False

    @model_validator(mode="after")
    def _check(self) -> EngineParams:
        n = len(self.speed_radps)
        for name in ("f1_gps", "alpha1_hf", "alpha2_hf", "p_m2_fraction", "torque_max_nm"):
            if len(getattr(self, name)) != n:
                raise ValueError(f"{name}: needs {n} values, one per speed_radps entry")
        if any(b <= a for a, b in zip(self.speed_radps, self.speed_radps[1:], strict=False)):
            raise ValueError("speed_radps: must increase strictly")
        if self.idle_speed_radps < self.speed_radps[0]:
            raise ValueError("idle_speed_radps: lies below the first speed_radps entry")
        for a1, a2 in zip(self.alpha1_hf, self.alpha2_hf, strict=True):
            if not (ALPHA_HF_MIN <= a1 <= 4.0 and ALPHA_HF_MIN <= a2 <= 4.0):
                raise ValueError(f"alpha1_hf/alpha2_hf: must lie in [{ALPHA_HF_MIN}, 4.0]")
            if a2 < a1:
                raise ValueError("alpha2_hf: must be >= alpha1_hf (convex fuel map)")
        if any(not (0.0 < f < 5.0) for f in self.f1_gps):
            raise ValueError("f1_gps: each offset must lie in (0, 5) g/s")
        if any(not (0.1 < r <= 1.0) for r in self.p_m2_fraction):
            raise ValueError("p_m2_fraction: each value must lie in (0.1, 1]")
        if any(not (0.0 < t < 2000.0) for t in self.torque_max_nm):
            raise ValueError("torque_max_nm: each value must lie in (0, 2000) N m")
        return self


class EngineMapParams(_Strict):
    """A 2-D ICE fuel map f(tau_m, omega) of eq. (1), for the S-HEV e-line (2)-(4) and the
    S/P-HEV operating point: fuel rate on a speed x torque grid (bilinear in between)."""

    speed_radps: list[float] = Field(min_length=2)
    torque_nm: list[float] = Field(min_length=2)
    fuel_gps: list[list[float]]  # [speed index][torque index], g/s
    torque_max_nm: list[float]  # full-load torque per speed

    @model_validator(mode="after")
    def _check(self) -> EngineMapParams:
        for name in ("speed_radps", "torque_nm"):
            v = getattr(self, name)
            if any(b <= a for a, b in zip(v, v[1:], strict=False)):
                raise ValueError(f"{name}: must increase strictly")
        if len(self.fuel_gps) != len(self.speed_radps) or any(
            len(row) != len(self.torque_nm) for row in self.fuel_gps
        ):
            raise ValueError("fuel_gps: needs one row per speed, one value per torque")
        if any(f < 0.0 or f > 50.0 for row in self.fuel_gps for f in row):
            raise ValueError("fuel_gps: each value must lie in [0, 50] g/s")
        if len(self.torque_max_nm) != len(self.speed_radps):
            raise ValueError("torque_max_nm: needs one value per speed")
        return self


class PlanetaryParams(_Strict):
    """Planetary gear set of the S/P-HEV, eq. (17)-(18): Z = R_r / R_s."""

    z_ratio: float = Field(gt=1.0, lt=10.0)


class MotorGeneratorParams(_Strict):
    """MG of eq. (5)-(8); limits given at the electric side as in section VI."""

    eta_mm: float = Field(gt=0.3, le=1.0)  # motor mode
    eta_gm: float = Field(gt=0.3, le=1.0)  # generator mode
    p_e_max_w: float = Field(gt=0.0, lt=1e6)  # electric power limit, both directions
    # Top shaft speed, either direction (S/P-HEV MG1 on the sun, MG2 on the ring); None = none.
    speed_max_radps: float | None = Field(default=None, gt=0.0, lt=5000.0)


class BatteryParams(_Strict):
    """Battery of eq. (24)-(26), (72)."""

    e_cap_j: float = Field(gt=1e4, lt=1e10)  # effective capacity E_cap
    eta_bat: float = Field(gt=0.3, le=1.0)  # round trip, eta_plus * eta_minus
    p_b_max_w: float = Field(gt=0.0, lt=1e6)  # terminal limits, charge and discharge
    soe0: float = Field(ge=0.0, le=1.0)
    soe_min: float = Field(ge=0.0, lt=1.0)
    soe_max: float = Field(gt=0.0, le=1.0)

    @model_validator(mode="after")
    def _check(self) -> BatteryParams:
        if self.soe_min >= self.soe_max:
            raise ValueError("soe_min: must be below soe_max")
        if not (self.soe_min <= self.soe0 <= self.soe_max):
            raise ValueError("soe0: must lie within [soe_min, soe_max]")
        return self


class StrategyParams(_Strict):
    """Online EM settings: lambda and its PI law (71)."""

    soe_ref: float = Field(ge=0.0, le=1.0)
    lambda0_gpj: float = Field(ge=0.0, lt=1e-3)  # initial / constant lambda, g/J
    k_p_gpj: float = Field(ge=0.0, lt=1.0)  # g/J per unit SOE error
    k_i_gpjs: float = Field(ge=0.0, lt=1.0)  # g/J per (unit SOE error * s)
    kinetic_share: float = Field(default=0.0, ge=0.0, le=1.0)  # SOE_ref lowered by this share of KE
    lambda_min_gpj: float = Field(default=0.0, ge=0.0, lt=1e-3)
    lambda_max_gpj: float = Field(default=2.0e-4, gt=0.0, lt=1e-3)
    # The adaptive PI of `ecms-api` (docs/lambda_adaptation.md, (A1)-(A8)); times in s and
    # shares, one setting for every car (the horizon map (A7) supplies each car's gain).
    api_tau_s: float = Field(default=100.0, gt=0.0, lt=1e5)  # (A5) K_P = T_b / tau
    api_ti_s: float = Field(default=0.0, ge=0.0, lt=1e6)  # (A5) integral time, 0 = P only
    api_i_max: float = Field(default=0.05, ge=0.0, le=1.0)  # (A6) integral clamp, unit SOE
    api_mech_share: float = Field(default=0.35, ge=0.0, le=1.0)  # (A1) share of m v^2/2
    api_pot_share: float = Field(default=0.0, ge=0.0, le=1.0)  # (A2) share of m g h; 0 = off
    api_band_soe: float = Field(default=0.015, ge=0.0, lt=0.5)  # (A8) e_b, unit SOE; 0 = off
    api_band_tol: float = Field(default=0.1, gt=0.0, le=1.0)  # (A8) P_s step / P_b,max
    api_decel_mps2: float = Field(default=1.0, gt=0.0, lt=10.0)  # (A1) deceleration of a stop
    api_height_tau_s: float = Field(default=900.0, ge=0.0, lt=1e6)  # (A2) 0 = never forget
    api_horizon_s: float = Field(default=1800.0, gt=0.0, lt=1e6)  # (A7) T_h, forgetting time
    api_prior_s: float = Field(default=120.0, gt=0.0, lt=1e6)  # (A7) T_0, weight of lambda0
    api_guard: float = Field(default=0.05, ge=0.0, lt=0.5)  # (A3) reference kept this far inside
    # Engine starts in the law (docs/engine_starts.md (E4)-(E5)): a switch is taken as kept
    # for start_horizon_s (T_a, at least the minimum time it starts), and start_share (a) of
    # a start is charged to the start, the rest to the stop (one setting for every car).
    # Chosen on the six bundled cycles (tools/tune_starts.py).
    start_horizon_s: float = Field(default=10.0, gt=0.0, lt=1e4)
    start_share: float = Field(default=0.5, ge=0.0, le=1.0)

    @model_validator(mode="after")
    def _check(self) -> StrategyParams:
        if not (self.lambda_min_gpj <= self.lambda0_gpj <= self.lambda_max_gpj):
            raise ValueError("lambda0_gpj: must lie within [lambda_min_gpj, lambda_max_gpj]")
        return self


class VehicleParams(_Strict):
    """A whole vehicle: topology, components, auxiliaries and EM settings."""

    name: str
    topology: Literal["parallel", "series", "series_parallel"]
    p_aux_w: float = Field(ge=0.0, lt=1e5)  # P_L, auxiliary electric load
    chassis: ChassisParams
    transmission: TransmissionParams
    engine: EngineParams
    motor_generator: MotorGeneratorParams
    battery: BatteryParams
    strategy: StrategyParams
    # Series and series/parallel topologies (section II):
    engine_map: EngineMapParams | None = None
    generator: MotorGeneratorParams | None = None  # S-HEV generator (motor_generator drives)
    mg2: MotorGeneratorParams | None = None  # S/P-HEV MG2 (motor_generator is MG1)
    planetary: PlanetaryParams | None = None  # S/P-HEV
    # Parallel topology: p1 = ISG on the crank, the clutch after it (the paper's); p2 = a
    # clutch between engine and MG, the MG on the gearbox input (docs/idealisations.md).
    layout: Literal["p1", "p2"] = "p1"

    @model_validator(mode="after")
    def _check_topology(self) -> VehicleParams:
        need = {
            "parallel": (),
            "series": ("engine_map", "generator"),
            "series_parallel": ("engine_map", "mg2", "planetary"),
        }[self.topology]
        missing = [k for k in need if getattr(self, k) is None]
        if missing:
            raise ValueError(f"topology '{self.topology}' needs the section(s) {missing}")
        return self


def _check_layout(params: VehicleParams, source: str) -> None:
    """The layout keys that only some drive trains have (one line naming the key)."""
    if params.layout != "p1" and params.topology != "parallel":
        raise ConfigError(
            f"{source}: key 'layout': '{params.layout}' is a parallel layout, "
            f"but the topology is '{params.topology}'"
        )
    if params.engine.drag_when_off and (params.topology, params.layout) != ("parallel", "p1"):
        where = f"layout '{params.layout}'" if params.topology == "parallel" else params.topology
        raise ConfigError(
            f"{source}: key 'engine.drag_when_off': the {where} drive train has no machine on "
            "the crank that turns the engine while it is off (only the parallel p1 layout)"
        )


def _format_error(source: str, err: ValidationError) -> str:
    lines = [f"{source}: invalid vehicle parameters"]
    for e in err.errors():
        key = ".".join(str(p) for p in e["loc"]) or "<root>"
        msg = e["msg"].removeprefix("Value error, ")
        lines.append(f"  key '{key}': {msg}")
    return "\n".join(lines)


def vehicle_from_dict(data: Any, source: str = "<dict>") -> VehicleParams:
    """Validate a parsed mapping; raise ConfigError naming each bad key."""
    if not isinstance(data, dict):
        raise ConfigError(f"{source}: expected a mapping at the top level")
    try:
        params = VehicleParams.model_validate(data)
    except ValidationError as err:
        raise ConfigError(_format_error(source, err)) from None
    _check_finite(params, source)
    _check_layout(params, source)
    return params


def _check_finite(params: BaseModel, source: str, prefix: str = "") -> None:
    for key, value in params:
        name = f"{prefix}{key}"
        values = value if isinstance(value, list) else [value]
        for v in values:
            if isinstance(v, BaseModel):
                _check_finite(v, source, f"{name}.")
            elif isinstance(v, float) and not math.isfinite(v):
                raise ConfigError(f"{source}: key '{name}': must be finite")


def load_vehicle(path: str | Path) -> VehicleParams:
    """Read and validate a vehicle YAML file."""
    p = Path(path)
    try:
        text = p.read_text(encoding="utf-8")
    except OSError as exc:
        raise ConfigError(f"{p}: cannot read vehicle file ({exc.strerror})") from None
    try:
        data = yaml.safe_load(text)
    except yaml.YAMLError as exc:
        raise ConfigError(f"{p}: not valid YAML ({exc})") from None
    return vehicle_from_dict(data, str(p))
