"""Node parameters as data: one table per node that declares, validates and documents.

Every node of the stack keeps its parameters in one :class:`ParameterTable` of
:class:`ParameterSpec` rows (name, type by its default, range, choices, whether it may
change at run time and how, description with its unit). The same table

- declares them (:func:`suspension_ros.parameters.declare_table` turns each row into a
  ROS descriptor with its range, read-only flag and constraints),
- validates values at start and on every run-time change (:meth:`ParameterTable.check`,
  :meth:`ParameterTable.check_change`), refusing with :class:`ParameterError`, and
- documents them (:meth:`ParameterTable.markdown`, the tables of ``docs/``).

Plain Python, no ROS.

Examples
--------
>>> table = ParameterTable("example_node", (
...     ParameterSpec("gain", 1.0, "Gain [-]", 0.0, 10.0),
...     ParameterSpec("mode", "fast", "Mode", choices=("fast", "slow"), runtime=False)))
>>> table.check({"gain": 2.0, "mode": "slow"})
{'gain': 2.0, 'mode': 'slow'}
>>> table.check({"gain": 20.0})
Traceback (most recent call last):
...
suspension_core.parameters.ParameterError: parameter 'gain': 20.0 is outside [0.0, 10.0]
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any, Iterable, Iterator, Mapping, Optional

from suspension_core.errors import ConfigError

#: :attr:`ParameterSpec.envelope` values: how a safety parameter may change at run time.
AT_MOST_START = "at_most_start"
AT_LEAST_START = "at_least_start"


class ParameterError(ConfigError):
    """A node parameter is invalid: ``parameter '<name>': <problem>`` (exit code 2 at start)."""

    def __init__(self, name: str, problem: str, source: str = "<parameters>") -> None:
        super().__init__(source, name, problem)
        self.args = (f"parameter '{name}': {problem}",)

    def __str__(self) -> str:
        return self.args[0]


@dataclass(frozen=True)
class ParameterSpec:
    """One node parameter.

    Attributes
    ----------
    name : str
    default : bool, int, float, str or list of str
        Default value (the type of the parameter).
    description : str
        What it is, with its unit.
    low, high : float, optional
        Inclusive range of a number.
    choices : tuple of str, optional
        Allowed values of a string.
    runtime : bool
        May change at run time (otherwise only at start).
    envelope : str
        For a safety parameter that may change at run time: ``AT_MOST_START`` or
        ``AT_LEAST_START`` (see :func:`runtime_envelope`); "" for the others.
    """

    name: str
    default: Any
    description: str
    low: Optional[float] = None
    high: Optional[float] = None
    choices: tuple[str, ...] = ()
    runtime: bool = True
    envelope: str = ""


def runtime_envelope(spec: ParameterSpec, start_value: Any) -> Optional[tuple[Any, Any]]:
    """The inclusive range a safety parameter may take at run time, or None when it has no envelope.

    ``start_value`` is its value at start (params file, ``-p``, or the default): the bound.
    """
    if spec.envelope == AT_MOST_START:
        return spec.low, start_value
    if spec.envelope == AT_LEAST_START:
        return start_value, spec.high
    return None


def check_runtime_change(spec: ParameterSpec, start_value: Any, value: Any) -> Optional[str]:
    """Why ``spec`` may not take ``value`` at run time (None when it may).

    Read-only parameters and values outside the envelope (:func:`runtime_envelope`) are
    refused, naming the parameter and the envelope.
    """
    if not spec.runtime:
        return f"'{spec.name}' is read-only at run time (its value at start, {start_value!r}, stays): restart the node"
    envelope = runtime_envelope(spec, start_value)
    if envelope is None:
        return None
    low, high = envelope
    if isinstance(value, (int, float)) and not isinstance(value, bool) and not low <= value <= high:
        direction = "lowered" if spec.envelope == AT_MOST_START else "raised"
        return (f"'{spec.name}': {value} is outside its run-time envelope [{low}, {high}]: a safety parameter may "
                f"only be {direction} at run time, the value at start ({start_value}) is the bound")
    return None


def check_value(spec: ParameterSpec, value: Any) -> Optional[str]:
    """Why ``value`` is not acceptable for ``spec`` (None when it is)."""
    default = spec.default
    if isinstance(default, (list, tuple)):
        if not isinstance(value, (list, tuple)) or not all(isinstance(item, str) for item in value):
            return f"expected a list of strings, got {value!r}"
        return None
    if isinstance(default, bool):
        ok = isinstance(value, bool)
    elif isinstance(default, int):
        ok = isinstance(value, int) and not isinstance(value, bool)
    elif isinstance(default, float):
        ok = isinstance(value, (int, float)) and not isinstance(value, bool)
    else:
        ok = isinstance(value, str)
    if not ok:
        return f"expected a {type(default).__name__}, got {value!r}"
    if isinstance(value, (int, float)) and not isinstance(value, bool):
        if not math.isfinite(value):
            return f"must be finite, got {value}"
        if spec.low is not None and not spec.low <= value <= spec.high:
            return f"{value} is outside [{spec.low}, {spec.high}]"
    if spec.choices and value not in spec.choices:
        return f"{value!r} is not one of {', '.join(spec.choices)}"
    return None


class ParameterTable:
    """The parameters of one node, in declaration order.

    Parameters
    ----------
    node_name : str
        The node's default name (the section of its params files).
    specs : iterable of ParameterSpec
        One row per parameter; names must be distinct.
    """

    def __init__(self, node_name: str, specs: Iterable[ParameterSpec]) -> None:
        self.node_name = node_name
        self.specs: tuple[ParameterSpec, ...] = tuple(specs)
        self._by_name = {spec.name: spec for spec in self.specs}
        if len(self._by_name) != len(self.specs):
            raise ValueError(f"{node_name}: parameter names must be distinct")
        for spec in self.specs:
            problem = check_value(spec, spec.default)
            if problem:
                raise ValueError(f"{node_name}: the default of '{spec.name}': {problem}")

    def __iter__(self) -> Iterator[ParameterSpec]:
        return iter(self.specs)

    def __len__(self) -> int:
        return len(self.specs)

    def __contains__(self, name: object) -> bool:
        return name in self._by_name

    def __getitem__(self, name: str) -> ParameterSpec:
        return self._by_name[name]

    def get(self, name: str) -> Optional[ParameterSpec]:
        return self._by_name.get(name)

    @property
    def names(self) -> tuple[str, ...]:
        return tuple(spec.name for spec in self.specs)

    def defaults(self) -> dict[str, Any]:
        """Every parameter at its default (lists copied)."""
        return {spec.name: list(spec.default) if isinstance(spec.default, (list, tuple)) else spec.default
                for spec in self.specs}

    def check(self, values: Mapping[str, Any]) -> dict[str, Any]:
        """``values`` over the defaults, every value checked; :class:`ParameterError` for the first problem."""
        merged = self.defaults()
        for name, value in values.items():
            if name not in self._by_name:
                raise ParameterError(name, f"unknown parameter of {self.node_name}", self.node_name)
            merged[name] = value
        for spec in self.specs:
            problem = check_value(spec, merged[spec.name])
            if problem:
                raise ParameterError(spec.name, problem, self.node_name)
        return merged

    def check_change(self, name: str, start_value: Any, value: Any) -> Optional[str]:
        """Why ``name`` may not take ``value`` at run time (None when it may), one line naming it."""
        spec = self._by_name.get(name)
        if spec is None:
            return f"unknown parameter '{name}'"
        problem = check_runtime_change(spec, start_value, value)
        if problem:
            return problem
        problem = check_value(spec, value)
        return f"'{name}': {problem}" if problem else None

    def markdown(self) -> str:
        """The table as Markdown: name, default, range or choices, run time, description."""
        rows = ["| parameter | default | range | at run time | description |", "|---|---|---|---|---|"]
        for spec in self.specs:
            if spec.choices:
                limits = ", ".join(spec.choices)
            elif spec.low is not None:
                # Whole numbers written out (1073741824, not 1.07374e+09), others short.
                exact = isinstance(spec.default, int) and not isinstance(spec.default, bool)
                limits = f"[{int(spec.low)}, {int(spec.high)}]" if exact else f"[{spec.low:g}, {spec.high:g}]"
            else:
                limits = ""
            change = {AT_MOST_START: "lowered only", AT_LEAST_START: "raised only"}.get(
                spec.envelope, "yes" if spec.runtime else "read-only")
            default = spec.default if not isinstance(spec.default, str) else (f"`{spec.default}`" if spec.default
                                                                             else '""')
            description = spec.description.replace("|", "\\|")
            rows.append(f"| `{spec.name}` | {default} | {limits} | {change} | {description} |")
        return "\n".join(rows) + "\n"
