"""Bags of a lockstep run in simulation time, as rosbag2 records with --use-sim-time.

One real 2 s lockstep run (plant node 2-DOF, LPV controller node, recorder with
config/nodes/recording/recorder.yaml, as processes), then:

- rosbags' AnyReader and mcap's reader with the mcap-ros2-support decoder open the bag, and
  every message's log time is its header stamp in simulation time (the controller's
  statuses published before the run, stamped on the wall clock, at the simulation time);
- the replay node at rate 1 plays it in 2 s of wall-clock time (the run itself took less);
- ``bag info`` prints its 2 s, its start and end in simulation time, and each topic's QoS.
"""
from __future__ import annotations

import os
import re
import signal
import time
import warnings
from pathlib import Path

import pytest

pytestmark = [pytest.mark.ros]

REPO = Path(__file__).resolve().parents[2]
PREFIX = f"/sim_time_bag_{os.getpid()}"
TOPICS = tuple(f"{PREFIX}/suspension/{name}" for name in ("measurement", "force_command", "controller_status"))
DURATION_S = 2.0
STEPS = 2001  # samples at 0, 1, ..., 2000 ms


def _stamp_ns(message) -> int:
    return message.header.stamp.sec * 1_000_000_000 + message.header.stamp.nanosec


@pytest.fixture
def lockstep_bag(tmp_path: Path, start_process) -> dict:
    """A 2 s lockstep run recorded with the shipped recorder parameters; its bag and the run's wall time."""
    bag = tmp_path / "run.mcap"
    progress = f"{PREFIX}/recorder_progress"
    controller = start_process(
        ["ros2", "run", "suspension_control", "controller_node", "--ros-args",
         "--params-file", str(REPO / "config/nodes/controller/lpv.yaml"), "-p", "mode:=lockstep",
         "-p", f"measurement_topic:={TOPICS[0]}", "-p", f"command_topic:={TOPICS[1]}",
         "-p", f"status_topic:={TOPICS[2]}"], name="controller")
    recorder = start_process(
        ["ros2", "run", "suspension_control", "recorder", "--ros-args",
         "--params-file", str(REPO / "config/nodes/recording/recorder.yaml"), "-p", f"output_path:={bag}",
         "-p", f"topics:={list(TOPICS)}", "-p", "stop_after_idle_s:=1.0", "-p", f"progress_topic:={progress}"],
        name="recorder")
    plant = start_process(
        ["ros2", "run", "quarter_car_sim", "plant_node", "--ros-args",
         "--params-file", str(REPO / "config/nodes/plant/plant_two_dof.yaml"),
         "-p", f"scenario_file:={REPO / 'config/scenarios/bump.yaml'}", "-p", f"duration_s:={DURATION_S}",
         "-p", f"measurement_topic:={TOPICS[0]}", "-p", f"command_topic:={TOPICS[1]}",
         "-p", f"clock_topic:={PREFIX}/clock", "-p", "wait_for_subscribers:=2",
         "-p", "recorder_window_steps:=500", "-p", f"recorder_progress_topic:={progress}"], name="plant")
    assert plant.wait(timeout=120) == 0, plant.output()
    assert recorder.wait(timeout=30) == 0, recorder.output()
    assert controller.stop(signal.SIGINT) == 0, controller.output()
    output = plant.output()
    assert re.search(rf"\bmeasurements={STEPS}\b", output) and re.search(r"\btimeouts=0\b", output), output
    return {"bag": bag, "run_wall_s": float(re.search(r"\bwall_s=([0-9.]+)", output).group(1))}


@pytest.mark.slow
def test_lockstep_bag_is_in_sim_time_and_replays_in_real_time(lockstep_bag, rclpy_context, capsys) -> None:
    bag = lockstep_bag["bag"]
    check_log_times_are_sim_time(bag)
    check_replay_takes_the_run_duration(bag, rclpy_context, lockstep_bag["run_wall_s"])
    check_bag_info(bag, capsys)


def check_log_times_are_sim_time(bag: Path) -> None:
    from mcap.reader import make_reader
    from mcap_ros2.decoder import DecoderFactory
    from rosbags.highlevel import AnyReader

    with AnyReader([bag]) as reader:
        logged = {t: [] for t in TOPICS}
        for connection, log_time_ns, raw in reader.messages():
            logged[connection.topic].append((log_time_ns, reader.deserialize(raw, connection.msgtype)))
    measurements, commands, statuses = (logged[t] for t in TOPICS)
    assert [m.sequence for _, m in measurements] == list(range(STEPS))
    assert [log for log, _ in measurements] == [k * 1_000_000 for k in range(STEPS)]  # 1 ms steps from 0
    assert all(log == _stamp_ns(m) for log, m in measurements + commands)
    assert len(commands) == STEPS and statuses
    # A status stamped in simulation time is logged at it; one stamped on the wall clock (published
    # before the first measurement) at the simulation time then reached: within the run, never wall time.
    assert all(log == _stamp_ns(s) or _stamp_ns(s) > 10**18 for log, s in statuses)
    assert all(0 <= log <= DURATION_S * 1e9 for log, _ in statuses)
    with open(bag, "rb") as handle, warnings.catch_warnings():
        warnings.simplefilter("ignore", DeprecationWarning)
        reader = make_reader(handle, decoder_factories=[DecoderFactory()])
        decoded = [(channel.topic, message.log_time, ros_msg)
                   for _, channel, message, ros_msg in reader.iter_decoded_messages(topics=list(TOPICS[:2]))]
        statistics = reader.get_summary().statistics
    assert len(decoded) == 2 * STEPS
    assert all(log == _stamp_ns(m) for _, log, m in decoded)
    assert (statistics.message_start_time, statistics.message_end_time) == (0, int(DURATION_S * 1e9))


def check_replay_takes_the_run_duration(bag: Path, context, run_wall_s: float) -> None:
    from rclpy.parameter import Parameter

    from suspension_control.nodes.replay_node import ReplayNode

    node = ReplayNode(context=context, parameter_overrides=[Parameter("bag_path", value=str(bag)),
                                                            Parameter("start_delay_s", value=0.0)])
    try:
        begin = time.monotonic()
        summary = node.play()
        wall_s = time.monotonic() - begin
    finally:
        node.destroy_node()
    assert sum(summary.published.values()) >= 2 * STEPS and not summary.interrupted
    # rate 1 is real time: the 2 s of simulation take 2 s on the wall clock (the run took run_wall_s)
    assert DURATION_S - 0.01 <= summary.span_s <= wall_s < DURATION_S + 0.5, (summary.span_s, wall_s, run_wall_s)


def check_bag_info(bag: Path, capsys) -> None:
    from suspension_control.cli.bag import main

    assert main(["info", str(bag)]) == 0
    out = capsys.readouterr().out
    assert re.search(r"^Storage id:        mcap$", out, re.M)
    assert re.search(r"^Duration:          2\.000000000s$", out, re.M), out
    assert re.search(r"^Start:             .* \(0\.000000000\)$", out, re.M), out
    assert re.search(r"^End:               .* \(2\.000000000\)$", out, re.M), out
    assert re.search(rf"Topic: {re.escape(TOPICS[0])} \| Type: suspension_msgs/msg/PlantMeasurement \| "
                     rf"Count: {STEPS} \| Serialization Format: cdr$", out, re.M), out
    assert out.count("Offered QoS: reliable, volatile") >= 3, out
