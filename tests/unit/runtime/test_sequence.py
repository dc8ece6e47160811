"""Sequence numbers and stamps of the measurement stream: every case classified and counted, no exception."""
import random

import pytest

from suspension_control.runtime.sequence import (COUNTER_MAX, DUPLICATE, IN_ORDER, IRREGULAR, JUMP,
                                                 SEQUENCE_MODULUS, SequenceMonitor, sequence_advance)

TOP = SEQUENCE_MODULUS - 1  # 2**64 - 1


def feed(monitor: SequenceMonitor, sequences) -> list[int]:
    return [monitor.observe(k) for k in sequences]


def test_in_order_stream_is_quiet() -> None:
    monitor = SequenceMonitor(1e-3, 20)
    assert feed(monitor, range(1000)) == [IN_ORDER] * 1000
    assert monitor.last == 999 and monitor.gap_samples == monitor.duplicates == monitor.forward_jumps == 0


def test_gap_within_the_limit_is_in_order_and_counts_the_missing_samples() -> None:
    monitor = SequenceMonitor(1e-3, 20)
    assert feed(monitor, [0, 1, 2, 7, 8, 28]) == [IN_ORDER, IN_ORDER, IN_ORDER, IRREGULAR, IN_ORDER, IRREGULAR]
    assert monitor.gap_samples == 4 + 19 and monitor.forward_jumps == 0


def test_duplicates_are_dropped_and_not_counted_as_missing() -> None:
    monitor = SequenceMonitor(1e-3, 20)
    assert feed(monitor, [0, 1, 1, 1, 2]) == [IN_ORDER, IN_ORDER, DUPLICATE, DUPLICATE, IN_ORDER]
    assert monitor.duplicates == 2 and monitor.gap_samples == 0


def test_a_lone_outlier_leaves_the_stream_and_the_gap_count_alone() -> None:
    """One forged 2**64 - 1 among the plant's numbers (the value that once stopped ControllerStatus for good)."""
    monitor = SequenceMonitor(1e-3, 20)
    assert feed(monitor, [0, 1, 2, TOP, 3, 4]) == [IN_ORDER, IN_ORDER, IN_ORDER, JUMP, IN_ORDER, IN_ORDER]
    # Modulo 2**64, 2**64 - 1 is 3 samples behind 2: a jump backward.
    assert monitor.backward_jumps == 1 and monitor.gap_samples == 0 and monitor.last == 4
    assert feed(monitor, [1_000_000_000, 5]) == [JUMP, IN_ORDER]  # far ahead (a forged number): the same
    assert monitor.forward_jumps == 1 and monitor.gap_samples == 0 and monitor.last == 5


def test_a_restarted_plant_is_followed_from_its_second_sample() -> None:
    monitor = SequenceMonitor(1e-3, 20)
    feed(monitor, range(5000))
    assert feed(monitor, [0, 1, 2]) == [JUMP, IRREGULAR, IN_ORDER]
    assert monitor.last == 2 and monitor.backward_jumps == 1 and monitor.gap_samples == 0


def test_a_confirmed_jump_ahead_counts_its_gap() -> None:
    """E.g. the reader's queue overflowed while the controller was stopped."""
    monitor = SequenceMonitor(1e-3, 20)
    feed(monitor, range(100))
    assert feed(monitor, [3000, 3000, 3001, 3002]) == [JUMP, DUPLICATE, IRREGULAR, IN_ORDER]
    assert monitor.forward_jumps == 1 and monitor.duplicates == 1 and monitor.gap_samples == 3000 - 99 - 1


def test_backward_jumps_and_duplicates_do_not_inflate_the_missing_samples() -> None:
    """Measured as missed periods in lockstep: a step back and forward again is no gap."""
    monitor = SequenceMonitor(1e-3, 20)
    feed(monitor, range(100))
    feed(monitor, [50])
    feed(monitor, range(100, 200))
    feed(monitor, [199, 199, 150, 150])
    feed(monitor, range(200, 300))
    assert monitor.gap_samples == 0 and monitor.backward_jumps == 2 and monitor.duplicates == 3
    assert monitor.last == 299


def test_wrap_around_is_in_order_and_counted() -> None:
    monitor = SequenceMonitor(1e-3, 20)
    assert feed(monitor, [TOP - 2, TOP - 1, TOP, 0, 1]) == [IN_ORDER, IN_ORDER, IN_ORDER, IRREGULAR, IN_ORDER]
    assert monitor.wraps == 1 and monitor.gap_samples == 0
    assert feed(monitor, [TOP]) == [JUMP]  # and back is a backward jump
    assert monitor.backward_jumps == 1


def test_jump_limit_one_makes_any_gap_a_jump() -> None:
    monitor = SequenceMonitor(1e-3, 1)
    assert feed(monitor, [0, 2, 3]) == [IN_ORDER, JUMP, IRREGULAR]
    monitor.set_jump_limit(5)
    assert feed(monitor, [6]) == [IRREGULAR]
    with pytest.raises(ValueError):
        monitor.set_jump_limit(0)


def test_random_numbers_never_raise_nor_overflow_a_counter() -> None:
    rng = random.Random(11)
    monitor = SequenceMonitor(1e-3, 20)
    values = [rng.choice([0, 1, TOP, TOP - 1, rng.getrandbits(64), rng.getrandbits(8)]) for _ in range(20000)]
    kinds = feed(monitor, values)
    assert set(kinds) <= {IN_ORDER, IRREGULAR, DUPLICATE, JUMP}
    for name in ("gap_samples", "duplicates", "backward_jumps", "forward_jumps", "wraps"):
        assert 0 <= getattr(monitor, name) <= COUNTER_MAX, name
    # Many confirmed jumps ahead by ~2**63 each: the gap count saturates, it does not wrap.
    monitor = SequenceMonitor(1e-3, 20)
    for k in range(8):
        base = (k * (1 << 62)) % SEQUENCE_MODULUS
        feed(monitor, [base, base + 1])
    assert 0 < monitor.gap_samples <= COUNTER_MAX


@pytest.mark.parametrize("sequence, sec, nanosec, plausible", [
    (0, 0, 0, True),
    (1234, 1, 234_000_000, True),
    (1234, 1, 234_400_000, True),          # within half a sample
    (1234, 1, 234_600_000, False),         # more than half a sample off
    (5, -1, 999_000_000, False),           # negative
    (5, 0, 1_000_000_000, False),          # malformed nanoseconds
    (5, 2_000_000_000, 0, False),          # far in the future
    (TOP, 0, 5_000_000, False),            # the stamp of sample 5 on a forged number
])
def test_stamp_is_sequence_times_the_sample_time(sequence: int, sec: int, nanosec: int, plausible: bool) -> None:
    monitor = SequenceMonitor(1e-3, 20)
    assert monitor.stamp_plausible(sequence, sec, nanosec) is plausible
    assert monitor.implausible_stamps == (0 if plausible else 1)


def test_a_stamp_going_backward_with_the_sequence_in_order_is_implausible() -> None:
    monitor = SequenceMonitor(1e-3, 20)
    assert monitor.stamp_plausible(10, 0, 10_000_000)
    assert not monitor.stamp_plausible(11, 0, 9_000_000)


def test_sequence_advance() -> None:
    assert sequence_advance(5, None) == 0
    assert sequence_advance(7, 5) == 2
    assert sequence_advance(0, TOP) == 1
    assert sequence_advance(4, 5) >= 1 << 63
