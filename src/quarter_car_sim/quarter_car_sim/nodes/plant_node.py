"""The plant node: steps a quarter-car backend and exchanges samples with a controller.

``ros2 run quarter_car_sim plant_node --ros-args --params-file config/plant/plant_two_dof.yaml``

Publishes ``PlantMeasurement`` and ``/clock`` every 1 ms of simulation time, subscribes to
``ForceCommand`` and applies it through the actuator model (bound, lag, fail-safe).
Topics, QoS and the lockstep protocol: docs/interfaces.md; usage: docs/plant.md.

Pacing ``lockstep``: step k + 1 only once the command answering measurement k has arrived
(or ``lockstep_timeout_s`` passed: counted, fail-safe force). ``realtime``: steps paced to
absolute wall-clock deadlines (late steps counted, never skipped), the latest command
applied, and a watchdog that switches to the fail-safe force when no command came for
``watchdog_timeout_s``. Commands are taken from the subscription with a wait set of our
own (the fastest way measured, see docs/plant.md); parameter services are served
between steps. The run ends at the scenario's duration: one summary line, exit code 0.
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
from quarter_car_sim.plant import PlantState, make_backend
from quarter_car_sim.scenario import load_scenario
from quarter_car_sim.vehicle import ConfigError, load_vehicle, resolve_path
from suspension_msgs.msg import ForceCommand, PlantMeasurement

# docs/interfaces.md
SAMPLE_QOS = QoSProfile(reliability=ReliabilityPolicy.RELIABLE, history=HistoryPolicy.KEEP_LAST, depth=2000)
CLOCK_QOS = QoSProfile(reliability=ReliabilityPolicy.RELIABLE, history=HistoryPolicy.KEEP_LAST, depth=1)
SERVICE_PERIOD_STEPS = 50   # serve parameter services every 50 steps (cheap, yet responsive)
STARTUP_SETTLE_S = 0.3      # let discovery finish both ways once the graph is matched


class ParameterError(Exception):
    """A node parameter is invalid; the message names it."""


def _float_range(low: float, high: float) -> list[FloatingPointRange]:
    return [FloatingPointRange(from_value=low, to_value=high)]


# name: (default, description, range (float/int) or None, read_only)
PARAMETERS = {
    "backend": ("two_dof", "Plant backend: two_dof | mujoco", None, True),
    "vehicle_file": ("config/vehicle/renault_scenic.yaml", "Vehicle YAML file (relative: cwd, then $SUSPENSION_ROOT)", None, True),
    "scenario_file": ("config/scenarios/step_reference.yaml", "Scenario YAML file: road, duration, payload", None, True),
    "tables": ("", "Nonlinear spring/damper table file; empty: linear spring", None, True),
    "geometry_file": ("config/plant/mujoco_geometry.yaml",
                      "MuJoCo backend: suspension geometry YAML (ignored by two_dof)", None, True),
    "pacing": ("lockstep", "lockstep (deterministic, as fast as the controller) | realtime (wall clock)", None, True),
    "lockstep_timeout_s": (0.5, "Lockstep: wait this long for the answer to a step, then count a timeout [s]",
                           _float_range(1e-4, 60.0), False),
    "watchdog_timeout_s": (0.02, "Realtime: no command within this time gives the fail-safe force [s]",
                           _float_range(1e-3, 10.0), False),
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
        for topic in ("measurement_topic", "command_topic", "clock_topic"):
            if not isinstance(p[topic], str) or not p[topic]:
                raise ParameterError(f"parameter '{topic}': expected a topic name, got {p[topic]!r}")
        self.pacing = p["pacing"]
        self.vehicle = load_vehicle(_path_parameter(p, "vehicle_file"))
        self.scenario = load_scenario(_path_parameter(p, "scenario_file"))
        options: dict[str, object] = {"payload": self.scenario.payload}   # None: no payload
        if p["tables"]:
            from quarter_car_sim.tables import load_suspension_tables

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
                                failsafe_damping_n_s_m=self.vehicle.damping_n_s_m)
        self.actuator = Actuator(limits, self.dt_s)
        self.lockstep_timeout_ns = int(p["lockstep_timeout_s"] * 1e9)
        self.watchdog_timeout_ns = int(p["watchdog_timeout_s"] * 1e9)
        self.late_tolerance_ns = int(p["late_tolerance_s"] * 1e9)
        self.wait_for_subscribers = int(p["wait_for_subscribers"])
        self.startup_timeout_s = float(p["startup_timeout_s"])
        self.add_on_set_parameters_callback(self._on_set_parameters)

        self.counters = Counters()
        self._meas_pub = self.create_publisher(PlantMeasurement, p["measurement_topic"], SAMPLE_QOS)
        self._clock_pub = self.create_publisher(Clock, p["clock_topic"], CLOCK_QOS)
        self._cmd_sub = self.create_subscription(ForceCommand, p["command_topic"], self._on_command, SAMPLE_QOS)
        self._measurement_msg = PlantMeasurement()
        self._measurement_msg.header.frame_id = self.backend.name
        self._measurement_msg.travel_min_m = self.backend.travel_min_m
        self._measurement_msg.travel_max_m = self.backend.travel_max_m
        self._clock_msg = Clock()
        # Latest command: its sequence, force and wall-clock arrival time.
        self._cmd_sequence = -1
        self._cmd_force_n = 0.0
        self._cmd_rx_ns = 0
        # A wait set of our own over the command subscription and the signal guard.
        self._sigint_gc = SignalHandlerGuardCondition(context=self.context)
        self._wait_set = _rclpy.WaitSet(1, 1, 0, 0, 0, 0, self.context.handle)
        self._service_executor = SingleThreadedExecutor(context=self.context)
        self._service_executor.add_node(self)

    # -- commands ---------------------------------------------------------------------------

    def _on_command(self, msg: ForceCommand) -> None:
        self._cmd_sequence = msg.measurement_sequence
        self._cmd_force_n = msg.force_n
        self._cmd_rx_ns = time.monotonic_ns()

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
        for param in params:
            if param.name == "lockstep_timeout_s":
                self.lockstep_timeout_ns = int(param.value * 1e9)
            elif param.name == "watchdog_timeout_s":
                self.watchdog_timeout_ns = int(param.value * 1e9)
            else:
                return SetParametersResult(successful=False, reason=f"'{param.name}' cannot change during a run")
        return SetParametersResult(successful=True)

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

    def wait_for_graph(self) -> bool:
        """Wait for the subscribers and a command publisher; False on timeout or shutdown."""
        if self.wait_for_subscribers == 0:
            return True
        deadline = time.monotonic() + self.startup_timeout_s
        while self.context.ok():
            if (self._meas_pub.get_subscription_count() >= self.wait_for_subscribers
                    and self._cmd_sub.get_publisher_count() >= 1):
                time.sleep(STARTUP_SETTLE_S)
                return self.context.ok()
            if time.monotonic() > deadline:
                self.get_logger().error(
                    f"startup_timeout_s passed: {self._meas_pub.get_subscription_count()} of "
                    f"{self.wait_for_subscribers} measurement subscriptions, "
                    f"{self._cmd_sub.get_publisher_count()} command publishers")
                return False
            self._service_executor.spin_once(timeout_sec=0.02)
        return False

    def _serve(self, k: int) -> None:
        if k % SERVICE_PERIOD_STEPS == 0:
            try:
                self._service_executor.spin_once(timeout_sec=0.0)
            except Exception as exc:  # a failing service request must not stop the simulation
                self.get_logger().error(f"parameter service request failed: {type(exc).__name__}: {exc}")

    def run_lockstep(self) -> bool:
        """Run to the end in lockstep; False if interrupted."""
        state = self.backend.reset()
        self._publish(0, state, 0.0, 0)
        for k in range(self.last_sequence + 1):
            deadline = time.monotonic_ns() + self.lockstep_timeout_ns
            while self._cmd_sequence < k:
                if not self._take_commands(deadline):
                    return False
                if time.monotonic_ns() >= deadline and self._cmd_sequence < k:
                    break
            answered = self._cmd_sequence == k
            if not answered:
                self.counters.timeouts += 1
            if k == self.last_sequence:
                break  # the last answer is waited for (so it is recorded) but not applied
            flags = 0 if answered else PlantMeasurement.FLAG_LOCKSTEP_TIMEOUT
            state, force, flags = self._advance(self._cmd_force_n if answered else None, state, flags)
            self._publish(k + 1, state, force, flags)
            self._serve(k)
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

    def summary(self, completed: bool, wall_s: float) -> str:
        c, a = self.counters, self.actuator
        rate = c.steps / wall_s if wall_s > 0 else 0.0
        return (f"plant_node: {'done' if completed else 'interrupted'}: backend={self.backend.name} "
                f"pacing={self.pacing} scenario={self.scenario.name} measurements={c.measurements} steps={c.steps} "
                f"sim_time_s={c.steps * self.dt_s:.3f} timeouts={c.timeouts} late_steps={c.late_steps} "
                f"rejected_commands={a.rejected_commands} failsafe_steps={a.failsafe_steps} "
                f"saturated_steps={a.saturated_steps} watchdog_trips={c.watchdog_trips} "
                f"wall_s={wall_s:.3f} steps_per_s={rate:.0f}")

    def flush(self) -> None:
        """Give reliable subscribers the last samples before the publishers go away."""
        if self.context.ok():
            self._meas_pub.wait_for_all_acked(Duration(seconds=2.0))


def main(args: list[str] | None = None) -> int:
    try:
        rclpy.init(args=args)
    except Exception as exc:  # e.g. a --params-file that cannot be read or parsed
        print(f"plant_node: error: cannot start ROS: {exc}", file=sys.stderr, flush=True)
        return 2
    node = None
    code = 0
    try:
        node = PlantNode()
        if not node.wait_for_graph():
            code = 1 if node.context.ok() else 0
            if code == 0:
                print("plant_node: interrupted before the run started", flush=True)
        else:
            # The first log message is slow (rosout set-up): send it before the clock starts.
            node.get_logger().info(f"running {node.scenario.name} on {node.backend.name}, {node.pacing}, "
                                   f"{node.last_sequence} steps of {node.dt_s * 1e3:g} ms")
            t0 = time.monotonic()
            completed = node.run_lockstep() if node.pacing == "lockstep" else node.run_realtime()
            wall_s = time.monotonic() - t0
            node.flush()
            print(node.summary(completed, wall_s), flush=True)
    except (ParameterError, ConfigError) as exc:
        print(f"plant_node: error: {exc}", file=sys.stderr, flush=True)
        code = 2
    except (KeyboardInterrupt, rclpy.executors.ExternalShutdownException):
        code = 0
    finally:
        if node is not None:
            node.destroy_node()
        rclpy.try_shutdown()
    return code


if __name__ == "__main__":
    sys.exit(main())
