"""The plant node with a semi-active damper (actuator_file) against a real controller, recorded.

Processes started with ``ros2 run``, in lockstep, paced on the recorder: the LPV controller's
force requests (pushing ones too) are projected by the plant on the damper's map. On the bag,
every force applied over a step is the map's at the deflection rate that started it: inside the
map and dissipative, with the damper's level and the valve's power recorded with it.
"""
from __future__ import annotations

import os
import re
import signal
from pathlib import Path

import numpy as np
import pytest

pytestmark = [pytest.mark.ros]

REPO = Path(__file__).resolve().parents[2]
BASE = f"/plant_actuators_test_{os.getpid()}"
MEASUREMENT, COMMAND, STATUS = (f"{BASE}/suspension/{name}" for name in ("measurement", "force_command", "status"))
PROGRESS = f"{BASE}/recorder_progress"


def read_topics(bag: Path) -> dict[str, list]:
    """Every message of the bag by topic, decoded by rosbags from the schema in the file."""
    from rosbags.highlevel import AnyReader

    with AnyReader([bag]) as reader:
        by_topic: dict[str, list] = {}
        for connection, _, raw in reader.messages():
            by_topic.setdefault(connection.topic, []).append(reader.deserialize(raw, connection.msgtype))
    return by_topic


@pytest.fixture
def semi_active_run(tmp_path: Path, start_process):
    bag = tmp_path / "semi.mcap"
    controller = start_process(["ros2", "run", "suspension_control", "controller_node", "--ros-args",
                                "--params-file", str(REPO / "config/nodes/controller/lpv.yaml"),
                                "-p", "mode:=lockstep", "-p", f"measurement_topic:={MEASUREMENT}",
                                "-p", f"command_topic:={COMMAND}", "-p", f"status_topic:={STATUS}"],
                               name="controller")
    recorder = start_process(["ros2", "run", "suspension_control", "recorder", "--ros-args", "--params-file",
                              str(REPO / "config/nodes/recording/recorder.yaml"), "-p", f"output_path:={bag}",
                              "-p", f"topics:={[MEASUREMENT, COMMAND, STATUS]}", "-p", "stop_after_idle_s:=1.5",
                              "-p", f"progress_topic:={PROGRESS}"], name="recorder")
    plant = start_process(["ros2", "run", "quarter_car_sim", "plant_node", "--ros-args",
                           "--params-file", str(REPO / "config/nodes/plant/plant_two_dof.yaml"),
                           "-p", "actuator_file:=config/vehicle/actuator_semi_active.yaml",
                           "-p", f"scenario_file:={REPO / 'config/scenarios/bump.yaml'}",
                           "-p", f"measurement_topic:={MEASUREMENT}", "-p", f"command_topic:={COMMAND}",
                           "-p", f"clock_topic:={BASE}/clock", "-p", "wait_for_subscribers:=2",
                           "-p", "recorder_window_steps:=500", "-p", f"recorder_progress_topic:={PROGRESS}"],
                          name="plant")
    assert plant.wait(timeout=120) == 0, plant.output()
    assert recorder.wait(timeout=30) == 0, recorder.output()
    assert controller.stop(signal.SIGINT) == 0, controller.output()
    return bag, plant.output()


@pytest.mark.slow
def test_a_semi_active_plant_applies_only_dissipative_forces_inside_the_map(semi_active_run):
    from suspension_core.damper import dissipative, load_damper_map

    bag, summary = semi_active_run
    damper = load_damper_map(REPO / "config/vehicle/semi_active_damper.yaml")
    topics = read_topics(bag)
    measurements, commands = topics[MEASUREMENT], topics[COMMAND]
    n = int(re.search(r"\bmeasurements=(\d+)\b", summary).group(1))
    assert re.search(r"\btimeouts=0\b", summary) and re.search(r"\bfailsafe_steps=0\b", summary)
    assert [m.sequence for m in measurements] == list(range(n)) and n == 4001
    assert sorted(c.measurement_sequence for c in commands) == list(range(n))
    rate = np.array([m.deflection_rate_m_s for m in measurements])
    applied = np.array([m.applied_force_n for m in measurements])
    level = np.array([m.damper_level for m in measurements])
    power = np.array([m.actuator_power_w for m in measurements])
    asked = np.array([c.force_n for c in sorted(commands, key=lambda c: c.measurement_sequence)])

    # The force over the step [k, k + 1] (measurement k + 1) is the map's at measurement k's rate.
    for k in range(n - 1):
        v, u = rate[k], applied[k + 1]
        soft, hard = damper.force_range_n(v)
        assert min(soft, hard) - 1e-9 <= u <= max(soft, hard) + 1e-9, (k, v, u)
        assert dissipative(u, v), (k, v, u)
        assert u == pytest.approx(damper.force_n(level[k + 1], v), rel=1e-12, abs=1e-12)
    # The controller asked for pushing (u v > 0) and beyond the hard curve: the plant projected it.
    pushing = asked[:-1] * rate[:-1] > 0.0
    assert pushing.sum() > 100 and re.search(r"\bsaturated_steps=[1-9]", summary)
    assert np.all(applied[1:][pushing] * rate[:-1][pushing] <= 0.0)
    assert np.abs(applied[1:] - asked[:-1]).max() > 100.0
    # The level over each step (the valve's first-order response to the projected request) and its i^2 R power.
    level, power = level[1:], power[1:]
    assert np.all((0.0 <= level) & (level <= 1.0)) and level.min() < 0.05 and level.max() > 0.5
    np.testing.assert_allclose(power, [damper.coil_power_w(x) for x in level], rtol=1e-12)
    assert power.max() > 1.0
