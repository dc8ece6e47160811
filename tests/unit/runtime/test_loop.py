"""The real-time loop: absolute deadlines, every missed period counted, statistics."""
import math
import time

import pytest

from suspension_control.runtime.loop import PeriodicLoop, WindowStatistics, summarize


def test_missed_periods_are_counted_not_caught_up() -> None:
    calls = []

    def body() -> None:
        calls.append(time.monotonic())
        if len(calls) == 50:
            time.sleep(0.0105)  # started in period 49, ends in period 59

    stats = WindowStatistics(keep_all=True)
    loop = PeriodicLoop(1e-3, body, stats)
    loop.run(duration_s=0.2)
    # Periods 50..58 had no update: 9 missed (the machine may add a few of its own).
    assert loop.missed_periods >= 9
    assert loop.updates + loop.missed_periods in range(199, 202)
    # No burst after the stall: the next update came in the next period, then 1 ms apart.
    gap_after = calls[50] - calls[49]
    assert gap_after > 0.010
    assert max(stats.all_compute_s) > 0.010


def test_body_exceptions_are_counted_and_the_loop_goes_on() -> None:
    count = {"n": 0}

    def body() -> None:
        count["n"] += 1
        if count["n"] == 20:
            loop.stop()
        raise RuntimeError("boom")

    loop = PeriodicLoop(1e-3, body)
    loop.run(duration_s=30.0)
    assert loop.body_errors == count["n"] == 20 and isinstance(loop.last_error, RuntimeError)


def test_thread_start_stop() -> None:
    loop = PeriodicLoop(1e-3, lambda: None)
    loop.start()
    deadline = time.monotonic() + 10.0
    while loop.updates <= 50 and time.monotonic() < deadline:
        time.sleep(0.01)
    loop.stop()
    updates = loop.updates
    time.sleep(0.02)
    assert updates > 50 and loop.updates == updates


def test_window_statistics_take_and_reset() -> None:
    stats = WindowStatistics()
    stats.record(math.nan, 1e-5)
    for k in range(100):
        stats.record(1e-3 + k * 1e-6, 2e-5)
    (p_mean, p_p99, p_max), (c_mean, c_p99, c_max) = stats.take()
    assert p_max == pytest.approx(1.099e-3) and p_p99 == pytest.approx(1.098e-3)
    assert c_mean == pytest.approx((1e-5 + 100 * 2e-5) / 101)
    assert all(math.isnan(v) for v in stats.take()[0])
    assert summarize([3.0]) == (3.0, 3.0, 3.0)
