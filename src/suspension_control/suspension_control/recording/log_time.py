"""The log time of a recorded message in simulation time (the recorder's ``log_time:=stamp``).

``ros2 bag record --use-sim-time`` logs each message at the node clock, the latest
``/clock`` received. That works for a message without a stamp, but the ``/clock`` of a
step and that step's samples travel on different topics: a recorder that lags its
lockstep plant by some steps (as it may, within the plant's recorder window) logs a
sample at a neighbouring step's time, and the plant publishes ``/clock`` only while
subscribed (one message more per 1 ms step). :class:`StampLogTime` takes the log time
from the message itself, so in a lockstep run it is exactly the simulation time:

- a message whose type starts with a ``std_msgs/Header`` and whose stamp is simulation
  time is logged at its stamp;
- any other message (no header, or a stamp on the wall clock, such as a
  status published by a node without ``use_sim_time`` before the run started) is logged
  at the simulation time reached so far: the latest simulation stamp recorded (in lockstep
  the simulation does not move between its samples, so this is the step in which the
  message came), or, with ``use_sim_time``, the ``/clock`` time if that is later;
- a message that comes before any simulation time is known is held, and logged at the
  first one (``None`` from :meth:`log_time_ns`; :meth:`take_held` gives them back).

A stamp within :data:`WALL_STAMP_WINDOW_NS` of the wall clock at its receipt counts as a
wall-clock stamp: the simulations of this stack start at 0. (A simulator whose clock
starts at the wall-clock time needs ``log_time:=receive`` with ``use_sim_time``.)
Plain Python, no ROS.
"""
from __future__ import annotations

from typing import Any

from .writer import header_stamp_ns

LOG_TIME_SOURCES = ("stamp", "receive")
WALL_STAMP_WINDOW_NS = 86_400 * 1_000_000_000  # one day: simulation stamps are nowhere near the wall clock
MAX_HELD_MESSAGES = 100_000  # held before any simulation time: then written at their receive time


class StampLogTime:
    """Log times in simulation time from the messages' header stamps (module docstring).

    Parameters
    ----------
    max_held : int
        Messages held before the first simulation time at most; past that the graph is taken
        to have no simulation time at all, and every message from then on, the held ones
        too, is logged at its receive time (:attr:`receive_mode`).
    """

    def __init__(self, max_held: int = MAX_HELD_MESSAGES) -> None:
        self.sim_time_ns: int | None = None  # the latest simulation time known
        self._held: list[Any] = []
        self._max_held = int(max_held)
        #: No simulation time came before the hold was full: receive times from then on.
        self.receive_mode = False

    def is_sim_stamp(self, stamp_ns: int | None, receive_ns: int) -> bool:
        """True for a stamp in simulation time: not negative, far from the wall clock."""
        return stamp_ns is not None and stamp_ns >= 0 and abs(receive_ns - stamp_ns) > WALL_STAMP_WINDOW_NS

    def log_time_ns(self, data: bytes | memoryview, header_first: bool, receive_ns: int,
                    clock_ns: int = 0) -> int | None:
        """The log time of a message, or None to hold it until a simulation time is known.

        Parameters
        ----------
        data : bytes
            The CDR message.
        header_first : bool
            Its type starts with a ``std_msgs/Header``.
        receive_ns : int
            Wall-clock receive time [ns since the epoch].
        clock_ns : int
            The ``/clock`` time [ns] when the recorder has ``use_sim_time`` (0: none yet).
        """
        if clock_ns > 0 and (self.sim_time_ns is None or clock_ns > self.sim_time_ns):
            self.sim_time_ns = clock_ns
        stamp = header_stamp_ns(data) if header_first else None
        if self.is_sim_stamp(stamp, receive_ns):
            if self.sim_time_ns is None or stamp > self.sim_time_ns:  # type: ignore[operator]
                self.sim_time_ns = stamp
            return stamp
        if self.sim_time_ns is None and (self.receive_mode or len(self._held) >= self._max_held):
            self.receive_mode = True
            return receive_ns
        return self.sim_time_ns

    def hold(self, item: Any) -> None:
        """Keep a message that :meth:`log_time_ns` could not place yet."""
        self._held.append(item)

    @property
    def held(self) -> int:
        """Messages held."""
        return len(self._held)

    def take_held(self) -> list[Any]:
        """The held messages, in arrival order; none are held afterwards."""
        held, self._held = self._held, []
        return held
