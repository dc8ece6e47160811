"""QoS profiles as rosbag2 stores them (``offered_qos_profiles``, metadata version 9).

rosbag2 keeps, for every topic, the QoS offered by its publishers as a YAML list; on
replay it offers the same. Version 9 (Jazzy) writes the policies as strings
(``keep_last``, ``reliable``, ``volatile``, ``automatic``) and durations as
``{sec, nsec}``, with 9223372036.854775807 s meaning infinite. Plain Python, no ROS.
"""
from __future__ import annotations

from dataclasses import dataclass
from typing import Any, Iterable, Mapping

import yaml

INFINITE_NS = 9223372036854775807  # RMW_DURATION_INFINITE
_HISTORY = ("system_default", "keep_last", "keep_all", "unknown")
_RELIABILITY = ("system_default", "reliable", "best_effort", "unknown", "best_available")
_DURABILITY = ("system_default", "transient_local", "volatile", "unknown", "best_available")
_LIVELINESS = ("system_default", "automatic", "manual_by_node", "manual_by_topic", "unknown",
               "best_available")


@dataclass(frozen=True)
class QosProfile:
    """One offered QoS profile. Durations in nanoseconds; policy names as rosbag2 writes them."""

    history: str = "keep_last"
    depth: int = 100
    reliability: str = "reliable"
    durability: str = "volatile"
    deadline_ns: int = INFINITE_NS
    lifespan_ns: int = INFINITE_NS
    liveliness: str = "automatic"
    liveliness_lease_duration_ns: int = INFINITE_NS
    avoid_ros_namespace_conventions: bool = False

    def __post_init__(self) -> None:
        for field, allowed in (("history", _HISTORY), ("reliability", _RELIABILITY),
                               ("durability", _DURABILITY), ("liveliness", _LIVELINESS)):
            if getattr(self, field) not in allowed:
                raise ValueError(f"QoS {field} '{getattr(self, field)}' is not one of {allowed}")
        if self.depth < 0:
            raise ValueError(f"QoS depth must be >= 0, got {self.depth}")

    def to_rosbag2(self) -> dict[str, Any]:
        """The mapping rosbag2 (metadata version 9) writes for this profile."""
        return {
            "history": self.history,
            "depth": int(self.depth),
            "reliability": self.reliability,
            "durability": self.durability,
            "deadline": _duration(self.deadline_ns),
            "lifespan": _duration(self.lifespan_ns),
            "liveliness": self.liveliness,
            "liveliness_lease_duration": _duration(self.liveliness_lease_duration_ns),
            "avoid_ros_namespace_conventions": bool(self.avoid_ros_namespace_conventions),
        }

    @classmethod
    def from_rosbag2(cls, data: Mapping[str, Any]) -> "QosProfile":
        """Parse one profile as written by rosbag2 (string or integer policies)."""
        def policy(key: str, names: tuple[str, ...]) -> str:
            value = data.get(key, names[0])
            if isinstance(value, int):  # metadata version <= 8 wrote the enum values
                return names[value] if 0 <= value < len(names) else "unknown"
            return str(value)

        return cls(
            history=policy("history", _HISTORY),
            depth=int(data.get("depth", 0)),
            reliability=policy("reliability", _RELIABILITY),
            durability=policy("durability", _DURABILITY),
            deadline_ns=_nanoseconds(data.get("deadline")),
            lifespan_ns=_nanoseconds(data.get("lifespan")),
            liveliness=policy("liveliness", _LIVELINESS),
            liveliness_lease_duration_ns=_nanoseconds(data.get("liveliness_lease_duration")),
            avoid_ros_namespace_conventions=bool(data.get("avoid_ros_namespace_conventions", False)),
        )


def _duration(ns: int) -> dict[str, int]:
    ns = int(ns)
    return {"sec": ns // 1_000_000_000, "nsec": ns % 1_000_000_000}


def _nanoseconds(value: Any) -> int:
    if not isinstance(value, Mapping):
        return INFINITE_NS
    return int(value.get("sec", 0)) * 1_000_000_000 + int(value.get("nsec", 0))


def qos_profiles_to_yaml(profiles: Iterable[QosProfile]) -> str:
    """The ``offered_qos_profiles`` channel-metadata string (a YAML list), as rosbag2 writes it."""
    items = [p.to_rosbag2() for p in profiles]
    if not items:
        return ""
    return yaml.safe_dump(items, default_flow_style=False, sort_keys=False)


def qos_profiles_from_yaml(text: str) -> list[QosProfile]:
    """Parse an ``offered_qos_profiles`` string; an empty string gives an empty list."""
    if not text.strip():
        return []
    data = yaml.safe_load(text)
    if not isinstance(data, list):
        raise ValueError("offered_qos_profiles is not a YAML list")
    return [QosProfile.from_rosbag2(item) for item in data]
