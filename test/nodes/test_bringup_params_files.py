"""bringup takes a parameter file per node (--em-params-file, --plant-params-file,
--logger-params-file), the files launch/hev_em.launch.py passes: an option given on the
command line wins over its file, an option not given takes the file's value."""

from __future__ import annotations

import json
import subprocess
from pathlib import Path
from typing import Any

import pytest

from hev_em.nodes.node_params import NodeConfigError
from hev_em.share import config_path
from hev_em_sim.bringup import file_params

#: ecms-pi, the bundled P-HEV with its file's engine start costs (the paper's free-start
#: vehicle gives 427.9087491104032 g; README "Engine starts").
NEDC_FUEL_G = 462.6287832898044


def _write(path: Path, text: str) -> str:
    path.write_text(text, encoding="utf-8")
    return str(path)


def test_file_params_reads_wildcard_then_node_with_their_types(tmp_path: Path) -> None:
    path = _write(
        tmp_path / "p.yaml",
        "/**:\n  ros__parameters:\n    diagnostics_period_s: 2.0\n    modes: all\n"
        "em_node:\n  ros__parameters:\n    lambda_gpj: 7e-05\n    modes: MA,C\n"
        "other_node:\n  ros__parameters:\n    cycle: us06\n",
    )
    values = {p.name: p.value for p in file_params(path, "em_node")}
    # 7e-05 is a float, as rcl reads it (YAML 1.1 and PyYAML make it the string '7e-05')
    assert values == {"diagnostics_period_s": 2.0, "modes": "MA,C", "lambda_gpj": 7e-05}
    assert isinstance(values["lambda_gpj"], float)
    assert file_params(None, "em_node") == []


@pytest.mark.parametrize(
    "text, message",
    [
        ("plant_sim_node:\n  ros__parameters:\n    cycle: us06\n", "no parameters for em_node"),
        ("em_node: [1, 2]\n", "has no ros__parameters mapping"),
        ("em_node:\n  ros__parameters: {a: {b: 1}}\n", "em_node"),
        ("em_node: {ros__parameters: [\n", "not a parameter file of em_node"),
    ],
    ids=["other-node", "no-mapping", "nested", "not-yaml"],
)
def test_a_bad_file_is_one_clear_error(tmp_path: Path, text: str, message: str) -> None:
    path = _write(tmp_path / "bad.yaml", text)
    with pytest.raises(NodeConfigError, match=message):
        file_params(path, "em_node")


def test_the_shipped_files_give_the_default_closed_loop(rclpy_context: Any) -> None:
    from hev_em_sim.bringup import run_closed_loop

    files = {n: str(config_path(f"{n}.yaml")) for n in ("em_node", "plant_sim_node")}
    result = run_closed_loop(rclpy_context, params_files=files)
    assert result["fuel_total_g"] == NEDC_FUEL_G
    assert result["fallbacks"] == 0


def _bringup(*args: str) -> subprocess.CompletedProcess[str]:
    return subprocess.run(["bringup", "--json", *args], capture_output=True, text=True, timeout=120)


def test_an_option_given_wins_over_the_file_one_not_given_takes_it(
    ros_domain_id: int, tmp_path: Path
) -> None:
    em = _write(tmp_path / "em.yaml", "em_node:\n  ros__parameters:\n    strategy: baseline\n")
    from_file = _bringup("--em-params-file", em)
    assert from_file.returncode == 0, from_file.stderr
    assert json.loads(from_file.stdout)["strategy"] == "baseline"
    baseline_fuel = json.loads(from_file.stdout)["fuel_total_g"]
    given = _bringup("--em-params-file", em, "--strategy", "ecms-pi")
    assert given.returncode == 0, given.stderr
    assert json.loads(given.stdout)["fuel_total_g"] == NEDC_FUEL_G
    assert baseline_fuel > NEDC_FUEL_G * 1.3  # the baseline did run: 607.79 g


def test_a_missing_file_stops_bringup_with_one_line(ros_domain_id: int, tmp_path: Path) -> None:
    done = _bringup("--plant-params-file", str(tmp_path / "none.yaml"))
    assert done.returncode == 2
    lines = done.stderr.strip().splitlines()
    assert len(lines) == 1 and "none.yaml" in lines[0] and "plant_sim_node" in lines[0], lines
