"""The drive train of a vehicle file, by its `topology` key."""

from __future__ import annotations

from hev_em.model.p2_layout import ParallelP2Hybrid
from hev_em.model.parallel_hybrid import ParallelHybrid
from hev_em.model.params import ConfigError, VehicleParams
from hev_em.model.series_hybrid import SeriesHybrid
from hev_em.model.topology import Topology


def make_topology(vehicle: VehicleParams) -> Topology:
    """ParallelHybrid ('parallel', layout p1; ParallelP2Hybrid for p2), SeriesHybrid
    ('series') or PowerSplitHybrid ('series_parallel')."""
    if vehicle.topology == "parallel" and vehicle.layout == "p2":
        return ParallelP2Hybrid(vehicle)
    if vehicle.topology == "parallel":
        return ParallelHybrid(vehicle)
    if vehicle.topology == "series":
        return SeriesHybrid(vehicle)
    if vehicle.topology == "series_parallel":
        # deferred: its compiled envelope loads numba, which the other cars never need
        from hev_em.model.power_split import PowerSplitHybrid

        return PowerSplitHybrid(vehicle)
    raise ConfigError(f"{vehicle.name}: key 'topology': '{vehicle.topology}' is not supported")
