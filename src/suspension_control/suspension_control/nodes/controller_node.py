"""controller_node: the suspension controller (passive, skyhook, LTI or LPV H-infinity, semi-active laws).

    controller_node --ros-args --params-file config/nodes/controller/lpv.yaml

Subscribes to PlantMeasurement, publishes ForceCommand and ControllerStatus (topics
and QoS: docs/interfaces.md). The numerical work is in ``suspension_control.runtime``;
this node declares the parameters, converts messages and owns the loop (docs/controller.md).

Threads: the main thread spins the node's executor (the parameter services). The
measurements are answered, and the status published, in a thread of their own, which takes
the measurements from the subscription of a helper node that no executor spins: the
1 kHz loop in real time, a wait on the subscription in lockstep. So a parameter change,
which waits for its files to load and its law to build (in a third thread, at most
``load_timeout_s``), never holds up an answer; the threads share only the interpreter
lock (the switch interval is :data:`SWITCH_INTERVAL_S`).

The parameters are the table :data:`suspension_control.runtime.configuration.PARAMETERS`
(declared, checked at start and at run time, and shown in docs/controller.md from it).
The command-line contract of :mod:`suspension_core.cli`, kept by
:func:`suspension_ros.node_runner.run_node`: a bad params file, an unknown parameter, a
bad value or an invalid file refuse to start with one line naming it, exit code 2;
Ctrl-C and SIGTERM stop it with exit code 0.
"""
from __future__ import annotations

import math
import os
import sys
import threading
import time
from typing import Any, Optional

import rclpy
from builtin_interfaces.msg import Time
from rclpy.node import Node
from rclpy.qos import HistoryPolicy, QoSProfile, ReliabilityPolicy

from suspension_control.runtime.configuration import PARAMETERS, BackgroundBuilder, build_controller, jump_limit_samples
from suspension_control.runtime.loop import PeriodicLoop, WindowStatistics
from suspension_control.runtime.realtime import RealtimeOptions
from suspension_control.runtime.sequence import COUNTER_MAX, DUPLICATE, JUMP, SequenceMonitor, sequence_advance
from suspension_control.runtime.strategies import semi_active_command
from suspension_control.runtime.supervisor import (FAULT_IMPLAUSIBLE_STAMP, FAULT_INPUT_INTERRUPTED, FAULT_SEQUENCE,
                                                   ControllerRuntime, describe_faults)
from suspension_core.cli import one_line
from suspension_core.errors import ConfigError
from suspension_core.parameters import ParameterError
from suspension_msgs.msg import ControllerStatus, ForceCommand, PlantMeasurement
from suspension_ros.node_runner import run_node
from suspension_ros.parameters import declare_table, guard_changes
from suspension_ros.qos import SAMPLE_QOS
from suspension_ros.waiting import SubscriptionWaiter
from suspension_ros.wire import ENCAPSULATION, Unpacker, message_struct

PROGRAM = "controller_node"
#: ForceCommand.damper_command: an active strategy commands none, a semi-active one its map's kind.
_DAMPER_NONE, _DAMPER_DAMPING, _DAMPER_CURRENT = (ForceCommand.DAMPER_COMMAND_NONE, ForceCommand.DAMPER_COMMAND_DAMPING,
                                                  ForceCommand.DAMPER_COMMAND_CURRENT)
#: The strategies that run a vertex-controller file (ControllerStatus.controller_file names it).
FILE_STRATEGIES = ("lti", "lpv", "semi_clipped", "semi_lpv")
STATUS_QOS = QoSProfile(reliability=ReliabilityPolicy.RELIABLE, history=HistoryPolicy.KEEP_LAST, depth=10)
#: The interpreter's thread switch interval in this process [s] (Python's default is 5 ms).
#: A thread waiting for the interpreter lock gets it after at most about this long, so a
#: file being loaded for a run-time change delays an answer by about this much, not by up
#: to 5 ms per wake-up (docs/controller.md "Run-time changes").
SWITCH_INTERVAL_S = 2e-4
#: Plant flags meaning that the plant applied its own fail-safe force over the previous
#: step, not our command: the controller's state no longer matches what the car got.
PLANT_FAILSAFE_FLAGS = PlantMeasurement.FLAG_FAILSAFE_ACTIVE | PlantMeasurement.FLAG_LOCKSTEP_TIMEOUT
#: Longest the lockstep answering thread waits on the subscription before it looks at the
#: stop request and the context again [ns].
_ANSWER_WAIT_NS = 100_000_000
#: Serialized measurements (lockstep) are read with one struct call: the value indices.
_UNPACK_MEASUREMENT = Unpacker(PlantMeasurement)
_SEC, _NANOSEC, _SEQUENCE, _DEFLECTION, _RATE, _ACCEL, _FLAGS = (
    _UNPACK_MEASUREMENT.items.index(name) for name in ("header.stamp.sec", "header.stamp.nanosec", "sequence",
                                                       "deflection_m", "deflection_rate_m_s", "sprung_accel_m_s2",
                                                       "flags"))


def _counter(value: int) -> int:
    """A count as a ControllerStatus uint64 (saturated: never an exception on publication)."""
    return value if value <= COUNTER_MAX else COUNTER_MAX


class ControllerNode(Node):
    """The controller node (see the module docstring).

    Raises
    ------
    UsageError, ParameterError, ConfigError
        An unknown parameter, a bad value or an invalid file (exit code 2 in :func:`main`).
    """

    #: Whether the lockstep measurement subscription takes serialized bytes (see :meth:`_on_lockstep`):
    #: no PlantMeasurement, Header and Time objects built per sample (bench/README.md, "lockstep.py").
    LOCKSTEP_RAW = True

    def __init__(self, executor: Any = None, **kwargs: Any) -> None:
        super().__init__(PROGRAM, **kwargs)
        # executor: the one executor of a composed graph (ros2 run suspension_control compose);
        # the measurements are then answered from its callbacks, not from a thread of our own.
        composed = executor is not None
        # Declared from the table (an unknown parameter refused: the overrides apply to every
        # node of the process, this node is the one to check), the safety envelopes fixed.
        self._values = declare_table(self, PARAMETERS)
        self._start_values = dict(self._values)  # the run-time envelopes' bounds
        setup = build_controller(self._values)  # ParameterError, ConfigError: refuse to start
        self._vehicle = setup.vehicle
        self._controller_file = setup.controller_file
        self._builder = BackgroundBuilder(self._values["load_timeout_s"])
        self.runtime = ControllerRuntime(setup.strategy, setup.settings)
        self._mode = self._values["mode"]
        if composed and self._mode != "lockstep":
            raise ParameterError("mode", "a composed graph runs in lockstep only: give mode:=lockstep "
                                 "(realtime: run the nodes as processes)", PROGRAM)
        self._stale_timeout_ns = int(self._values["stale_timeout_s"] * 1e9)
        self.sequences = SequenceMonitor(setup.settings.sample_time_s, jump_limit_samples(self._values))
        self._applied_sequence: Optional[int] = None
        # Periods, and the whole cycle (taking the measurement, update, DDS publish) per update:
        self.statistics = WindowStatistics()
        # Compute time of one update, as reported: schedule, blend, state update, message.
        self.compute_statistics = WindowStatistics()
        # The command's serializer per number of vertex weights (see _answer).
        self._pack_command: dict[int, Any] = {}
        self._latest: Optional[PlantMeasurement] = None
        self._latest_ns = 0
        self._last_update_ns: Optional[int] = None
        self._errors = 0
        self._command_pub = self.create_publisher(ForceCommand, self._values["command_topic"], SAMPLE_QOS)
        self._status_pub = self.create_publisher(ControllerStatus, self._values["status_topic"], STATUS_QOS)
        guard_changes(self, PARAMETERS, self._start_values, self._apply_changes)
        status_period_s = 1.0 / self._values["status_rate_hz"]
        self._status_every = max(1, round(status_period_s / setup.settings.sample_time_s))
        self.loop: Optional[PeriodicLoop] = None
        self._answering: Optional[threading.Thread] = None
        self._stop_answering = threading.Event()
        self._reader_node = None
        if composed:  # one callback of the graph's executor per measurement, in the plant's thread
            self._reader = self.create_subscription(PlantMeasurement, self._values["measurement_topic"],
                                                    self._on_lockstep, SAMPLE_QOS, raw=self.LOCKSTEP_RAW)
            self._log_start(setup)
            return
        # The answering thread takes the measurements itself, from a subscription of a helper
        # node that no executor spins: no executor callback per sample, and nothing the
        # parameter services do can hold it up.
        self._reader_node = rclpy.create_node(self.get_name() + "_measurement_reader", context=self.context,
                                              namespace=self.get_namespace())
        # Never called (no executor spins the helper node); lockstep takes the serialized bytes.
        self._reader = self._reader_node.create_subscription(
            PlantMeasurement, self._values["measurement_topic"], lambda _msg: None, SAMPLE_QOS,
            raw=self._mode == "lockstep" and self.LOCKSTEP_RAW)
        if self._mode == "lockstep":
            self._answering = threading.Thread(target=self._answer_lockstep, name="controller-lockstep", daemon=True)
            self._answering.start()
        else:
            # The status is published from the loop too (every status period's worth of
            # updates, after the command): it goes on while the main thread waits for a build.
            self._cycles = 0
            # The real-time options (realtime_*; ParameterError for a bad CPU list) are applied
            # in the loop's thread, which logs one line per option: applied, or why not.
            options = RealtimeOptions.from_values(self._values)
            self.loop = PeriodicLoop(setup.settings.sample_time_s, self._realtime_cycle, self.statistics,
                                     options=options, report=self.get_logger().info)
            self.loop.start()
        self._log_start(setup)

    def _log_start(self, setup: Any) -> None:
        for note in setup.notes:
            self.get_logger().info(note)
        self.get_logger().info(f"strategy {self._values['strategy']} ({self._controller_file or 'no file'}), "
                               f"mode {self._mode}, force limit {setup.settings.force_limit_n} N; fail-safe until "
                               f"{setup.settings.recovery_samples} good measurements, then a "
                               f"{setup.settings.transfer_time_s} s transfer")

    # --- measurements and updates -------------------------------------------------
    def _realtime_input_faults(self, msg: PlantMeasurement) -> int:
        """Real time: the plant's fail-safe flags, and a jump since the measurement of the previous update."""
        faults = FAULT_INPUT_INTERRUPTED if msg.flags & PLANT_FAILSAFE_FLAGS else 0
        sequence = msg.sequence
        # More plant time since the previous update than a stale input: the loop was held up
        # (a stopped and resumed controller) or the stream moved (a restarted plant), and the
        # controller's state no longer follows the plant. (In lockstep every measurement is
        # answered, so the sequence monitor alone sees such jumps.)
        if sequence_advance(sequence, self._applied_sequence) > self.sequences.jump_limit:
            faults |= FAULT_INPUT_INTERRUPTED
        self._applied_sequence = sequence
        return faults

    def _realtime_cycle(self) -> None:
        self._realtime_update()
        self._cycles += 1
        if self._cycles % self._status_every == 0:
            self._publish_status_safely()

    def _realtime_update(self) -> None:
        handle, msg_type = self._reader.handle, self._reader.msg_type
        sequences = self.sequences
        faults = 0
        while True:  # drain: keep the newest sample in order
            taken = handle.take_message(msg_type, False)
            if taken is None:
                break
            msg = taken[0]
            kind = sequences.observe(msg.sequence)
            if kind:
                faults |= FAULT_SEQUENCE
                if kind == DUPLICATE:
                    continue
                if kind == JUMP:  # not followed before the next sample confirms it
                    faults |= FAULT_INPUT_INTERRUPTED
                    continue
            if not sequences.stamp_plausible(msg.sequence, msg.header.stamp.sec, msg.header.stamp.nanosec):
                faults |= FAULT_IMPLAUSIBLE_STAMP
            self._latest = msg
            self._latest_ns = time.monotonic_ns()
        msg = self._latest
        if msg is None:  # nothing to answer before the plant starts
            return
        stale = time.monotonic_ns() - self._latest_ns > self._stale_timeout_ns
        self._update(msg, stale, faults | self._realtime_input_faults(msg))

    def _answer_lockstep(self) -> None:
        """The lockstep answering thread: wait on the subscription, answer each measurement."""
        SubscriptionWaiter(self._reader_node, self._reader).serve(
            self._on_lockstep, self._stop_answering, _ANSWER_WAIT_NS, report=self.get_logger().error)

    def _on_lockstep(self, taken: bytes | PlantMeasurement) -> None:
        """Answer one lockstep measurement: its serialized bytes (:attr:`LOCKSTEP_RAW`) or the message."""
        start = time.monotonic_ns()
        try:
            if isinstance(taken, bytes):
                values = _UNPACK_MEASUREMENT(taken)
                sequence, sec, nanosec, flags = values[_SEQUENCE], values[_SEC], values[_NANOSEC], values[_FLAGS]
                deflection_m, rate_m_s, accel_m_s2 = values[_DEFLECTION], values[_RATE], values[_ACCEL]
            else:
                sequence, stamp, flags = taken.sequence, taken.header.stamp, taken.flags
                sec, nanosec = stamp.sec, stamp.nanosec
                deflection_m, rate_m_s = taken.deflection_m, taken.deflection_rate_m_s
                accel_m_s2 = taken.sprung_accel_m_s2
            sequences = self.sequences
            kind = sequences.observe(sequence)
            faults = 0
            if kind:
                faults = FAULT_SEQUENCE
                if kind == DUPLICATE:  # answered already: a second update would step the state twice
                    self.runtime.window_fault_flags |= FAULT_SEQUENCE
                    return
                if kind == JUMP:  # answered (a restarted plant waits for it), in fail-safe
                    faults |= FAULT_INPUT_INTERRUPTED
            if flags & PLANT_FAILSAFE_FLAGS:  # our previous answer was not applied (it timed out)
                faults |= FAULT_INPUT_INTERRUPTED
            if not sequences.stamp_plausible(sequence, sec, nanosec):
                faults |= FAULT_IMPLAUSIBLE_STAMP
            self._answer(sequence, sec, nanosec, deflection_m, rate_m_s, accel_m_s2, False, faults)
            finish = time.monotonic_ns()
            last = self._last_update_ns
            self.statistics.record((start - last) * 1e-9 if last is not None else float("nan"), (finish - start) * 1e-9)
            self._last_update_ns = start
            if self.runtime.updates % self._status_every == 0:
                self._publish_status(Time(sec=sec, nanosec=nanosec))
        except Exception as exc:  # noqa: BLE001 - never let an exception end the answering thread
            self._report_error(exc)

    def _update(self, msg: PlantMeasurement, stale: bool, faults: int) -> None:
        """Answer ``msg`` (a PlantMeasurement): one update, one command published."""
        stamp = msg.header.stamp
        self._answer(msg.sequence, stamp.sec, stamp.nanosec, msg.deflection_m, msg.deflection_rate_m_s,
                     msg.sprung_accel_m_s2, stale, faults)

    def _answer(self, sequence: int, sec: int, nanosec: int, deflection_m: float, rate_m_s: float,
                accel_m_s2: float, stale: bool, faults: int) -> None:
        start = time.monotonic_ns()
        runtime = self.runtime
        force = runtime.step(deflection_m, rate_m_s, accel_m_s2, stale, faults)
        # The strategy's rho and alpha read directly (fewer lookups: each costs with the cold
        # caches of the 1 kHz loop), after step(), which may switch the strategy. The command
        # goes out serialized, one struct call (suspension_ros.wire), its layout per number
        # of vertex weights.
        strategy = runtime.strategy
        alpha = strategy.alpha
        pack = self._pack_command.get(len(alpha))
        if pack is None:
            pack = self._pack_command[len(alpha)] = message_struct(ForceCommand, {"vertex_weights": len(alpha)})[0].pack
        # A semi-active strategy's damper setting (its force: the one it expects of the damper);
        # the active strategies' force as is, NaN damping and current.
        force, damping_n_s_m, current_a = semi_active_command(strategy, force, rate_m_s, runtime.failsafe,
                                                              runtime.settings.failsafe_damping_n_s_m)
        kind = (_DAMPER_DAMPING if damping_n_s_m == damping_n_s_m else
                _DAMPER_CURRENT if current_a == current_a else _DAMPER_NONE)  # x == x: not NaN
        data = pack(ENCAPSULATION, sec, nanosec, 1, b"", sequence, force, kind, damping_n_s_m, current_a,
                    strategy.rho, len(alpha), *alpha, runtime.failsafe)
        self.compute_statistics.record(math.nan, (time.monotonic_ns() - start) * 1e-9)
        self._command_pub.publish(data)

    # --- status -------------------------------------------------------------------
    def _publish_status_safely(self) -> None:
        try:
            latest = self._latest
            self._publish_status(latest.header.stamp if latest is not None else self.get_clock().now().to_msg())
        except Exception as exc:  # noqa: BLE001
            self._report_error(exc)

    def _publish_status(self, stamp) -> None:
        runtime = self.runtime
        sequences = self.sequences
        (p_mean, p_p99, p_max), _cycle = self.statistics.take()
        _period, (c_mean, c_p99, c_max) = self.compute_statistics.take()
        status = ControllerStatus()
        status.header.stamp = stamp
        status.strategy = runtime.strategy.name
        status.controller_file = self._controller_file if runtime.strategy.name in FILE_STRATEGIES else ""
        status.mode = self._mode
        status.rho = runtime.rho
        status.vertex_weights = runtime.alpha
        status.force_n = runtime.force_n
        status.period_mean_s, status.period_p99_s, status.period_max_s = p_mean, p_p99, p_max
        status.compute_mean_s, status.compute_p99_s, status.compute_max_s = c_mean, c_p99, c_max
        status.updates = _counter(runtime.updates)
        status.missed_periods = _counter(self.loop.missed_periods if self.loop is not None else sequences.gap_samples)
        status.stale_inputs = _counter(runtime.stale_inputs)
        status.invalid_inputs = _counter(runtime.invalid_inputs)
        status.saturated_updates = _counter(runtime.saturated_updates)
        status.failsafe_updates = _counter(runtime.failsafe_updates)
        status.sequence_gaps = _counter(sequences.gap_samples)
        status.duplicate_measurements = _counter(sequences.duplicates)
        status.backward_jumps = _counter(sequences.backward_jumps)
        status.forward_jumps = _counter(sequences.forward_jumps)
        status.sequence_wraps = _counter(sequences.wraps)
        status.implausible_stamps = _counter(sequences.implausible_stamps)
        status.interrupted_inputs = _counter(runtime.interrupted_inputs)
        # Every fault seen since the previous status, so that none shorter than its period is missed.
        status.fault_flags = runtime.take_window_faults()
        status.failsafe_active = runtime.failsafe
        text = describe_faults(status.fault_flags)
        if self.loop is not None and self.loop.body_errors:
            errors = f"{self.loop.body_errors} loop errors, last: {self.loop.last_error!r}"
            text = (text + "; " if text else "") + errors
        status.fault_text = text
        self._status_pub.publish(status)

    def _report_error(self, exc: Exception) -> None:
        if not self.context.ok():  # Ctrl-C or SIGTERM mid-update (the context is gone): a stop, not an error
            return
        self._errors += 1
        self.get_logger().error(f"update failed ({self._errors} so far): {exc!r}", throttle_duration_sec=1.0)

    # --- parameters at run time ----------------------------------------------------
    def _apply_changes(self, changes: dict[str, Any]) -> Optional[str]:
        """Build the law of a change (checked by the table) off the answering thread, hand it over bumplessly.

        Returns None when it is applied, else the reason it is refused (one line).
        """
        candidate = {**self._values, **changes}
        if self.runtime.transfer_in_progress:
            return ("a bumpless transfer is in progress: retry after "
                    f"transfer_time_s ({self.runtime.settings.transfer_time_s} s)")
        what = f"parameter 'controller_file' ({candidate['controller_file']})" if "controller_file" in changes \
            else "parameters " + ", ".join(sorted(changes))
        try:
            setup = self._builder.build(candidate, what, vehicle=self._vehicle)
            self.runtime.request_transfer(setup.strategy, setup.settings)
        except (ConfigError, TimeoutError, RuntimeError, ValueError) as exc:
            return one_line(exc)
        self._values = candidate
        self._controller_file = setup.controller_file
        self._stale_timeout_ns = int(candidate["stale_timeout_s"] * 1e9)
        self.sequences.set_jump_limit(jump_limit_samples(candidate))
        self.get_logger().info("parameters changed: " + ", ".join(f"{name}={value!r}"
                                                                  for name, value in changes.items()))
        return None

    def stop(self) -> None:
        """Stop the answering thread (loop or lockstep) and its reader (before the node is destroyed)."""
        if self.loop is not None:
            self.loop.stop()
        if self._answering is not None:
            self._stop_answering.set()
            self._answering.join(2.0)
            self._answering = None
        if self._reader_node is not None:
            self._reader_node.destroy_node()
            self._reader_node = None


def main(args: Optional[list[str]] = None) -> int:
    """Run the node until Ctrl-C or SIGTERM (0); 2 for a refused configuration, 1 for a failure."""
    sys.setswitchinterval(SWITCH_INTERVAL_S)
    # SUSPENSION_EXECUTOR=single switches to the SingleThreadedExecutor (for comparisons).
    return run_node(PROGRAM, ControllerNode, args, executor_kind=os.environ.get("SUSPENSION_EXECUTOR", "events"))


if __name__ == "__main__":
    sys.exit(main())
