"""The shipped parameter files and docs/nodes.md are what the nodes' tables generate, and
every table says in --help what the node declares."""

from __future__ import annotations

from typing import Any

import pytest

from hev_em_sim.node_files import TABLES, generated


@pytest.mark.parametrize("path", list(generated()), ids=lambda p: p.name)
def test_shipped_file_is_generated_from_the_tables(path: Any) -> None:
    want = generated()[path]
    assert path.read_text(encoding="utf-8") == want, (
        f"{path} is out of date: run python -m hev_em_sim.node_files"
    )


@pytest.mark.parametrize("table", TABLES, ids=lambda t: t.node)
def test_help_and_docstring_list_every_parameter(table: Any) -> None:
    from hev_em.nodes.param_table import parser

    text = parser(table.node, table.summary, table).format_help()
    module = {
        "em_node": "hev_em.nodes.em_node",
        "mcap_logger_node": "hev_em.nodes.mcap_logger_node",
        "plant_sim_node": "hev_em_sim.plant_sim_node",
        "bag_player_node": "hev_em_sim.bag_player_node",
    }[table.node]
    doc = __import__(module, fromlist=["_"]).__doc__
    for name in table.names:
        assert f"  {name} (" in text, name
        assert f"  {name} (" in doc, name
