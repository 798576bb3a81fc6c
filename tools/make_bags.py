"""Regenerate bags/: one cycle bag per bundled cycle and the reference closed-loop run.

Run inside the environment: `source env.sh && python tools/make_bags.py`. The reference run
is a real recording of the ROS graph (bringup: plant_sim_node, em_node, mcap_logger_node,
lockstep, default P-HEV with the paper's free engine starts, ecms-pi on NEDC);
test/bag/test_bundled_bags.py checks that both stay equal to what the code produces now.
"""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

from hev_em.cycles import bundled_cycle_names, load_cycle
from hev_em.cycles.cycle_bag import write_cycle_bag
from hev_em.model.paper import write_paper_vehicle
from hev_em.share import default_vehicle_path

BAGS = Path(__file__).resolve().parents[1] / "bags"
REFERENCE = BAGS / "nedc_closed_loop.mcap"  # recorded with hev_em.model.paper's vehicle


def main() -> int:
    BAGS.mkdir(exist_ok=True)
    for name in bundled_cycle_names():
        path = write_cycle_bag(load_cycle(name), BAGS / f"{name}.mcap")
        path.chmod(0o644)
        print(f"wrote {path}")
    env = dict(os.environ, ROS_AUTOMATIC_DISCOVERY_RANGE="LOCALHOST")
    # The reference run is the paper's study: the default P-HEV with free engine starts.
    vehicle = write_paper_vehicle(default_vehicle_path(), BAGS.parent / "out" / "p_hev_paper.yaml")
    cmd = ["bringup", "--cycle", "nedc", "--strategy", "ecms-pi", "--vehicle", str(vehicle)]
    cmd += ["--record", str(REFERENCE)]
    if REFERENCE.exists():
        REFERENCE.unlink()
    done = subprocess.run(cmd, env=env, check=False)
    if done.returncode != 0:
        print(f"bringup failed with exit code {done.returncode}", file=sys.stderr)
        return done.returncode
    REFERENCE.chmod(0o644)
    print(f"wrote {REFERENCE}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
