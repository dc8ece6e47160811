"""The parameter tables of the docs are the nodes' parameter tables (tools/parameter_docs.py writes them)."""
from __future__ import annotations

import importlib.util
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parents[3]


def _tool():
    spec = importlib.util.spec_from_file_location("parameter_docs", REPO / "tools" / "parameter_docs.py")
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


@pytest.mark.parametrize("doc, table", [
    ("docs/controller.md", ("suspension_control.runtime.configuration", "PARAMETERS")),
    ("docs/recording-analysis.md", ("suspension_control.nodes.recorder_node", "PARAMETERS")),
    ("docs/recording-analysis.md", ("suspension_control.nodes.replay_node", "PARAMETERS")),
])
def test_each_node_table_is_in_its_doc(doc: str, table: tuple[str, str]) -> None:
    assert table in _tool().tables_in((REPO / doc).read_text()), f"{doc} has no generated table of {table}"


@pytest.mark.parametrize("doc", sorted(p.name for p in (REPO / "docs").glob("*.md")))
def test_generated_tables_equal_their_parameter_tables(doc: str) -> None:
    tool = _tool()
    text = (REPO / "docs" / doc).read_text()
    assert tool.regenerate(text, doc) == text, f"docs/{doc} is stale: run python tools/parameter_docs.py"


def test_a_table_lists_every_parameter_once() -> None:
    from suspension_control.runtime.configuration import PARAMETERS

    rows = [line for line in PARAMETERS.markdown().splitlines() if line.startswith("| `")]
    assert [row.split("`")[1] for row in rows] == list(PARAMETERS.names)
