"""A plain colcon build (no --symlink-install) runs from a directory outside the checkout:
`hev-em simulate`, `bringup` and em_node find the default vehicle in the install's share
directory, and answer what the source run answers."""

from __future__ import annotations

import json
import re
import signal
import time
from pathlib import Path
from typing import Any

import pytest
from plain_install import ROOT, PlainInstall

import hev_em
from hev_em.model.factory import make_topology
from hev_em.share import default_vehicle_path, share_dir
from hev_em.sim.simulate import simulate
from hev_em.strategy.factory import make_strategy

pytestmark = pytest.mark.install

#: NEDC closed loop, default P-HEV with its file's engine start costs, ecms-pi (the paper's
#: free-start vehicle gives 427.9087491104032 g; README "Engine starts").
NEDC_FUEL_G = 462.6287832898044


def _source_nedc() -> Any:
    vehicle = hev_em.load_vehicle(default_vehicle_path())
    model = make_topology(vehicle)
    demand = hev_em.load_cycle("nedc")
    from hev_em.model.demand import demand_series

    return simulate(model, demand_series(vehicle, demand), make_strategy(model, "ecms-pi"))


def test_the_install_is_a_copy_with_its_own_share_directory(plain_install: PlainInstall) -> None:
    done = plain_install.run(
        "python -c 'import hev_em, hev_em.share as s; "
        "from ament_index_python.packages import get_package_share_directory as g; "
        'print(hev_em.__file__); print(s.share_dir()); print(g("hev_em"))\''
    )
    assert done.returncode == 0, done.stderr
    module, found, ament = done.stdout.split()
    assert Path(module).is_relative_to(plain_install.prefix), module
    assert Path(found) == Path(ament) == plain_install.share
    assert not Path(module).resolve().is_relative_to(ROOT), "the install links to the checkout"
    for name in ("p_hev_midsize.yaml", "s_hev.yaml", "sp_hev.yaml", "em_node.yaml"):
        assert (plain_install.share / "config" / name).is_file(), name
    assert (plain_install.share / "launch" / "hev_em.launch.py").is_file()
    assert share_dir() == ROOT, "the source run reads the checkout's files"


def test_simulate_from_outside_the_checkout_equals_the_source_run(
    plain_install: PlainInstall,
) -> None:
    done = plain_install.run("hev-em simulate --cycle nedc --json")
    assert done.returncode == 0, done.stderr
    installed = json.loads(done.stdout)
    source = _source_nedc().summary()
    installed.pop("wall_s")
    source.pop("wall_s", None)
    mismatch = {k: installed.pop(k) for k in ("car_vehicle", "controller_vehicle", "soe_sensor")}
    assert mismatch["controller_vehicle"]["same_as_car"] is True
    source["modes"] = "all"
    assert installed == json.loads(json.dumps(source))
    assert installed["fuel_g"] == NEDC_FUEL_G


def test_bringup_from_outside_the_checkout_equals_the_source_run(
    plain_install: PlainInstall, ros_domain_id: int
) -> None:
    done = plain_install.run("bringup --cycle nedc --json", timeout=90.0)
    assert done.returncode == 0, done.stderr
    result = json.loads(done.stdout.strip().splitlines()[-1])
    offline = _source_nedc()
    assert result["fuel_total_g"] == offline.fuel_g == NEDC_FUEL_G
    assert result["e_s_end_j"] == offline.e_s_end_j
    assert result["fallbacks"] == 0


def test_em_node_process_from_outside_the_checkout(
    plain_install: PlainInstall, ros_domain_id: int
) -> None:
    """The installed em_node and plant_sim_node, each a process, close the loop on NEDC;
    em_node then stops cleanly on SIGINT."""
    em = plain_install.popen("em_node")
    try:
        plant = plain_install.run("plant_sim_node --ros-args -p start_timeout_s:=30.0", 120.0)
        assert plant.returncode == 0, plant.stderr[-2000:]
        done = re.search(
            r"cycle done: (\d+) steps .* fuel ([0-9.]+) g, .* (\d+) fallbacks", plant.stderr
        )
        assert done, plant.stderr[-2000:]
        assert (int(done[1]), done[2], int(done[3])) == (1180, f"{NEDC_FUEL_G:.3f}", 0)
    finally:
        em.send_signal(signal.SIGINT)
        t0 = time.monotonic()
        _, em_err = em.communicate(timeout=15)
    assert em.returncode == 0, em_err[-2000:]
    assert "Traceback" not in em_err
    assert "p_hev_midsize" in em_err, "em_node did not load the bundled vehicle"
    assert time.monotonic() - t0 < 15.0
