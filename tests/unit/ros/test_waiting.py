"""SubscriptionWaiter on real rclpy subscriptions: the wait, the decoded takes, the answering loop.

Publisher and subscriptions are two nodes of one context (real DDS, one process).
"""
from __future__ import annotations

import threading
import time

import pytest

pytestmark = pytest.mark.ros
msgs = pytest.importorskip("suspension_msgs.msg")

from suspension_ros.qos import SAMPLE_QOS  # noqa: E402
from suspension_ros.waiting import SubscriptionWaiter  # noqa: E402
from suspension_ros.wire import Unpacker  # noqa: E402

TOPICS = ("/test_waiting/a", "/test_waiting/b")
_UNPACK = Unpacker(msgs.ForceCommand, last_field="force_n")
_SEQUENCE = _UNPACK.items.index("measurement_sequence")


@pytest.fixture
def graph(rclpy_context):
    """A node publishing ForceCommand on both topics, and a helper node subscribing raw (spun by nobody)."""
    import rclpy

    talker = rclpy.create_node("test_waiting_talker", context=rclpy_context)
    reader = rclpy.create_node("test_waiting_reader", context=rclpy_context)
    pubs = [talker.create_publisher(msgs.ForceCommand, topic, SAMPLE_QOS) for topic in TOPICS]
    subs = [reader.create_subscription(msgs.ForceCommand, topic, lambda _msg: None, SAMPLE_QOS, raw=True)
            for topic in TOPICS]
    deadline = time.monotonic() + 10.0
    while not all(p.get_subscription_count() >= 1 and s.get_publisher_count() >= 1 for p, s in zip(pubs, subs)):
        assert time.monotonic() < deadline, "publisher and subscriptions never matched"
        time.sleep(0.01)
    yield reader, pubs, subs
    talker.destroy_node()
    reader.destroy_node()


def _publish(pub, sequence: int) -> None:
    pub.publish(msgs.ForceCommand(measurement_sequence=sequence, force_n=float(sequence)))


def _sequence(data: bytes) -> int:
    return _UNPACK(data)[_SEQUENCE]


def _wait_take(waiter: SubscriptionWaiter, timeout_s: float = 5.0):
    deadline = time.monotonic() + timeout_s
    while time.monotonic() < deadline:
        if waiter.wait(100_000_000):
            taken = waiter.take()
            if taken is not None:
                return taken
    raise AssertionError("nothing came")


def test_the_wait_times_out_then_wakes_on_a_message_and_takes_it_decoded(graph) -> None:
    reader, pubs, subs = graph
    waiter = SubscriptionWaiter(reader, subs[0], decode=_sequence)
    start = time.monotonic()
    assert not waiter.wait(50_000_000) and time.monotonic() - start >= 0.04
    assert waiter.take() is None
    _publish(pubs[0], 7)
    assert _wait_take(waiter) == 7
    assert waiter.take() is None


def test_several_subscriptions_are_taken_in_turn_each_with_its_decode(graph) -> None:
    reader, pubs, subs = graph
    waiter = SubscriptionWaiter(reader, subs, decode=[lambda d: ("a", _sequence(d)), lambda d: ("b", _sequence(d))])
    for k in range(3):
        _publish(pubs[0], k)
        _publish(pubs[1], 10 + k)
    taken = [_wait_take(waiter) for _ in range(6)]
    assert sorted(taken) == [("a", 0), ("a", 1), ("a", 2), ("b", 10), ("b", 11), ("b", 12)]
    # In turn: neither subscription's backlog is drained before the other is taken from.
    assert taken[:2] in ([("a", 0), ("b", 10)], [("b", 10), ("a", 0)]), taken
    assert [t for t in taken if t[0] == "a"] == [("a", 0), ("a", 1), ("a", 2)]  # each in order


def test_serve_answers_every_message_and_ends_on_stop_within_the_poll(graph) -> None:
    reader, pubs, subs = graph
    waiter = SubscriptionWaiter(reader, subs, decode=_sequence)
    answered: list[int] = []
    waits = []
    cond = threading.Condition()

    def answer(sequence: int) -> None:
        with cond:
            answered.append(sequence)
            cond.notify_all()

    stop = threading.Event()
    thread = threading.Thread(target=waiter.serve, args=(answer, stop, 20_000_000),
                              kwargs={"after_wait": lambda: waits.append(1)}, daemon=True)
    thread.start()
    for k in range(50):
        _publish(pubs[k % 2], k)
    with cond:
        assert cond.wait_for(lambda: len(answered) == 50, 5.0), answered
    assert sorted(answered) == list(range(50))
    assert waits  # called after the waits
    stop.set()
    thread.join(1.0)
    assert not thread.is_alive()


def test_serve_reports_an_exception_of_the_answer_in_one_line(graph) -> None:
    reader, pubs, subs = graph
    reports: list[str] = []

    def answer(_sequence: int) -> None:
        raise ValueError("bad sample")

    thread = threading.Thread(target=SubscriptionWaiter(reader, subs[0], decode=_sequence).serve,
                              args=(answer, threading.Event(), 20_000_000), kwargs={"report": reports.append})
    thread.start()
    _publish(pubs[0], 1)
    thread.join(5.0)
    assert not thread.is_alive() and reports == ["answering stopped: ValueError('bad sample')"]


def test_a_waiter_with_an_interrupt_keeps_it_alive(graph) -> None:
    import gc

    from rclpy.signals import SignalHandlerGuardCondition

    reader, pubs, subs = graph
    waiter = SubscriptionWaiter(reader, subs[0], SignalHandlerGuardCondition(reader.context), _sequence)
    gc.collect()  # the guard condition is referenced by the waiter only
    assert not waiter.wait(10_000_000)
    _publish(pubs[0], 3)
    assert _wait_take(waiter) == 3
