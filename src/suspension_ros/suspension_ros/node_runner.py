"""Start, run and stop a node of the stack, keeping the command-line contract of :mod:`suspension_core.cli`.

:func:`run_node` is the ``main`` of every node: ``rclpy.init`` (a bad ``--params-file``
refused in one line), the node built (a bad parameter or file: exit 2), spun or run until
done, Ctrl-C or SIGTERM (exit 0), a failure of its job (:class:`NodeFailure`: exit 1), and
always a clean shutdown (the node's ``stop()`` if it has one, executor, node, context).

Examples
--------
A node file ends with::

    def main(args: list[str] | None = None) -> int:
        return run_node("talker", Talker, args)
"""
from __future__ import annotations

import sys
from typing import Any, Callable, Iterable, Mapping, Optional, Sequence

from suspension_core.cli import EXIT_FAILURE, EXIT_OK, EXIT_USAGE, UsageError, check_params_files, one_line, print_error
from suspension_core.errors import ConfigError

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


class NodeFailure(Exception):
    """The node's job failed after it started (exit code 1); the message is one line."""


def run_node(program: str, make_node: Callable[[], Any], args: Optional[Sequence[str]] = None, *,
             run: Optional[Callable[[Any], int]] = None, executor_kind: str = "events",
             init_options: Optional[Mapping[str, Any]] = None) -> int:
    """Run one node of the stack from start to clean shutdown; the exit code of the contract.

    Parameters
    ----------
    program : str
        The name in the one-line errors (``<program>: error: ...``).
    make_node : callable
        Builds the node (after ``rclpy.init``). :class:`~suspension_core.cli.UsageError`,
        :class:`~suspension_core.errors.ConfigError` or rclpy's ``ParameterException``
        from it: "refusing to start", exit 2; :class:`NodeFailure` or any other exception:
        exit 1, in one line.
    args : sequence of str, optional
        The command line (``sys.argv`` when None).
    run : callable, optional
        ``run(node) -> exit code`` for a node that drives its own loop (the plant); by
        default the node is spun on an executor of ``executor_kind`` until shutdown.
    executor_kind : {"events", "single"}
        The executor of the default spin (:func:`suspension_ros.executors.make_executor`).
    init_options : mapping, optional
        More keyword arguments of ``rclpy.init`` (e.g. ``signal_handler_options`` for a
        node that handles Ctrl-C and SIGTERM itself).

    Returns
    -------
    int
        0 done or stopped by Ctrl-C/SIGTERM, 1 failed, 2 refused.
    """
    import rclpy
    from rclpy.exceptions import ParameterException
    from rclpy.executors import ExternalShutdownException

    from suspension_ros.executors import make_executor, spin_until_shutdown

    try:
        init_ros(args, **(init_options or {}))
    except UsageError as exc:
        print_error(program, exc)
        return EXIT_USAGE
    node = None
    executor = None
    code = EXIT_OK
    try:
        try:
            node = make_node()
        except (UsageError, ConfigError, ParameterException) as exc:
            print_error(program, f"refusing to start: {exc}")
            return EXIT_USAGE
        except NodeFailure as exc:
            print_error(program, exc)
            return EXIT_FAILURE
        if run is not None:
            code = run(node)
        else:
            executor = make_executor(node.context, executor_kind)
            executor.add_node(node)
            spin_until_shutdown(executor, node.context)
    except (KeyboardInterrupt, ExternalShutdownException):
        code = EXIT_OK
    except (UsageError, ConfigError) as exc:
        print_error(program, exc)
        code = EXIT_USAGE
    except Exception as exc:  # noqa: BLE001 - one line, not a traceback
        if node is not None and not node.context.ok():
            # Ctrl-C or SIGTERM: rclpy's handler shuts the context down at once, so a publish
            # or take in flight fails (RCLError "context is invalid") before KeyboardInterrupt
            # arrives. That is the stop the user asked for, not a failure of the job.
            code = EXIT_OK
        elif isinstance(exc, NodeFailure):
            print_error(program, exc)
            code = EXIT_FAILURE
        else:
            print_error(program, f"{'cannot start' if node is None else 'failed'}: {type(exc).__name__}: {exc}")
            code = EXIT_FAILURE
    finally:
        if node is not None and callable(getattr(node, "stop", None)):
            node.stop()
        if executor is not None:
            executor.shutdown()
        if node is not None:
            node.destroy_node()
        rclpy.try_shutdown()
    sys.stdout.flush()
    return code
