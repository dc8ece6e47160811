"""Waiting on subscriptions without an executor: the one home of rclpy's private wait set.

Jazzy's rclpy has its wait set only in ``rclpy.impl.implementation_singleton``; every node
that takes its samples itself, off any executor, waits through :class:`SubscriptionWaiter`:
the plant's lockstep waits for the commands and the recorder's progress
(``quarter_car_sim.nodes.plant_graph``), the answering threads of ``controller_node`` and
``modal_skyhook_node`` (``suspension_control.nodes``). Why not an executor: docs/plant.md,
"How commands are received" (``spin_once(timeout)`` of a SingleThreadedExecutor halves the
lockstep throughput; the EventsExecutor's ``spin_once(0)`` costs about 100 us even with
nothing to take).
"""
from __future__ import annotations

import threading
from typing import Any, Callable, Optional, Sequence, Union

from rclpy.impl.implementation_singleton import rclpy_implementation as _rclpy
from rclpy.node import Node
from rclpy.signals import SignalHandlerGuardCondition

Decode = Callable[[Any], Any]


class SubscriptionWaiter:
    """Wait on one subscription (or several) without an executor, and take its messages one by one.

    The wait wakes on a message, the timeout, or, with ``interrupt``, Ctrl-C / SIGTERM. A
    subscription is taken as it was created: a raw one (``raw=True``) gives its serialized
    bytes. No executor may spin the subscriptions' node (it would take the messages first):
    a thread that answers them waits on the subscriptions of a helper node of its own.

    Parameters
    ----------
    node : Node
        A node of the subscriptions' context.
    subscription : rclpy.subscription.Subscription, or a list of them
        The subscription(s) to wait on (the full vehicle's: one per corner).
    interrupt : SignalHandlerGuardCondition, optional
        Wakes the wait on Ctrl-C / SIGTERM (the main thread's waits); a thread that is
        stopped through :meth:`serve`'s ``stop`` needs none.
    decode : callable, or a list of them (one per subscription), optional
        Applied to each message taken: :meth:`take` returns what it gives (which must not be None).
    """

    def __init__(self, node: Node, subscription: Any, interrupt: Optional[SignalHandlerGuardCondition] = None,
                 decode: Union[Decode, Sequence[Optional[Decode]], None] = None) -> None:
        subscriptions = list(subscription) if isinstance(subscription, (list, tuple)) else [subscription]
        decodes = list(decode) if isinstance(decode, (list, tuple)) else [decode] * len(subscriptions)
        if len(decodes) != len(subscriptions):
            raise ValueError(f"{len(subscriptions)} subscriptions, {len(decodes)} decodes")
        self._entries = [(sub.handle, sub.msg_type, sub.raw, d) for sub, d in zip(subscriptions, decodes)]
        self._handles = [sub.handle for sub in subscriptions]
        self._next = 0   # several subscriptions: taken from in turn, so that none starves
        self._interrupt = interrupt  # kept: once collected, its handle is destroyed
        self._interrupt_handle = interrupt.handle if interrupt is not None else None
        self._ok = node.context.ok
        self._wait_set = _rclpy.WaitSet(len(subscriptions), 0 if interrupt is None else 1, 0, 0, 0, 0,
                                        node.context.handle)

    def _block(self, timeout_ns: int) -> Any:
        ws = self._wait_set
        ws.clear_entities()
        for handle in self._handles:
            ws.add_subscription(handle)
        if self._interrupt_handle is not None:
            ws.add_guard_condition(self._interrupt_handle)
        ws.wait(timeout_ns)
        return ws

    def wait(self, timeout_ns: int) -> bool:
        """Block until a message may be taken, ``timeout_ns`` passed or Ctrl-C; True if one may."""
        return bool(self._block(timeout_ns).get_ready_entities("subscription"))

    def take(self) -> Any:
        """The next message (decoded), or None (never blocks)."""
        entries = self._entries
        if len(entries) == 1:
            return self._take(*entries[0])
        n = len(entries)
        for j in range(n):
            i = (self._next + j) % n
            taken = self._take(*entries[i])
            if taken is not None:
                self._next = (i + 1) % n
                return taken
        return None

    def serve(self, answer: Callable[[Any], None], stop: threading.Event, poll_ns: int,
              after_wait: Optional[Callable[[], None]] = None,
              report: Optional[Callable[[str], None]] = None) -> None:
        """An answering thread's loop: hand every message taken to ``answer`` until ``stop`` is set or shutdown.

        Parameters
        ----------
        answer : callable
            Called with each message taken (decoded), in the order taken.
        stop : threading.Event
            Looked at before each message and after each wait: set, the loop ends.
        poll_ns : int
            Longest wait [ns]: how late the loop sees ``stop`` or the context's shutdown at most.
        after_wait : callable, optional
            Called after each wait, once what came has been answered (e.g. to expire what is overdue).
        report : callable, optional
            Given the one line of an exception that ended the loop (other than at shutdown,
            where the wait set may go invalid); None: the exception propagates.
        """
        ok, take, block = self._ok, self.take, self._block
        try:
            while not stop.is_set() and ok():
                block(poll_ns)
                while not stop.is_set():
                    taken = take()
                    if taken is None:
                        break
                    answer(taken)
                if after_wait is not None:
                    after_wait()
        except Exception as exc:  # noqa: BLE001 - at shutdown the wait set may go invalid
            if ok() and not stop.is_set():
                if report is None:
                    raise
                report(f"answering stopped: {exc!r}")

    @staticmethod
    def _take(handle: Any, msg_type: Any, raw: bool, decode: Optional[Decode]) -> Any:
        try:
            info = handle.take_message(msg_type, raw)
        except RuntimeError as exc:
            # Ctrl-C or SIGTERM while pybind11 converts the arguments (a class and a bool, which
            # cannot fail otherwise) surfaces as this RuntimeError instead of KeyboardInterrupt:
            # it is the interrupt, and must stop the node like one (exit 0), not fail it.
            if "Unable to convert call argument" in str(exc):
                raise KeyboardInterrupt from None
            raise
        if info is None:
            return None
        return info[0] if decode is None else decode(info[0])
