"""bags/: the cycle bags equal the bundled cycles, the reference run equals the model.

If a change to the model or a cycle makes these fail, regenerate the bags with
`source env.sh && python tools/make_bags.py` and commit them.
"""

from __future__ import annotations

from pathlib import Path

import pytest

from hev_em.analysis.compare import compare_bag
from hev_em.bag import BagReader
from hev_em.cycles import bundled_cycle_names, load_cycle
from hev_em.model.demand import DemandSeries
from hev_em.model.factory import make_topology
from hev_em.model.paper import paper_vehicle
from hev_em.model.parallel_hybrid import ParallelHybrid
from hev_em.sim.simulate import simulate
from hev_em.strategy.factory import make_strategy

BAGS = Path(__file__).resolve().parents[2] / "bags"
REGEN = "regenerate with: source env.sh && python tools/make_bags.py"


@pytest.mark.parametrize("name", bundled_cycle_names())
def test_cycle_bag_equals_bundled_cycle(name: str) -> None:
    bag = BAGS / f"{name}.mcap"
    assert bag.is_file(), REGEN
    assert load_cycle(bag) == load_cycle(name), REGEN


def test_reference_closed_loop_run(model: ParallelHybrid, nedc_demand: DemandSeries) -> None:
    bag = BAGS / "nedc_closed_loop.mcap"
    reader = BagReader(bag)
    assert not reader.truncated
    for topic in ("/hev/drive_demand", "/hev/battery", "/hev/em_command", "/hev/plant_state"):
        assert reader.counts()[topic] >= 1180
    assert reader.qos_profiles("/hev/plant_state")  # rosbag2's offered_qos_profiles
    reader.verify()  # every message decodes with its ros2msg schema
    obj, _ = compare_bag(bag)
    paper = make_topology(paper_vehicle(model.vehicle))  # the bag is the paper's study
    offline = simulate(paper, nedc_demand, make_strategy(paper, "ecms-pi"))
    assert obj["fuel_g"] == offline.fuel_g, REGEN  # the ROS loop reproduces the offline run
    assert obj["soe_end"] == offline.e_s_end_j / offline.e_cap_j, REGEN
    assert obj["fallback_steps"] == 0 and 0.0 < obj["gap_pct"] < 2.0


def test_a_bag_without_a_cycle_is_a_cycle_error() -> None:
    from hev_em.cycles import CycleError

    with pytest.raises(CycleError, match="not a cycle bag"):
        load_cycle(BAGS / "nedc_closed_loop.mcap")
