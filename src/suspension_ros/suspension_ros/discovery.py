"""Topics whose message type a node takes from the graph (a ``types`` entry of ''), once a publisher shows it."""
from __future__ import annotations

from typing import Any


def take_known_types(node: Any, pending: dict[str, str], purpose: str) -> list[tuple[str, str]]:
    """The ``(topic, type)`` of ``pending`` whose type is given or now on the graph; those leave ``pending``.

    A topic given with the type '' waits until a publisher on the graph names its type (the
    first of several, with a warning that says which is ``purpose``: e.g. "recording"). The
    recorder and the Foxglove bridge subscribe to what this gives.
    """
    if not pending:
        return []
    graph: dict[str, list[str]] = {}
    if any(not type_name for type_name in pending.values()):
        graph = dict(node.get_topic_names_and_types())
    known = []
    for topic, type_name in list(pending.items()):
        if not type_name:
            found = graph.get(topic, [])
            if not found:
                continue
            if len(found) > 1:
                node.get_logger().warning(f"{topic} has several types {found}; {purpose} {found[0]}")
            type_name = found[0]
        del pending[topic]
        known.append((topic, type_name))
    return known
