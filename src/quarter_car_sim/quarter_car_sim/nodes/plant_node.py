"""The plant node: steps a quarter-car backend and exchanges samples with a controller.

``ros2 run quarter_car_sim plant_node --ros-args --params-file config/nodes/plant/plant_two_dof.yaml``

Publishes ``PlantMeasurement`` and ``/clock`` every 1 ms of simulation time, subscribes to
``ForceCommand`` and applies it through the actuator model (bound, lag, fail-safe).
Topics, QoS and the lockstep protocol: docs/interfaces.md; usage: docs/plant.md.

Pacing ``lockstep``: step k + 1 only once the command answering measurement k has arrived
(or ``lockstep_timeout_s`` passed: counted, fail-safe force). A controller silent for
``controller_loss_timeout_s`` is lost: the run ends (exit 1), or goes on at full speed with
the fail-safe force until answers return, as ``on_controller_loss`` says. With
``recorder_window_steps`` > 0 the plant never runs more than that many steps ahead of what
the recorder has written (its RecorderProgress), so no sample can be lost on the way to
the bag. ``realtime``: steps paced to absolute wall-clock deadlines (late steps counted,
never skipped), the latest command applied, and a watchdog that switches to the
fail-safe force when no command came for ``watchdog_timeout_s``. In both, a command
answering a measurement that was not asked for is ignored and counted, commands that
return after a fail-safe are rate-limited (``resume_ramp_time_s``), and a second
measurement publisher, or more command publishers than ``command_publishers``, on the
topics ends the run (another graph on this ROS domain). Commands are taken from the
subscription with a wait set of our own (the fastest way measured, see docs/plant.md);
parameter services are served between steps. The run ends at the scenario's duration:
one summary line, exit code 0 (1 when the run failed, 2 for bad parameters: the
contract of :mod:`suspension_core.cli`).
"""
from __future__ import annotations

import sys
import time
from dataclasses import dataclass
from pathlib import Path

import rclpy
from rcl_interfaces.msg import FloatingPointRange, IntegerRange, ParameterDescriptor, SetParametersResult
from rclpy.duration import Duration
from rclpy.executors import SingleThreadedExecutor
from rclpy.impl.implementation_singleton import rclpy_implementation as _rclpy
from rclpy.node import Node
from rclpy.qos import HistoryPolicy, QoSProfile, ReliabilityPolicy
from rclpy.signals import SignalHandlerGuardCondition
from rosgraph_msgs.msg import Clock

from quarter_car_sim.actuator import Actuator, ActuatorLimits
from suspension_core.cli import EXIT_FAILURE, EXIT_OK, EXIT_USAGE, UsageError, print_error
from suspension_ros.node_runner import init_ros, refuse_unknown_parameters
from suspension_ros.qos import PROGRESS_QOS, SAMPLE_QOS
from quarter_car_sim.plant import PlantState, make_backend
from quarter_car_sim.scenario import load_scenario
from suspension_core.errors import ConfigError
from suspension_core.paths import resolve_path
from suspension_core.vehicle import load_vehicle
from suspension_msgs.msg import ForceCommand, PlantMeasurement, RecorderProgress

CLOCK_QOS = QoSProfile(reliability=ReliabilityPolicy.RELIABLE, history=HistoryPolicy.KEEP_LAST, depth=1)
SERVICE_PERIOD_STEPS = 50   # serve parameter services every 50 steps (cheap, yet responsive)
GRAPH_CHECK_PERIOD_STEPS = 20   # look for foreign publishers every 20 steps (two graph queries, ~4 us each)
FOREIGN_LINGER_S = 2.0          # a plant that met another graph stays visible this long, so that it notices too
RECORDER_HOLD_WARNING_NS = 1_000_000_000  # a hold for the recorder longer than this is logged
STARTUP_SETTLE_S = 0.3      # let discovery finish both ways once the graph is matched


class ParameterError(UsageError):
    """A node parameter is invalid; the message names it."""


class RunFailure(Exception):
    """The run cannot go on (controller lost, recorder stopped, a foreign graph); one line."""


class ForeignGraph(RunFailure):
    """Another graph publishes on the plant's topics (the same ROS domain)."""


def _float_range(low: float, high: float) -> list[FloatingPointRange]:
    return [FloatingPointRange(from_value=low, to_value=high)]


# name: (default, description, range (float/int) or None, read_only)
PARAMETERS = {
    "backend": ("two_dof", "Plant backend: two_dof | mujoco", None, True),
    "vehicle_file": ("config/vehicle/renault_scenic.yaml", "Vehicle YAML file (relative: cwd, then $SUSPENSION_ROOT)", None, True),
    "scenario_file": ("config/scenarios/step_reference.yaml", "Scenario YAML file: road, duration, payload", None, True),
    "tables": ("", "Nonlinear spring/damper table file; empty: linear spring", None, True),
    "geometry_file": ("config/vehicle/mujoco_geometry.yaml",
                      "MuJoCo backend: suspension geometry YAML (ignored by two_dof)", None, True),
    "pacing": ("lockstep", "lockstep (deterministic, as fast as the controller) | realtime (wall clock)", None, True),
    "lockstep_timeout_s": (0.5, "Lockstep: wait this long for the answer to a step, then count a timeout [s]; "
                           "at run time only lowered (the start value is the bound)",
                           _float_range(1e-4, 60.0), False),
    "controller_loss_timeout_s": (1.0, "Lockstep: no answer for this long (timeouts in a row) means the controller "
                                  "is lost [s]", _float_range(1e-3, 600.0), True),
    "on_controller_loss": ("stop", "Lockstep, controller lost: stop (end the run, exit 1) | failsafe (go on at "
                           "full speed with the fail-safe force, back to lockstep when answers return)", None, True),
    "recorder_window_steps": (0, "Lockstep: run at most this many steps ahead of what the recorder has written "
                              "(RecorderProgress; < the 2000-sample queues); 0: no recorder to wait for",
                              [IntegerRange(from_value=0, to_value=1500, step=1)], True),
    "recorder_progress_topic": ("/suspension/recorder_progress", "RecorderProgress topic (recorder_window_steps > 0)",
                                None, True),
    "recorder_timeout_s": (10.0, "Lockstep: end the run (exit 1) if the recorder has not caught up after this [s]",
                           _float_range(0.1, 3600.0), True),
    "watchdog_timeout_s": (0.02, "Realtime: no command within this time gives the fail-safe force [s]; at run "
                           "time only lowered (the start value is the bound)",
                           _float_range(1e-3, 10.0), False),
    "resume_ramp_time_s": (0.1, "After a fail-safe, returning commands may change by 2 force_bound_n dt / this per "
                           "step until caught up [s]; 0: no limit", _float_range(0.0, 10.0), True),
    "command_publishers": (1, "Command publishers expected; a second measurement publisher or more command "
                           "publishers than this ends the run (another graph on the domain)",
                           [IntegerRange(from_value=1, to_value=100, step=1)], True),
    "late_tolerance_s": (0.0005, "Realtime: a step starting later than its deadline by more than this is late [s]",
                         _float_range(0.0, 1.0), True),
    "wait_for_subscribers": (1, "Matched measurement subscriptions (and a command publisher) to wait for; 0: none",
                             [IntegerRange(from_value=0, to_value=100, step=1)], True),
    "startup_timeout_s": (30.0, "Give up (exit 1) if the subscribers have not appeared after this [s]",
                          _float_range(0.1, 3600.0), True),
    "force_bound_n": (3000.0, "Actuator force bound |F| [N]", _float_range(1.0, 1.0e6), True),
    "actuator_bandwidth_hz": (0.0, "Actuator first-order lag bandwidth [Hz]; 0: no lag",
                              _float_range(0.0, 1.0e4), True),
    "duration_s": (0.0, "Simulated duration [s]; 0: the scenario's", _float_range(0.0, 86400.0), True),
    "measurement_topic": ("/suspension/measurement", "PlantMeasurement topic", None, True),
    "command_topic": ("/suspension/force_command", "ForceCommand topic", None, True),
    "clock_topic": ("/clock", "Clock topic", None, True),
}


def _path_parameter(values: dict, name: str) -> Path:
    """Resolve a file parameter (cwd, then $SUSPENSION_ROOT); ParameterError naming it if absent."""
    try:
        return resolve_path(values[name], field=name)
    except ConfigError as exc:
        raise ParameterError(f"parameter '{name}': {exc.problem}") from None


@dataclass
class Counters:
    """Run statistics, printed in the summary line."""

    measurements: int = 0
    steps: int = 0
    timeouts: int = 0
    late_steps: int = 0
    watchdog_trips: int = 0
    accepted_commands: int = 0
    unexpected_commands: int = 0    # answering a measurement that was not asked for: ignored
    late_commands: int = 0          # lockstep: answering a step that had already timed out: ignored
    controller_losses: int = 0
    recorder_waits: int = 0         # lockstep: steps held back for the recorder


class PlantNode(Node):
    """Plant node (see the module docstring). Raises ParameterError or ConfigError when set up wrong."""

    def __init__(self) -> None:
        super().__init__("plant_node")
        for name, (default, description, value_range, read_only) in PARAMETERS.items():
            descriptor = ParameterDescriptor(description=description, read_only=read_only)
            if value_range and isinstance(value_range[0], FloatingPointRange):
                descriptor.floating_point_range = value_range
            elif value_range:
                descriptor.integer_range = value_range
            try:
                self.declare_parameter(name, default, descriptor)
            except Exception as exc:  # rclpy raises several types for out-of-range or mistyped values
                raise ParameterError(f"parameter '{name}': {exc}") from None
        p = {name: self.get_parameter(name).value for name in PARAMETERS}
        if p["backend"] not in ("two_dof", "mujoco"):
            raise ParameterError(f"parameter 'backend': expected two_dof or mujoco, got {p['backend']!r}")
        if p["pacing"] not in ("lockstep", "realtime"):
            raise ParameterError(f"parameter 'pacing': expected lockstep or realtime, got {p['pacing']!r}")
        if p["on_controller_loss"] not in ("stop", "failsafe"):
            raise ParameterError(f"parameter 'on_controller_loss': expected stop or failsafe, "
                                 f"got {p['on_controller_loss']!r}")
        topics = ["measurement_topic", "command_topic", "clock_topic"]
        if p["recorder_window_steps"] > 0:
            topics.append("recorder_progress_topic")
        for topic in topics:
            if not isinstance(p[topic], str) or not p[topic]:
                raise ParameterError(f"parameter '{topic}': expected a topic name, got {p[topic]!r}")
        self.pacing = p["pacing"]
        self.vehicle = load_vehicle(_path_parameter(p, "vehicle_file"))
        self.scenario = load_scenario(_path_parameter(p, "scenario_file"))
        options: dict[str, object] = {"payload": self.scenario.payload}   # None: no payload
        if p["tables"]:
            from suspension_core.tables import load_suspension_tables

            tables = load_suspension_tables(_path_parameter(p, "tables"))
            tables.check_matches_vehicle(self.vehicle)
            options["tables"] = tables
        if p["backend"] == "mujoco":
            options["geometry_file"] = _path_parameter(p, "geometry_file")
        try:
            self.backend = make_backend(p["backend"], self.vehicle, self.scenario.road, **options)
        except ConfigError:
            raise
        except (ImportError, ValueError, TypeError) as exc:  # e.g. mujoco missing, a bad option
            raise ParameterError(f"parameter 'backend': cannot build {p['backend']!r}: {exc}") from None
        self.dt_s = self.backend.sample_time_s
        self.dt_ns = int(round(self.dt_s * 1e9))
        duration_s = p["duration_s"] or self.scenario.duration_s
        self.last_sequence = int(round(duration_s / self.dt_s))
        limits = ActuatorLimits(force_bound_n=p["force_bound_n"], bandwidth_hz=p["actuator_bandwidth_hz"],
                                failsafe_damping_n_s_m=self.vehicle.damping_n_s_m,
                                resume_ramp_time_s=p["resume_ramp_time_s"])
        self.actuator = Actuator(limits, self.dt_s)
        self.lockstep_timeout_ns = int(p["lockstep_timeout_s"] * 1e9)
        self.watchdog_timeout_ns = int(p["watchdog_timeout_s"] * 1e9)
        # The safety envelope: a run-time change may tighten these, never loosen them.
        self._timeout_bounds_ns = {"lockstep_timeout_s": self.lockstep_timeout_ns,
                                   "watchdog_timeout_s": self.watchdog_timeout_ns}
        self.controller_loss_timeout_ns = int(p["controller_loss_timeout_s"] * 1e9)
        self.stop_on_controller_loss = p["on_controller_loss"] == "stop"
        self.recorder_window_steps = int(p["recorder_window_steps"]) if self.pacing == "lockstep" else 0
        self.recorder_timeout_ns = int(p["recorder_timeout_s"] * 1e9)
        self.command_publishers = int(p["command_publishers"])
        self.late_tolerance_ns = int(p["late_tolerance_s"] * 1e9)
        self.wait_for_subscribers = int(p["wait_for_subscribers"])
        self.startup_timeout_s = float(p["startup_timeout_s"])
        self.add_on_set_parameters_callback(self._on_set_parameters)

        self.counters = Counters()
        self._meas_pub = self.create_publisher(PlantMeasurement, p["measurement_topic"], SAMPLE_QOS)
        self._clock_pub = self.create_publisher(Clock, p["clock_topic"], CLOCK_QOS)
        self._cmd_sub = self.create_subscription(ForceCommand, p["command_topic"], self._on_command, SAMPLE_QOS)
        self._progress_sub = None
        if self.recorder_window_steps:
            self._progress_sub = self.create_subscription(RecorderProgress, p["recorder_progress_topic"],
                                                          self._on_progress, PROGRESS_QOS)
        # What the recorder has written of the measurement and command topics (-1: not heard yet).
        self._recorded_measurements = -1
        self._recorded_commands = -1
        self._recorder_matched = False   # its subscriptions have matched our publisher and the controller's
        self._recorder_problem = ""
        self._measurement_msg = PlantMeasurement()
        self._measurement_msg.header.frame_id = self.backend.name
        self._measurement_msg.travel_min_m = self.backend.travel_min_m
        self._measurement_msg.travel_max_m = self.backend.travel_max_m
        self._clock_msg = Clock()
        # The newest measurement published: the one whose answer is awaited in lockstep.
        self._published_sequence = -1
        # Latest accepted command: its sequence, force and wall-clock arrival time.
        self._cmd_sequence = -1
        self._cmd_force_n = 0.0
        self._cmd_rx_ns = 0
        # A wait set of our own over the command subscription and the signal guard.
        self._sigint_gc = SignalHandlerGuardCondition(context=self.context)
        self._wait_set = _rclpy.WaitSet(1, 1, 0, 0, 0, 0, self.context.handle)
        self._progress_wait_set = _rclpy.WaitSet(1, 1, 0, 0, 0, 0, self.context.handle)
        self._service_executor = SingleThreadedExecutor(context=self.context)
        self._service_executor.add_node(self)

    # -- commands ---------------------------------------------------------------------------

    def _on_command(self, msg: ForceCommand) -> None:
        sequence = msg.measurement_sequence
        published = self._published_sequence
        if self.pacing == "lockstep":
            accepted, late = sequence == published, sequence < published
        else:
            # Real time: an answer to a recent measurement (no older than the watchdog: one
            # computed from older data is no fresher than none), never one not yet sent.
            oldest = published - self.watchdog_timeout_ns // self.dt_ns
            accepted = max(self._cmd_sequence, oldest) <= sequence <= published
            late = sequence < published and not accepted
        if not accepted:
            if late:
                self.counters.late_commands += 1
            else:
                self.counters.unexpected_commands += 1
            return
        self.counters.accepted_commands += 1
        self._cmd_sequence = sequence
        self._cmd_force_n = msg.force_n
        self._cmd_rx_ns = time.monotonic_ns()

    def _on_progress(self, msg: RecorderProgress) -> None:
        written = dict(zip(msg.topics, msg.messages_written))
        matched = dict(zip(msg.topics, msg.publishers_matched))
        self._recorder_matched = all(matched.get(t, 0) >= 1 for t in (self._meas_pub.topic_name,
                                                                       self._cmd_sub.topic_name))
        for attribute, topic in (("_recorded_measurements", self._meas_pub.topic_name),
                                 ("_recorded_commands", self._cmd_sub.topic_name)):
            if topic not in written:
                self._recorder_problem = (f"the recorder ({msg.bag_path}) does not record {topic}: "
                                          "recorder_window_steps needs the measurement and command topics")
                return
            setattr(self, attribute, max(getattr(self, attribute), int(written[topic])))
        if msg.write_errors or msg.stopped:
            self._recorder_problem = (f"the recorder stopped writing {msg.bag_path}" if msg.stopped else
                                      f"the recorder failed to write {msg.write_errors} messages to {msg.bag_path}")

    def _take_commands(self, until_ns: int) -> bool:
        """Wait for commands until ``until_ns`` (monotonic), taking each; False on shutdown.

        Returns as soon as one command was taken (the caller decides whether to go on), or
        at ``until_ns``.
        """
        ws, sub = self._wait_set, self._cmd_sub
        while True:
            remaining = until_ns - time.monotonic_ns()
            ws.clear_entities()
            ws.add_subscription(sub.handle)
            ws.add_guard_condition(self._sigint_gc.handle)
            ws.wait(max(remaining, 0))
            if not self.context.ok():
                return False
            if sub.handle.pointer in ws.get_ready_entities("subscription"):
                # One message per call: the answer is normally the only one waiting, and a
                # second take just to find the queue empty costs as much as the first.
                info = sub.handle.take_message(sub.msg_type, sub.raw)
                if info is not None:
                    self._on_command(info[0])
                    return True
            if remaining <= 0:
                return True

    def _drain_commands(self) -> None:
        """Take every command waiting in the subscription, without waiting."""
        sub = self._cmd_sub
        while True:
            info = sub.handle.take_message(sub.msg_type, sub.raw)
            if info is None:
                return
            self._on_command(info[0])

    def _on_set_parameters(self, params: list) -> SetParametersResult:
        # The timeouts are part of the safety net: any process on the domain may call this
        # service, so a change may only tighten them (the start-up value is the bound).
        changes = {}
        for param in params:
            bound_ns = self._timeout_bounds_ns.get(param.name)
            if bound_ns is None:
                return SetParametersResult(successful=False, reason=f"'{param.name}' cannot change during a run")
            value_ns = int(param.value * 1e9)
            if value_ns > bound_ns:
                return SetParametersResult(successful=False, reason=(
                    f"'{param.name}' may only be lowered during a run: {param.value:g} s is above its start "
                    f"value {bound_ns / 1e9:g} s (restart the plant to raise it)"))
            changes[param.name] = value_ns
        self.lockstep_timeout_ns = changes.get("lockstep_timeout_s", self.lockstep_timeout_ns)
        self.watchdog_timeout_ns = changes.get("watchdog_timeout_s", self.watchdog_timeout_ns)
        return SetParametersResult(successful=True)

    # -- the recorder and the graph -----------------------------------------------------------

    def _take_progress(self, until_ns: int | None) -> None:
        """Take the recorder's progress messages; wait for one until ``until_ns`` if given."""
        ws, sub = self._progress_wait_set, self._progress_sub
        while True:
            info = sub.handle.take_message(sub.msg_type, sub.raw)
            if info is not None:
                self._on_progress(info[0])
                continue
            if until_ns is None:
                return
            remaining = until_ns - time.monotonic_ns()
            if remaining <= 0:
                return
            ws.clear_entities()
            ws.add_subscription(sub.handle)
            ws.add_guard_condition(self._sigint_gc.handle)
            ws.wait(remaining)
            if not self.context.ok():
                return
            until_ns = None if sub.handle.pointer in ws.get_ready_entities("subscription") else until_ns

    def _recorder_lag(self) -> int:
        """Steps between what was sent (measurements, accepted commands) and what is in the bag."""
        return max(self.counters.measurements - self._recorded_measurements,
                   self.counters.accepted_commands - self._recorded_commands)

    def _hold_for_recorder(self, window: int) -> None:
        """Lockstep: wait while the recorder is more than ``window`` behind; RunFailure if it stays so."""
        if self._recorder_lag() <= window:
            return
        self._take_progress(None)
        if self._recorder_lag() > window:
            self.counters.recorder_waits += 1
            start_ns = time.monotonic_ns()
            deadline = start_ns + self.recorder_timeout_ns
            told = False
            while self._recorder_lag() > window and not self._recorder_problem:
                now_ns = time.monotonic_ns()
                if not told and now_ns - start_ns > RECORDER_HOLD_WARNING_NS:
                    self.get_logger().warning(f"waiting for the recorder: {self._recorder_lag()} messages behind "
                                              f"at step {self._published_sequence}")
                    told = True
                if now_ns >= deadline:
                    raise RunFailure(f"the recorder is {self._recorder_lag()} messages behind and has not caught up "
                                     f"within recorder_timeout_s = {self.recorder_timeout_ns / 1e9:g} s")
                self._take_progress(min(deadline, start_ns + RECORDER_HOLD_WARNING_NS) if not told else deadline)
                if not self.context.ok():
                    return
        if self._recorder_problem:
            raise RunFailure(self._recorder_problem)

    def _foreign_publishers(self) -> tuple[int, int] | None:
        """(measurement, command) publisher counts if another graph publishes on the topics, else None."""
        plants = self.count_publishers(self._meas_pub.topic_name)
        controllers = self.count_publishers(self._cmd_sub.topic_name)
        return (plants, controllers) if plants > 1 or controllers > self.command_publishers else None

    def linger_while_foreign(self) -> None:
        """After a foreign-graph failure: stay on the graph (up to FOREIGN_LINGER_S) while the
        other graph is there, so that its plant, checking every few steps, meets this one too
        instead of running on with whatever this run mixed into it."""
        deadline = time.monotonic() + FOREIGN_LINGER_S
        while self.context.ok() and time.monotonic() < deadline and self._foreign_publishers() is not None:
            self._service_executor.spin_once(timeout_sec=0.05)

    def _check_alone(self) -> None:
        """RunFailure if another graph publishes on this plant's topics (same ROS domain)."""
        counts = self._foreign_publishers()
        if counts is not None:
            plants, controllers = counts
            raise ForeignGraph(f"foreign publishers on this domain: {plants} on {self._meas_pub.topic_name} (1 expected), "
                             f"{controllers} on {self._cmd_sub.topic_name} ({self.command_publishers} expected); "
                             "another graph is using ROS_DOMAIN_ID "
                             f"{self.context.get_domain_id()}")

    # -- stepping ---------------------------------------------------------------------------

    def _publish(self, k: int, state: PlantState, applied_force_n: float, flags: int) -> None:
        stamp_ns = k * self.dt_ns
        self._clock_msg.clock.sec, self._clock_msg.clock.nanosec = divmod(stamp_ns, 1_000_000_000)
        self._clock_pub.publish(self._clock_msg)
        m = self._measurement_msg
        m.header.stamp = self._clock_msg.clock
        m.sequence = k
        m.deflection_m = state.deflection_m
        m.deflection_rate_m_s = state.deflection_rate_m_s
        m.sprung_accel_m_s2 = state.sprung_accel_m_s2
        m.sprung_height_m = state.sprung_height_m
        m.unsprung_height_m = state.unsprung_height_m
        m.road_height_m = state.road_height_m
        m.tire_force_n = state.tire_force_n
        m.wheel_in_contact = state.wheel_in_contact
        m.applied_force_n = applied_force_n
        m.flags = flags | (PlantMeasurement.FLAG_END_STOP if state.at_end_stop else 0)
        self._meas_pub.publish(m)
        self._published_sequence = k
        self.counters.measurements += 1

    def _advance(self, command_n: float | None, state: PlantState, extra_flags: int) -> tuple[PlantState, float, int]:
        out = self.actuator.apply(command_n, state.deflection_rate_m_s)
        state = self.backend.step(out.applied_force_n)
        self.counters.steps += 1
        flags = extra_flags
        if out.failsafe:
            flags |= PlantMeasurement.FLAG_FAILSAFE_ACTIVE
        if out.rejected:
            flags |= PlantMeasurement.FLAG_COMMAND_REJECTED
        if out.saturated:
            flags |= PlantMeasurement.FLAG_FORCE_SATURATED
        return state, out.applied_force_n, flags

    def _graph_ready(self) -> bool:
        if self.wait_for_subscribers and (self._meas_pub.get_subscription_count() < self.wait_for_subscribers
                                          or self._cmd_sub.get_publisher_count() < 1):
            return False
        if self.recorder_window_steps:  # the recorder's progress: it names its topics and matched publishers
            self._take_progress(None)
            if not self._recorder_problem and (self._recorded_measurements < 0 or not self._recorder_matched):
                return False
        return True

    def wait_for_graph(self) -> bool:
        """Wait for the subscribers, a command publisher and the recorder; False on shutdown.

        Raises RunFailure after ``startup_timeout_s``, or when another graph publishes on
        the topics.
        """
        deadline = time.monotonic() + self.startup_timeout_s
        while self.context.ok():
            # (A process killed hard stays in the graphs of those that knew it until its DDS lease
            # ends, but a new process never learns of it: it cannot look foreign here.)
            if self._graph_ready():
                time.sleep(STARTUP_SETTLE_S)
                if self._recorder_problem:
                    raise RunFailure(self._recorder_problem)
                self._check_alone()
                return self.context.ok()
            if time.monotonic() > deadline:
                recorder = ""
                if self.recorder_window_steps:
                    seen = self._recorded_measurements >= 0
                    recorder = (f", recorder progress {'seen' if seen else 'not seen'} on "
                                f"{self._progress_sub.topic_name}"
                                + ("" if not seen or self._recorder_matched else
                                   " (its subscriptions not yet matched with the plant and the controller)"))
                raise RunFailure(
                    f"startup_timeout_s passed: {self._meas_pub.get_subscription_count()} of "
                    f"{self.wait_for_subscribers} measurement subscriptions, "
                    f"{self._cmd_sub.get_publisher_count()} command publishers{recorder}")
            self._service_executor.spin_once(timeout_sec=0.02)
        return False

    def _serve(self, k: int) -> None:
        if k % GRAPH_CHECK_PERIOD_STEPS == 0:
            self._check_alone()
        if k % SERVICE_PERIOD_STEPS == 0:
            try:
                self._service_executor.spin_once(timeout_sec=0.0)
            except Exception as exc:  # a failing service request must not stop the simulation
                self.get_logger().error(f"parameter service request failed: {type(exc).__name__}: {exc}")

    def _await_answer(self, k: int) -> bool | None:
        """Wait up to ``lockstep_timeout_s`` for the answer to step k; None on shutdown."""
        deadline = time.monotonic_ns() + self.lockstep_timeout_ns
        while self._cmd_sequence != k:
            if not self._take_commands(deadline):
                return None
            if time.monotonic_ns() >= deadline:
                break
        return self._cmd_sequence == k

    def run_lockstep(self) -> bool:
        """Run to the end in lockstep; False if interrupted, RunFailure if the run cannot go on."""
        state = self.backend.reset()
        self._publish(0, state, 0.0, 0)
        lost = False          # the controller was lost and the run goes on in fail-safe
        silent_since_ns = None
        silent_since_step = 0
        for k in range(self.last_sequence + 1):
            if lost:  # full speed: take what came, wait for nothing
                late_before = self.counters.late_commands
                self._drain_commands()
                answered = self._cmd_sequence == k
                # Any answer, even to an old step, means the controller is back (e.g. resumed and
                # working through its queue): wait for its answers again.
                if answered or self.counters.late_commands > late_before:
                    lost, silent_since_ns = False, None
                    self.get_logger().warning(f"answers are back at step {k} (t = {k * self.dt_s:.3f} s): "
                                              "lockstep again, the force rate-limited from the fail-safe")
            else:
                started_ns = time.monotonic_ns()
                answered = self._await_answer(k)
                if answered is None:
                    return False
                if answered:
                    silent_since_ns = None
                else:
                    self.counters.timeouts += 1
                    if silent_since_ns is None:
                        silent_since_ns, silent_since_step = started_ns, k
                    silent_ns = time.monotonic_ns() - silent_since_ns
                    if silent_ns >= self.controller_loss_timeout_ns:
                        self.counters.controller_losses += 1
                        message = (f"controller lost: no answer for {silent_ns / 1e9:.2f} s, since step "
                                   f"{silent_since_step} (t = {silent_since_step * self.dt_s:.3f} s)")
                        if self.stop_on_controller_loss:
                            raise RunFailure(message + "; on_controller_loss = stop: the run ends")
                        self.get_logger().error(message + "; on_controller_loss = failsafe: going on with the "
                                                "fail-safe force at full speed")
                        lost = True
            if k == self.last_sequence:
                break  # the last answer is waited for (so it is recorded) but not applied
            flags = 0 if answered else PlantMeasurement.FLAG_LOCKSTEP_TIMEOUT
            state, force, flags = self._advance(self._cmd_force_n if answered else None, state, flags)
            if self.recorder_window_steps:
                self._hold_for_recorder(self.recorder_window_steps)
            self._publish(k + 1, state, force, flags)
            self._serve(k)
        if self.recorder_window_steps:  # the run is over once all of it is in the bag
            self._hold_for_recorder(0)
        return True

    def run_realtime(self) -> bool:
        """Run to the end paced to the wall clock; False if interrupted."""
        state = self.backend.reset()
        self._publish(0, state, 0.0, 0)
        start_ns = time.monotonic_ns()  # after the first publication, which is slow (first send)
        fresh_before = True
        for k in range(1, self.last_sequence + 1):
            deadline = start_ns + k * self.dt_ns
            # Sleep to the deadline, then take what came: one wake-up per step (cheaper and
            # as precise as a bare sleep loop); arrival times are known to within a step.
            remaining = deadline - time.monotonic_ns()
            if remaining > 0:
                time.sleep(remaining * 1e-9)
            if not self.context.ok():
                return False
            self._drain_commands()
            now = time.monotonic_ns()
            if now - deadline > self.late_tolerance_ns:
                self.counters.late_steps += 1
            fresh = self._cmd_sequence >= 0 and now - self._cmd_rx_ns <= self.watchdog_timeout_ns
            if fresh != fresh_before:
                if fresh:
                    self.get_logger().info(f"commands arriving at t = {k * self.dt_s:.3f} s: strategy force applied")
                elif self._cmd_sequence >= 0:
                    self.counters.watchdog_trips += 1
                    self.get_logger().warning(f"no command for {self.watchdog_timeout_ns / 1e9:g} s at t = "
                                              f"{k * self.dt_s:.3f} s: fail-safe force applied")
                else:
                    self.get_logger().info("no command yet: fail-safe force applied until the first one")
                fresh_before = fresh
            state, force, flags = self._advance(self._cmd_force_n if fresh else None, state, 0)
            self._publish(k, state, force, flags)
            self._serve(k)
        return True

    def summary(self, outcome: str, wall_s: float) -> str:
        """The run's one summary line; ``outcome`` is done, interrupted or failed."""
        c, a = self.counters, self.actuator
        rate = c.steps / wall_s if wall_s > 0 else 0.0
        return (f"plant_node: {outcome}: backend={self.backend.name} "
                f"pacing={self.pacing} scenario={self.scenario.name} measurements={c.measurements} steps={c.steps} "
                f"sim_time_s={c.steps * self.dt_s:.3f} timeouts={c.timeouts} late_steps={c.late_steps} "
                f"rejected_commands={a.rejected_commands} failsafe_steps={a.failsafe_steps} "
                f"saturated_steps={a.saturated_steps} ramped_steps={a.ramped_steps} watchdog_trips={c.watchdog_trips} "
                f"unexpected_commands={c.unexpected_commands} late_commands={c.late_commands} "
                f"controller_losses={c.controller_losses} recorder_waits={c.recorder_waits} "
                f"wall_s={wall_s:.3f} steps_per_s={rate:.0f}")

    def flush(self) -> None:
        """Give reliable subscribers the last samples before the publishers go away."""
        if self.context.ok():
            self._meas_pub.wait_for_all_acked(Duration(seconds=2.0))


def main(args: list[str] | None = None) -> int:
    """Run the plant to the end of its scenario; the exit codes of :mod:`suspension_core.cli`."""
    try:
        init_ros(args)
    except UsageError as exc:
        print_error("plant_node", exc)
        return EXIT_USAGE
    node = None
    code = EXIT_OK
    try:
        node = PlantNode()
        refuse_unknown_parameters(node)
        if not node.wait_for_graph():
            print("plant_node: interrupted before the run started", flush=True)
        else:
            # The first log message is slow (rosout set-up): send it before the clock starts.
            node.get_logger().info(f"running {node.scenario.name} on {node.backend.name}, {node.pacing}, "
                                   f"{node.last_sequence} steps of {node.dt_s * 1e3:g} ms")
            t0 = time.monotonic()
            failure = None
            try:
                completed = node.run_lockstep() if node.pacing == "lockstep" else node.run_realtime()
            except RunFailure as exc:
                completed, failure = False, exc
            wall_s = time.monotonic() - t0
            node.flush()
            print(node.summary("failed" if failure else "done" if completed else "interrupted", wall_s), flush=True)
            if failure is not None:
                print_error("plant_node", failure)
                code = EXIT_FAILURE
                if isinstance(failure, ForeignGraph):
                    node.linger_while_foreign()
    except (UsageError, ConfigError) as exc:
        print_error("plant_node", exc)
        code = EXIT_USAGE
    except RunFailure as exc:  # before the run: the graph never came, or is not ours alone
        print_error("plant_node", exc)
        code = EXIT_FAILURE
        if isinstance(exc, ForeignGraph):
            node.linger_while_foreign()
    except (KeyboardInterrupt, rclpy.executors.ExternalShutdownException):
        code = EXIT_OK
    finally:
        if node is not None:
            node.destroy_node()
        rclpy.try_shutdown()
    return code


if __name__ == "__main__":
    sys.exit(main())
