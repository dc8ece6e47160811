"""Node parameters as data: one table per node that declares, validates and documents.

Plain Python, no ROS: the nodes declare their table through
:func:`suspension_ros.parameters.declare_table`.
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any, Optional

#: :attr:`ParameterSpec.envelope` values: how a safety parameter may change at run time.
AT_MOST_START = "at_most_start"
AT_LEAST_START = "at_least_start"


@dataclass(frozen=True)
class ParameterSpec:
    """One node parameter.

    Attributes
    ----------
    name : str
    default : bool, int, float or str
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
