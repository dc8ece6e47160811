"""`ros2 run suspension_control demo --config config/demo/full_vehicle.yaml`, end to end and short.

Real processes over DDS: the MuJoCo full vehicle (vehicle_plant_node), one controller_node per
corner started in its corner's namespace, the recorder; then `analyze`. Also as one composed
process, which must record the same measurements; and a corner controller that refuses to
start fails the demo in one line naming the run and the corner.
"""
from __future__ import annotations

import subprocess
from pathlib import Path

import pytest
import yaml

from suspension_control.recording.reader import decode_columns, read_bag
from suspension_core.full_vehicle import CORNERS

pytestmark = [pytest.mark.ros, pytest.mark.slow]

REPO = Path(__file__).resolve().parents[2]
DEMO_FILE = REPO / "config" / "demo" / "full_vehicle.yaml"
BUMP = "config/scenarios/full_vehicle/speed_bump_10ms.yaml"
DURATION_S = 1.5   # the front wheels meet the bump at 1 s, the rear ones 0.27 s later


def _demo_file(tmp_path: Path, labels: tuple[str, ...], rear_left_params: Path | None = None) -> Path:
    """The shipped demo file with only the runs of ``labels`` (every input of the others need not exist)."""
    doc = yaml.safe_load(DEMO_FILE.read_text())
    doc["demo"]["runs"] = [run for run in doc["demo"]["runs"] if run["label"] in labels]
    if rear_left_params is not None:
        for run in doc["demo"]["runs"]:
            run["corner_params"]["rear_left"] = str(rear_left_params)
    path = tmp_path / "full_vehicle.yaml"
    path.write_text(yaml.safe_dump(doc))
    return path


def _demo(config: Path, output: Path, *args: str) -> subprocess.CompletedProcess:
    return subprocess.run(["ros2", "run", "suspension_control", "demo", "--config", str(config), "--scenario", BUMP,
                           "--duration", str(DURATION_S), "--output", str(output), *args],
                          capture_output=True, text=True, timeout=300, cwd=REPO)


def _measurements(bag_path: Path) -> dict[str, list[bytes]]:
    bag = read_bag(bag_path)
    assert bag.complete, bag.problems
    return {c: [m.data.rstrip(b"\0") for m in bag.topic_messages(f"/{c}/suspension/measurement")] for c in CORNERS}


@pytest.fixture(scope="module")
def demo_runs(tmp_path_factory: pytest.TempPathFactory) -> tuple[Path, subprocess.CompletedProcess]:
    tmp = tmp_path_factory.mktemp("full_vehicle_demo")
    out = tmp / "out"
    result = _demo(_demo_file(tmp, ("passive", "lpv", "modal_skyhook")), out)
    assert result.returncode == 0, result.stdout[-3000:] + result.stderr[-3000:]
    return out / "speed_bump_10ms", result


def test_every_corner_and_the_chassis_are_recorded_sample_for_sample(demo_runs) -> None:
    folder, result = demo_runs
    samples = round(DURATION_S * 1000) + 1
    for label in ("passive", "lpv", "modal_skyhook"):
        bag = read_bag(folder / "runs" / f"{label}.mcap")
        assert bag.complete, bag.problems
        for corner in CORNERS:
            for topic in ("measurement", "force_command"):   # lockstep: every sample answered
                assert bag.topics[f"/{corner}/suspension/{topic}"].message_count == samples, (label, corner, topic)
        assert bag.topics["/suspension/chassis_state"].message_count == samples, label
    for label in ("passive", "lpv"):
        # Each corner's controller ran in its namespace as its own process and reported its status.
        bag = read_bag(folder / "runs" / f"{label}.mcap")
        for corner in CORNERS:
            assert bag.topics[f"/{corner}/suspension/controller_status"].message_count > 0, (label, corner)
            log = (folder / "logs" / f"{label}-controller-{corner}.log").read_text()
            assert f"[{corner}.controller_node]" in log, log[-2000:]
    # The modal Skyhook: one node for the vehicle, answering the four corners with its law, not the fail-safe.
    bag = read_bag(folder / "runs" / "modal_skyhook.mcap")
    for corner in CORNERS:
        topic = f"/{corner}/suspension/force_command"
        failsafe = decode_columns(bag.topics[topic], bag.streams[topic])["failsafe"]
        assert failsafe.size == samples and not failsafe.any(), (corner, int(failsafe.sum()))
    log = (folder / "logs" / "modal_skyhook-controller.log").read_text()
    assert f"modal_skyhook_node: {samples} updates, 0 in fail-safe," in log, log[-2000:]
    assert (folder / "report" / "report.md").is_file()
    assert "[speed_bump_10ms/lpv] simulated" in result.stdout   # the progress line


def test_composed_run_records_the_measurements_of_the_processes(demo_runs, tmp_path: Path) -> None:
    folder, _ = demo_runs
    result = _demo(_demo_file(tmp_path, ("lpv",)), tmp_path / "out", "--composed")
    assert result.returncode == 0, result.stdout[-3000:] + result.stderr[-3000:]
    composed = _measurements(tmp_path / "out" / "speed_bump_10ms" / "runs" / "lpv.mcap")
    # Lockstep: the same bytes (but the end padding an in-process reader sees) in one process as in six.
    assert composed == _measurements(folder / "runs" / "lpv.mcap")


def test_a_corner_controller_that_refuses_to_start_fails_the_demo_naming_it(tmp_path: Path) -> None:
    params = yaml.safe_load((REPO / "config/nodes/controller/full_vehicle/rear_passive.yaml").read_text())
    params["/**"]["ros__parameters"]["force_limit_n"] = -1.0
    bad = tmp_path / "rear_left_bad.yaml"
    bad.write_text(yaml.safe_dump(params))
    result = _demo(_demo_file(tmp_path, ("passive",), rear_left_params=bad), tmp_path / "out")
    assert result.returncode == 1, result.stdout[-3000:] + result.stderr[-3000:]
    failed = [line for line in result.stderr.splitlines() if line.startswith("[demo] FAILED")]
    assert failed == ["[demo] FAILED: speed_bump_10ms: [passive] the controller /rear_left exited early (code 2):"], \
        result.stderr
    assert "force_limit_n" in result.stderr and "Traceback" not in result.stderr
