"""The rclpy executor the project's nodes spin with.

The EventsExecutor costs about a third of the SingleThreadedExecutor per callback
(measured here: about 10 % against 30 % CPU for a 1 kHz timer), so it is the default. It is only
driven by ``spin_once(timeout)`` loops: its ``spin()`` can miss a shutdown and hang.
"""
from __future__ import annotations

from rclpy.context import Context
from rclpy.executors import Executor, ExternalShutdownException, SingleThreadedExecutor

EXECUTOR_KINDS = ("events", "single")


def make_executor(context: Context, kind: str = "events") -> Executor:
    """An executor of ``kind`` ("events": EventsExecutor, "single": SingleThreadedExecutor)."""
    if kind == "events":
        from rclpy.experimental.events_executor import EventsExecutor

        return EventsExecutor(context=context)
    if kind == "single":
        return SingleThreadedExecutor(context=context)
    raise ValueError(f"executor kind must be one of {', '.join(EXECUTOR_KINDS)}, got {kind!r}")


def spin_until_shutdown(executor: Executor, context: Context, timeout_s: float = 0.1) -> None:
    """Spin ``executor`` until ``context`` shuts down (Ctrl-C, SIGTERM or a node's request).

    ``spin_once`` with a timeout rather than ``spin()``: the EventsExecutor's ``spin()`` can
    miss a shutdown and hang (seen here: 96 % CPU, SIGTERM ignored).
    """
    try:
        while context.ok():
            executor.spin_once(timeout_sec=timeout_s)
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
