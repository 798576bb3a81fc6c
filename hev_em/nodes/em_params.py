"""em_node's parameter table (hev_em.nodes.param_table): the one place its parameters,
their defaults, ranges and descriptions are written; em_node declares it, --help, the
docstring, config/em_node.yaml and docs/nodes.md are generated from it."""

from __future__ import annotations

from hev_em.nodes.param_table import DIAGNOSTICS_PERIOD, VEHICLE, FromVehicle, Param, ParamTable
from hev_em.strategy.factory import STRATEGIES

#: Largest PI gains accepted (at start and at run time). K_P = 1e-2 g/J turns a 0.01 SOE
#: error into 1e-4 g/J, more than the vehicle's whole lambda0; K_I = 1e-4 g/(J s) makes the
#: integral time K_P/K_I as short as 100 s for that K_P. Beyond these the loop is not slow.
K_P_MAX_GPJ = 1e-2
K_I_MAX_GPJS = 1e-4
LAMBDA_MAX_GPJ = 1e-3  # the vehicle schema's bound on lambda
NODE_NAME = "em_node"

PARAMS = ParamTable(
    NODE_NAME,
    "Energy-management controller (a lifecycle node): subscribes to hev/drive_demand and "
    "hev/battery, solves the ECMS law of Kessels et al. 2008 with a PI-adapted lambda each "
    "step and publishes the set-points on hev/em_command.",
    (
        VEHICLE,
        Param("strategy", str, "ecms-pi", "the energy-management law", choices=STRATEGIES),
        Param(
            "lambda_gpj",
            float,
            FromVehicle("strategy.lambda0_gpj"),
            "constant lambda of 'ecms' [g/J]",
            (0.0, LAMBDA_MAX_GPJ),
        ),
        Param("modes", str, "all", "modes the law may use: all | none | a list such as 'MA,C'"),
        Param(
            "k_p_gpj",
            float,
            FromVehicle("strategy.k_p_gpj"),
            "PI gain K_P of ecms-pi [g/J per unit SOE error]",
            (0.0, K_P_MAX_GPJ),
            dynamic=True,
        ),
        Param(
            "k_i_gpjs",
            float,
            FromVehicle("strategy.k_i_gpjs"),
            "PI gain K_I of ecms-pi [g/J per unit SOE error and s]",
            (0.0, K_I_MAX_GPJS),
            dynamic=True,
        ),
        Param(
            "stale_timeout_s",
            float,
            2.0,
            "while active: STALE (log and /diagnostics) if no demand arrives for this long "
            "once demands came [s]",
            (0.01, 3600.0),
        ),
        DIAGNOSTICS_PERIOD,
        Param(
            "autostart",
            bool,
            True,
            "configure and activate at start; false: stay unconfigured for a lifecycle manager "
            "(hev-em lifecycle, bringup)",
        ),
    ),
)
