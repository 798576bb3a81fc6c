"""The three drive trains of config/ as one parametrised fixture.

Every test that takes ``topology`` (or a fixture built on it) runs once per vehicle file,
with ids p_hev, s_hev and sp_hev; ``profile`` is that car's row of topologies.cases.
"""

from __future__ import annotations

import pytest
from topologies.cases import PROFILES, Profile, car_model

from hev_em.model.topology import Topology
from hev_em.strategy.ecms import EcmsLaw


@pytest.fixture(scope="session", params=list(PROFILES), ids=list(PROFILES))
def car(request: pytest.FixtureRequest) -> str:
    """The id of the drive train under test."""
    return str(request.param)


@pytest.fixture(scope="session")
def profile(car: str) -> Profile:
    return PROFILES[car]


@pytest.fixture(scope="session")
def topology(car: str) -> Topology:
    """The drive train of a vehicle file, as make_topology builds it."""
    return car_model(car)


@pytest.fixture(scope="session")
def law(topology: Topology) -> EcmsLaw:
    return EcmsLaw(topology)
