"""mcap_logger_node's `vehicle` parameter: the bag carries that vehicle from its start; a
bad file stops the node before any bag is written; '' records none."""

from __future__ import annotations

from pathlib import Path
from typing import Any

import pytest
from rclpy.parameter import Parameter

from hev_em.bag import BagReader
from hev_em.model import identity
from hev_em.model.params import load_vehicle

CONFIG = Path(__file__).resolve().parents[2] / "config"


def _logger(context: Any, path: Path, vehicle: str) -> Any:
    from hev_em.nodes.mcap_logger_node import McapLoggerNode

    overrides = [Parameter("path", value=str(path)), Parameter("vehicle", value=vehicle)]
    return McapLoggerNode(context=context, parameter_overrides=overrides)


def test_logger_records_the_vehicle_it_is_given(rclpy_context: Any, tmp_path: Path) -> None:
    node = _logger(rclpy_context, tmp_path / "run.mcap", str(CONFIG / "s_hev.yaml"))
    try:  # streaming: the record is in the file from the start, before any message
        data = BagReader(tmp_path / "run.mcap").mcap_metadata()[identity.METADATA_NAME]
    finally:
        node.destroy_node()
    vehicle, ident = identity.from_metadata(data, "run.mcap")
    assert vehicle == load_vehicle(CONFIG / "s_hev.yaml")
    assert ident.name == "s_hev_range_extender" and data["source"].endswith("s_hev.yaml")


def test_logger_without_a_vehicle_records_none(rclpy_context: Any, tmp_path: Path) -> None:
    _logger(rclpy_context, tmp_path / "none.mcap", "").destroy_node()
    assert identity.METADATA_NAME not in BagReader(tmp_path / "none.mcap").mcap_metadata()


def test_a_bad_vehicle_file_stops_the_logger(rclpy_context: Any, tmp_path: Path) -> None:
    from hev_em.nodes.node_params import NodeConfigError

    with pytest.raises(NodeConfigError, match="parameter 'vehicle'.*cannot read"):
        _logger(rclpy_context, tmp_path / "bad.mcap", str(tmp_path / "missing.yaml"))
    assert not (tmp_path / "bad.mcap").exists()
