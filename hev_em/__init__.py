"""hev_em: supervisory energy management for hybrid electric vehicles (Kessels et al. 2008).

The public API is :mod:`hev_em.api`, re-exported here (``hev_em.load_vehicle``,
``hev_em.load_cycle``, ``hev_em.simulate``, ``hev_em.solve_dp``). The layers below it import
no ROS; the ROS nodes live in :mod:`hev_em.nodes` and :mod:`hev_em_sim` (README.md,
"Architecture").
"""

__version__ = "0.1.0"

from hev_em import api
from hev_em.api import *  # noqa: F403 - the public API is api.__all__, written once there

__all__ = [*api.__all__, "__version__"]
