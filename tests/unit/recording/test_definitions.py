"""Message definitions and type hashes from the ament index (no ROS import)."""
from __future__ import annotations

import json
import os
from pathlib import Path

import pytest

from suspension_control.recording import QosProfile, UnknownMessageTypeError, lookup_definition, normalize_type_name
from suspension_control.recording.definitions import SEPARATOR, msg_dependencies, read_msg_text
from suspension_control.recording.qos import qos_profiles_from_yaml, qos_profiles_to_yaml


def _share(package: str) -> Path:
    for prefix in os.environ["AMENT_PREFIX_PATH"].split(os.pathsep):
        candidate = Path(prefix) / "share" / package
        if candidate.is_dir():
            return candidate
    raise AssertionError(f"{package} not installed")


def test_full_text_appends_every_nested_type_once_after_separators() -> None:
    definition = lookup_definition("suspension_msgs/PlantMeasurement")
    own = (_share("suspension_msgs") / "msg/PlantMeasurement.msg").read_text()
    header = (_share("std_msgs") / "msg/Header.msg").read_text()
    time_msg = (_share("builtin_interfaces") / "msg/Time.msg").read_text()
    assert definition.type_name == "suspension_msgs/msg/PlantMeasurement"
    assert definition.text == (own + f"\n{SEPARATOR}\nMSG: std_msgs/Header\n" + header
                               + f"\n{SEPARATOR}\nMSG: builtin_interfaces/Time\n" + time_msg)
    assert len(SEPARATOR) == 80 and set(SEPARATOR) == {"="}
    assert definition.header_first


def test_type_hash_is_the_installed_rihs01() -> None:
    data = json.loads((_share("suspension_msgs") / "msg/ForceCommand.json").read_text())
    expected = next(h["hash_string"] for h in data["type_hashes"]
                    if h["type_name"] == "suspension_msgs/msg/ForceCommand")
    assert lookup_definition("suspension_msgs/msg/ForceCommand").type_hash == expected
    assert expected.startswith("RIHS01_") and len(expected) == 7 + 64


def test_clock_has_no_header_and_a_nested_time() -> None:
    definition = lookup_definition("rosgraph_msgs/msg/Clock")
    assert not definition.header_first
    assert definition.text.count("MSG: ") == 1 and "MSG: builtin_interfaces/Time" in definition.text


def test_dependencies_parse_arrays_bounds_constants_and_comments() -> None:
    text = ("# a comment mentioning foo/Bar baz\n"
            "Header header\nother_pkg/Thing[] things\nLocal[3] locals\nstring<=8 name\n"
            "uint8 CONSTANT=3\nfloat64[<=4] values  # trailing comment x/Y z\n")
    assert msg_dependencies(text, "my_pkg") == ["my_pkg/Local", "other_pkg/Thing", "std_msgs/Header"]


@pytest.mark.parametrize("bad", ["", "NoPackage", "a/b/c/d", "pkg/msg/", "1pkg/Type"])
def test_malformed_type_names_are_refused(bad: str) -> None:
    with pytest.raises(UnknownMessageTypeError, match="not of the form"):
        normalize_type_name(bad)


def test_missing_type_is_reported_with_its_name() -> None:
    with pytest.raises(UnknownMessageTypeError, match="suspension_msgs/msg/NoSuchType"):
        read_msg_text("suspension_msgs/NoSuchType")
    with pytest.raises(UnknownMessageTypeError, match="no_such_pkg/msg/Thing"):
        lookup_definition("no_such_pkg/msg/Thing")


def test_qos_yaml_round_trip_in_rosbag2_version_9_form() -> None:
    profiles = [QosProfile(depth=100), QosProfile(history="unknown", depth=0, reliability="best_effort",
                                                  deadline_ns=1_500_000_000)]
    text = qos_profiles_to_yaml(profiles)
    assert "reliability: reliable" in text and "history: keep_last" in text
    assert "sec: 9223372036" in text and "nsec: 854775807" in text  # infinite, as rmw reports it
    assert qos_profiles_from_yaml(text) == profiles
    assert qos_profiles_from_yaml("") == [] and qos_profiles_to_yaml([]) == ""
    # metadata version <= 8 wrote enum numbers
    old = qos_profiles_from_yaml("- history: 1\n  depth: 5\n  reliability: 2\n  durability: 2\n  liveliness: 1\n")
    assert old[0].history == "keep_last" and old[0].reliability == "best_effort" and old[0].durability == "volatile"
    with pytest.raises(ValueError, match="reliability"):
        QosProfile(reliability="sometimes")
