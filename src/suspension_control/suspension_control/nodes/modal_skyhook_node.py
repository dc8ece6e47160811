"""modal_skyhook_node: one controller for the four corners, the modal (heave, pitch, roll) Skyhook.

    ros2 run suspension_control modal_skyhook_node --ros-args \\
        --params-file config/nodes/controller/full_vehicle/modal_skyhook.yaml

It takes the place of the four corner controller nodes. Lockstep: it subscribes to the chassis
state (``/suspension/chassis_state``) and to each corner's measurement
(``<corner namespace>/suspension/measurement``); when it holds the chassis state and the four
measurements of sample k, it publishes the four ForceCommand of k
(``<corner namespace>/suspension/force_command``; ``rho`` NaN, no vertex weights). The law is
:class:`suspension_core.modal_skyhook.ModalSkyhookLaw` (its parameter file:
``modal_skyhook_file``); the heave rate is the quarter car's leaky integrator
(:class:`suspension_control.runtime.strategies.LeakyIntegrator`) of the heave acceleration
fitted to the four corner accelerometers; pitch and roll rates are the chassis state's.

Fail-safe: a sample still incomplete after ``missing_timeout_s`` (a measurement or the chassis
state lost), or one with a non-finite value, is answered with the passive damper
``-failsafe_damping_n_s_m d'`` at every corner (a missing or non-finite corner with its last
good rate), ``failsafe`` set in its commands. A sample left behind by a newer complete one is
dropped (the plant has moved on). At the end (Ctrl-C, SIGTERM) one status line: updates,
fail-safe and saturated updates, dropped samples.

Threads: as controller_node, a thread of its own takes the samples from the subscriptions of a
helper node that no executor spins; the main thread spins the node (its parameter services).
Composed (``ros2 run suspension_control compose``, the ``executor`` argument), the graph's
executor calls the subscriptions and a timer instead. The command-line contract of
:mod:`suspension_core.cli` through :func:`suspension_ros.node_runner.run_node`: a bad
parameter or file refuses to start in one line (exit 2); Ctrl-C exits 0.
"""
from __future__ import annotations

import math
import sys
import threading
import time
from functools import partial
from typing import Any, Optional

import rclpy
from rclpy.node import Node

from suspension_control.runtime.strategies import LeakyIntegrator
from suspension_core.full_vehicle import (DEFAULT_CORNER_NAMESPACES, corner_namespaces_problem, corner_topic,
                                          load_full_vehicle)
from suspension_core.modal_skyhook import ModalSkyhookLaw, load_modal_skyhook_parameters
from suspension_core.parameters import ParameterError, ParameterSpec, ParameterTable
from suspension_core.paths import resolve_path
from suspension_msgs.msg import ChassisState, ForceCommand, PlantMeasurement
from suspension_ros.node_runner import run_node
from suspension_ros.parameters import declare_table
from suspension_ros.qos import SAMPLE_QOS
from suspension_ros.waiting import SubscriptionWaiter
from suspension_ros.wire import ENCAPSULATION, Unpacker, message_struct

PROGRAM = "modal_skyhook_node"

PARAMETERS = ParameterTable(PROGRAM, (
    ParameterSpec("modal_skyhook_file", "config/controllers/modal_skyhook.yaml",
                  "The law's parameters (gains, passive part, estimator, vehicle file)", runtime=False),
    ParameterSpec("corner_namespaces", list(DEFAULT_CORNER_NAMESPACES),
                  "The four corners' namespaces, in the order front_left, front_right, rear_left, rear_right; "
                  "each ends in its corner's name", runtime=False),
    ParameterSpec("measurement_topic", "suspension/measurement", "Each corner's PlantMeasurement, relative to "
                  "its namespace", runtime=False),
    ParameterSpec("command_topic", "suspension/force_command", "Each corner's ForceCommand, relative to its "
                  "namespace", runtime=False),
    ParameterSpec("chassis_topic", "/suspension/chassis_state", "The ChassisState topic", runtime=False),
    ParameterSpec("sample_time_s", 0.001, "Sample time of the heave-rate estimator [s]", 1e-5, 1.0, runtime=False),
    ParameterSpec("force_limit_n", 3000.0, "Bound of each corner's force command [N]", 1.0, 1e5, runtime=False),
    ParameterSpec("failsafe_damping_n_s_m", 1500.0, "Fail-safe passive damper per corner [N s/m]", 0.0, 1e5,
                  runtime=False),
    ParameterSpec("missing_timeout_s", 0.1, "A sample still incomplete this long is answered in fail-safe [s] "
                  "(below the plant's lockstep_timeout_s)", 1e-3, 10.0, runtime=False),
))

_MEASUREMENT = Unpacker(PlantMeasurement)
_M_SEC, _M_NSEC, _M_SEQ, _M_RATE, _M_ACCEL = (_MEASUREMENT.items.index(name) for name in (
    "header.stamp.sec", "header.stamp.nanosec", "sequence", "deflection_rate_m_s", "sprung_accel_m_s2"))
_CHASSIS = Unpacker(ChassisState)
_C_SEC, _C_NSEC, _C_SEQ, _C_PITCH, _C_ROLL = (_CHASSIS.items.index(name) for name in (
    "header.stamp.sec", "header.stamp.nanosec", "sequence", "pitch_rate_rad_s", "roll_rate_rad_s"))
_PACK_COMMAND = message_struct(ForceCommand, {"vertex_weights": 0})[0].pack
#: Longest the answering thread waits on the subscriptions before it looks at the stop request [ns].
_WAIT_NS = 20_000_000
#: Where a sample's chassis state goes in its slots (after the four corners).
_CHASSIS_SLOT = 4


def _decode_measurement(slot: int, data: bytes) -> tuple[int, int, tuple]:
    """A corner's serialized PlantMeasurement: its slot, sequence and (sec, nanosec, rate, accel)."""
    v = _MEASUREMENT(data)
    return slot, v[_M_SEQ], (v[_M_SEC], v[_M_NSEC], v[_M_RATE], v[_M_ACCEL])


def _decode_chassis(data: bytes) -> tuple[int, int, tuple]:
    """A serialized ChassisState: its slot, sequence and (sec, nanosec, pitch rate, roll rate)."""
    v = _CHASSIS(data)
    return _CHASSIS_SLOT, v[_C_SEQ], (v[_C_SEC], v[_C_NSEC], v[_C_PITCH], v[_C_ROLL])


def corner_topics(namespaces: list[str], topic: str, parameter: str) -> list[str]:
    """The four corners' resolved topics; :class:`ParameterError` for a namespace or topic that cannot be one."""
    problem = corner_namespaces_problem(namespaces)
    if problem:
        raise ParameterError("corner_namespaces", problem, PROGRAM)
    if not topic or topic.startswith(("/", "~")):
        raise ParameterError(parameter, f"{topic!r} must be relative to the corner namespaces (the four corners "
                             "cannot share one topic)", PROGRAM)
    return [corner_topic(namespace, topic) for namespace in namespaces]


class ModalSkyhookNode(Node):
    """The modal Skyhook node (see the module docstring).

    Raises
    ------
    UsageError, ParameterError, ConfigError
        An unknown parameter, a bad value or an invalid file (exit code 2 in :func:`main`).
    """

    def __init__(self, executor: Any = None, **kwargs: Any) -> None:
        super().__init__(PROGRAM, **kwargs)
        values = declare_table(self, PARAMETERS)
        namespaces = list(values["corner_namespaces"])
        measurement_topics = corner_topics(namespaces, values["measurement_topic"], "measurement_topic")
        command_topics = corner_topics(namespaces, values["command_topic"], "command_topic")
        path = resolve_path(values["modal_skyhook_file"], source=PROGRAM, field="modal_skyhook_file")
        parameters = load_modal_skyhook_parameters(path)  # ConfigError: refuse to start
        self.law = ModalSkyhookLaw(load_full_vehicle(parameters.vehicle_file), parameters, values["force_limit_n"])
        self.estimator = LeakyIntegrator(parameters.velocity_estimator_time_constant_s, values["sample_time_s"])
        self._failsafe_damping = values["failsafe_damping_n_s_m"]
        self._timeout_ns = int(values["missing_timeout_s"] * 1e9)
        self._publishers = [self.create_publisher(ForceCommand, topic, SAMPLE_QOS) for topic in command_topics]
        # sequence -> [fl, fr, rl, rr, chassis] values (None until taken) and when it was first seen.
        self._pending: dict[int, list] = {}
        self._first_seen_ns: dict[int, int] = {}
        self._last_answered = -1
        self._held = [(0.0, 0.0)] * 4  # each corner's last good (rate, accel): the fail-safe's
        self.updates = self.failsafe_updates = self.saturated_updates = self.dropped_samples = 0
        self.late_messages = 0
        self._stop = threading.Event()
        self._thread: Optional[threading.Thread] = None
        self._reader_node = None
        kinds = [PlantMeasurement] * 4 + [ChassisState]
        topics = measurement_topics + [values["chassis_topic"]]
        self._decodes = [partial(_decode_measurement, slot) for slot in range(4)] + [_decode_chassis]
        if executor is not None:  # composed: the graph's executor calls these
            self._readers = [self.create_subscription(kind, topic, lambda data, decode=decode: self._hold(decode(data)),
                                                      SAMPLE_QOS, raw=True)
                             for kind, topic, decode in zip(kinds, topics, self._decodes)]
            self._timer = self.create_timer(values["missing_timeout_s"] / 2, self._expire)
        else:
            # The answering thread takes the samples itself from the helper node's subscriptions
            # (their callbacks are never called: no executor spins that node).
            self._reader_node = rclpy.create_node(self.get_name() + "_reader", context=self.context,
                                                  namespace=self.get_namespace())
            self._readers = [self._reader_node.create_subscription(kind, topic, lambda _msg: None, SAMPLE_QOS,
                                                                   raw=True) for kind, topic in zip(kinds, topics)]
            self._thread = threading.Thread(target=self._answer_loop, name="modal-skyhook-lockstep", daemon=True)
            self._thread.start()
        p = parameters
        self.get_logger().info(
            f"modal Skyhook ({path}): c_z {p.heave_damping_n_s_m:g} N s/m, c_theta {p.pitch_damping_n_m_s_rad:g} "
            f"and c_phi {p.roll_damping_n_m_s_rad:g} N m s/rad, c0 {p.passive_damping_n_s_m:g} N s/m; corners "
            f"{', '.join(namespaces)}; force limit {values['force_limit_n']:g} N, lockstep")

    # --- taking the samples ---------------------------------------------------------
    def _hold(self, taken: tuple[int, int, tuple]) -> None:
        """Keep a decoded message (its slot, sequence and values); answer its sample once complete."""
        slot, sequence, value = taken
        if sequence <= self._last_answered:
            self.late_messages += 1
            return
        sample = self._pending.get(sequence)
        if sample is None:
            sample = self._pending[sequence] = [None] * 5
            self._first_seen_ns[sequence] = time.monotonic_ns()
        sample[slot] = value
        if all(item is not None for item in sample):
            for older in [k for k in self._pending if k < sequence]:  # the plant has moved on
                self._forget(older)
                self.dropped_samples += 1
            self._answer(sequence, self._forget(sequence))

    def _forget(self, sequence: int) -> list:
        self._first_seen_ns.pop(sequence, None)
        return self._pending.pop(sequence)

    def _expire(self) -> None:
        """Answer, in fail-safe, the oldest sample incomplete for longer than ``missing_timeout_s``."""
        if not self._pending:
            return
        now = time.monotonic_ns()
        for sequence in sorted(self._pending):
            if now - self._first_seen_ns[sequence] >= self._timeout_ns:
                self._answer(sequence, self._forget(sequence))

    def _answer_loop(self) -> None:
        """The answering thread: wait on the five subscriptions, take everything, answer what is complete."""
        SubscriptionWaiter(self._reader_node, self._readers, decode=self._decodes).serve(
            self._hold, self._stop, _WAIT_NS, after_wait=self._expire, report=self.get_logger().error)

    # --- the update -----------------------------------------------------------------
    def _answer(self, sequence: int, sample: list) -> None:
        """Publish the four commands of ``sample`` (its corners, then its chassis state; None if missing)."""
        failsafe = False
        rates, accels = [], []
        stamp = next(item[:2] for item in sample if item is not None)
        for corner in range(4):
            item = sample[corner]
            if item is not None and math.isfinite(item[2]) and math.isfinite(item[3]):
                self._held[corner] = item[2:]
            else:
                failsafe = True
            rate, accel = self._held[corner]
            rates.append(rate)
            accels.append(accel)
        chassis = sample[_CHASSIS_SLOT]
        if chassis is None or not (math.isfinite(chassis[2]) and math.isfinite(chassis[3])):
            failsafe = True
        law = self.law
        heave_rate = self.estimator.update(law.heave_accel_m_s2(accels))
        if failsafe:
            forces = law.passive_forces(rates, self._failsafe_damping)
            self.failsafe_updates += 1
        else:
            forces, saturated = law.corner_forces(heave_rate, chassis[2], chassis[3], rates)
            self.saturated_updates += saturated
        sec, nanosec = stamp
        for publisher, force in zip(self._publishers, forces):
            publisher.publish(_PACK_COMMAND(ENCAPSULATION, sec, nanosec, 1, b"", sequence, force,
                                            ForceCommand.DAMPER_COMMAND_NONE, math.nan, math.nan, math.nan, 0,
                                            failsafe))
        self.updates += 1
        self._last_answered = sequence

    def status_line(self) -> str:
        """The counts of the run, in one line."""
        return (f"{self.updates} updates, {self.failsafe_updates} in fail-safe, {self.saturated_updates} saturated, "
                f"{self.dropped_samples} samples dropped, {self.late_messages} late messages")

    def stop(self) -> None:
        """Stop the answering thread and its reader; log the status line."""
        if self._thread is not None:
            self._stop.set()
            self._thread.join(2.0)
            self._thread = None
        if self._reader_node is not None:
            self._reader_node.destroy_node()
            self._reader_node = None
        print(f"{PROGRAM}: {self.status_line()}", flush=True)


def main(args: Optional[list[str]] = None) -> int:
    """Run the node until Ctrl-C or SIGTERM (0); 2 for a refused configuration, 1 for a failure."""
    return run_node(PROGRAM, ModalSkyhookNode, args)


if __name__ == "__main__":
    sys.exit(main())
