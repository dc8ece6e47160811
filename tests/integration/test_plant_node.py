"""The plant node as a real process over DDS, answered by an in-process rclpy responder."""
from __future__ import annotations

import math
import re
import signal
import time
from pathlib import Path

import pytest

pytestmark = pytest.mark.ros

SCENARIO = """\
scenario:
  name: short_step
  duration_s: {duration}
  road: {{type: step, time_s: 0.1, height_m: -0.04}}
"""
DAMPING = 1500.0


def scenario_file(tmp_path: Path, duration: float = 0.6) -> Path:
    path = tmp_path / "short_step.yaml"
    path.write_text(SCENARIO.format(duration=duration))
    return path


class Responder:
    """Answers each measurement from its subscription callback (lockstep partner)."""

    def __init__(self, context, skip=(), nan_at=(), answer_until=None, also_send=None) -> None:
        from rclpy.executors import SingleThreadedExecutor
        from rclpy.node import Node
        from rclpy.qos import HistoryPolicy, QoSProfile, ReliabilityPolicy

        from suspension_msgs.msg import ForceCommand, PlantMeasurement

        # The project's sample QoS (docs/interfaces.md): deeper than any recorder window.
        qos = QoSProfile(reliability=ReliabilityPolicy.RELIABLE, history=HistoryPolicy.KEEP_LAST, depth=2000)
        self.node = Node("test_responder", context=context)
        self.executor = SingleThreadedExecutor(context=context)
        self.executor.add_node(self.node)
        self.skip, self.nan_at, self.answer_until = set(skip), set(nan_at), answer_until
        self.also_send = dict(also_send or {})  # at step k, also send a command answering step also_send[k]
        self.measurements: list = []
        self._cmd_type = ForceCommand
        self._pub = self.node.create_publisher(ForceCommand, "/suspension/force_command", qos)
        self.node.create_subscription(PlantMeasurement, "/suspension/measurement", self._on_measurement, qos)

    def _on_measurement(self, msg) -> None:
        self.measurements.append(msg)
        k = msg.sequence
        if k in self.skip or (self.answer_until is not None and k >= self.answer_until):
            return
        cmd = self._cmd_type()
        cmd.header.stamp = msg.header.stamp
        cmd.measurement_sequence = k
        cmd.force_n = math.nan if k in self.nan_at else -DAMPING * msg.deflection_rate_m_s
        if k in self.also_send:  # before the real answer, so that the plant sees it first
            extra = self._cmd_type()
            extra.measurement_sequence, extra.force_n = self.also_send[k], 2500.0
            self._pub.publish(extra)
        self._pub.publish(cmd)

    def spin_until(self, condition, proc, timeout: float = 60.0) -> None:
        """Spin until ``condition()`` holds (the plant must still be running)."""
        deadline = time.monotonic() + timeout
        while not condition():
            assert proc.proc.poll() is None and time.monotonic() < deadline, proc.output()
            self.executor.spin_once(timeout_sec=0.01)

    def serve(self, proc, timeout: float = 60.0) -> int:
        """Spin until the plant process exits; return its exit code."""
        deadline = time.monotonic() + timeout
        while proc.proc.poll() is None:
            assert time.monotonic() < deadline, f"plant did not finish:\n{proc.output()}"
            self.executor.spin_once(timeout_sec=0.01)
        for _ in range(20):  # anything still in flight
            self.executor.spin_once(timeout_sec=0.005)
        self.node.destroy_node()
        return proc.proc.returncode


def start_plant(start_process, config_dir: Path, scenario: Path, *overrides: str, params: str = "plant_two_dof.yaml"):
    argv = ["ros2", "run", "quarter_car_sim", "plant_node", "--ros-args",
            "--params-file", str(config_dir / "nodes" / "plant" / params), "-p", f"scenario_file:={scenario}"]
    for item in overrides:
        argv += ["-p", item]
    return start_process(argv, name="plant_node")


def summary(output: str, outcome: str = "done") -> dict[str, str]:
    line = next(line for line in output.splitlines() if line.startswith(f"plant_node: {outcome}"))
    return dict(re.findall(r"(\w+)=(\S+)", line))


@pytest.mark.slow
def test_lockstep_exact_counts_and_sequences(rclpy_context, start_process, config_dir, tmp_path):
    from suspension_msgs.msg import PlantMeasurement

    responder = Responder(rclpy_context)
    plant = start_plant(start_process, config_dir, scenario_file(tmp_path))
    assert responder.serve(plant) == 0, plant.output()
    seqs = [m.sequence for m in responder.measurements]
    assert seqs == list(range(601))
    for m in responder.measurements:
        assert m.header.stamp.sec * 1_000_000_000 + m.header.stamp.nanosec == m.sequence * 1_000_000
        assert m.header.frame_id == "two_dof"
        assert m.flags & PlantMeasurement.FLAG_LOCKSTEP_TIMEOUT == 0
    stats = summary(plant.output())
    assert (stats["measurements"], stats["steps"], stats["timeouts"], stats["rejected_commands"]) == ("601", "600", "0", "0")
    # The step at 0.1 s reached the plant and the controller's damping was applied with no delay but one sample.
    m = responder.measurements
    assert m[100].road_height_m == -0.04 and m[99].road_height_m == 0.0
    assert m[150].applied_force_n == pytest.approx(-DAMPING * m[149].deflection_rate_m_s)
    assert min(x.sprung_height_m for x in m) < -0.01


@pytest.mark.slow
def test_lockstep_runs_are_deterministic(rclpy_context, start_process, config_dir, tmp_path):
    fields = ("sequence", "deflection_m", "deflection_rate_m_s", "sprung_accel_m_s2", "sprung_height_m",
              "unsprung_height_m", "road_height_m", "tire_force_n", "applied_force_n", "flags")
    runs = []
    for _ in range(2):
        responder = Responder(rclpy_context)
        plant = start_plant(start_process, config_dir, scenario_file(tmp_path, 0.4))
        assert responder.serve(plant) == 0, plant.output()
        runs.append([tuple(getattr(m, f) for f in fields) for m in responder.measurements])
    assert len(runs[0]) == 401
    assert runs[0] == runs[1]


@pytest.mark.slow
def test_lockstep_timeout_is_counted_and_failsafe_applied(rclpy_context, start_process, config_dir, tmp_path):
    from suspension_msgs.msg import PlantMeasurement

    responder = Responder(rclpy_context, skip={150})
    # The default 0.5 s timeout: a shorter one also trips on the stalls of a loaded machine.
    plant = start_plant(start_process, config_dir, scenario_file(tmp_path, 0.3))
    assert responder.serve(plant) == 0, plant.output()
    m = responder.measurements
    assert [x.sequence for x in m] == list(range(301))
    flagged = [x.sequence for x in m if x.flags & PlantMeasurement.FLAG_LOCKSTEP_TIMEOUT]
    assert flagged == [151]
    assert m[151].flags & PlantMeasurement.FLAG_FAILSAFE_ACTIVE
    assert m[151].applied_force_n == pytest.approx(-DAMPING * m[150].deflection_rate_m_s)  # the passive law
    assert summary(plant.output())["timeouts"] == "1"


def test_nan_command_is_rejected_and_counted(rclpy_context, start_process, config_dir, tmp_path):
    from suspension_msgs.msg import PlantMeasurement

    responder = Responder(rclpy_context, nan_at={120, 121})
    plant = start_plant(start_process, config_dir, scenario_file(tmp_path, 0.3))
    assert responder.serve(plant) == 0, plant.output()
    m = responder.measurements
    rejected = [x.sequence for x in m if x.flags & PlantMeasurement.FLAG_COMMAND_REJECTED]
    assert rejected == [121, 122]
    assert all(math.isfinite(x.applied_force_n) for x in m)
    assert m[122].applied_force_n == pytest.approx(-DAMPING * m[121].deflection_rate_m_s)
    stats = summary(plant.output())
    assert stats["rejected_commands"] == "2" and stats["timeouts"] == "0"


@pytest.mark.slow
def test_realtime_watchdog_applies_and_flags_failsafe(rclpy_context, start_process, config_dir, tmp_path):
    from suspension_msgs.msg import PlantMeasurement

    responder = Responder(rclpy_context, answer_until=300)
    plant = start_plant(start_process, config_dir, scenario_file(tmp_path, 0.8), "watchdog_timeout_s:=0.02",
                        params="plant_two_dof_realtime.yaml")
    t0 = time.monotonic()
    assert responder.serve(plant) == 0, plant.output()
    assert time.monotonic() - t0 > 0.8                       # paced to the wall clock
    # Real time does not wait for a slow subscriber: on a loaded machine a stall longer than
    # the QoS depth may drop samples, so check order and flags, not completeness.
    m = responder.measurements
    seqs = [x.sequence for x in m]
    assert seqs == sorted(set(seqs)) and seqs[-1] == 800
    answered = [x for x in m if 10 <= x.sequence < 300 and not x.flags & PlantMeasurement.FLAG_FAILSAFE_ACTIVE]
    assert answered, "the responder's commands were never applied"
    assert answered[-1].applied_force_n != 0.0
    late = [x for x in m if x.sequence >= 300 + 20 + 15]   # 20 ms watchdog (+ slack for a stall)
    assert late and all(x.flags & PlantMeasurement.FLAG_FAILSAFE_ACTIVE for x in late)
    last, before = m[-1], {x.sequence: x for x in m}.get(799)
    if before is not None:
        assert last.applied_force_n == pytest.approx(-DAMPING * before.deflection_rate_m_s)
    output = plant.output()
    assert "fail-safe force applied" in output
    stats = summary(output)
    assert stats["measurements"] == "801" and int(stats["watchdog_trips"]) >= 1


@pytest.mark.parametrize("override, named", [
    ("pacing:=fast", "pacing"),
    ("force_bound_n:=-5.0", "force_bound_n"),
    ("backend:=adams", "backend"),
    ("vehicle_file:=no/such/vehicle.yaml", "vehicle_file"),
    ("force_bound_nn:=100.0", "unknown parameter 'force_bound_nn'"),   # a typo: refused, not ignored
    ("on_controller_loss:=retry", "on_controller_loss"),
])
def test_bad_parameters_are_refused_naming_them(start_process, config_dir, tmp_path, override, named):
    plant = start_plant(start_process, config_dir, scenario_file(tmp_path), override)
    assert plant.wait(timeout=30) == 2
    output = plant.output()
    assert named in output and "Traceback" not in output


def test_bad_scenario_field_is_named(start_process, config_dir, tmp_path):
    bad = tmp_path / "bad.yaml"
    bad.write_text("scenario:\n  duration_s: 1.0\n  road: {type: step, height_m: high}\n")
    plant = start_plant(start_process, config_dir, bad)
    assert plant.wait(timeout=30) == 2
    assert f"{bad}: field 'scenario.road.height_m'" in plant.output()


def test_startup_timeout_without_subscribers(start_process, config_dir, tmp_path):
    plant = start_plant(start_process, config_dir, scenario_file(tmp_path), "startup_timeout_s:=1.0")
    assert plant.wait(timeout=30) == 1
    assert "startup_timeout_s" in plant.output()


@pytest.mark.slow
def test_runtime_parameter_changes_are_validated(rclpy_context, start_process, config_dir, tmp_path):
    from rclpy.parameter import Parameter
    from rclpy.parameter_client import AsyncParameterClient

    responder = Responder(rclpy_context)
    plant = start_plant(start_process, config_dir, scenario_file(tmp_path, 4.0), params="plant_two_dof_realtime.yaml")
    client = AsyncParameterClient(responder.node, "plant_node")
    deadline = time.monotonic() + 20.0
    while not client.services_are_ready():
        assert time.monotonic() < deadline and plant.proc.poll() is None, plant.output()
        responder.executor.spin_once(timeout_sec=0.05)

    def answer(future):
        while not future.done():
            assert time.monotonic() < deadline, "no answer from the plant's parameter service"
            responder.executor.spin_once(timeout_sec=0.01)
        return future.result()

    def set_one(name, value):
        return answer(client.set_parameters([Parameter(name, value=value)])).results[0]

    assert set_one("watchdog_timeout_s", 0.01).successful          # tightening the safety net: allowed
    loosened = set_one("watchdog_timeout_s", 0.05)                  # loosening it: never, during a run
    assert not loosened.successful and "0.02" in loosened.reason   # refused, naming the start value: the bound
    described = answer(client.describe_parameters(["watchdog_timeout_s"])).descriptors[0]
    assert "run-time envelope" in described.additional_constraints and "0.02" in described.additional_constraints
    assert not set_one("lockstep_timeout_s", 5.0).successful
    refused = set_one("backend", "mujoco")
    assert not refused.successful and "read-only" in refused.reason
    out_of_range = set_one("lockstep_timeout_s", -1.0)
    assert not out_of_range.successful
    assert responder.serve(plant) == 0, plant.output()


@pytest.mark.slow
@pytest.mark.parametrize("backend, tables", [("mujoco", ""), ("two_dof", "config/vehicle/suspension_tables.yaml")])
def test_lockstep_with_mujoco_and_with_tables(rclpy_context, start_process, config_dir, tmp_path, backend, tables):
    responder = Responder(rclpy_context)
    plant = start_plant(start_process, config_dir, scenario_file(tmp_path, 0.3), f"backend:={backend}",
                        f"tables:={tables}" if tables else "tables:=''")
    assert responder.serve(plant) == 0, plant.output()
    m = responder.measurements
    assert [x.sequence for x in m] == list(range(301))
    assert all(x.header.frame_id == backend for x in m)
    assert m[0].deflection_m == pytest.approx(0.0, abs=1e-6)                 # static equilibrium
    assert min(x.sprung_height_m for x in m) < -0.005                          # the step went through
    assert summary(plant.output())["timeouts"] == "0"


def test_unreadable_params_file_is_a_clean_error(start_process, tmp_path):
    plant = start_process(["ros2", "run", "quarter_car_sim", "plant_node", "--ros-args",
                           "--params-file", str(tmp_path / "missing.yaml")], name="plant_node")
    assert plant.wait(timeout=30) == 2
    output = plant.output()
    assert output.strip() == (f"plant_node: error: params file {tmp_path / 'missing.yaml'}: cannot read: "
                              "No such file or directory")   # one line, naming the file


# --- faults mid-run (docs/reliability.md) ---------------------------------------------------

@pytest.mark.slow
def test_a_lost_lockstep_controller_ends_the_run(rclpy_context, start_process, config_dir, tmp_path):
    responder = Responder(rclpy_context, answer_until=200)   # the controller falls silent at step 200
    plant = start_plant(start_process, config_dir, scenario_file(tmp_path, 30.0))
    assert responder.serve(plant) == 1, plant.output()
    output = plant.output()
    assert "plant_node: error: controller lost: no answer for" in output and "since step 200" in output
    assert "Traceback" not in output
    stats = summary(output, "failed")
    # Two 0.5 s lockstep timeouts make the 1 s controller_loss_timeout_s: the run ends there,
    # not 30 simulated seconds later at two steps a second.
    assert (stats["timeouts"], stats["controller_losses"], stats["steps"]) == ("2", "1", "201")


@pytest.mark.slow
def test_a_killed_controller_process_ends_the_run(start_process, config_dir, tmp_path, rclpy_context):
    import signal

    from rclpy.executors import SingleThreadedExecutor
    from rclpy.node import Node
    from rclpy.qos import qos_profile_sensor_data
    from rosgraph_msgs.msg import Clock

    controller = start_process(["ros2", "run", "suspension_control", "responder", "--ros-args",
                                "-p", "damping_n_s_m:=1500.0"], name="responder")
    plant = start_plant(start_process, config_dir, scenario_file(tmp_path, 60.0))
    watcher = Node("test_clock_watcher", context=rclpy_context)   # listens only (no command publisher)
    executor = SingleThreadedExecutor(context=rclpy_context)
    executor.add_node(watcher)
    sim_time = []
    watcher.create_subscription(Clock, "/clock", lambda m: sim_time.append(m.clock.sec), qos_profile_sensor_data)
    deadline = time.monotonic() + 60.0
    while not (sim_time and sim_time[-1] >= 1):   # the run is under way
        assert plant.proc.poll() is None and time.monotonic() < deadline, plant.output()
        executor.spin_once(timeout_sec=0.01)
    controller.stop(signal.SIGKILL)
    assert plant.wait(timeout=60) == 1, plant.output()
    assert "controller lost" in plant.output()
    assert int(summary(plant.output(), "failed")["timeouts"]) == 2


@pytest.mark.slow
def test_on_controller_loss_failsafe_goes_on_at_full_speed_and_returns_to_lockstep(
        rclpy_context, start_process, config_dir, tmp_path):
    from suspension_msgs.msg import PlantMeasurement

    responder = Responder(rclpy_context, skip={200, 201})   # two answers missing: 2 x 0.5 s without any
    plant = start_plant(start_process, config_dir, scenario_file(tmp_path, 1.0), "on_controller_loss:=failsafe")
    assert responder.serve(plant) == 0, plant.output()
    output = plant.output()
    stats = summary(output)
    assert (stats["measurements"], stats["controller_losses"], stats["timeouts"]) == ("1001", "1", "2")
    assert "on_controller_loss = failsafe" in output and "answers are back" in output
    m = responder.measurements
    assert [x.sequence for x in m] == list(range(1001))
    # In fail-safe from the first missing answer until the plant, running ahead at full speed,
    # took an answer again; lockstep (and the law) after that, to the end.
    failsafe = [x.sequence for x in m if x.flags & PlantMeasurement.FLAG_FAILSAFE_ACTIVE]
    assert failsafe == list(range(201, failsafe[-1] + 1)) and failsafe[-1] < 900
    assert all(not x.flags & PlantMeasurement.FLAG_LOCKSTEP_TIMEOUT for x in m[failsafe[-1] + 1:])


def test_a_command_answering_an_unexpected_step_is_ignored_and_counted(rclpy_context, start_process, config_dir,
                                                                       tmp_path):
    # A command answering measurement 10^9 (from a stray or faulty node) used to make the plant
    # stop waiting for answers; one answering an old step is late. Both are ignored and counted.
    responder = Responder(rclpy_context, also_send={50: 10**9, 60: 55})
    plant = start_plant(start_process, config_dir, scenario_file(tmp_path, 0.3))
    assert responder.serve(plant) == 0, plant.output()
    stats = summary(plant.output())
    assert (stats["unexpected_commands"], stats["late_commands"], stats["timeouts"]) == ("1", "1", "0")
    m = responder.measurements
    assert m[51].applied_force_n == pytest.approx(-DAMPING * m[50].deflection_rate_m_s)  # not the stray 2500 N
    assert m[61].applied_force_n == pytest.approx(-DAMPING * m[60].deflection_rate_m_s)


@pytest.mark.slow
def test_a_second_plant_on_the_same_domain_ends_both_runs(rclpy_context, start_process, config_dir, tmp_path):
    from rclpy.qos import qos_profile_sensor_data
    from rosgraph_msgs.msg import Clock

    responder = Responder(rclpy_context)
    first = start_plant(start_process, config_dir, scenario_file(tmp_path, 60.0))
    sim_time = []
    responder.node.create_subscription(Clock, "/clock", lambda m: sim_time.append(m.clock.sec), qos_profile_sensor_data)
    responder.spin_until(lambda: sim_time and sim_time[-1] >= 1, first)
    second = start_plant(start_process, config_dir, scenario_file(tmp_path, 60.0))
    assert responder.serve(second) == 1, second.output()
    assert responder.serve(first) == 1, first.output()
    for plant in (first, second):
        output = plant.output()
        assert "foreign publishers on this domain: 2 on /suspension/measurement" in output, output
        assert "Traceback" not in output


@pytest.mark.slow
def test_lockstep_waits_for_a_stalled_recorder_and_the_bag_loses_nothing(rclpy_context, start_process, config_dir,
                                                                        tmp_path):
    import os
    import signal

    from suspension_control.analysis.integrity import check_bag

    bag = tmp_path / "run.mcap"
    recorder = start_process(["ros2", "run", "suspension_control", "recorder", "--ros-args", "--params-file",
                              str(config_dir / "nodes" / "recording" / "recorder.yaml"), "-p", f"output_path:={bag}",
                              "-p", "stop_after_idle_s:=1.0"], name="recorder")
    responder = Responder(rclpy_context)
    plant = start_plant(start_process, config_dir, scenario_file(tmp_path, 4.0), "wait_for_subscribers:=2",
                        "recorder_window_steps:=300")
    responder.spin_until(lambda: len(responder.measurements) > 500, plant)
    # Stop the recorder (the whole process group: `ros2 run` and the node) for as long as the
    # plant needs to notice; without flow control it would outrun the 2000-sample queues.
    os.killpg(recorder.proc.pid, signal.SIGSTOP)
    try:
        responder.spin_until(lambda: "waiting for the recorder" in plant.output(), plant)
    finally:
        os.killpg(recorder.proc.pid, signal.SIGCONT)
    assert responder.serve(plant) == 0, plant.output()
    assert int(summary(plant.output())["recorder_waits"]) >= 1
    assert recorder.wait(timeout=60) == 0, recorder.output()
    integrity = check_bag(bag, expected_duration_s=4.0)
    assert integrity.complete, integrity.verdict
    assert (integrity.measurements, integrity.commands, integrity.missing) == (4001, 4001, 0)


@pytest.mark.parametrize("after_steps", [1, 97, 503, 1511])
def test_ctrl_c_in_the_middle_of_a_lockstep_run_exits_0(rclpy_context, start_process, config_dir, tmp_path,
                                                       after_steps):
    """Ctrl-C stops a stepping plant cleanly wherever it lands: in a publish, a take or the wait.

    rclpy's handler shuts the context down at once, so a publish or take in flight fails before
    KeyboardInterrupt arrives; that is the stop the user asked for (exit 0), not a failure.
    """
    plant = start_plant(start_process, config_dir, scenario_file(tmp_path, 60.0))
    responder = Responder(rclpy_context)
    responder.spin_until(lambda: len(responder.measurements) >= after_steps, plant)
    plant.proc.send_signal(signal.SIGINT)
    code = responder.serve(plant)
    assert code == 0 and "Traceback" not in plant.output() and "error" not in plant.output(), plant.output()
