"""controller_node: the suspension controller (passive, skyhook, LTI or LPV H-infinity).

    controller_node --ros-args --params-file config/controller/lpv.yaml

Subscribes to PlantMeasurement, publishes ForceCommand and ControllerStatus (topics
and QoS: docs/interfaces.md). The numerical work is in ``suspension_control.runtime``;
this node declares the parameters, converts messages and owns the loop (docs/controller.md).
Refuses to start (exit code 1, message naming the file or parameter and the problem)
when the configuration is invalid.
"""
from __future__ import annotations

import math
import os
import sys
import time
from pathlib import Path
from typing import Any, Optional

import rclpy
from rcl_interfaces.msg import (FloatingPointRange, IntegerRange, ParameterDescriptor,
                                SetParametersResult)
from rclpy.node import Node
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy
from suspension_msgs.msg import ControllerStatus, ForceCommand, PlantMeasurement

from suspension_control.nodes.executors import make_executor, spin_until_shutdown
from suspension_control.runtime.configuration import (PARAMETERS, SPECS, SetupError, build_controller,
                                                      check_value)
from suspension_control.runtime.loop import PeriodicLoop, WindowStatistics
from suspension_control.runtime.supervisor import ControllerRuntime, describe_faults

DATA_QOS = QoSProfile(reliability=ReliabilityPolicy.RELIABLE, history=HistoryPolicy.KEEP_LAST, depth=2000,
                      durability=DurabilityPolicy.VOLATILE)
STATUS_QOS = QoSProfile(reliability=ReliabilityPolicy.RELIABLE, history=HistoryPolicy.KEEP_LAST, depth=10)


def _descriptor(spec) -> ParameterDescriptor:
    text = spec.description + (f" (one of: {', '.join(spec.choices)})" if spec.choices else "")
    descriptor = ParameterDescriptor(description=text, read_only=not spec.runtime)
    if spec.low is not None and isinstance(spec.default, float):
        descriptor.floating_point_range = [FloatingPointRange(from_value=float(spec.low), to_value=float(spec.high))]
    elif spec.low is not None and isinstance(spec.default, int):
        descriptor.integer_range = [IntegerRange(from_value=int(spec.low), to_value=int(spec.high), step=1)]
    if spec.choices:
        descriptor.additional_constraints = "one of: " + ", ".join(spec.choices)
    return descriptor


class ControllerNode(Node):
    """The controller node (see the module docstring)."""

    def __init__(self, **kwargs: Any) -> None:
        super().__init__("controller_node", **kwargs)
        for spec in PARAMETERS:
            self.declare_parameter(spec.name, spec.default, _descriptor(spec))
        self._values = {spec.name: self.get_parameter(spec.name).value for spec in PARAMETERS}
        self._base_dir = Path(os.environ.get("SUSPENSION_ROOT", os.getcwd()))
        setup = build_controller(self._values, base_dir=self._base_dir)  # SetupError: refuse to start
        self._vehicle = setup.vehicle
        self._controller_file = setup.controller_file
        self.runtime = ControllerRuntime(setup.strategy, setup.settings)
        self._mode = self._values["mode"]
        self._stale_timeout_ns = int(self._values["stale_timeout_s"] * 1e9)
        # Periods, and the whole cycle (taking the measurement, update, DDS publish) per update:
        self.statistics = WindowStatistics()
        # Compute time of one update, as reported: schedule, blend, state update, message.
        self.compute_statistics = WindowStatistics()
        # One command message, refilled every update (publish serializes it before returning).
        self._command = ForceCommand()
        self._command_header = self._command.header
        self._latest: Optional[PlantMeasurement] = None
        self._latest_ns = 0
        self._last_sequence: Optional[int] = None
        self._last_update_ns: Optional[int] = None
        self._sequence_gaps = 0
        self._errors = 0
        self._command_pub = self.create_publisher(ForceCommand, self._values["command_topic"], DATA_QOS)
        self._status_pub = self.create_publisher(ControllerStatus, self._values["status_topic"], STATUS_QOS)
        self.add_on_set_parameters_callback(self._on_set_parameters)
        status_period_s = 1.0 / self._values["status_rate_hz"]
        self.loop: Optional[PeriodicLoop] = None
        self._reader_node = None
        if self._mode == "lockstep":
            self._status_every = max(1, round(status_period_s / setup.settings.sample_time_s))
            self.create_subscription(PlantMeasurement, self._values["measurement_topic"], self._on_lockstep, DATA_QOS)
        else:
            # The loop thread takes the measurements itself, from a subscription of a helper node
            # that no executor spins: no executor callback per sample, in another thread,
            # competing with the loop for the interpreter lock.
            self._reader_node = rclpy.create_node(self.get_name() + "_measurement_reader", context=self.context,
                                                  namespace=self.get_namespace())
            self._reader = self._reader_node.create_subscription(
                PlantMeasurement, self._values["measurement_topic"], lambda _msg: None, DATA_QOS)
            self.create_timer(status_period_s, self._publish_status_safely)
            self.loop = PeriodicLoop(setup.settings.sample_time_s, self._realtime_update, self.statistics)
            self.loop.start()
        for note in setup.notes:
            self.get_logger().info(note)
        self.get_logger().info(f"strategy {self._values['strategy']} ({self._controller_file or 'no file'}), "
                               f"mode {self._mode}, force limit {setup.settings.force_limit_n} N")

    # --- measurements and updates -------------------------------------------------
    def _realtime_update(self) -> None:
        handle, msg_type = self._reader.handle, self._reader.msg_type
        while True:  # drain: keep the newest sample
            taken = handle.take_message(msg_type, False)
            if taken is None:
                break
            self._latest = taken[0]
            self._latest_ns = time.monotonic_ns()
        msg = self._latest
        if msg is None:  # nothing to answer before the plant starts
            return
        stale = time.monotonic_ns() - self._latest_ns > self._stale_timeout_ns
        self._update(msg, stale)

    def _on_lockstep(self, msg: PlantMeasurement) -> None:
        start = time.monotonic_ns()
        try:
            if self._last_sequence is not None and msg.sequence > self._last_sequence + 1:
                self._sequence_gaps += msg.sequence - self._last_sequence - 1
            self._last_sequence = msg.sequence
            self._update(msg, False)
            finish = time.monotonic_ns()
            last = self._last_update_ns
            self.statistics.record((start - last) * 1e-9 if last is not None else float("nan"), (finish - start) * 1e-9)
            self._last_update_ns = start
            if self.runtime.updates % self._status_every == 0:
                self._publish_status(msg.header.stamp)
        except Exception as exc:  # noqa: BLE001 - never let an exception escape a callback
            self._report_error(exc)

    def _update(self, msg: PlantMeasurement, stale: bool) -> None:
        start = time.monotonic_ns()
        runtime = self.runtime
        force = runtime.step(msg.deflection_m, msg.deflection_rate_m_s, msg.sprung_accel_m_s2, stale)
        # Fewer lookups (each costs with the cold caches of the 1 kHz loop): the reused
        # command's header, and the strategy's rho and alpha read directly (not through the
        # runtime's properties); the strategy is read after step(), which may switch it.
        strategy = runtime.strategy
        command = self._command
        self._command_header.stamp = msg.header.stamp
        command.measurement_sequence = msg.sequence
        command.force_n = force
        command.rho = strategy.rho
        command.vertex_weights = strategy.alpha
        command.failsafe = runtime.failsafe
        self.compute_statistics.record(math.nan, (time.monotonic_ns() - start) * 1e-9)
        self._command_pub.publish(command)

    # --- status -------------------------------------------------------------------
    def _publish_status_safely(self) -> None:
        try:
            latest = self._latest
            self._publish_status(latest.header.stamp if latest is not None else self.get_clock().now().to_msg())
        except Exception as exc:  # noqa: BLE001
            self._report_error(exc)

    def _publish_status(self, stamp) -> None:
        runtime = self.runtime
        (p_mean, p_p99, p_max), _cycle = self.statistics.take()
        _period, (c_mean, c_p99, c_max) = self.compute_statistics.take()
        status = ControllerStatus()
        status.header.stamp = stamp
        status.strategy = runtime.strategy.name
        status.controller_file = self._controller_file if runtime.strategy.name in ("lti", "lpv") else ""
        status.mode = self._mode
        status.rho = runtime.rho
        status.vertex_weights = runtime.alpha
        status.force_n = runtime.force_n
        status.period_mean_s, status.period_p99_s, status.period_max_s = p_mean, p_p99, p_max
        status.compute_mean_s, status.compute_p99_s, status.compute_max_s = c_mean, c_p99, c_max
        status.updates = runtime.updates
        status.missed_periods = self.loop.missed_periods if self.loop is not None else self._sequence_gaps
        status.stale_inputs = runtime.stale_inputs
        status.invalid_inputs = runtime.invalid_inputs
        status.saturated_updates = runtime.saturated_updates
        status.failsafe_updates = runtime.failsafe_updates
        # Every fault seen since the previous status, so that none shorter than its period is missed.
        status.fault_flags = runtime.take_window_faults()
        status.failsafe_active = runtime.failsafe
        text = describe_faults(status.fault_flags)
        if self.loop is not None and self.loop.body_errors:
            text = (text + "; " if text else "") + f"{self.loop.body_errors} loop errors, last: {self.loop.last_error!r}"
        status.fault_text = text
        self._status_pub.publish(status)

    def _report_error(self, exc: Exception) -> None:
        self._errors += 1
        self.get_logger().error(f"update failed ({self._errors} so far): {exc!r}", throttle_duration_sec=1.0)

    # --- parameters at run time ----------------------------------------------------
    def _on_set_parameters(self, parameters: list) -> SetParametersResult:
        try:
            candidate = dict(self._values)
            for parameter in parameters:
                spec = SPECS.get(parameter.name)
                if spec is None:
                    return SetParametersResult(successful=False, reason=f"unknown parameter '{parameter.name}'")
                if not spec.runtime:
                    return SetParametersResult(successful=False,
                                               reason=f"'{parameter.name}' is read-only at run time: restart the node")
                problem = check_value(spec, parameter.value)
                if problem:
                    return SetParametersResult(successful=False, reason=f"'{parameter.name}': {problem}")
                candidate[parameter.name] = parameter.value
            if self.runtime.transfer_in_progress:
                return SetParametersResult(successful=False, reason="a bumpless transfer is in progress: retry after "
                                           f"transfer_time_s ({self.runtime.settings.transfer_time_s} s)")
            setup = build_controller(candidate, base_dir=self._base_dir, vehicle=self._vehicle)
            self.runtime.request_transfer(setup.strategy, setup.settings)
        except (SetupError, RuntimeError, ValueError) as exc:
            return SetParametersResult(successful=False, reason=str(exc))
        self._values = candidate
        self._controller_file = setup.controller_file
        self._stale_timeout_ns = int(candidate["stale_timeout_s"] * 1e9)
        self.get_logger().info("parameters changed: " + ", ".join(f"{p.name}={p.value!r}" for p in parameters))
        return SetParametersResult(successful=True)

    def stop(self) -> None:
        """Stop the real-time loop and its reader (before the node is destroyed)."""
        if self.loop is not None:
            self.loop.stop()
        if self._reader_node is not None:
            self._reader_node.destroy_node()
            self._reader_node = None


def main(args: Optional[list[str]] = None) -> int:
    """Run the node until Ctrl-C or SIGTERM; 1 when the configuration is refused."""
    rclpy.init(args=args)
    node = None
    try:
        node = ControllerNode()
    except Exception as exc:  # noqa: BLE001 - a refused configuration is a message and exit 1, not a traceback
        print(f"controller_node: refusing to start: {exc}", file=sys.stderr)
        rclpy.try_shutdown()
        return 1
    # SUSPENSION_EXECUTOR=single switches to the SingleThreadedExecutor (for comparisons).
    executor = make_executor(node.context, os.environ.get("SUSPENSION_EXECUTOR", "events"))
    executor.add_node(node)
    try:
        spin_until_shutdown(executor, node.context)
    finally:
        node.stop()
        executor.shutdown()
        node.destroy_node()
        rclpy.try_shutdown()
    return 0


if __name__ == "__main__":
    sys.exit(main())
