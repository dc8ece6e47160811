"""modal_skyhook_node in a real ROS graph: a chassis state and four corner measurements in, four commands out.

The node runs as its own process (``ros2 run suspension_control modal_skyhook_node``); the test
process publishes ChassisState and the four corners' PlantMeasurement of each sample and checks
the four ForceCommand against :class:`suspension_core.modal_skyhook.ModalSkyhookLaw` (with the
leaky-integrator heave estimate), and the fail-safe of a NaN or missing corner. Composed with the
vehicle plant in one process (``ros2 run suspension_control compose``), it answers every sample.
"""
from __future__ import annotations

import math
import threading
import time
from pathlib import Path

import pytest

pytestmark = pytest.mark.ros

REPO = Path(__file__).resolve().parents[2]
PARAMS = REPO / "config" / "nodes" / "controller" / "full_vehicle" / "modal_skyhook.yaml"
PLANT_PARAMS = REPO / "config" / "nodes" / "plant" / "vehicle_mujoco.yaml"
CORNERS = ("front_left", "front_right", "rear_left", "rear_right")


def node_argv(*overrides: str) -> list[str]:
    argv = ["ros2", "run", "suspension_control", "modal_skyhook_node", "--ros-args", "--params-file", str(PARAMS)]
    for item in overrides:
        argv += ["-p", item]
    return argv


class VehicleStandIn:
    """Publishes what the vehicle plant publishes per sample; collects the four corners' commands."""

    def __init__(self, context) -> None:
        import rclpy
        from rclpy.executors import SingleThreadedExecutor
        from rclpy.qos import HistoryPolicy, QoSProfile, ReliabilityPolicy

        from suspension_msgs.msg import ChassisState, ForceCommand, PlantMeasurement

        self.node = rclpy.create_node("vehicle_stand_in", context=context)
        qos = QoSProfile(reliability=ReliabilityPolicy.RELIABLE, history=HistoryPolicy.KEEP_LAST, depth=100)
        self.chassis_pub = self.node.create_publisher(ChassisState, "/suspension/chassis_state", qos)
        self.corner_pubs = [self.node.create_publisher(PlantMeasurement, f"/{c}/suspension/measurement", qos)
                            for c in CORNERS]
        self.commands: dict[int, dict[int, object]] = {}
        self._cond = threading.Condition()
        self.command_subs = [self.node.create_subscription(ForceCommand, f"/{corner}/suspension/force_command",
                                                           lambda msg, i=index: self._on_command(i, msg), qos)
                             for index, corner in enumerate(CORNERS)]
        self.ChassisState, self.PlantMeasurement = ChassisState, PlantMeasurement
        self.executor = SingleThreadedExecutor(context=context)
        self.executor.add_node(self.node)
        self._running = True
        self._thread = threading.Thread(target=self._spin, daemon=True)
        self._thread.start()

    def _spin(self) -> None:
        while self._running:
            self.executor.spin_once(timeout_sec=0.05)

    def _on_command(self, corner: int, msg) -> None:
        with self._cond:
            self.commands.setdefault(msg.measurement_sequence, {})[corner] = msg
            self._cond.notify_all()

    def wait_for_node(self, timeout_s: float = 30.0) -> None:
        """Until every publisher here has matched the node's subscription and every subscription its publisher."""
        deadline = time.monotonic() + timeout_s
        while not (all(p.get_subscription_count() >= 1 for p in [*self.corner_pubs, self.chassis_pub])
                   and all(s.get_publisher_count() >= 1 for s in self.command_subs)):
            assert time.monotonic() < deadline, "modal_skyhook_node did not appear in the graph"
            time.sleep(0.05)

    def publish(self, k: int, pitch_rate: float, roll_rate: float, rates, accels, skip: int | None = None) -> None:
        sec, nanosec = divmod(k * 1_000_000, 1_000_000_000)
        chassis = self.ChassisState()
        chassis.header.stamp.sec, chassis.header.stamp.nanosec = sec, nanosec
        chassis.sequence, chassis.pitch_rate_rad_s, chassis.roll_rate_rad_s = k, pitch_rate, roll_rate
        self.chassis_pub.publish(chassis)
        for index, pub in enumerate(self.corner_pubs):
            if index == skip:
                continue
            msg = self.PlantMeasurement()
            msg.header.stamp.sec, msg.header.stamp.nanosec = sec, nanosec
            msg.header.frame_id = "mujoco_full_vehicle"
            msg.sequence, msg.deflection_rate_m_s, msg.sprung_accel_m_s2 = k, rates[index], accels[index]
            pub.publish(msg)

    def step(self, k: int, *sample, timeout_s: float = 5.0, **options) -> list:
        """Publish sample k and wait for its four commands (in corner order)."""
        self.publish(k, *sample, **options)
        with self._cond:
            assert self._cond.wait_for(lambda: len(self.commands.get(k, {})) == 4, timeout_s), \
                f"no four answers to sample {k}: {sorted(self.commands.get(k, {}))}"
            return [self.commands[k][i] for i in range(4)]

    def close(self) -> None:
        self._running = False
        self._thread.join(2.0)
        self.executor.shutdown()
        self.node.destroy_node()


@pytest.fixture
def vehicle(rclpy_context):
    stand_in = VehicleStandIn(rclpy_context)
    yield stand_in
    stand_in.close()


def sample(k: int):
    """A chassis heaving, pitching and rolling at 1.5 Hz: pitch and roll rates, corner rates and accelerations."""
    t, w = k * 1e-3, 2 * math.pi * 1.5
    return (0.05 * math.cos(w * t), -0.08 * math.sin(w * t), [0.03 * math.sin(w * t + i) for i in range(4)],
            [0.6 * math.cos(w * t + 0.5 * i) for i in range(4)])


def test_four_commands_per_sample_follow_the_law_with_a_fail_safe(start_process, vehicle) -> None:
    from suspension_control.runtime.strategies import LeakyIntegrator
    from suspension_core.full_vehicle import load_full_vehicle
    from suspension_core.modal_skyhook import ModalSkyhookLaw, load_modal_skyhook_parameters

    params = load_modal_skyhook_parameters(REPO / "config" / "controllers" / "modal_skyhook.yaml")
    law = ModalSkyhookLaw(load_full_vehicle(params.vehicle_file), params, 3000.0)
    estimator = LeakyIntegrator(params.velocity_estimator_time_constant_s, 1e-3)
    proc = start_process(node_argv())
    vehicle.wait_for_node()
    for k in range(150):
        pitch_rate, roll_rate, rates, accels = sample(k)
        commands = vehicle.step(k, pitch_rate, roll_rate, rates, accels)
        heave_rate = estimator.update(law.heave_accel_m_s2(accels))
        expected, _ = law.corner_forces(heave_rate, pitch_rate, roll_rate, rates)
        for corner, (cmd, force) in enumerate(zip(commands, expected)):
            assert cmd.measurement_sequence == k and not cmd.failsafe, (k, corner)
            assert math.isnan(cmd.rho) and len(cmd.vertex_weights) == 0
            assert cmd.force_n == pytest.approx(force, rel=1e-9, abs=1e-9), (k, corner)
            assert cmd.header.stamp.nanosec == k * 1_000_000
    # A NaN rate at the rear right: the passive fail-safe at every corner, the NaN corner on its last rate.
    k = 150
    pitch_rate, roll_rate, rates, accels = sample(k)
    held_rate = sample(k - 1)[2][3]
    commands = vehicle.step(k, pitch_rate, roll_rate, rates[:3] + [math.nan], accels)
    assert all(cmd.failsafe for cmd in commands)
    assert [cmd.force_n for cmd in commands] == pytest.approx([-1500.0 * r for r in rates[:3] + [held_rate]])
    # A corner's measurement missing: answered in fail-safe after missing_timeout_s (0.1 s).
    k = 151
    pitch_rate, roll_rate, rates, accels = sample(k)
    commands = vehicle.step(k, pitch_rate, roll_rate, rates, accels, skip=1)
    assert all(cmd.failsafe for cmd in commands)
    held = [rates[0], sample(150)[2][1], rates[2], rates[3]]  # the missing corner on its last rate
    assert [cmd.force_n for cmd in commands] == pytest.approx([-1500.0 * r for r in held])
    # Good again: the law at once.
    commands = vehicle.step(152, *sample(152))
    assert not any(cmd.failsafe for cmd in commands)
    assert proc.running()
    assert proc.stop() == 0  # Ctrl-C: a clean stop
    out = proc.output()
    assert "153 updates, 2 in fail-safe" in out and "Traceback" not in out, out


def test_in_a_composed_graph_it_answers_every_sample_of_the_vehicle_plant(start_process) -> None:
    argv = ["ros2", "run", "suspension_control", "compose",
            "--node", "vehicle_plant_node", "--params-file", str(PLANT_PARAMS),
            "-p", "duration_s:=0.5", "-p", "wait_for_chassis_subscribers:=1",
            "--node", "modal_skyhook_node", "--params-file", str(PARAMS)]
    proc = start_process(argv, name="compose")
    assert proc.wait(timeout=120) == 0, proc.output()
    out = proc.output()
    summary = next((line for line in out.splitlines() if "vehicle_plant_node: done:" in line), None)
    assert summary is not None, out
    for field in ("steps=500", "timeouts=0", "failsafe_steps=0", "controller_losses=0"):
        assert f" {field} " in summary, summary
    # Every sample answered by the law (the 500 steps' and the last measurement), none in fail-safe.
    assert "modal_skyhook_node: 501 updates, 0 in fail-safe" in out and "Traceback" not in out, out


@pytest.mark.parametrize("override, expect", [
    ("corner_namespaces:=['/front_left','/rear_left','/front_right','/rear_right']", "corner_namespaces"),
    ("measurement_topic:=/suspension/measurement", "measurement_topic"),
    ("modal_skyhook_file:=/nowhere/modal.yaml", "modal_skyhook_file"),
    ("force_limt_n:=100.0", "force_limt_n"),
])
def test_bad_parameters_are_refused_in_one_line(start_process, override: str, expect: str) -> None:
    proc = start_process(node_argv(override))
    assert proc.wait(timeout=30) == 2
    out = proc.output()
    assert expect in out and "Traceback" not in out and len(out.strip().splitlines()) == 1, out
