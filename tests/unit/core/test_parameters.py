"""suspension_core.parameters: the one parameter table per node (declare, check, document)."""
import math

import pytest

from suspension_core.errors import ConfigError
from suspension_core.parameters import AT_LEAST_START, AT_MOST_START, ParameterError, ParameterSpec, ParameterTable


def table() -> ParameterTable:
    return ParameterTable("test_node", (
        ParameterSpec("gain", 1.0, "Gain [-]", 0.0, 10.0),
        ParameterSpec("count", 3, "Count", 1, 5),
        ParameterSpec("mode", "fast", "Mode", choices=("fast", "slow"), runtime=False),
        ParameterSpec("enabled", True, "On or off"),
        ParameterSpec("topics", ["/a", "/b"], "Topics"),
        ParameterSpec("timeout_s", 0.5, "Timeout [s]", 0.001, 60.0, envelope=AT_MOST_START),
        ParameterSpec("samples", 20, "Samples", 1, 1000, envelope=AT_LEAST_START),
    ))


def test_defaults_pass_and_values_override():
    values = table().check({"gain": 2, "mode": "slow"})
    assert values["gain"] == 2 and values["mode"] == "slow" and values["count"] == 3
    assert values["topics"] == ["/a", "/b"]


@pytest.mark.parametrize("name, value, problem", [
    ("gain", 20.0, "outside [0.0, 10.0]"),
    ("gain", math.nan, "must be finite"),
    ("gain", "1", "expected a float"),
    ("count", 2.5, "expected a int"),
    ("count", True, "expected a int"),
    ("enabled", 1, "expected a bool"),
    ("mode", "medium", "not one of fast, slow"),
    ("topics", ["/a", 3], "expected a list of strings"),
])
def test_bad_values_are_refused_naming_the_parameter(name, value, problem):
    with pytest.raises(ParameterError) as caught:
        table().check({name: value})
    assert str(caught.value).startswith(f"parameter '{name}': ") and problem in str(caught.value)
    assert isinstance(caught.value, ConfigError) and caught.value.field == name


def test_unknown_parameter_is_refused():
    with pytest.raises(ParameterError, match="parameter 'gian': unknown parameter of test_node"):
        table().check({"gian": 1.0})


def test_run_time_rules():
    t = table()
    assert t.check_change("gain", 1.0, 5.0) is None
    assert "read-only at run time" in t.check_change("mode", "fast", "slow")
    assert t.check_change("timeout_s", 0.5, 0.1) is None
    assert "only be lowered" in t.check_change("timeout_s", 0.5, 0.6)
    assert t.check_change("samples", 20, 40) is None
    assert "only be raised" in t.check_change("samples", 20, 10)
    assert "outside" in t.check_change("gain", 1.0, 11.0)
    assert t.check_change("nope", None, 1) == "unknown parameter 'nope'"


def test_table_refuses_duplicates_and_bad_defaults():
    with pytest.raises(ValueError, match="distinct"):
        ParameterTable("n", (ParameterSpec("a", 1.0, ""), ParameterSpec("a", 2.0, "")))
    with pytest.raises(ValueError, match="the default of 'a'"):
        ParameterTable("n", (ParameterSpec("a", 20.0, "", 0.0, 1.0),))


def test_markdown_documents_every_row():
    text = table().markdown()
    lines = text.strip().splitlines()
    assert len(lines) == 2 + len(table())
    assert "| `timeout_s` | 0.5 | [0.001, 60] | lowered only | Timeout [s] |" in lines
    assert "| `mode` | `fast` | fast, slow | read-only | Mode |" in lines
