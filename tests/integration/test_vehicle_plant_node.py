"""The full vehicle's graph from `ros2 run` processes: one plant, four unmodified controllers, a recorder.

Each controller is the quarter car's controller_node started with ``-r __ns:=/<corner>``.
In lockstep the run is deterministic (two runs record the same bytes), and the physics is
the expected one: a step up under the left wheels rolls the body left side up, the rear
left wheel meets the step wheelbase / speed after the front left one, the right wheels
never do. A controller in a namespace that is no corner's, and bad input, end the start
in one line.
"""
from __future__ import annotations

import struct
from pathlib import Path

import numpy as np
import pytest

from suspension_control.recording.reader import read_bag
from suspension_core.full_vehicle import CORNERS, load_full_vehicle

pytestmark = [pytest.mark.ros]

REPO = Path(__file__).resolve().parents[2]
PLANT_PARAMS = REPO / "config" / "nodes" / "plant" / "vehicle_mujoco.yaml"
VEHICLE = REPO / "config" / "vehicle" / "renault_scenic_full.yaml"
CHASSIS = "/suspension/chassis_state"
SPEED_M_S, STEP_DISTANCE_M, STEP_HEIGHT_M = 10.0, 3.0, 0.03


def _measurement(corner: str) -> str:
    return f"/{corner}/suspension/measurement"


def _command(corner: str) -> str:
    return f"/{corner}/suspension/force_command"


def _left_step_scenario(tmp_path: Path, duration_s: float) -> Path:
    path = tmp_path / "left_step.yaml"
    path.write_text(f"""scenario:
  name: left_step
  description: "3 cm step up under the left wheels only, at 10 m/s"
  duration_s: {duration_s}
  road_two_track:
    type: step
    speed_m_s: {SPEED_M_S}
    side: left
    distance_m: {STEP_DISTANCE_M}
    height_m: {STEP_HEIGHT_M}
    rise_length_m: 0.05
""")
    return path


def _recorder_argv(bag: Path) -> list[str]:
    return ["ros2", "run", "suspension_control", "recorder", "--ros-args",
            "--params-file", str(REPO / "config" / "nodes" / "recording" / "vehicle_recorder.yaml"),
            "-p", f"output_path:={bag}", "-p", "stop_after_idle_s:=1.0"]


def _controller_argv(namespace: str) -> list[str]:
    return ["ros2", "run", "suspension_control", "controller_node", "--ros-args", "-r", f"__ns:={namespace}",
            "-p", "strategy:=passive", "-p", "mode:=lockstep"]


def _plant_argv(*overrides: str) -> list[str]:
    argv = ["ros2", "run", "quarter_car_sim", "vehicle_plant_node", "--ros-args", "--params-file", str(PLANT_PARAMS)]
    for override in overrides:
        argv += ["-p", override]
    return argv


def _run_graph(start_process, tmp_path: Path, name: str, duration_s: float) -> Path:
    """Plant, four passive controllers and a recorder, in lockstep, to the end; the bag."""
    bag = tmp_path / f"{name}.mcap"
    recorder = start_process(_recorder_argv(bag), name=f"{name}-recorder")
    controllers = [start_process(_controller_argv(f"/{c}"), name=f"{name}-{c}") for c in CORNERS]
    plant = start_process(_plant_argv(f"scenario_file:={_left_step_scenario(tmp_path, duration_s)}",
                                      "wait_for_subscribers:=2", "wait_for_chassis_subscribers:=1",
                                      "recorder_window_steps:=500"), name=f"{name}-plant")
    assert plant.wait(timeout=300) == 0, plant.output()
    assert "vehicle_plant_node: done:" in plant.output() and " timeouts=0 " in plant.output(), plant.output()
    for controller in controllers:
        assert controller.stop() == 0, controller.output()
    assert recorder.wait(timeout=60) == 0, recorder.output()
    return bag


def _column(messages, fmt: str, offset: int) -> np.ndarray:
    """One float64 field of every message (CDR little endian after the 4-byte encapsulation)."""
    return np.array([struct.unpack_from(fmt, m.data, offset)[0] for m in messages])


def _decoded(bag, topic: str, field: str) -> np.ndarray:
    from rclpy.serialization import deserialize_message

    from suspension_msgs.msg import ChassisState, PlantMeasurement

    msg_type = ChassisState if topic == CHASSIS else PlantMeasurement
    return np.array([getattr(deserialize_message(m.data, msg_type), field) for m in bag.topic_messages(topic)])


@pytest.mark.slow
def test_the_full_vehicle_graph_is_deterministic_and_rolls_toward_the_step(start_process, tmp_path: Path) -> None:
    duration_s = 1.5
    first = read_bag(_run_graph(start_process, tmp_path, "first", duration_s))
    second = read_bag(_run_graph(start_process, tmp_path, "second", duration_s))
    samples = int(round(duration_s / 1e-3)) + 1
    topics = [CHASSIS] + [t for c in CORNERS for t in (_measurement(c), _command(c))]
    for topic in topics:
        a, b = [m.data for m in first.topic_messages(topic)], [m.data for m in second.topic_messages(topic)]
        assert len(a) == len(b) == samples, topic
        assert a == b, f"{topic}: the two lockstep runs differ"

    vehicle = load_full_vehicle(VEHICLE)
    t = np.arange(samples) * 1e-3
    front_at_s = STEP_DISTANCE_M / SPEED_M_S
    rear_at_s = front_at_s + vehicle.wheelbase_m / SPEED_M_S

    def first_time(topic: str, field: str, level: float) -> float:
        values = _decoded(first, topic, field)
        return float(t[np.argmax(values > level)]) if np.any(values > level) else float("inf")

    half = STEP_HEIGHT_M / 2
    # The road under each wheel: the left wheels meet the step, the rear one wheelbase / speed later.
    assert first_time(_measurement("front_left"), "road_height_m", half) == pytest.approx(front_at_s + 0.0025, abs=2e-3)
    assert first_time(_measurement("rear_left"), "road_height_m", half) == pytest.approx(rear_at_s + 0.0025, abs=2e-3)
    for corner in ("front_right", "rear_right"):
        assert np.all(_decoded(first, _measurement(corner), "road_height_m") == 0.0), corner
    # The wheels follow: each left wheel rises after its own road does, the rear one delayed by L / v.
    delay = (first_time(_measurement("rear_left"), "unsprung_height_m", 0.01)
             - first_time(_measurement("front_left"), "unsprung_height_m", 0.01))
    assert delay == pytest.approx(vehicle.wheelbase_m / SPEED_M_S, abs=3e-3)
    # The body rolls toward the step's side (left up: roll > 0) and heaves up; the roll rate starts positive.
    roll = _decoded(first, CHASSIS, "roll_rad")
    after = t > front_at_s
    assert roll[after].max() > 5e-3 and roll[after].max() > 5 * -roll[after].min()
    roll_rate = _decoded(first, CHASSIS, "roll_rate_rad_s")
    onset = np.argmax(np.abs(roll_rate) > 0.02)
    assert roll_rate[onset] > 0 and t[onset] > front_at_s
    assert _decoded(first, CHASSIS, "heave_m")[after].max() > 0.0
    # The corner measurement's chassis point is the chassis state's (z - x theta + y phi).
    x, y = vehicle.corner_position_m("front_left")
    expected = (_decoded(first, CHASSIS, "heave_m") - x * _decoded(first, CHASSIS, "pitch_rad")
                + y * roll)
    assert np.allclose(_decoded(first, _measurement("front_left"), "sprung_height_m"), expected, atol=1e-12)


def test_a_controller_in_another_namespace_is_named_at_start(start_process, tmp_path: Path) -> None:
    for namespace in ("/frnt_left", "/front_right", "/rear_left", "/rear_right"):
        start_process(_controller_argv(namespace), name=namespace.strip("/"))
    plant = start_process(_plant_argv("startup_timeout_s:=120.0"), name="plant")
    assert plant.wait(timeout=150) == 1, plant.output()
    lines = [line for line in plant.output().splitlines() if "error:" in line]
    assert len(lines) == 1, plant.output()
    assert ("corner front_left: no controller publishes on /front_left/suspension/force_command, but ForceCommand "
            "goes to /frnt_left/suspension/force_command") in lines[0]
    assert "Traceback" not in plant.output()


def _vehicle_with(tmp_path: Path, old: str, new: str) -> Path:
    text = VEHICLE.read_text()
    assert old in text
    path = tmp_path / "vehicle.yaml"
    path.write_text(text.replace(old, new, 1))
    return path


@pytest.mark.parametrize("case, overrides, expected", [
    ("negative track", lambda tmp: [f"vehicle_file:={_vehicle_with(tmp, 'front_track_m: 1.51', 'front_track_m: -1')}"],
     "front_track_m"),
    ("masses that do not sum",
     lambda tmp: [f"vehicle_file:={_vehicle_with(tmp, 'sprung_mass_kg: 364.9', 'sprung_mass_kg: 300.0')}"],
     "sprung_mass_kg"),
    ("three namespaces", lambda tmp: ["corner_namespaces:=[/a,/b,/c]"], "'corner_namespaces': expected 4 namespaces"),
    ("an absolute corner topic", lambda tmp: ["measurement_topic:=/suspension/measurement"],
     "'measurement_topic': expected a topic relative to the corner namespaces"),
    ("a quarter-car scenario", lambda tmp: [f"scenario_file:={REPO / 'config' / 'scenarios' / 'bump.yaml'}"],
     "road_two_track"),
])
def test_bad_input_is_refused_in_one_line(start_process, tmp_path: Path, case, overrides, expected) -> None:
    plant = start_process(_plant_argv(*overrides(tmp_path)), name="plant")
    assert plant.wait(timeout=60) == 2, plant.output()
    output = plant.output().strip().splitlines()
    assert len(output) == 1 and expected in output[0] and "vehicle_plant_node" in output[0], (case, output)
