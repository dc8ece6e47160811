"""Sequence numbers and stamps of the measurements: gaps, duplicates, jumps, implausible stamps.

The plant numbers its samples ``k = 0, 1, 2, ...`` (``PlantMeasurement.sequence``, a
``uint64``) and stamps sample k with the simulation time ``k * sample_time``
(docs/interfaces.md). :class:`SequenceMonitor` checks every measurement the controller
receives against the stream seen so far, in modulo-2**64 arithmetic, so that no value
(``2**64 - 1`` included) can make a counter overflow or raise:

- the next number (``last + 1``, also ``2**64 - 1 -> 0``: a wrap-around, counted) is in
  order;
- ``last + 2 .. last + jump_limit``: in order after a gap (the samples in between are
  missing, counted in :attr:`SequenceMonitor.gap_samples`);
- ``last`` again: a duplicate, to be ignored (a second update on the same sample would
  advance the controller state twice);
- anything else (further ahead, or behind): a jump. It is not taken as the new position
  of the stream until the next measurement confirms it (continues it): a lone forged or
  stray number (``2**64 - 1`` among the plant's) is an outlier and leaves the stream as
  it was, while a restarted plant (back to 0) or a stream resumed after the controller
  was stopped (far ahead) is followed from its second sample on. A jump means the
  controller's state no longer follows the plant: the runtime goes to fail-safe
  (``FAULT_INPUT_INTERRUPTED``) and recovers through the bumpless transfer.

``jump_limit`` is ``stale_timeout_s / sample_time_s`` samples: a jump of more plant time
than a stale input is a stale input.

A stamp is implausible when it is negative, malformed (nanoseconds >= 1e9), or not
``sequence * sample_time`` within half a sample (which also catches one far in the future
or going backward with the sequence in order).

Plain Python, no ROS.
"""
from __future__ import annotations

from typing import Optional

SEQUENCE_MODULUS = 1 << 64
_HALF = 1 << 63
#: Largest value of a uint64 counter in ControllerStatus (counters saturate there).
COUNTER_MAX = SEQUENCE_MODULUS - 1

#: :meth:`SequenceMonitor.observe` results.
IN_ORDER = 0     # the next sample
IRREGULAR = 1    # in order, but after a gap, a wrap-around or a confirmed jump
DUPLICATE = 2    # the previous sample again: ignore it
JUMP = 3         # not where the stream is: fail-safe; followed once the next one confirms it


class SequenceMonitor:
    """Checks the measurement stream's sequence numbers and stamps (see the module docstring).

    Parameters
    ----------
    sample_time_s : float
        The plant's sample time (the stamp of sample k is ``k * sample_time_s``).
    jump_limit_samples : int
        Largest step of the sequence still in order (1: no gap allowed), >= 1.

    Attributes
    ----------
    last : int or None
        Sequence number of the stream's latest sample in order (None before the first).
    gap_samples : int
        Samples missing between samples in order (a confirmed jump forward counts its
        gap; an outlier counts none).
    duplicates, backward_jumps, forward_jumps, wraps, implausible_stamps : int
        Counters since start: each measurement counted once, at arrival (a jump when it
        arrives, confirmed or not).
    """

    def __init__(self, sample_time_s: float, jump_limit_samples: int) -> None:
        if not sample_time_s > 0.0:
            raise ValueError(f"sample_time_s must be > 0, got {sample_time_s}")
        self.sample_time_ns = int(round(sample_time_s * 1e9))
        self._stamp_tolerance_ns = self.sample_time_ns // 2
        self.set_jump_limit(jump_limit_samples)
        self.last: Optional[int] = None
        self._candidate: Optional[int] = None
        self.gap_samples = 0
        self.duplicates = 0
        self.backward_jumps = 0
        self.forward_jumps = 0
        self.wraps = 0
        self.implausible_stamps = 0

    def set_jump_limit(self, jump_limit_samples: int) -> None:
        """Change the largest in-order step (a run-time change of ``stale_timeout_s``)."""
        if jump_limit_samples < 1:
            raise ValueError(f"jump_limit_samples must be >= 1, got {jump_limit_samples}")
        self.jump_limit = int(jump_limit_samples)

    def observe(self, sequence: int) -> int:
        """Classify the measurement numbered ``sequence``: IN_ORDER, IRREGULAR, DUPLICATE or JUMP."""
        last = self.last
        if last is None:
            self.last = sequence
            return IN_ORDER
        step = (sequence - last) % SEQUENCE_MODULUS
        if step == 1 and sequence:  # the common case first
            self.last = sequence
            self._candidate = None
            return IN_ORDER
        if 0 < step <= self.jump_limit:
            self._accept(sequence, step)
            self._candidate = None
            return IRREGULAR
        if step == 0:
            self.duplicates += 1
            return DUPLICATE
        candidate = self._candidate
        if candidate is not None:
            from_candidate = (sequence - candidate) % SEQUENCE_MODULUS
            if 0 < from_candidate <= self.jump_limit:  # the jump is confirmed: follow the stream there
                jumped = (candidate - last) % SEQUENCE_MODULUS
                if jumped < _HALF:  # ahead: the samples skipped are missing
                    self.gap_samples = min(COUNTER_MAX, self.gap_samples + jumped - 1)
                self.last = candidate
                self._accept(sequence, from_candidate)
                self._candidate = None
                return IRREGULAR
            if from_candidate == 0:
                self.duplicates += 1
                return DUPLICATE
        if step >= _HALF:
            self.backward_jumps += 1
        else:
            self.forward_jumps += 1
        self._candidate = sequence
        return JUMP

    def _accept(self, sequence: int, step: int) -> None:
        if step > 1:
            self.gap_samples = min(COUNTER_MAX, self.gap_samples + step - 1)
        if sequence < self.last:  # in order modulo 2**64: 2**64 - 1 -> 0
            self.wraps += 1
        self.last = sequence

    def stamp_plausible(self, sequence: int, sec: int, nanosec: int) -> bool:
        """True when the stamp ``sec, nanosec`` is ``sequence * sample_time`` (see the module docstring).

        An implausible one is counted in :attr:`implausible_stamps`.
        """
        if sec >= 0 and 0 <= nanosec < 1_000_000_000 and \
                abs(sec * 1_000_000_000 + nanosec - sequence * self.sample_time_ns) <= self._stamp_tolerance_ns:
            return True
        self.implausible_stamps += 1
        return False


def sequence_advance(sequence: int, previous: Optional[int]) -> int:
    """Samples from ``previous`` to ``sequence`` in modulo-2**64 arithmetic (0 when ``previous`` is None).

    A step backward gives a number of at least 2**63.
    """
    if previous is None:
        return 0
    return (sequence - previous) % SEQUENCE_MODULUS
