"""What every plant node does on the graph: commands in, the waits, the startup and foreign-graph checks, the end.

The quarter car's plant node (:mod:`quarter_car_sim.nodes.plant_node`) and the full
vehicle's (:mod:`quarter_car_sim.nodes.vehicle_plant_node`) are :class:`PlantGraph`
subclasses: each builds what it simulates and publishes its samples; the command
subscriptions and how they are waited on (:class:`suspension_ros.waiting.SubscriptionWaiter`, or
:class:`ExecutorQueue` in a composed graph), the recorder's progress, waiting for the graph
at start, ending the run when another graph publishes on the topics, the parameter
services between steps, the summary line and the exit codes (:func:`run`) are here. The
protocol itself is :mod:`quarter_car_sim.pacing`.
"""
from __future__ import annotations

import math
import time
from collections import deque
from functools import partial
from pathlib import Path
from typing import Any, Callable, NamedTuple

from rclpy.duration import Duration
from rclpy.executors import ExternalShutdownException, SingleThreadedExecutor
from rclpy.node import Node
from rclpy.qos import HistoryPolicy, QoSProfile, ReliabilityPolicy
from rclpy.signals import SignalHandlerGuardCondition
from rosgraph_msgs.msg import Clock

from quarter_car_sim.actuator import ActuatorFile, ForceRequest, load_actuator_file
from quarter_car_sim.pacing import (LOCKSTEP, REALTIME, MonotonicClock, Pacer, PacingFailure, PacingSettings,
                                    RecorderTracker, Sample)
from suspension_core.cli import EXIT_FAILURE, EXIT_OK, print_error
from suspension_core.errors import ConfigError
from suspension_core.parameters import AT_MOST_START, ParameterError, ParameterSpec, ParameterTable
from suspension_core.paths import resolve_path
from suspension_msgs.msg import ForceCommand, PlantMeasurement, RecorderProgress
from suspension_ros.node_runner import NodeFailure
from suspension_ros.parameters import guard_changes
from suspension_ros.qos import PROGRESS_QOS, SAMPLE_QOS
from suspension_ros.waiting import SubscriptionWaiter
from suspension_ros.wire import ENCAPSULATION, Unpacker, message_struct

CLOCK_QOS = QoSProfile(reliability=ReliabilityPolicy.RELIABLE, history=HistoryPolicy.KEEP_LAST, depth=1)
SERVICE_PERIOD_STEPS = 50   # serve parameter services every 50 steps (cheap, yet responsive)
GRAPH_CHECK_PERIOD_STEPS = 20   # look for foreign publishers every 20 steps (two graph queries, ~4 us each)
# A plant that met another graph stays visible this long (at most: it leaves as soon as the
# other has gone), so that the other notices too. Longer than Fast DDS's participant
# announcement period (3 s): a process that missed the first discovery replies under load
# learns of this one at the next announcement.
FOREIGN_LINGER_S = 5.0
STARTUP_SETTLE_S = 0.3      # let discovery finish both ways once the graph is matched

#: The parameters of the protocol, the actuators and the graph, the same in every plant node (in its table).
PACING_PARAMETERS: tuple[ParameterSpec, ...] = (
    ParameterSpec("pacing", LOCKSTEP, "lockstep: deterministic, as fast as the controller; realtime: the wall clock",
                  choices=(LOCKSTEP, REALTIME), runtime=False),
    ParameterSpec("lockstep_timeout_s", 0.5, "Lockstep: wait this long for the answer to a step, then count a "
                  "timeout [s]", 1e-4, 60.0, envelope=AT_MOST_START),
    ParameterSpec("controller_loss_timeout_s", 1.0, "Lockstep: no answer for this long (timeouts in a row) means "
                  "the controller is lost [s]", 1e-3, 600.0, runtime=False),
    ParameterSpec("on_controller_loss", "stop", "Lockstep, controller lost: stop (end the run, exit 1), or "
                  "failsafe (go on at full speed with the fail-safe force, back to lockstep when answers return)",
                  choices=("stop", "failsafe"), runtime=False),
    ParameterSpec("recorder_window_steps", 0, "Lockstep: run at most this many steps ahead of what the recorder has "
                  "written (RecorderProgress; < the 2000-sample queues); 0: no recorder to wait for", 0, 1500,
                  runtime=False),
    ParameterSpec("recorder_progress_topic", "/suspension/recorder_progress",
                  "RecorderProgress topic (recorder_window_steps > 0)", runtime=False),
    ParameterSpec("recorder_timeout_s", 10.0, "Lockstep: end the run (exit 1) if the recorder has not caught up "
                  "after this [s]", 0.1, 3600.0, runtime=False),
    ParameterSpec("watchdog_timeout_s", 0.02, "Realtime: no command within this time gives the fail-safe force [s]",
                  1e-3, 10.0, envelope=AT_MOST_START),
    ParameterSpec("resume_ramp_time_s", 0.1, "After a fail-safe, returning commands may change by "
                  "2 force_bound_n dt / this per step until caught up [s]; 0: no limit", 0.0, 10.0, runtime=False),
    ParameterSpec("command_publishers", 1, "Command publishers expected; a second measurement publisher or more "
                  "command publishers than this ends the run (another graph on the domain)", 1, 100, runtime=False),
    ParameterSpec("late_tolerance_s", 0.0005, "Realtime: a step starting later than its deadline by more than this "
                  "is late [s]", 0.0, 1.0, runtime=False),
    ParameterSpec("wait_for_subscribers", 1, "Matched measurement subscriptions (and a command publisher) to wait "
                  "for; 0: none", 0, 100, runtime=False),
    ParameterSpec("startup_timeout_s", 30.0, "Give up (exit 1) if the subscribers have not appeared after this [s]",
                  0.1, 3600.0, runtime=False),
    ParameterSpec("force_bound_n", 3000.0, "Actuator force bound |F| [N]", 1.0, 1.0e6, runtime=False),
    ParameterSpec("actuator_bandwidth_hz", 0.0, "Actuator first-order lag bandwidth [Hz]; 0: no lag", 0.0, 1.0e4,
                  runtime=False),
    ParameterSpec("actuator_file", "", "Actuator file (actuator: block; e.g. config/vehicle/actuator_active_20hz.yaml, "
                  "actuator_semi_active.yaml): an active actuator's bound, lag and power, or a semi-active damper, "
                  "in place of force_bound_n and actuator_bandwidth_hz; empty: the ideal actuator of those two",
                  runtime=False),
    ParameterSpec("duration_s", 0.0, "Simulated duration [s]; 0: the scenario's", 0.0, 86400.0, runtime=False),
)
CLOCK_TOPIC_PARAMETER = ParameterSpec("clock_topic", "/clock", "Clock topic", runtime=False)


#: Whether the command subscriptions take serialized bytes (decoded by :func:`decode_command`):
#: no ForceCommand, Header and Time objects built per step (bench/README.md, "lockstep.py").
COMMAND_RAW = True
_UNPACK_COMMAND = Unpacker(ForceCommand, last_field="damper_current_a")
_COMMAND_SEQUENCE, _COMMAND_FORCE, _COMMAND_KIND, _COMMAND_DAMPING, _COMMAND_CURRENT = (
    _UNPACK_COMMAND.items.index(name) for name in ("measurement_sequence", "force_n", "damper_command",
                                                   "damping_n_s_m", "damper_current_a"))
_PACK_CLOCK = message_struct(Clock)[0].pack


class Command(NamedTuple):
    """What the pacer needs of a received ForceCommand: the answer, and the input it is for.

    ``force_n`` is a plain float when the command carries no damper command
    (``damper_command`` NONE), else a :class:`quarter_car_sim.actuator.ForceRequest` carrying
    the commanded damping or current: the pacer hands the force on as it is, so the damper
    command reaches the actuator with it.
    """

    measurement_sequence: int
    force_n: float
    slot: int = 0


def _request(force_n: float, damper_command: int, damping_n_s_m: float, damper_current_a: float) -> float:
    """The force, with the damper command when the message has one (the other field NaN: not used)."""
    if damper_command == ForceCommand.DAMPER_COMMAND_DAMPING:
        return ForceRequest(force_n, damping_n_s_m, math.nan)
    if damper_command == ForceCommand.DAMPER_COMMAND_CURRENT:
        return ForceRequest(force_n, math.nan, damper_current_a)
    return force_n   # NONE, and any value this plant does not know: the force request alone


def decode_command(taken: Any, slot: int = 0) -> Any:
    """What the command subscription of input ``slot`` received (serialized bytes, or a ForceCommand),
    as the pacer's ``accept`` takes it."""
    if not isinstance(taken, bytes):
        force_n = _request(taken.force_n, taken.damper_command, taken.damping_n_s_m, taken.damper_current_a)
        if not slot and not isinstance(force_n, ForceRequest):
            return taken   # no damper command: the message as it is
        return Command(taken.measurement_sequence, force_n, slot)
    values = _UNPACK_COMMAND(taken)
    return Command(values[_COMMAND_SEQUENCE], _request(values[_COMMAND_FORCE], values[_COMMAND_KIND],
                                                       values[_COMMAND_DAMPING], values[_COMMAND_CURRENT]), slot)


def actuator_file_parameter(values: dict[str, Any], program: str) -> ActuatorFile | None:
    """The actuator file of parameter ``actuator_file`` (None when empty: the ideal actuator of the parameters).

    ParameterError when ``actuator_bandwidth_hz`` is set too (the file's lag would replace it);
    ConfigError naming the file and field for a bad file.
    """
    if not values["actuator_file"]:
        return None
    if values["actuator_bandwidth_hz"] > 0.0:
        raise ParameterError("actuator_bandwidth_hz", "is replaced by actuator_file: give the lag there "
                             "(bandwidth_hz) and leave this 0", program)
    return load_actuator_file(path_parameter(values, "actuator_file", program))


class RunFailure(NodeFailure):
    """The run cannot go on (controller lost, recorder stopped, a foreign graph); one line, exit code 1."""


class ForeignGraph(RunFailure):
    """Another graph publishes on the plant's topics (the same ROS domain)."""


def path_parameter(values: dict[str, Any], name: str, program: str) -> Path:
    """Resolve a file parameter (cwd, then $SUSPENSION_ROOT); ParameterError naming it if absent."""
    try:
        return resolve_path(values[name], field=name)
    except ConfigError as exc:
        raise ParameterError(name, exc.problem, program) from None


class ExecutorQueue:
    """Composed graph: the messages of one subscription, received by the shared executor's callbacks.

    The counterpart of :class:`suspension_ros.waiting.SubscriptionWaiter` when the plant is one node of a
    one-process graph (``ros2 run suspension_control compose``): the controller and the
    recorder are callbacks of the same executor, so waiting for an answer means spinning
    that executor until the plant's own callback has put the answer here.

    Parameters
    ----------
    executor : rclpy.executors.Executor
        The graph's one executor (it holds this node and the others).
    context : rclpy.context.Context
        Ends the waits on shutdown (Ctrl-C, SIGTERM).
    decode : callable
        What :meth:`take` makes of a received item (as ``SubscriptionWaiter``'s ``decode``).
    """

    def __init__(self, executor: Any, context: Any, decode: Callable[[Any], Any]) -> None:
        self._items: deque = deque()
        self._executor = executor
        self._context = context
        self._decode = decode

    def push(self, item: Any) -> None:
        """The subscription's callback: keep ``item`` for :meth:`take`."""
        self._items.append(item)

    def wait(self, timeout_ns: int) -> bool:
        """Spin the executor until an item has come, ``timeout_ns`` passed or shutdown; True if one may be taken."""
        items, spin_once, ok = self._items, self._executor.spin_once, self._context.ok
        if items:
            return True
        deadline = time.monotonic_ns() + timeout_ns
        while ok():
            remaining = deadline - time.monotonic_ns()
            try:
                spin_once(timeout_sec=max(remaining, 0) * 1e-9)
            except ExternalShutdownException:  # Ctrl-C, SIGTERM: the pacer ends the run as interrupted
                return False
            if items:
                return True
            if remaining <= 0:
                return False
        return False

    def take(self) -> Any:
        """The next item, decoded, or None (never blocks)."""
        return self._decode(self._items.popleft()) if self._items else None


class PlantGraph(Node):
    """What every plant node does on the graph, whatever it simulates: its commands in, waits, checks, the end.

    A subclass (:class:`PlantNode`, the quarter car; the full vehicle's
    :class:`quarter_car_sim.nodes.vehicle_plant_node.VehiclePlantNode`) builds what it simulates,
    creates the publishers of its measurement topics and calls :meth:`_connect` with them,
    its command topics (one per input of the pacer, in slot order) and its pacing settings,
    and implements :meth:`publish`. The rest is here: the command subscriptions and their
    waits (:class:`SubscriptionWaiter`, or :class:`ExecutorQueue` composed), the recorder's
    progress, waiting for the graph at start, ending the run when another graph publishes on
    the topics, the parameter services between steps, the summary line.
    """

    def __init__(self, program: str, executor: Any = None, **kwargs: Any) -> None:
        super().__init__(program, **kwargs)
        self.program = program
        # executor: the one executor of a composed graph (ros2 run suspension_control compose),
        # which this node spins while it waits; None: a process of its own.
        self._graph_executor = executor

    def _check_common(self, p: dict[str, Any], topics: list[str]) -> None:
        """ParameterError for an empty topic among ``topics``, or realtime pacing in a composed graph."""
        if p["recorder_window_steps"] > 0:
            topics = [*topics, "recorder_progress_topic"]
        for topic in topics:
            if not p[topic]:
                raise ParameterError(topic, f"expected a topic name, got {p[topic]!r}", self.program)
        self.pacing = p["pacing"]
        if self._graph_executor is not None and self.pacing != LOCKSTEP:
            raise ParameterError("pacing", "a composed graph runs in lockstep only: give pacing:=lockstep "
                                 "(realtime: run the nodes as processes)", self.program)

    def _timing(self, p: dict[str, Any], sample_time_s: float, scenario_duration_s: float) -> PacingSettings:
        """The sample period, the run's length and the pacing settings, from the parameters."""
        self.dt_s = sample_time_s
        self.dt_ns = int(round(self.dt_s * 1e9))
        duration_s = p["duration_s"] or scenario_duration_s
        self.last_sequence = int(round(duration_s / self.dt_s))
        self.command_publishers = int(p["command_publishers"])
        self.wait_for_subscribers = int(p["wait_for_subscribers"])
        self.startup_timeout_s = float(p["startup_timeout_s"])
        return PacingSettings(
            pacing=self.pacing, dt_ns=self.dt_ns, dt_s=self.dt_s, last_sequence=self.last_sequence,
            lockstep_timeout_ns=int(p["lockstep_timeout_s"] * 1e9),
            watchdog_timeout_ns=int(p["watchdog_timeout_s"] * 1e9),
            controller_loss_timeout_ns=int(p["controller_loss_timeout_s"] * 1e9),
            stop_on_controller_loss=p["on_controller_loss"] == "stop",
            recorder_window_steps=int(p["recorder_window_steps"]) if self.pacing == LOCKSTEP else 0,
            recorder_timeout_ns=int(p["recorder_timeout_s"] * 1e9), late_tolerance_ns=int(p["late_tolerance_s"] * 1e9))

    def _connect(self, p: dict[str, Any], table: ParameterTable, settings: PacingSettings, corner: Any,
                 measurement_pubs: list[Any], command_topics: list[str], waited_pubs: list[Any] | None = None) -> None:
        """Subscribe to the commands, the recorder's progress; build the pacer.

        ``measurement_pubs`` are the publishers of the topics published once per sample (the
        recorder must write them all; one publisher each); ``waited_pubs`` those that must
        have ``wait_for_subscribers`` matched subscriptions before the start (default: all).
        """
        executor = self._graph_executor
        self._measurement_pubs = measurement_pubs
        self._waited_pubs = measurement_pubs if waited_pubs is None else waited_pubs
        self._clock_pub = self.create_publisher(Clock, p["clock_topic"], CLOCK_QOS)
        # Commands are taken by the pacer's waits. In a process of its own the callback serves
        # those the parameter executor happens to take between steps; composed, the graph's
        # executor queues every one for the waits (ExecutorQueue).
        decodes = [decode_command] if len(command_topics) == 1 else [partial(decode_command, slot=i)
                                                                       for i in range(len(command_topics))]
        self._cmd_subs = []
        if executor is not None:
            self._commands = ExecutorQueue(executor, self.context, lambda item: item[0](item[1]))
        for decode, topic in zip(decodes, command_topics):
            if executor is not None:
                def on_command(taken: Any, decode: Callable[[Any], Any] = decode) -> None:
                    self._commands.push((decode, taken))
            else:
                def on_command(taken: Any, decode: Callable[[Any], Any] = decode) -> None:
                    self.pacer.accept(decode(taken))
            self._cmd_subs.append(self.create_subscription(ForceCommand, topic, on_command, SAMPLE_QOS,
                                                           raw=COMMAND_RAW))
        recorder = None
        self._progress_sub = None
        self._progress = None
        if settings.recorder_window_steps:
            recorder = RecorderTracker([pub.topic_name for pub in measurement_pubs],
                                       [sub.topic_name for sub in self._cmd_subs])
            on_progress = recorder.update
            if executor is not None:
                self._progress = ExecutorQueue(executor, self.context, lambda msg: msg)
                on_progress = self._progress.push
            self._progress_sub = self.create_subscription(RecorderProgress, p["recorder_progress_topic"],
                                                          on_progress, PROGRESS_QOS)
        # /clock only while someone subscribes (looked at every GRAPH_CHECK_PERIOD_STEPS steps).
        self._clock_subscribed = True
        if executor is None:
            interrupt = SignalHandlerGuardCondition(context=self.context)
            self._commands = SubscriptionWaiter(self, self._cmd_subs, interrupt, decodes)
            if self._progress_sub is not None:
                self._progress = SubscriptionWaiter(self, self._progress_sub, interrupt)
            # Parameter services, the startup wait: served between steps by an executor of its own.
            self._service_executor = SingleThreadedExecutor(context=self.context)
            self._service_executor.add_node(self)
        else:
            self._service_executor = executor  # the graph's: every wait for an answer spins it
        self.pacer = Pacer(settings, corner, _RosPorts(self), MonotonicClock(), recorder)
        guard_changes(self, table, p, self._apply_changes)

    def _apply_changes(self, changes: dict[str, Any]) -> None:
        """Run-time changes that passed the table (the timeouts, only ever lowered)."""
        settings = self.pacer.settings
        if "lockstep_timeout_s" in changes:
            settings.lockstep_timeout_ns = int(changes["lockstep_timeout_s"] * 1e9)
        if "watchdog_timeout_s" in changes:
            settings.watchdog_timeout_ns = int(changes["watchdog_timeout_s"] * 1e9)

    # -- the ports of the pacer ------------------------------------------------------------------

    def publish(self, k: int, sample: Any) -> None:
        """Publish measurement ``k`` (and the clock, when subscribed, at its time)."""
        raise NotImplementedError

    def _measurement_bytes(self, sec: int, nanosec: int, k: int, sample: Sample,
                           travel_m: tuple[float, float]) -> bytes:
        """Measurement ``k`` of one corner, serialized (``_pack_measurement``, ``_frame_id`` set by the subclass)."""
        state = sample.state
        flags = PlantMeasurement.FLAG_LOCKSTEP_TIMEOUT if sample.lockstep_timeout else 0
        if sample.failsafe:
            flags |= PlantMeasurement.FLAG_FAILSAFE_ACTIVE
        if sample.rejected:
            flags |= PlantMeasurement.FLAG_COMMAND_REJECTED
        if sample.saturated:
            flags |= PlantMeasurement.FLAG_FORCE_SATURATED
        if state.at_end_stop:
            flags |= PlantMeasurement.FLAG_END_STOP
        return self._pack_measurement(
            ENCAPSULATION, sec, nanosec, self._frame_id_length, self._frame_id, k, state.deflection_m,
            state.deflection_rate_m_s, state.sprung_accel_m_s2, state.sprung_height_m, state.unsprung_height_m,
            state.road_height_m, state.tire_force_n, state.wheel_in_contact, sample.applied_force_n,
            sample.power_w, sample.damper_level, travel_m[0], travel_m[1], flags)

    def _publish_clock(self, sec: int, nanosec: int) -> None:
        self._clock_pub.publish(_PACK_CLOCK(ENCAPSULATION, sec, nanosec))

    def serve(self, k: int) -> None:
        """Between steps: look for a foreign graph, serve the parameter services."""
        if k % GRAPH_CHECK_PERIOD_STEPS == 0:
            self._check_alone()
            self._clock_subscribed = self._clock_pub.get_subscription_count() > 0
        if k % SERVICE_PERIOD_STEPS == 0 and self._graph_executor is None:  # composed: served in every wait
            try:
                self._service_executor.spin_once(timeout_sec=0.0)
            except ExternalShutdownException:
                return  # Ctrl-C or SIGTERM: the pacer's next wait ends the run as interrupted
            except Exception as exc:  # a failing service request must not stop the simulation
                self.get_logger().error(f"parameter service request failed: {type(exc).__name__}: {exc}")

    # -- the graph ---------------------------------------------------------------------------------

    def _foreign_publishers(self) -> str:
        """What another graph publishes on this plant's topics ("" if nothing): the counts per topic."""
        plants = [(pub.topic_name, self.count_publishers(pub.topic_name)) for pub in self._measurement_pubs]
        controllers = [(sub.topic_name, self.count_publishers(sub.topic_name)) for sub in self._cmd_subs]
        if all(n <= 1 for _, n in plants) and all(n <= self.command_publishers for _, n in controllers):
            return ""
        # One topic of each kind: both named; several: those with too many publishers.
        counts = [f"{n} on {topic} (1 expected)" for topic, n in plants if n > 1 or len(plants) == 1]
        counts += [f"{n} on {topic} ({self.command_publishers} expected)" for topic, n in controllers
                   if n > self.command_publishers or len(controllers) == 1]
        return ", ".join(counts)

    def linger_while_foreign(self) -> None:
        """After a foreign-graph failure: stay on the graph (up to FOREIGN_LINGER_S) while the
        other graph is there, so that its plant, checking every few steps, meets this one too
        instead of running on with whatever this run mixed into it."""
        deadline = time.monotonic() + FOREIGN_LINGER_S
        while self.context.ok() and time.monotonic() < deadline and self._foreign_publishers():
            self._service_executor.spin_once(timeout_sec=0.05)

    def _check_alone(self) -> None:
        """ForeignGraph if another graph publishes on this plant's topics (same ROS domain)."""
        counts = self._foreign_publishers()
        if counts:
            raise ForeignGraph(f"foreign publishers on this domain: {counts}; another graph is using ROS_DOMAIN_ID "
                               f"{self.context.get_domain_id()}")

    def _graph_ready(self) -> bool:
        if self.wait_for_subscribers and (
                any(pub.get_subscription_count() < self.wait_for_subscribers for pub in self._waited_pubs)
                or any(sub.get_publisher_count() < 1 for sub in self._cmd_subs)):
            return False
        recorder = self.pacer.recorder
        if recorder is not None:  # the recorder's progress: it names its topics and matched publishers
            self.pacer.take_progress(None)
            if not recorder.problem and (not recorder.seen or not recorder.matched):
                return False
        return True

    def _waiting_for(self) -> str:
        """At the startup timeout: what has not appeared."""
        if len(self._waited_pubs) == 1 and len(self._cmd_subs) == 1:
            return (f"{self._waited_pubs[0].get_subscription_count()} of {self.wait_for_subscribers} measurement "
                    f"subscriptions, {self._cmd_subs[0].get_publisher_count()} command publishers")
        missing = [f"{pub.get_subscription_count()} of {self.wait_for_subscribers} subscriptions on {pub.topic_name}"
                   for pub in self._waited_pubs if pub.get_subscription_count() < self.wait_for_subscribers]
        missing += [f"no publisher on {sub.topic_name}" for sub in self._cmd_subs if sub.get_publisher_count() < 1]
        return ", ".join(missing) or "the graph complete"

    def wait_for_graph(self) -> bool:
        """Wait for the subscribers, a command publisher per command topic and the recorder; False on shutdown.

        Raises RunFailure after ``startup_timeout_s``, or when another graph publishes on
        the topics.
        """
        recorder = self.pacer.recorder
        deadline = time.monotonic() + self.startup_timeout_s
        while self.context.ok():
            # (A process killed hard stays in the graphs of those that knew it until its DDS lease
            # ends, but a new process never learns of it: it cannot look foreign here.)
            if self._graph_ready():
                time.sleep(STARTUP_SETTLE_S)
                if recorder is not None and recorder.problem:
                    raise RunFailure(recorder.problem)
                self._check_alone()
                return self.context.ok()
            if time.monotonic() > deadline:
                waiting_for = ""
                if recorder is not None:
                    waiting_for = (f", recorder progress {'seen' if recorder.seen else 'not seen'} on "
                                   f"{self._progress_sub.topic_name}"
                                   + ("" if not recorder.seen or recorder.matched else
                                      " (its subscriptions not yet matched with the plant and the controller)"))
                raise RunFailure(f"startup_timeout_s passed: {self._waiting_for()}{waiting_for}")
            self._service_executor.spin_once(timeout_sec=0.02)
        return False

    # -- the end of the run ----------------------------------------------------------------------

    def summary(self, outcome: str, wall_s: float) -> str:
        """The run's one summary line; ``outcome`` is done, interrupted or failed (actuator counts: all inputs)."""
        c, actuators = self.pacer.counters, self.actuators
        rate = c.steps / wall_s if wall_s > 0 else 0.0

        def total(name: str) -> int:
            return sum(getattr(a, name) for a in actuators)

        return (f"{self.program}: {outcome}: backend={self.backend.name} "
                f"pacing={self.pacing} scenario={self.scenario.name} measurements={c.measurements} steps={c.steps} "
                f"sim_time_s={c.steps * self.dt_s:.3f} timeouts={c.timeouts} late_steps={c.late_steps} "
                f"rejected_commands={total('rejected_commands')} failsafe_steps={total('failsafe_steps')} "
                f"saturated_steps={total('saturated_steps')} ramped_steps={total('ramped_steps')} "
                f"watchdog_trips={c.watchdog_trips} "
                f"unexpected_commands={c.unexpected_commands} late_commands={c.late_commands} "
                f"controller_losses={c.controller_losses} recorder_waits={c.recorder_waits} "
                f"wall_s={wall_s:.3f} steps_per_s={rate:.0f}")

    def flush(self) -> None:
        """Give reliable subscribers the last samples before the publishers go away."""
        if self.context.ok():
            for pub in self._measurement_pubs:
                pub.wait_for_all_acked(Duration(seconds=2.0))

    def drive(self) -> int:
        """In a composed graph: wait for it, run the scenario to the end (spinning the graph's
        executor in every wait) and print the summary, as :func:`main` does; the exit code."""
        return run(self)


class _RosPorts:
    """The pacer's ports (:class:`quarter_car_sim.pacing.Ports`) on a plant node."""

    def __init__(self, node: PlantGraph) -> None:
        self.publish = node.publish
        self.serve = node.serve
        self.wait_for_command = node._commands.wait
        self.take_command = node._commands.take
        progress = node._progress
        self.wait_for_progress = progress.wait if progress is not None else None
        self.take_progress = progress.take if progress is not None else None
        self.ok = node.context.ok
        self._logger = node.get_logger()

    def log(self, level: str, text: str) -> None:
        # One call site per severity: rclpy refuses a call site whose severity changes.
        if level == "info":
            self._logger.info(text)
        elif level == "warning":
            self._logger.warning(text)
        else:
            self._logger.error(text)


def run(node: PlantGraph) -> int:
    """Wait for the graph, run the protocol to the end, print the summary; the exit code."""
    try:
        started = node.wait_for_graph()
    except RunFailure as exc:  # the graph never came, or is not ours alone
        print_error(node.program, exc)
        if isinstance(exc, ForeignGraph):
            node.linger_while_foreign()
        return EXIT_FAILURE
    except Exception:  # noqa: BLE001 - a graph query or wait failing because Ctrl-C shut ROS down
        if node.context.ok():
            raise
        started = False
    if not started:
        print(f"{node.program}: interrupted before the run started", flush=True)
        return EXIT_OK
    # The first log message is slow (rosout set-up): send it before the clock starts.
    node.get_logger().info(f"running {node.scenario.name} on {node.backend.name}, {node.pacing}, "
                           f"{node.last_sequence} steps of {node.dt_s * 1e3:g} ms")
    t0 = time.monotonic()
    failure = None
    try:
        completed = node.pacer.run()
    except (KeyboardInterrupt, ExternalShutdownException):  # Ctrl-C, SIGTERM: the summary all the same
        completed = False
    except PacingFailure as exc:
        completed, failure = False, RunFailure(str(exc))
    except RunFailure as exc:  # a foreign graph, met between steps
        completed, failure = False, exc
    except Exception:  # noqa: BLE001 - a publication or graph query failing because Ctrl-C shut ROS down
        if node.context.ok():
            raise
        completed = False
    wall_s = time.monotonic() - t0
    node.flush()
    print(node.summary("failed" if failure else "done" if completed else "interrupted", wall_s), flush=True)
    if failure is None:
        return EXIT_OK
    print_error(node.program, failure)
    if isinstance(failure, ForeignGraph):
        node.linger_while_foreign()
    return EXIT_FAILURE
