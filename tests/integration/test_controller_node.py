"""controller_node in a real ROS graph, driven by an in-process plant stand-in.

The node runs as its own process (``ros2 run suspension_control controller_node``); the
test process publishes PlantMeasurement samples (good, NaN, out of range, or none) and
reads ForceCommand and ControllerStatus, and calls the node's parameter services.
"""
from __future__ import annotations

import math
import threading
import time
from pathlib import Path

import numpy as np
import pytest

pytestmark = pytest.mark.ros

REPO = Path(__file__).resolve().parents[2]
EXAMPLE_LTI = REPO / "config" / "controllers" / "example_lti.yaml"


#: The schedule these tests were written for (the test file's rho1 in [0.1, 0.9]), over
#: config/nodes/controller/lpv.yaml's own (theta in [0, 1] with a lead).
TEST_SCHEDULE = ("rho_min:=0.1", "rho_max:=0.9", "schedule_comfort_fraction:=0.3", "schedule_limit_fraction:=0.7",
                 "schedule_lead_time_s:=0.0")


def controller_argv(params_file: str, *overrides: str) -> list[str]:
    argv = ["ros2", "run", "suspension_control", "controller_node", "--ros-args", "--params-file",
            str(REPO / "config" / "nodes" / "controller" / params_file)]
    for item in overrides:
        argv += ["-p", item]
    return argv


def write_test_lpv_file(path: Path, gains_n_m: tuple[float, float] = (5000.0, 1250.0)) -> Path:
    """A valid two-vertex file over rho1 in [0.1, 0.9]: u_hinf = -(500 (1 + i) + g_i / (s / w + 1)) z_def."""
    from suspension_core.controller_file import (ControllerVertex, VertexControllerSet, design_hash,
                                                 save_vertex_controllers)
    from suspension_core.discretize import discretize
    from suspension_core.state_space import StateSpace
    from suspension_core.vehicle import VehicleParameters

    w = 2 * math.pi * 5.0
    vertices = []
    for index, (rho, gain) in enumerate(zip((0.1, 0.9), gains_n_m)):
        continuous = StateSpace(np.array([[-w]]), np.array([[w]]), np.array([[-gain]]),
                                np.array([[-500.0 * (1 + index)]]))
        vertices.append(ControllerVertex(np.array([rho]), StateSpace.from_system(continuous),
                                         StateSpace.from_system(discretize(continuous, 1e-3, "tustin"))))
    metadata = {"vehicle": VehicleParameters().to_dict()}
    controllers = VertexControllerSet("test_lpv", ("rho1",), np.array([[0.1, 0.9]]), tuple(vertices), 1e-3,
                                      "tustin", 1500.0, 1.0, design_hash(metadata, 1e-3, "tustin", 1500.0), metadata)
    save_vertex_controllers(controllers, path)
    return path


class PlantStandIn:
    """In-process publisher of measurements and reader of commands and status."""

    def __init__(self, context) -> None:
        import rclpy
        from rclpy.executors import SingleThreadedExecutor
        from rclpy.qos import HistoryPolicy, QoSProfile, ReliabilityPolicy

        from suspension_msgs.msg import ControllerStatus, ForceCommand, PlantMeasurement

        self.node = rclpy.create_node("plant_stand_in", context=context)
        qos = QoSProfile(reliability=ReliabilityPolicy.RELIABLE, history=HistoryPolicy.KEEP_LAST, depth=100)
        self.pub = self.node.create_publisher(PlantMeasurement, "/suspension/measurement", qos)
        self.commands: dict[int, object] = {}
        self.command_list: list[object] = []
        self.statuses: list[object] = []
        self._cond = threading.Condition()
        self.node.create_subscription(ForceCommand, "/suspension/force_command", self._on_command, qos)
        self.node.create_subscription(ControllerStatus, "/suspension/controller_status", self._on_status, 10)
        self.msg_type = PlantMeasurement
        self.executor = SingleThreadedExecutor(context=context)
        self.executor.add_node(self.node)
        self._thread = threading.Thread(target=self._spin, daemon=True)
        self._running = True
        self._thread.start()

    def _spin(self) -> None:
        while self._running:
            self.executor.spin_once(timeout_sec=0.05)

    def _on_command(self, msg) -> None:
        with self._cond:
            self.commands[msg.measurement_sequence] = msg
            self.command_list.append(msg)
            self._cond.notify_all()

    def _on_status(self, msg) -> None:
        with self._cond:
            self.statuses.append(msg)
            self._cond.notify_all()

    def wait_for_controller(self, timeout_s: float = 20.0) -> None:
        deadline = time.monotonic() + timeout_s
        while self.pub.get_subscription_count() < 1 or self.node.count_publishers("/suspension/force_command") < 1:
            assert time.monotonic() < deadline, "controller_node did not appear in the graph"
            time.sleep(0.05)
        time.sleep(0.3)  # discovery both ways

    def publish(self, k: int, deflection_m: float, rate_m_s: float, accel_m_s2: float = 0.0) -> None:
        msg = self.msg_type()
        msg.header.stamp.sec, msg.header.stamp.nanosec = divmod(k * 1_000_000, 1_000_000_000)
        msg.sequence = k
        msg.deflection_m, msg.deflection_rate_m_s, msg.sprung_accel_m_s2 = deflection_m, rate_m_s, accel_m_s2
        msg.travel_min_m, msg.travel_max_m = -0.09, 0.05
        self.pub.publish(msg)

    def step(self, k: int, *sample: float, timeout_s: float = 5.0):
        """Lockstep: publish sample k and wait for the command answering it."""
        self.publish(k, *sample)
        with self._cond:
            assert self._cond.wait_for(lambda: k in self.commands, timeout_s), f"no answer to measurement {k}"
            return self.commands[k]

    def wait_status(self, predicate, timeout_s: float = 5.0):
        with self._cond:
            assert self._cond.wait_for(lambda: any(predicate(s) for s in self.statuses), timeout_s), \
                f"no status matching; last: {self.statuses[-1] if self.statuses else None}"
            return next(s for s in reversed(self.statuses) if predicate(s))

    def set_parameters(self, atomically: bool = False, **values):
        """Call the node's set_parameters (or set_parameters_atomically) service."""
        from rcl_interfaces.srv import SetParameters, SetParametersAtomically
        from rclpy.parameter import Parameter

        service = SetParametersAtomically if atomically else SetParameters
        name = "/controller_node/set_parameters" + ("_atomically" if atomically else "")
        client = self.node.create_client(service, name)
        assert client.wait_for_service(timeout_sec=10.0)
        request = service.Request(parameters=[Parameter(k, value=v).to_parameter_msg() for k, v in values.items()])
        future = client.call_async(request)
        deadline = time.monotonic() + 10.0
        while not future.done():
            assert time.monotonic() < deadline, "set_parameters timed out"
            time.sleep(0.01)
        self.node.destroy_client(client)
        result = future.result()
        return [result.result] if atomically else result.results

    def close(self) -> None:
        self._running = False
        self._thread.join(2.0)
        self.executor.shutdown()
        self.node.destroy_node()


def sine(k: int) -> tuple[float, float, float]:
    w = 2 * math.pi * 2.0
    t = k * 1e-3
    return 0.02 * math.sin(w * t), 0.02 * w * math.cos(w * t), -0.5 * math.sin(w * t)


@pytest.fixture
def stand_in(rclpy_context):
    plant = PlantStandIn(rclpy_context)
    yield plant
    plant.close()


# ----------------------------------------------------------------------------- start-up


@pytest.mark.parametrize("problem", ["missing", "corrupt", "wrong_strategy"])
def test_refuses_to_start_with_a_bad_controller_file(start_process, tmp_path: Path, problem: str) -> None:
    if problem == "missing":
        path, expect = tmp_path / "nowhere.yaml", ["parameter 'controller_file'", "nowhere.yaml", "file not found"]
        strategy = "lti"
    elif problem == "corrupt":
        path = tmp_path / "corrupt.yaml"
        path.write_text(EXAMPLE_LTI.read_text().replace("gamma: 0.", "gamma: -0."))
        expect, strategy = ["corrupt.yaml", "gamma"], "lti"
    else:
        path, expect, strategy = EXAMPLE_LTI, ["example_lti.yaml", "lpv"], "lpv"
    proc = start_process(controller_argv("lpv.yaml", f"strategy:={strategy}", f"controller_file:={path}"))
    assert proc.wait(timeout=30) == 2  # bad input: the contract of suspension_core.cli
    out = proc.output()
    for word in expect:
        assert word in out, out
    assert "Traceback" not in out and len(out.strip().splitlines()) == 1, out


# ----------------------------------------------------------------------------- lockstep


def test_lockstep_faults_failsafe_and_recovery(start_process, stand_in, tmp_path: Path) -> None:
    lpv_file = write_test_lpv_file(tmp_path / "lpv.yaml")
    proc = start_process(controller_argv("lpv.yaml", "mode:=lockstep", f"controller_file:={lpv_file}", *TEST_SCHEDULE))
    stand_in.wait_for_controller()
    k = 0
    for k in range(200):
        cmd = stand_in.step(k, *sine(k))
        # Fail-safe from the start until the 20th (recovery_samples) good sample, then the strategy.
        assert cmd.measurement_sequence == k and cmd.failsafe is (k < 19) and len(cmd.vertex_weights) == 2
        assert math.isclose(sum(cmd.vertex_weights), 1.0) and 0.1 <= cmd.rho <= 0.9
        assert cmd.header.stamp.nanosec == (k * 1_000_000) % 1_000_000_000
    bad_samples = [(math.nan, 0.1, 0.0), (0.0, math.inf, 0.0), (0.0, 0.1, -math.inf), (0.5, 0.1, 0.0)]
    for bad in bad_samples:
        k += 1
        cmd = stand_in.step(k, *bad)
        assert cmd.failsafe, bad
        expected_rate = 0.1 if math.isfinite(bad[1]) else sine(199)[1]
        assert cmd.force_n == pytest.approx(-1500.0 * expected_rate), bad
    # Good inputs again: the strategy is back at the 20th (recovery_samples) good sample.
    answers = [stand_in.step(k + 1 + i, *sine(k + 1 + i)) for i in range(250)]
    assert [a.failsafe for a in answers[:19]] == [True] * 19
    assert not any(a.failsafe for a in answers[19:])
    flagged = stand_in.wait_status(lambda s: s.updates == 300)  # its window holds the bad samples
    assert flagged.fault_flags & flagged.FAULT_INVALID_MEASUREMENT and "invalid" in flagged.fault_text
    status = stand_in.wait_status(lambda s: s.updates >= 400)
    assert status.invalid_inputs == len(bad_samples) and status.failsafe_updates == 19 + len(bad_samples) + 19
    assert status.strategy == "lpv" and status.mode == "lockstep" and status.fault_flags == 0
    assert status.controller_file.endswith("lpv.yaml") and status.compute_max_s > 0.0
    assert proc.proc.poll() is None  # never crashed


def test_lockstep_diverged_state_is_flagged_and_reset(start_process, stand_in, tmp_path: Path) -> None:
    """A state output |C x| beyond divergence_force_factor x force_limit_n is a diverged state (1 x 50 N here)."""
    lpv_file = write_test_lpv_file(tmp_path / "lpv.yaml")
    proc = start_process(controller_argv("lpv.yaml", "mode:=lockstep", f"controller_file:={lpv_file}", *TEST_SCHEDULE,
                                         "force_limit_n:=50.0", "divergence_force_factor:=1.0",
                                         "anti_windup:=none"))  # conditioning would hold C x near the bound
    stand_in.wait_for_controller()
    for k in range(130):  # small deflection: |u_hinf| well under 50 N (past the start-up fail-safe and transfer)
        assert stand_in.step(k, 1e-4, 0.0).failsafe is (k < 19)
    # Held 3 cm (rho 0.3): the lagged (state) term builds up toward 0.03 m * 4,060 N/m = 122 N > 50 N.
    answers = [stand_in.step(k, 0.03, 0.01) for k in range(130, 230)]
    first = next(i for i, a in enumerate(answers) if a.failsafe)
    assert 0 < first < 60 and answers[first].force_n == pytest.approx(-15.0)
    status = stand_in.wait_status(lambda s: s.fault_flags & s.FAULT_STATE_DIVERGED, timeout_s=10.0)
    assert "diverged" in status.fault_text and status.failsafe_updates >= 19
    for k in range(230, 430):
        stand_in.step(k, 1e-4, 0.0)
    status = stand_in.wait_status(lambda s: s.updates >= 400)
    assert not status.failsafe_active and status.fault_flags == 0
    cmd = stand_in.step(430, 1e-4, 0.0)
    assert not cmd.failsafe and abs(cmd.force_n) < 1.0  # state reset: back in control from zero
    assert proc.proc.poll() is None


def test_parameter_changes_refused_or_applied_bumplessly(start_process, stand_in, tmp_path: Path) -> None:
    lpv_file = write_test_lpv_file(tmp_path / "lpv.yaml")
    start_process(controller_argv("lpv.yaml", "mode:=lockstep", f"controller_file:={lpv_file}", *TEST_SCHEDULE))
    stand_in.wait_for_controller()
    forces = [stand_in.step(k, *sine(k)).force_n for k in range(200)]
    refused = {
        "force_limit_n": 1e9,                          # read-only (safety), and out of its declared range
        "rho_min": 0.95,                               # in range, but above rho_max
        "mode": "realtime",                            # read-only at run time
        "strategy": "bogus",                           # not a strategy
        "controller_file": str(tmp_path / "none.yaml"),  # missing file
    }
    for name, value in refused.items():
        (result,) = stand_in.set_parameters(**{name: value})
        assert not result.successful and result.reason, name
    assert "rho_max" in stand_in.set_parameters(rho_min=0.95)[0].reason
    assert "none.yaml" in stand_in.set_parameters(controller_file=str(tmp_path / "none.yaml"))[0].reason
    forces += [stand_in.step(k, *sine(k)).force_n for k in range(200, 300)]  # unchanged law
    (result,) = stand_in.set_parameters(atomically=True, strategy="passive", passive_damping_n_s_m=4000.0)
    assert result.successful, result.reason
    # A second change while the transfer runs is refused, saying why.
    (result,) = stand_in.set_parameters(passive_damping_n_s_m=100.0)
    assert not result.successful and "transfer" in result.reason
    forces += [stand_in.step(k, *sine(k)).force_n for k in range(300, 600)]
    steps = np.abs(np.diff(forces))
    own_motion = steps[120:299].max()  # the law alone (after the start-up fail-safe and transfer)
    bound = 2 * 3000.0 * 1e-3 / 0.1
    assert steps[299:].max() <= own_motion + bound
    passive = [-4000.0 * sine(k)[1] for k in range(600)]
    assert forces[450:] == pytest.approx(passive[450:])          # passive in full after the transfer
    assert abs(passive[300] - forces[299]) > own_motion + bound  # an instant switch would have jumped
    status = stand_in.wait_status(lambda s: s.strategy == "passive", timeout_s=10.0)
    assert math.isnan(status.rho) and list(status.vertex_weights) == []


# ----------------------------------------------------------------------------- real time


def test_realtime_loop_stale_measurement_and_recovery(start_process, stand_in, tmp_path: Path) -> None:
    lpv_file = write_test_lpv_file(tmp_path / "lpv.yaml")
    proc = start_process(controller_argv("lpv.yaml", "mode:=realtime", f"controller_file:={lpv_file}", *TEST_SCHEDULE))
    stand_in.wait_for_controller()

    def feed(first: int, seconds: float) -> int:
        k, end = first, time.monotonic() + seconds
        while time.monotonic() < end:
            stand_in.publish(k, *sine(k))
            k += 1
            time.sleep(0.002)
        return k

    k = feed(0, 0.6)
    healthy = stand_in.wait_status(lambda s: s.updates > 300 and not s.failsafe_active)
    assert 0.0005 < healthy.period_mean_s < 0.002 and healthy.compute_mean_s < healthy.period_mean_s
    count_before = len(stand_in.command_list)
    time.sleep(0.3)  # no measurement: stale after 20 ms
    stale = stand_in.wait_status(lambda s: s.fault_flags & s.FAULT_STALE_MEASUREMENT and s.failsafe_active)
    assert stale.stale_inputs > 0 and "stale" in stale.fault_text
    # The loop kept commanding (fail-safe) while the measurements stopped.
    during = stand_in.command_list[count_before:]
    assert len(during) > 100 and during[-1].failsafe
    end = feed(k, 0.5)
    recovered = stand_in.wait_status(lambda s: s.updates > stale.updates and s.fault_flags == 0
                                     and not s.failsafe_active)
    assert recovered.missed_periods >= 0 and proc.proc.poll() is None
    # The first answer to the last sample fed is the strategy's (later ones go stale: fail-safe).
    with stand_in._cond:
        assert stand_in._cond.wait_for(lambda: any(c.measurement_sequence == end - 1 for c in stand_in.command_list), 5.0)
        assert not next(c for c in stand_in.command_list if c.measurement_sequence == end - 1).failsafe


@pytest.mark.parametrize("mode, sig", [("realtime", "SIGTERM"), ("lockstep", "SIGINT")])
def test_clean_shutdown_on_signals(start_process, stand_in, mode: str, sig: str) -> None:
    import signal
    proc = start_process(controller_argv("lpv.yaml", f"mode:={mode}"))
    stand_in.wait_for_controller()
    for k in range(20):
        stand_in.publish(k, *sine(k))
        time.sleep(0.002)
    assert proc.stop(getattr(signal, sig), timeout=10.0) == 0
    out = proc.output()
    assert "Traceback" not in out and "lpv" in out
