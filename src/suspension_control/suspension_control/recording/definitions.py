"""ROS 2 message definitions and type hashes, looked up in the ament index.

The MCAP ``ros2msg`` schema of a type is its ``.msg`` text followed by the text of every
nested type it uses, each after a line of 80 ``=`` and a line ``MSG: pkg/Type``, the
layout rosbag2 writes and every ROS 2 MCAP reader (rosbag2, Foxglove, rosbags,
mcap_ros2) parses. The type hash (``RIHS01_...``) comes from the ``.json`` type
description that rosidl installs beside the ``.msg`` file.

:func:`types_from_schema` parses that layout back (with rosbags), for the readers and
the encoder; :func:`message_class` imports the generated Python class of an installed
type, for the nodes that subscribe and publish raw messages.

Plain Python: the ament index is searched through ``AMENT_PREFIX_PATH``; no ROS import
(:func:`message_class` imports the type's generated package when called).
"""
from __future__ import annotations

import importlib
import json
import os
import re
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Callable, Iterable

from suspension_core.cli import one_line
from suspension_core.parameters import ParameterError

SEPARATOR = "=" * 80
PRIMITIVE_TYPES = frozenset({
    "bool", "byte", "char", "float32", "float64", "int8", "uint8", "int16", "uint16",
    "int32", "uint32", "int64", "uint64", "string", "wstring",
})
# "pkg/Type" or "pkg/msg/Type"
_TYPE_NAME = re.compile(r"^([A-Za-z][A-Za-z0-9_]*)/(?:(msg|srv|action)/)?([A-Za-z][A-Za-z0-9_]*)$")
# The type token at the start of a field or constant line ("pkg/Type[] name", "string<=8 x").
_FIELD_TYPE = re.compile(r"^\s*([A-Za-z][A-Za-z0-9_/]*)(?:<=\d+)?(?:\[[^\]]*\])?\s+\S")


class UnknownMessageTypeError(LookupError):
    """A message type name is malformed or its definition is not installed."""


@dataclass(frozen=True)
class MessageDefinition:
    """The schema of one message type, as stored in an MCAP Schema record.

    Attributes
    ----------
    type_name : str
        Full name, ``pkg/msg/Type``.
    text : str
        The ``ros2msg`` text with all nested definitions.
    type_hash : str
        ``RIHS01_...`` hash of the type description, or ``""`` when none is installed.
    header_first : bool
        True when the first field is a ``std_msgs/Header`` (its stamp is the publish time).
    """

    type_name: str
    text: str
    type_hash: str
    header_first: bool


def normalize_type_name(type_name: str) -> str:
    """Return ``pkg/msg/Type`` for ``pkg/Type`` or ``pkg/msg/Type``.

    Raises
    ------
    UnknownMessageTypeError
        When the name does not have that form.
    """
    match = _TYPE_NAME.match(type_name.strip())
    if not match:
        raise UnknownMessageTypeError(
            f"message type '{type_name}' is not of the form 'pkg/msg/Type' or 'pkg/Type'")
    package, namespace, name = match.groups()
    return f"{package}/{namespace or 'msg'}/{name}"


def topic_types(topics: list[str], types: list[str]) -> list[str]:
    """The type per topic of a node's ``topics`` and ``types`` parameters ('' = discover from the graph).

    Checked: at least one topic, none empty, no duplicate; as many types as topics, or none
    (every one discovered); each type a ``pkg/msg/Type`` name. :class:`ParameterError` naming
    the parameter. (The recorder and the Foxglove bridge take their topics the same way.)
    """
    if not topics or any(not t for t in topics):
        raise ParameterError("topics", "give at least one topic name, none empty")
    if len(set(topics)) != len(topics):
        raise ParameterError("topics", f"duplicate topic in {topics}")
    if types and len(types) != len(topics):
        raise ParameterError("types", f"{len(types)} types for {len(topics)} topics "
                                      "(give one per topic, '' to discover it)")
    types = types or [""] * len(topics)
    for type_name in types:
        if type_name:
            try:
                normalize_type_name(type_name)
            except UnknownMessageTypeError as exc:
                raise ParameterError("types", one_line(exc)) from None
    return types


def _prefixes(prefix_path: str | None) -> list[Path]:
    value = os.environ.get("AMENT_PREFIX_PATH", "") if prefix_path is None else prefix_path
    return [Path(p) for p in value.split(os.pathsep) if p]


def _find_share_file(package: str, relative: str, prefixes: Iterable[Path]) -> Path | None:
    for prefix in prefixes:
        # The ament index marks an installed package; its share folder holds the interfaces.
        if (prefix / "share" / "ament_index" / "resource_index" / "packages" / package).exists() \
                or (prefix / "share" / package).is_dir():
            candidate = prefix / "share" / package / relative
            if candidate.is_file():
                return candidate
    return None


def msg_dependencies(text: str, package: str) -> list[str]:
    """Names (``pkg/Type``) of the non-primitive field types of a ``.msg`` text, sorted.

    A type without a package is in ``package``; ``Header`` alone means ``std_msgs/Header``.
    """
    dependencies: set[str] = set()
    for line in text.splitlines():
        line = line.split("#", 1)[0]
        match = _FIELD_TYPE.match(line)
        if not match:
            continue
        field_type = match.group(1)
        if field_type in PRIMITIVE_TYPES:
            continue
        if "/" in field_type:
            parts = field_type.split("/")
            dependencies.add(f"{parts[0]}/{parts[-1]}")
        elif field_type == "Header":
            dependencies.add("std_msgs/Header")
        else:
            dependencies.add(f"{package}/{field_type}")
    return sorted(dependencies)


def _first_field_type(text: str) -> str | None:
    for line in text.splitlines():
        line = line.split("#", 1)[0]
        match = _FIELD_TYPE.match(line)
        if match and "=" not in line:
            return match.group(1)
    return None


def starts_with_header(text: str, type_name: str) -> bool:
    """True when the first field of the ``.msg`` (or schema) ``text`` of ``type_name`` is a ``std_msgs/Header``."""
    first = _first_field_type(text)
    return first in ("std_msgs/Header", "std_msgs/msg/Header") or (
        first == "Header" and not normalize_type_name(type_name).startswith("std_msgs/"))


def read_msg_text(type_name: str, prefix_path: str | None = None) -> str:
    """The installed ``.msg`` text of one type (``share/<pkg>/msg/<Type>.msg``)."""
    full = normalize_type_name(type_name)
    package, namespace, name = full.split("/")
    path = _find_share_file(package, f"{namespace}/{name}.msg", _prefixes(prefix_path))
    if path is None:
        raise UnknownMessageTypeError(
            f"no definition of '{full}' in the ament index (searched share/{package}/"
            f"{namespace}/{name}.msg under AMENT_PREFIX_PATH); is its package built and sourced?")
    return path.read_text(encoding="utf-8")


def read_type_hash(type_name: str, prefix_path: str | None = None) -> str:
    """The ``RIHS01_...`` hash from ``share/<pkg>/msg/<Type>.json``, or ``""`` if absent."""
    full = normalize_type_name(type_name)
    package, namespace, name = full.split("/")
    path = _find_share_file(package, f"{namespace}/{name}.json", _prefixes(prefix_path))
    if path is None:
        return ""
    try:
        data = json.loads(path.read_text(encoding="utf-8"))
    except (OSError, ValueError):
        return ""
    for entry in data.get("type_hashes", []):
        if entry.get("type_name") == full:
            return str(entry.get("hash_string", ""))
    return ""


def full_definition_text(type_name: str, prefix_path: str | None = None) -> str:
    """The ``ros2msg`` schema text: the type's ``.msg`` text and every nested type after it.

    Nested types are appended depth first, each once, in sorted order of their names
    (the order rosbag2 writes), separated by a line of 80 ``=`` and ``MSG: pkg/Type``.
    """
    seen: set[str] = set()

    def expand(name: str, depth: int) -> str:
        if depth > 50:
            raise UnknownMessageTypeError(f"nesting too deep while resolving '{type_name}'")
        text = read_msg_text(name, prefix_path)
        package = normalize_type_name(name).split("/")[0]
        result = text
        for dependency in msg_dependencies(text, package):
            if dependency in seen:
                continue
            seen.add(dependency)
            result += f"\n{SEPARATOR}\nMSG: {dependency}\n" + expand(dependency, depth + 1)
        return result

    return expand(type_name, 0)


def lookup_definition(type_name: str, prefix_path: str | None = None) -> MessageDefinition:
    """Everything the recorder stores about a type: full text, hash, header position."""
    full = normalize_type_name(type_name)
    text = full_definition_text(full, prefix_path)
    header_first = starts_with_header(read_msg_text(full, prefix_path), full)
    return MessageDefinition(full, text, read_type_hash(full, prefix_path), header_first)


def types_from_schema(get_types_from_msg: Callable[[str, str], dict], text: str, type_name: str) -> dict:
    """The rosbags type definitions of a ``ros2msg`` schema (the layout of the module docstring).

    Parameters
    ----------
    get_types_from_msg : callable
        ``rosbags.typesys.get_types_from_msg`` (passed in: rosbags is imported by the caller,
        only when it decodes or encodes).
    text : str
        The schema: the type's ``.msg`` text, then each nested type after a line of 80
        ``=`` and a line ``MSG: pkg/Type``.
    type_name : str
        The schema's type, ``pkg/Type`` or ``pkg/msg/Type``.

    Returns
    -------
    dict
        Type name -> rosbags definition, for ``typestore.register``.

    Raises
    ------
    ValueError
        A nested definition without its ``MSG:`` line.
    """
    types: dict = {}
    parts = text.split("\n" + SEPARATOR + "\n")
    types.update(get_types_from_msg(parts[0], normalize_type_name(type_name)))
    for part in parts[1:]:
        first, _, body = part.partition("\n")
        if not first.startswith("MSG: "):
            raise ValueError(f"nested definition without 'MSG: ' line: {first[:40]!r}")
        types.update(get_types_from_msg(body, normalize_type_name(first[5:].strip())))
    return types


def message_class(type_name: str) -> Any:
    """The generated Python class of ``pkg/msg/Type`` (imports ``pkg.msg``).

    Raises
    ------
    UnknownMessageTypeError
        The name is malformed, or the package or the type is not importable.
    """
    package, namespace, name = normalize_type_name(type_name).split("/")
    try:
        return getattr(importlib.import_module(f"{package}.{namespace}"), name)
    except (ImportError, AttributeError) as exc:
        raise UnknownMessageTypeError(f"message type '{type_name}' is not importable: {exc}") from exc
