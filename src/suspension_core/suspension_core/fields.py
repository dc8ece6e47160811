"""The one validator of configuration mappings: typed fields, errors naming the file and the field.

Plain Python, no ROS.
"""
from __future__ import annotations

import math
from pathlib import Path
from typing import Any, Mapping

from suspension_core.errors import ConfigError

#: Default of a field that must be given.
REQUIRED = object()


def refuse_unknown_fields(data: Mapping[str, Any], known: "set[str] | frozenset[str] | tuple[str, ...]",
                          source: str | Path, prefix: str) -> None:
    """:class:`ConfigError` naming the first field of ``data`` that is not in ``known`` (a typo)."""
    unknown = sorted(set(data) - set(known), key=str)  # keys may be numbers too
    if unknown:
        raise ConfigError(source, f"{prefix}.{unknown[0]}", f"unknown field (known: {', '.join(sorted(known))})")


def finite_number(value: Any, source: str | Path, field: str, *, minimum: float | None = None,
                  positive: bool = False, maximum: float | None = None) -> float:
    """``value`` as a float, or :class:`ConfigError` naming ``source`` and ``field``.

    Refused: booleans, non-numbers, NaN and infinities, and values outside the bounds
    (``positive``: > 0; ``minimum``/``maximum``: inclusive).
    """
    if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(value):
        raise ConfigError(source, field, f"expected a finite number, got {value!r}")
    value = float(value)
    if positive and value <= 0.0:
        raise ConfigError(source, field, f"must be > 0, got {value}")
    if minimum is not None and value < minimum:
        raise ConfigError(source, field, f"must be >= {minimum}, got {value}")
    if maximum is not None and value > maximum:
        raise ConfigError(source, field, f"must be <= {maximum}, got {value}")
    return value


class MappingFields:
    """Typed access to a mapping's fields with errors naming file and field."""

    def __init__(self, data: Any, source: str | Path, prefix: str) -> None:
        if not isinstance(data, Mapping):
            raise ConfigError(source, prefix, f"expected a mapping, got {type(data).__name__}")
        self.data, self.source, self.prefix = data, source, prefix
        self.used: set[str] = set()

    def _get(self, name: str, default: Any) -> Any:
        self.used.add(name)
        if name in self.data and self.data[name] is not None:
            return self.data[name]
        if default is REQUIRED:
            raise ConfigError(self.source, f"{self.prefix}.{name}", "required field is missing")
        return default

    def number(self, name: str, default: Any = REQUIRED, *, minimum: float | None = None,
               positive: bool = False, maximum: float | None = None) -> float:
        return finite_number(self._get(name, default), self.source, f"{self.prefix}.{name}", minimum=minimum,
                             positive=positive, maximum=maximum)

    def integer(self, name: str, default: Any = REQUIRED, *, minimum: int | None = None) -> int:
        value = self._get(name, default)
        field = f"{self.prefix}.{name}"
        if isinstance(value, bool) or not isinstance(value, int):
            raise ConfigError(self.source, field, f"expected an integer, got {value!r}")
        if minimum is not None and value < minimum:
            raise ConfigError(self.source, field, f"must be >= {minimum}, got {value}")
        return value

    def choice(self, name: str, choices: tuple[str, ...], default: Any = REQUIRED) -> str:
        value = self._get(name, default)
        if not isinstance(value, str) or value not in choices:
            raise ConfigError(self.source, f"{self.prefix}.{name}", f"expected one of {', '.join(choices)}, got {value!r}")
        return value

    def string(self, name: str, default: Any = REQUIRED) -> str:
        value = self._get(name, default)
        if not isinstance(value, str) or not value:
            raise ConfigError(self.source, f"{self.prefix}.{name}", f"expected a non-empty string, got {value!r}")
        return value

    def nonempty_list(self, name: str, default: Any = REQUIRED) -> list[Any]:
        value = self._get(name, default)
        if not isinstance(value, list) or not value:
            raise ConfigError(self.source, f"{self.prefix}.{name}", f"expected a non-empty list, got {value!r}")
        return value

    def finish(self) -> None:
        """Refuse the fields of the mapping that no getter asked for."""
        refuse_unknown_fields(self.data, self.used, self.source, self.prefix)
