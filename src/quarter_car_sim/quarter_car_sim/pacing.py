"""The plant's pacing protocol, lockstep and real time, as plain Python behind small ports.

The plant node (:mod:`quarter_car_sim.nodes.plant_node`) only adapts this module to ROS:
it hands a :class:`Pacer` the simulated corner (:class:`Corner`: actuator and backend),
its :class:`Ports` (publish a measurement, wait for and take a command, wait for and
take the recorder's progress, serve the parameter services, log) and a :class:`Clock`.
Everything the protocol decides is here, and is unit-tested with fake ports and a fake
clock (``tests/unit/plant/test_pacing.py``). Topics and the message fields:
``docs/interfaces.md``; behaviour: ``docs/plant.md``.

**Lockstep** (:meth:`Pacer.run_lockstep`): publish measurement k, wait up to
``lockstep_timeout_ns`` for the command answering it (``measurement_sequence == k``),
apply it over the step [k, k + 1] and publish k + 1. No answer in time: a counted
timeout and the fail-safe force for that step (the sample says ``lockstep_timeout``).
Silent for ``controller_loss_timeout_ns`` (timeouts in a row): the controller is lost,
the run ends (:class:`PacingFailure`), or with ``stop_on_controller_loss = False`` it
goes on with the fail-safe force for the inputs lost (at full speed when every input is
lost; in lockstep with the others when some still answer), each back to lockstep as soon
as any answer of its own returns. With ``recorder_window_steps`` > 0 the plant never runs more than that many
steps ahead of what the recorder has written (its progress messages), and the run ends
once all of it is written; a recorder that does not catch up within
``recorder_timeout_ns`` ends the run. The last measurement's answer is waited for (so it
is recorded) but not applied.

**Real time** (:meth:`Pacer.run_realtime`): step k starts at the absolute deadline
``start + k dt`` (late steps counted, never skipped), after taking every command that
came; the latest accepted command is applied while it is younger than
``watchdog_timeout_ns``, else the fail-safe force (a watchdog trip, logged).

In both, a command answering a measurement that was not asked for is ignored and
counted (``unexpected_commands``; in real time also one older than the watchdog, or older
than the last accepted one: ``late_commands``); the actuator rate-limits the force that
returns after a fail-safe (:class:`quarter_car_sim.actuator.Actuator`).

What is stepped has one input per controller: the quarter car's :class:`Corner` one, the
full vehicle's :class:`VehicleCorners` four (one controller per corner). The pacer keeps one
:class:`CommandSlot` per input and calls a step answered when every slot holds the answer
(:meth:`Pacer.answered`); a lockstep timeout gives the fail-safe force to the inputs left
unanswered only, and in real time each input has its own watchdog. A command names its
input by a ``slot`` attribute (0 when it has none). Plain Python, no ROS.
"""
from __future__ import annotations

import math
import time
from dataclasses import dataclass
from typing import Any, Optional, Protocol, Sequence

from quarter_car_sim.actuator import Actuator
from quarter_car_sim.plant import PlantBackend, PlantState

#: Pacing modes.
LOCKSTEP = "lockstep"
REALTIME = "realtime"
#: A hold for the recorder longer than this is logged [ns].
RECORDER_HOLD_WARNING_NS = 1_000_000_000


class PacingFailure(Exception):
    """The run cannot go on (controller lost, recorder stopped or too slow); the message is one line."""


@dataclass
class PacingSettings:
    """What the protocol needs to know (times in integer nanoseconds of the monotonic clock).

    ``lockstep_timeout_ns`` and ``watchdog_timeout_ns`` may be changed during a run (the
    node narrows them on a parameter change); the rest is fixed at start.
    """

    pacing: str
    dt_ns: int
    dt_s: float
    last_sequence: int
    lockstep_timeout_ns: int
    watchdog_timeout_ns: int
    controller_loss_timeout_ns: int
    stop_on_controller_loss: bool = True
    recorder_window_steps: int = 0
    recorder_timeout_ns: int = 10_000_000_000
    late_tolerance_ns: int = 500_000


@dataclass
class Counters:
    """Run statistics, printed in the node's summary line."""

    measurements: int = 0
    steps: int = 0
    timeouts: int = 0
    late_steps: int = 0
    watchdog_trips: int = 0
    accepted_commands: int = 0
    unexpected_commands: int = 0    # answering a measurement that was not asked for: ignored
    late_commands: int = 0          # answering a step already answered or timed out: ignored
    controller_losses: int = 0
    recorder_waits: int = 0         # lockstep: steps held back for the recorder


@dataclass(frozen=True)
class Sample:
    """One measurement to publish: the plant state and what the step before it did.

    Attributes
    ----------
    state : PlantState
        The state at the sample's time.
    applied_force_n : float
        The actuator force over the step that led here (0 at the start).
    failsafe, rejected, saturated : bool
        The actuator's flags for that step (:class:`quarter_car_sim.actuator.ActuatorOutput`).
    lockstep_timeout : bool
        No answer was taken for that step (the fail-safe force was applied).
    power_w : float
        The power the actuator drew over that step [W].
    damper_level : float
        A semi-active damper's setting over that step (NaN for an active actuator).
    """

    state: PlantState
    applied_force_n: float
    failsafe: bool = False
    rejected: bool = False
    saturated: bool = False
    lockstep_timeout: bool = False
    power_w: float = 0.0
    damper_level: float = math.nan


class Corner:
    """One simulated corner: the actuator in front of the backend (one input, :attr:`input_names` ``("",)``).

    Parameters
    ----------
    backend : PlantBackend
        The quarter-car simulation.
    actuator : Actuator
        Bound, lag, fail-safe force and resume ramp of the commanded force.
    """

    def __init__(self, backend: PlantBackend, actuator: Actuator) -> None:
        self.backend = backend
        self.actuator = actuator
        self._state: Optional[PlantState] = None

    #: One input, named "" (the log lines of a one-input plant name none).
    input_names: tuple[str, ...] = ("",)

    def reset(self) -> Sample:
        """Static equilibrium at t = 0."""
        self._state = self.backend.reset()
        return Sample(self._state, 0.0)

    def advance(self, commands_n: Sequence[Optional[float]], lockstep_timeouts: Sequence[bool] = (False,)) -> Sample:
        """One step under ``commands_n[0]`` (None: the fail-safe force), through the actuator."""
        out = self.actuator.apply(commands_n[0], self._state.deflection_rate_m_s)
        self._state = self.backend.step(out.applied_force_n)
        return Sample(self._state, out.applied_force_n, out.failsafe, out.rejected, out.saturated, lockstep_timeouts[0],
                      out.power_w, out.damper_level)


@dataclass(frozen=True)
class VehicleSample:
    """One sample of the full vehicle: its state and, per corner, what :class:`Sample` holds for one.

    Attributes
    ----------
    state : FullVehicleState
        The chassis and the four corners (:class:`quarter_car_sim.models.full_vehicle_backend.FullVehicleState`).
    corners : tuple of Sample
        Per corner (CORNERS order), the corner's state and its actuator's flags.
    """

    state: Any
    corners: tuple[Sample, ...]


class VehicleCorners:
    """The full vehicle: one actuator in front of each corner of a full-vehicle backend.

    Parameters
    ----------
    backend
        A full-vehicle backend (``reset()`` and ``step(forces_n)`` of four forces, giving a
        state whose ``corners`` are the four :class:`~quarter_car_sim.plant.PlantState`).
    actuators : sequence of Actuator
        One per corner, in the backend's corner order.
    input_names : sequence of str
        The corners' names (log lines name the corner whose commands stop or return).
    """

    def __init__(self, backend: Any, actuators: Sequence[Actuator], input_names: Sequence[str]) -> None:
        if len(actuators) != len(input_names):
            raise ValueError(f"{len(actuators)} actuators for {len(input_names)} corners")
        self.backend = backend
        self.actuators = tuple(actuators)
        self.input_names = tuple(input_names)
        self._state: Any = None

    def reset(self) -> VehicleSample:
        """Static equilibrium at t = 0."""
        self._state = self.backend.reset()
        return VehicleSample(self._state, tuple(Sample(corner, 0.0) for corner in self._state.corners))

    def advance(self, commands_n: Sequence[Optional[float]], lockstep_timeouts: Sequence[bool]) -> VehicleSample:
        """One step under the four commands (None: that corner's fail-safe force), through the actuators."""
        outs = [actuator.apply(command, corner.deflection_rate_m_s)
                for actuator, command, corner in zip(self.actuators, commands_n, self._state.corners)]
        self._state = self.backend.step([out.applied_force_n for out in outs])
        return VehicleSample(self._state, tuple(
            Sample(corner, out.applied_force_n, out.failsafe, out.rejected, out.saturated, timeout, out.power_w,
                   out.damper_level)
            for corner, out, timeout in zip(self._state.corners, outs, lockstep_timeouts)))


class Clock(Protocol):
    """Monotonic time and sleeping."""

    def now_ns(self) -> int:
        """Monotonic time [ns]."""
        ...

    def sleep_ns(self, duration_ns: int) -> None:
        """Sleep ``duration_ns`` (> 0)."""
        ...


class MonotonicClock:
    """The machine's monotonic clock."""

    def now_ns(self) -> int:
        return time.monotonic_ns()

    def sleep_ns(self, duration_ns: int) -> None:
        time.sleep(duration_ns * 1e-9)


class Ports(Protocol):
    """What the protocol does outside itself (the node implements it over ROS).

    A command is any object with ``measurement_sequence`` (int) and ``force_n`` (float)
    (a ``suspension_msgs/ForceCommand``), and ``slot`` (int) naming its input when the plant
    has several (the full vehicle's corner index); a progress message any object with ``topics``,
    ``messages_written``, ``publishers_matched``, ``bag_path``, ``write_errors`` and
    ``stopped`` (a ``suspension_msgs/RecorderProgress``).
    """

    def publish(self, sequence: int, sample: Any) -> None:
        """Publish measurement ``sequence`` (a :class:`Sample`, or a :class:`VehicleSample`) and the clock."""
        ...

    def wait_for_command(self, timeout_ns: int) -> bool:
        """Block until a command may be taken, ``timeout_ns`` passed or shutdown; True if one may."""
        ...

    def take_command(self) -> Any:
        """The next command received, or None (never blocks)."""
        ...

    def wait_for_progress(self, timeout_ns: int) -> bool:
        """Block until a progress message may be taken, ``timeout_ns`` passed or shutdown; True if one may."""
        ...

    def take_progress(self) -> Any:
        """The next recorder progress message received, or None (never blocks)."""
        ...

    def serve(self, step: int) -> None:
        """Between steps: anything else the node serves (parameter services, graph checks)."""
        ...

    def ok(self) -> bool:
        """False once the process is shutting down (Ctrl-C, SIGTERM)."""
        ...

    def log(self, level: str, text: str) -> None:
        """Log ``text`` at ``level`` (``info``, ``warning`` or ``error``)."""
        ...


@dataclass
class CommandSlot:
    """The latest accepted command of one controller: its sequence, force and arrival time; and how many."""

    sequence: int = -1
    force_n: float = 0.0
    received_ns: int = 0
    accepted: int = 0
    late: int = 0      # answers to steps already answered or timed out

    @property
    def heard(self) -> int:
        """Answers of this controller so far, accepted or late: it is alive while this grows."""
        return self.accepted + self.late


class RecorderTracker:
    """What the recorder has written of the measurement and command topics (its progress messages).

    Parameters
    ----------
    measurement_topics : str or sequence of str
        The topics the plant publishes once per sample (the full vehicle's: the four corners'
        measurements and the chassis state).
    command_topics : str or sequence of str
        The command topic of each input, in slot order.

    The recorder must record all of them for the plant to wait for it.
    """

    def __init__(self, measurement_topics: str | Sequence[str], command_topics: str | Sequence[str]) -> None:
        self.measurement_topics = (measurement_topics,) if isinstance(measurement_topics, str) else tuple(
            measurement_topics)
        self.command_topics = (command_topics,) if isinstance(command_topics, str) else tuple(command_topics)
        self.topics = self.measurement_topics + self.command_topics
        self.written = dict.fromkeys(self.topics, -1)   # -1: not heard yet
        self.matched = False     # its subscriptions have matched our publishers and the controllers'
        self.problem = ""

    @property
    def measurements(self) -> int:
        """Measurements written (the fewest of the measurement topics); -1 before the first progress."""
        return min(self.written[topic] for topic in self.measurement_topics)

    @property
    def commands(self) -> int:
        """Commands written (the fewest of the command topics); -1 before the first progress."""
        return min(self.written[topic] for topic in self.command_topics)

    @property
    def seen(self) -> bool:
        """A progress message has come."""
        return self.measurements >= 0

    def update(self, progress: Any) -> None:
        """Take one progress message."""
        written = dict(zip(progress.topics, progress.messages_written))
        matched = dict(zip(progress.topics, progress.publishers_matched))
        self.matched = all(matched.get(topic, 0) >= 1 for topic in self.topics)
        for topic in self.topics:
            if topic not in written:
                self.problem = (f"the recorder ({progress.bag_path}) does not record {topic}: "
                                "recorder_window_steps needs the measurement and command topics")
                return
            self.written[topic] = max(self.written[topic], int(written[topic]))
        if progress.write_errors or progress.stopped:
            self.problem = (f"the recorder stopped writing {progress.bag_path}" if progress.stopped else
                            f"the recorder failed to write {progress.write_errors} messages to {progress.bag_path}")

    def lag(self, counters: Counters, commands: Sequence[CommandSlot]) -> int:
        """Messages sent (measurements; each input's accepted commands) and not yet written."""
        lag = counters.measurements - self.measurements
        for slot, topic in zip(commands, self.command_topics):
            lag = max(lag, slot.accepted - self.written[topic])
        return lag


class Pacer:
    """Runs a corner to the end under the lockstep or real-time protocol (see the module docstring).

    Parameters
    ----------
    settings : PacingSettings
        Timeouts, pacing, the last sequence.
    corner : Corner or VehicleCorners
        What is stepped: one input per controller (its ``input_names``).
    ports : Ports
        Measurements out, commands and recorder progress in.
    clock : Clock
        Monotonic time and sleeping.
    recorder : RecorderTracker, optional
        Needed when ``settings.recorder_window_steps`` > 0.

    Attributes
    ----------
    counters : Counters
        The run's statistics.
    published_sequence : int
        The newest measurement published (-1 before the first): the one whose answer is awaited.
    commands : list of CommandSlot
        Per input, the latest accepted command.
    """

    def __init__(self, settings: PacingSettings, corner: Corner | VehicleCorners, ports: Ports, clock: Clock,
                 recorder: Optional[RecorderTracker] = None) -> None:
        if settings.pacing not in (LOCKSTEP, REALTIME):
            raise ValueError(f"pacing must be {LOCKSTEP} or {REALTIME}, got {settings.pacing!r}")
        if settings.recorder_window_steps and recorder is None:
            raise ValueError("recorder_window_steps > 0 needs a RecorderTracker")
        self.settings = settings
        self.corner = corner
        self.ports = ports
        self.clock = clock
        self.recorder = recorder
        self.counters = Counters()
        self.published_sequence = -1
        self.commands = [CommandSlot() for _ in corner.input_names]
        if recorder is not None and len(recorder.command_topics) != len(self.commands):
            raise ValueError(f"{len(recorder.command_topics)} command topics for {len(self.commands)} inputs")

    @property
    def command(self) -> CommandSlot:
        """The latest accepted command of the first input (the quarter car's only one)."""
        return self.commands[0]

    # -- commands --------------------------------------------------------------------------

    def accept(self, command: Any) -> None:
        """Take one received command: accept it as the answer, or count it as late or unexpected."""
        sequence = command.measurement_sequence
        published = self.published_sequence
        index = getattr(command, "slot", 0)
        if not 0 <= index < len(self.commands):
            self.counters.unexpected_commands += 1
            return
        slot = self.commands[index]
        if self.settings.pacing == LOCKSTEP:
            accepted, late = sequence == published, sequence < published
        else:
            # Real time: an answer to a recent measurement (no older than the watchdog: one
            # computed from older data is no fresher than none), never one not yet sent.
            oldest = published - self.settings.watchdog_timeout_ns // self.settings.dt_ns
            accepted = max(slot.sequence, oldest) <= sequence <= published
            late = sequence < published and not accepted
        if not accepted:
            if late:
                self.counters.late_commands += 1
                slot.late += 1
            else:
                self.counters.unexpected_commands += 1
            return
        self.counters.accepted_commands += 1
        slot.accepted += 1
        slot.sequence = sequence
        slot.force_n = command.force_n
        slot.received_ns = self.clock.now_ns()

    def answered(self, sequence: int, inputs: Optional[Sequence[int]] = None) -> bool:
        """The answers of every input (or of ``inputs``, indices) to measurement ``sequence`` have been accepted."""
        commands = self.commands
        for slot in (commands if inputs is None else [commands[i] for i in inputs]):
            if slot.sequence != sequence:
                return False
        return True

    def _named(self, inputs: Sequence[int]) -> str:
        """With several inputs, `` from`` and their names (for the log); "" with one."""
        if len(self.commands) == 1:
            return ""
        return f" from {', '.join(self.corner.input_names[i] for i in inputs)}"

    def _take_commands(self, until_ns: int) -> bool:
        """Wait for commands until ``until_ns``, taking each; False on shutdown.

        Returns as soon as one command was taken (the caller decides whether to go on), or
        at ``until_ns``.
        """
        ports, clock = self.ports, self.clock
        while True:
            remaining = until_ns - clock.now_ns()
            ready = ports.wait_for_command(max(remaining, 0))
            if not ports.ok():
                return False
            if ready:
                # One message per call: the answer is normally the only one waiting, and a
                # second take just to find the queue empty costs as much as the first.
                command = ports.take_command()
                if command is not None:
                    self.accept(command)
                    return True
            if remaining <= 0:
                return True

    def _drain_commands(self) -> None:
        """Take every command waiting, without waiting."""
        take = self.ports.take_command
        while True:
            command = take()
            if command is None:
                return
            self.accept(command)

    def _await_answer(self, sequence: int, inputs: Optional[Sequence[int]] = None) -> Optional[bool]:
        """Wait up to ``lockstep_timeout_ns`` for the answers to ``sequence`` (of ``inputs``, default all);
        None on shutdown."""
        deadline = self.clock.now_ns() + self.settings.lockstep_timeout_ns
        while not self.answered(sequence, inputs):
            if not self._take_commands(deadline):
                return None
            if self.clock.now_ns() >= deadline:
                break
        return self.answered(sequence, inputs)

    # -- the recorder ------------------------------------------------------------------------

    def take_progress(self, until_ns: Optional[int]) -> None:
        """Take the recorder's progress messages; wait for one until ``until_ns`` if given."""
        ports, recorder = self.ports, self.recorder
        while True:
            progress = ports.take_progress()
            if progress is not None:
                recorder.update(progress)
                continue
            if until_ns is None:
                return
            remaining = until_ns - self.clock.now_ns()
            if remaining <= 0:
                return
            ready = ports.wait_for_progress(remaining)
            if not ports.ok():
                return
            until_ns = None if ready else until_ns

    def _hold_for_recorder(self, window: int) -> None:
        """Lockstep: wait while the recorder is more than ``window`` behind; PacingFailure if it stays so."""
        recorder, counters, commands = self.recorder, self.counters, self.commands
        if recorder.lag(counters, commands) <= window:
            return
        self.take_progress(None)
        if recorder.lag(counters, commands) > window:
            counters.recorder_waits += 1
            start_ns = self.clock.now_ns()
            deadline = start_ns + self.settings.recorder_timeout_ns
            told = False
            while recorder.lag(counters, commands) > window and not recorder.problem:
                now_ns = self.clock.now_ns()
                if not told and now_ns - start_ns > RECORDER_HOLD_WARNING_NS:
                    self.ports.log("warning", f"waiting for the recorder: {recorder.lag(counters, commands)} "
                                              "messages behind "
                                              f"at step {self.published_sequence}")
                    told = True
                if now_ns >= deadline:
                    raise PacingFailure(f"the recorder is {recorder.lag(counters, commands)} messages behind and "
                                        "has not "
                                        f"caught up within recorder_timeout_s = "
                                        f"{self.settings.recorder_timeout_ns / 1e9:g} s")
                self.take_progress(min(deadline, start_ns + RECORDER_HOLD_WARNING_NS) if not told else deadline)
                if not self.ports.ok():
                    return
        if recorder.problem:
            raise PacingFailure(recorder.problem)

    # -- stepping ----------------------------------------------------------------------------

    def _publish(self, sequence: int, sample: Any) -> None:
        self.ports.publish(sequence, sample)
        self.published_sequence = sequence
        self.counters.measurements += 1

    def _advance(self, commands_n: Sequence[Optional[float]], lockstep_timeouts: Sequence[bool]) -> Any:
        sample = self.corner.advance(commands_n, lockstep_timeouts)
        self.counters.steps += 1
        return sample

    def run(self) -> bool:
        """Run to the end with the configured pacing; False if interrupted, PacingFailure if it cannot go on."""
        return self.run_lockstep() if self.settings.pacing == LOCKSTEP else self.run_realtime()

    def run_lockstep(self) -> bool:
        """Run to the end in lockstep; False if interrupted, PacingFailure if the run cannot go on."""
        s, c, clock, log = self.settings, self.counters, self.clock, self.ports.log
        self._publish(0, self.corner.reset())
        everyone = range(len(self.commands))
        # Inputs whose controller was lost (on_controller_loss = failsafe): not waited for, their
        # corners in fail-safe, until they answer again; the answers heard from each when lost.
        lost: list[int] = []
        heard_when_lost: dict[int, int] = {}
        no_timeouts = [False] * len(self.commands)
        silent_since_ns = None
        silent_since_step = 0
        for k in range(s.last_sequence + 1):
            waited = [i for i in everyone if i not in heard_when_lost] if lost else None
            if waited == []:  # every controller lost: full speed, take what came, wait for nothing
                self._drain_commands()
            else:
                started_ns = clock.now_ns()
                got = self._await_answer(k, waited)
                if got is None:
                    return False
                if got:
                    silent_since_ns = None
                else:
                    c.timeouts += 1
                    if silent_since_ns is None:
                        silent_since_ns, silent_since_step = started_ns, k
                    silent_ns = clock.now_ns() - silent_since_ns
                    if silent_ns >= s.controller_loss_timeout_ns:
                        c.controller_losses += 1
                        silent = [i for i in (everyone if waited is None else waited)
                                  if self.commands[i].sequence != k]
                        message = (f"controller lost: no answer for {silent_ns / 1e9:.2f} s, since step "
                                   f"{silent_since_step} (t = {silent_since_step * s.dt_s:.3f} s)"
                                   + self._named(silent))
                        if s.stop_on_controller_loss:
                            raise PacingFailure(message + "; on_controller_loss = stop: the run ends")
                        log("error", message + "; on_controller_loss = failsafe: going on with the "
                                               "fail-safe force" + (" at full speed" if len(silent) == len(
                                                   self.commands) else " there, in lockstep with the others"))
                        for i in silent:
                            heard_when_lost[i] = self.commands[i].heard
                        lost = sorted(heard_when_lost)
                        silent_since_ns = None
                if lost:
                    self._drain_commands()
            if lost:
                # Any answer, even to an old step, means a controller is back (e.g. resumed and
                # working through its queue): wait for its answers again.
                back = [i for i in lost if self.commands[i].heard > heard_when_lost[i]]
                if back:
                    for i in back:
                        del heard_when_lost[i]
                    lost = sorted(heard_when_lost)
                    silent_since_ns = None
                    log("warning", f"answers are back{self._named(back)} at step {k} (t = {k * s.dt_s:.3f} s): "
                                   "lockstep again, the force rate-limited from the fail-safe")
            answered = self.answered(k)
            if k == s.last_sequence:
                break  # the last answer is waited for (so it is recorded) but not applied
            if answered:
                sample = self._advance([slot.force_n for slot in self.commands], no_timeouts)
            else:  # the inputs that answered get their command, the others the fail-safe force
                has = [slot.sequence == k for slot in self.commands]
                sample = self._advance([slot.force_n if ok else None for slot, ok in zip(self.commands, has)],
                                       [not ok for ok in has])
            if s.recorder_window_steps:
                self._hold_for_recorder(s.recorder_window_steps)
                if not self.ports.ok():  # shut down while held: nothing more goes out
                    return False
            self._publish(k + 1, sample)
            self.ports.serve(k)
        if s.recorder_window_steps:  # the run is over once all of it is in the bag
            self._hold_for_recorder(0)
            return self.ports.ok()
        return True

    def run_realtime(self) -> bool:
        """Run to the end paced to the monotonic clock; False if interrupted."""
        s, c, clock, ports = self.settings, self.counters, self.clock, self.ports
        slots, names = self.commands, self.corner.input_names
        self._publish(0, self.corner.reset())
        start_ns = clock.now_ns()  # after the first publication, which is slow (first send)
        fresh_before = [True] * len(slots)
        no_timeouts = [False] * len(slots)
        for k in range(1, s.last_sequence + 1):
            deadline = start_ns + k * s.dt_ns
            # Sleep to the deadline, then take what came: one wake-up per step (cheaper and
            # as precise as a bare sleep loop); arrival times are known to within a step.
            remaining = deadline - clock.now_ns()
            if remaining > 0:
                clock.sleep_ns(remaining)
            if not ports.ok():
                return False
            self._drain_commands()
            now = clock.now_ns()
            if now - deadline > s.late_tolerance_ns:
                c.late_steps += 1
            forces = []
            for i, slot in enumerate(slots):  # each input has its own watchdog
                fresh = slot.sequence >= 0 and now - slot.received_ns <= s.watchdog_timeout_ns
                if fresh != fresh_before[i]:
                    self._log_freshness(names[i], fresh, slot, k)
                    fresh_before[i] = fresh
                forces.append(slot.force_n if fresh else None)
            sample = self._advance(forces, no_timeouts)
            self._publish(k, sample)
            ports.serve(k)
        return True

    def _log_freshness(self, name: str, fresh: bool, slot: CommandSlot, k: int) -> None:
        """Real time: the commands of input ``name`` started or stopped coming (a watchdog trip)."""
        s, ports = self.settings, self.ports
        who = f"{name}: " if name else ""
        if fresh:
            ports.log("info", f"{who}commands arriving at t = {k * s.dt_s:.3f} s: strategy force applied")
        elif slot.sequence >= 0:
            self.counters.watchdog_trips += 1
            ports.log("warning", f"{who}no command for {s.watchdog_timeout_ns / 1e9:g} s at t = "
                                 f"{k * s.dt_s:.3f} s: fail-safe force applied")
        else:
            ports.log("info", f"{who}no command yet: fail-safe force applied until the first one")
