"""Declare a node's :class:`~suspension_core.parameters.ParameterTable` and guard its run-time changes.

The table (plain data, in the core) is the one source: the ROS descriptor of every
parameter (range, read-only flag, choices, run-time envelope) is made from it here, and
the ``set_parameters`` services are answered by :meth:`ParameterTable.check_change`.
"""
from __future__ import annotations

from typing import Any, Callable, Optional

from rcl_interfaces.msg import FloatingPointRange, IntegerRange, ParameterDescriptor, SetParametersResult
from rclpy.node import Node

from suspension_core.cli import one_line
from suspension_core.parameters import ParameterError, ParameterSpec, ParameterTable, runtime_envelope
from suspension_ros.node_runner import refuse_unknown_parameters


def descriptor(spec: ParameterSpec, start_value: Any = None) -> ParameterDescriptor:
    """The ROS descriptor of ``spec``; with ``start_value``, its range narrowed to the run-time envelope."""
    text = spec.description + (f" (one of: {', '.join(spec.choices)})" if spec.choices else "")
    result = ParameterDescriptor(description=text, read_only=not spec.runtime)
    low, high = spec.low, spec.high
    envelope = runtime_envelope(spec, start_value) if start_value is not None else None
    if envelope is not None:
        low, high = envelope
        result.additional_constraints = (f"run-time envelope [{low}, {high}], fixed at start "
                                         f"(the start value {start_value} is the bound)")
    if low is not None and isinstance(spec.default, float):
        result.floating_point_range = [FloatingPointRange(from_value=float(low), to_value=float(high))]
    elif low is not None and isinstance(spec.default, int) and not isinstance(spec.default, bool):
        result.integer_range = [IntegerRange(from_value=int(low), to_value=int(high), step=1)]
    if spec.choices:
        result.additional_constraints = "one of: " + ", ".join(spec.choices)
    return result


def declare_table(node: Node, table: ParameterTable) -> dict[str, Any]:
    """Declare every parameter of ``table`` on ``node`` and return the checked start values.

    Refuses (:class:`~suspension_core.parameters.ParameterError` or
    :class:`~suspension_core.cli.UsageError`, exit code 2) a value of the wrong type or out
    of range, a value not among the choices, and a parameter given to the node that the
    table does not declare (a typo would otherwise leave the default silently in force).
    Safety parameters with a run-time envelope get a descriptor narrowed to it.
    """
    for spec in table:
        try:
            node.declare_parameter(spec.name, spec.default, descriptor(spec))
        except Exception as exc:  # rclpy raises several types for out-of-range or mistyped values
            raise ParameterError(spec.name, one_line(exc), node.get_name()) from None
    refuse_unknown_parameters(node)
    values = table.check({spec.name: node.get_parameter(spec.name).value for spec in table})
    for spec in table:
        if spec.envelope:
            narrowed = descriptor(spec, values[spec.name])
            narrowed.type = node.describe_parameter(spec.name).type
            node.set_descriptor(spec.name, narrowed)
    return values


def guard_changes(node: Node, table: ParameterTable, start_values: dict[str, Any],
                  apply: Optional[Callable[[dict[str, Any]], Optional[str]]] = None) -> None:
    """Answer ``set_parameters`` on ``node`` from ``table``: read-only, envelope, type and range first.

    ``apply(changes)`` then gets the accepted ``{name: value}`` of one request and returns
    None to accept it or the reason to refuse it (one line). Without ``apply`` every change
    that passes the table is accepted.
    """
    def on_set(parameters: list) -> SetParametersResult:
        changes: dict[str, Any] = {}
        for parameter in parameters:
            problem = table.check_change(parameter.name, start_values.get(parameter.name), parameter.value)
            if problem:
                return SetParametersResult(successful=False, reason=problem)
            changes[parameter.name] = parameter.value
        if apply is not None:
            try:
                problem = apply(changes)
            except Exception as exc:  # noqa: BLE001 - a refusal with the reason, never an exception in the service
                problem = one_line(f"{type(exc).__name__}: {exc}")
            if problem:
                return SetParametersResult(successful=False, reason=problem)
        return SetParametersResult(successful=True)

    node.add_on_set_parameters_callback(on_set)
