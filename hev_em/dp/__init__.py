"""Offline dynamic programming over a whole cycle (Sim2, the benchmark of sec. VI).

Entry point: :func:`solve_dp` (model and demand; `hev_em.solve_dp` takes a vehicle and a cycle);
it returns a :class:`DpResult` whose ``to_run()`` is an ``hev_em.sim.run.Run``.
"""

from hev_em.dp.backward import DpInfeasibleError
from hev_em.dp.solve import DEFAULT_SOE_RES, DpResult, solve_dp
from hev_em.dp.stages import Stage, build_stages

__all__ = [
    "DEFAULT_SOE_RES",
    "DpInfeasibleError",
    "DpResult",
    "Stage",
    "build_stages",
    "solve_dp",
]
