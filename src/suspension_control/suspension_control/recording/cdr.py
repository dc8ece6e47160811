"""Serialize messages to CDR without ROS, from the installed ``.msg`` definitions.

For writing bags from plain Python (synthetic runs, conversions, tests): the types are
parsed by rosbags from the same schema text the bag stores, so what is written decodes
with every ROS 2 reader. Plain Python, no ROS import.
"""
from __future__ import annotations

from typing import Any, Mapping

from .definitions import lookup_definition, normalize_type_name, types_from_schema


class MessageEncoder:
    """Build and serialize messages of installed types.

    Examples
    --------
    >>> encoder = MessageEncoder()                                   # doctest: +SKIP
    >>> data = encoder.serialize("std_msgs/msg/String", {"data": "hi"})
    """

    def __init__(self) -> None:
        from rosbags.typesys import Stores, get_types_from_msg, get_typestore

        self._store = get_typestore(Stores.EMPTY)
        self._parse = get_types_from_msg
        self._known: set[str] = set()

    def _ensure(self, type_name: str) -> str:
        name = normalize_type_name(type_name)
        if name not in self._known:
            definition = lookup_definition(name)
            self._store.register(types_from_schema(self._parse, definition.text, name))
            self._known.add(name)
        return name

    def make(self, type_name: str, values: Mapping[str, Any] | None = None) -> Any:
        """A message object: nested mappings become nested messages, missing fields get defaults."""
        name = self._ensure(type_name)
        return self._build(name, dict(values or {}))

    def _build(self, name: str, values: dict[str, Any]) -> Any:
        import numpy as np

        cls = self._store.types[name]
        fields = self._store.fielddefs[name][1]
        kwargs: dict[str, Any] = {}
        for field_name, (kind, detail) in fields:
            value = values.pop(field_name, None)
            kwargs[field_name] = self._value(kind, detail, value, np)
        if values:
            raise KeyError(f"{name} has no field(s) {sorted(values)}")
        return cls(**kwargs)

    def _value(self, kind: Any, detail: Any, value: Any, np: Any) -> Any:

        kind_name = getattr(kind, "name", str(kind))
        if kind_name == "BASE":
            base = detail[0]
            if value is not None:
                return value
            if base == "string":
                return ""
            if base == "bool":
                return False
            return 0.0 if base.startswith("float") else 0
        if kind_name == "NAME":
            return self._build(detail, dict(value or {})) if not hasattr(value, "__msgtype__") else value
        # sequences and arrays
        sub_kind, sub_detail = detail[0]
        sub_name = getattr(sub_kind, "name", str(sub_kind))
        if sub_name == "BASE" and sub_detail[0] not in ("string", "bool"):
            dtype = {"float64": np.float64, "float32": np.float32, "uint8": np.uint8, "int8": np.int8,
                     "uint16": np.uint16, "int16": np.int16, "uint32": np.uint32, "int32": np.int32,
                     "uint64": np.uint64, "int64": np.int64, "byte": np.uint8, "char": np.uint8}[sub_detail[0]]
            if kind_name == "ARRAY" and value is None:
                return np.zeros(detail[1], dtype=dtype)
            return np.asarray(value if value is not None else [], dtype=dtype)
        items = list(value or [])
        return [self._value(sub_kind, sub_detail, item, np) for item in items]

    def serialize(self, type_name: str, values: Mapping[str, Any] | Any) -> bytes:
        """CDR bytes (little endian) of a message given as a mapping or a message object."""
        name = self._ensure(type_name)
        message = values if hasattr(values, "__msgtype__") else self._build(name, dict(values))
        return bytes(self._store.serialize_cdr(message, name))
