"""Start, run and stop a node of the stack, keeping the command-line contract of :mod:`suspension_core.cli`.

"""
from __future__ import annotations

from typing import Any, Iterable, Sequence

from suspension_core.cli import UsageError, check_params_files, one_line

# Parameters every rclpy node declares by itself (never "unknown").
_BUILTIN_PARAMETERS = frozenset({"use_sim_time", "start_type_description_service"})


def init_ros(args: Sequence[str] | None = None, **kwargs: Any) -> None:
    """``rclpy.init`` after :func:`check_params_files`; :class:`UsageError` if rcl refuses."""
    import rclpy

    check_params_files(args)
    try:
        rclpy.init(args=args, **kwargs)
    except Exception as exc:  # RCLError and friends: a command line rcl cannot take
        raise UsageError(f"cannot start ROS: {one_line(exc)}") from None


def unknown_parameters(node: Any, also_known: Iterable[str] = ()) -> list[str]:
    """Names given to ``node`` (params file or ``-p``) that it does not declare.

    rclpy ignores them silently, so a typo (``force_limt_n``) would leave the default in
    force; the caller refuses to start instead.
    """
    # rclpy keeps the overrides of the command line and params files in this attribute;
    # there is no public accessor in Jazzy.
    overrides = getattr(node, "_parameter_overrides", {}) or {}
    known = set(_BUILTIN_PARAMETERS) | set(also_known)
    return sorted(name for name in overrides if name not in known and not node.has_parameter(name))


def refuse_unknown_parameters(node: Any, also_known: Iterable[str] = ()) -> None:
    """:class:`UsageError` naming every parameter ``node`` was given but does not declare."""
    unknown = unknown_parameters(node, also_known)
    if unknown:
        plural = "s" if len(unknown) > 1 else ""
        raise UsageError(f"unknown parameter{plural} {', '.join(repr(n) for n in unknown)} for "
                         f"{node.get_name()} (a typo? `--ros-args` lists must match the declared names)")


