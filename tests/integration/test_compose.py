"""The composed graph (`ros2 run suspension_control compose`, `demo --composed`).

Plant, controller and recorder as nodes of one process on one executor must record the
same streams, message for message and byte for byte, as the three processes of the
multi-process graph; bad input is refused in one line naming the node (exit 2); Ctrl-C
ends the run with a valid bag (exit 0).
"""
from __future__ import annotations

import signal
import subprocess
import time
from pathlib import Path

import pytest

from suspension_control.cli.demo import build_run_specs, load_demo_config
from suspension_control.experiment import compose_argv, run_closed_loop
from suspension_control.recording.reader import read_bag

pytestmark = [pytest.mark.ros]

REPO = Path(__file__).resolve().parents[2]
DEMO_FILE = REPO / "config" / "demo" / "bump_comparison.yaml"
MEASUREMENT, COMMAND = "/suspension/measurement", "/suspension/force_command"


def _demo_specs(out: Path, backend: str, label: str, duration_s: float, composed: bool):
    demo = load_demo_config(DEMO_FILE)
    demo["backend"] = backend
    demo["duration_s"] = duration_s
    # The reference step starts at t = 1 s: a few seconds see the whole transient.
    return build_run_specs(demo, out, only={label}, composed=composed)[0]


def _streams(bag_path: Path) -> dict[str, list[bytes]]:
    """The recorded CDR per topic; every message of the bag must decode with rosbags, as outside ROS."""
    from rosbags.highlevel import AnyReader

    bag = read_bag(bag_path)
    assert bag.complete, bag.problems
    with AnyReader([bag_path]) as reader:
        decoded = sum(1 for connection, _, raw in reader.messages() if reader.deserialize(raw, connection.msgtype))
    assert decoded == bag.message_count
    return {topic: [m.data for m in bag.topic_messages(topic)] for topic in (MEASUREMENT, COMMAND)}


@pytest.mark.slow
@pytest.mark.parametrize("backend,label", [("mujoco", "lpv"), ("two_dof", "skyhook")])
def test_composed_streams_are_those_of_three_processes(tmp_path: Path, backend: str, label: str) -> None:
    separate = _demo_specs(tmp_path / "processes", backend, label, 3.0, composed=False)
    composed = _demo_specs(tmp_path / "composed", backend, label, 3.0, composed=True)
    run_closed_loop(separate)
    result = run_closed_loop(composed)
    assert "plant_node: done:" in result.plant_output and "recorder: stopped" in result.plant_output
    expected, got = _streams(separate.bag_path), _streams(composed.bag_path)
    for topic in (MEASUREMENT, COMMAND):
        assert len(got[topic]) == len(expected[topic]) == 3001, topic
        first_difference = next((i for i, (a, b) in enumerate(zip(expected[topic], got[topic]))
                                 if not _same_cdr(a, b)), None)
        assert first_difference is None, f"{topic}: message {first_difference} differs"


def _same_cdr(a: bytes, b: bytes) -> bool:
    """The same CDR bytes, but for the end padding: Fast DDS hands an in-process reader the
    payload padded to a multiple of 4 bytes (up to 3 zero bytes after the last field, which
    every reader ignores), a reader in another process the bytes without it."""
    short, long = sorted((a, b), key=len)
    return long[:len(short)] == short and len(long) - len(short) < 4 and not long[len(short):].strip(b"\0")


def test_without_a_recorder_window_the_bag_holds_every_message(tmp_path: Path) -> None:
    """The plant does not wait for the recorder: the last answer's copy to the recorder is still
    queued when the plant is done, and must reach the bag before it closes."""
    bag_path = tmp_path / "windowless.mcap"
    spec = _demo_specs(tmp_path, "two_dof", "lpv", 2.0, composed=True)
    spec.plant.overrides["recorder_window_steps"] = 0
    spec.recorder.overrides["output_path"] = str(bag_path)
    result = subprocess.run(compose_argv([spec.plant, spec.controller, spec.recorder]), capture_output=True,
                            text=True, cwd=REPO, timeout=300)
    assert result.returncode == 0, result.stdout + result.stderr
    bag = read_bag(bag_path)
    assert bag.topics[MEASUREMENT].message_count == bag.topics[COMMAND].message_count == 2001


def test_a_graph_refused_at_start_leaves_no_bag(tmp_path: Path) -> None:
    bag_path = tmp_path / "never.mcap"
    argv = ["ros2", "run", "suspension_control", "compose",
            "--node", "recorder", "--params-file", "config/nodes/recording/recorder.yaml",
            "-p", f"output_path:={bag_path}",
            "--node", "plant_node", "--params-file", "config/nodes/plant/plant_two_dof.yaml", "-p", "duration_s:=-1.0"]
    result = subprocess.run(argv, capture_output=True, text=True, cwd=REPO, timeout=120)
    assert result.returncode == 2 and "plant_node: parameter 'duration_s'" in result.stderr, result.stderr
    assert not bag_path.exists()


def test_composed_run_stops_on_ctrl_c_with_a_valid_bag(tmp_path: Path, start_process) -> None:
    bag_path = tmp_path / "interrupted.mcap"
    spec = _demo_specs(tmp_path, "two_dof", "passive", 600.0, composed=True)
    spec.recorder.overrides["output_path"] = str(bag_path)
    graph = start_process(compose_argv([spec.plant, spec.controller, spec.recorder]), name="compose")
    # Ctrl-C once the run is under way and the recorder has closed a chunk or two (flush_interval_s).
    deadline = time.monotonic() + 120.0
    while not ("running step_reference" in graph.output() and bag_path.exists()
               and bag_path.stat().st_size > 16_384):
        assert graph.running() and time.monotonic() < deadline, graph.output()
        time.sleep(0.05)
    graph.stop(signal.SIGINT, timeout=30.0)
    assert graph.proc.returncode == 0, graph.tail()
    out = graph.output()
    assert "plant_node: interrupted:" in out, out
    bag = read_bag(bag_path)
    assert bag.complete and bag.topics[MEASUREMENT].message_count > 0, bag.problems


@pytest.mark.parametrize("nodes,expected", [
    ([("plant_nod", [])], "compose: error: refusing to start: unknown component 'plant_nod' (known: controller_node, modal_skyhook_node, plant_node, recorder, vehicle_plant_node)"),
    ([], "compose: error: no node given"),
    ([("plant_node", ["--params-file", "does/not/exist.yaml"])], "compose: error: refusing to start: plant_node: params file does/not/exist.yaml: cannot read"),
    ([("plant_node", ["--params-file", "config/nodes/plant/plant_two_dof.yaml", "-p", "pacing:=realtime"])],
     "compose: error: refusing to start: plant_node: parameter 'pacing': a composed graph runs in lockstep only"),
    ([("controller_node", ["--params-file", "config/nodes/controller/lpv.yaml"])],
     "compose: error: refusing to start: controller_node: parameter 'mode': a composed graph runs in lockstep only"),
    ([("recorder", ["-p", "no_such_parameter:=1"])],
     "compose: error: refusing to start: recorder: unknown parameter 'no_such_parameter'"),
    ([("plant_node", []), ("plant_node", [])],
     "compose: error: refusing to start: 2 nodes drive the graph (plant_node, plant_node)"),
    ([("plant_node", ["--ros-args", "-p", "duration_s:=0.1"])],
     "compose: error: -p in the final --ros-args section would reach no node"),
])
def test_bad_graphs_are_refused_in_one_line(nodes, expected: str) -> None:
    argv = ["ros2", "run", "suspension_control", "compose"]
    for component, args in nodes:
        argv += ["--node", component, *args]
    result = subprocess.run(argv, capture_output=True, text=True, cwd=REPO, timeout=120)
    lines = [line for line in (result.stdout + result.stderr).splitlines() if line.strip()]
    assert result.returncode == 2, lines
    assert len(lines) == 1 and lines[0].startswith(expected), lines
    assert "Traceback" not in result.stderr
