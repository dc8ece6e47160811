"""Run integrity from real bags written with the project's writer: complete runs, gaps,
duplicates from two interleaved plants, lockstep timeouts, restarts, foreign publishers,
damaged files; and what `analyze` reports and exits with for each."""
from __future__ import annotations

import csv
import warnings
from pathlib import Path
from typing import Iterable, Sequence

import numpy as np
import pytest

from suspension_control.analysis import analyze_bags, check_bag, load_run
from suspension_control.analysis.integrity import MAX_STREAMS, SHOWN_RANGES
from suspension_control.analysis.synthetic import simulate_step, write_synthetic_bag
from suspension_control.cli.analyze import main as analyze_main
from suspension_control.recording import BagWriter, QosProfile, recover_bag
from suspension_control.recording.cdr import MessageEncoder
from suspension_core.cli import EXIT_FAILURE, EXIT_OK

M_TYPE, C_TYPE, S_TYPE = ("suspension_msgs/msg/PlantMeasurement", "suspension_msgs/msg/ForceCommand",
                          "suspension_msgs/msg/ControllerStatus")
M_TOPIC, C_TOPIC, S_TOPIC = "/suspension/measurement", "/suspension/force_command", "/suspension/controller_status"
TIMEOUT, FAILSAFE = 16, 1
N = 2001  # 2 s at 1 kHz: samples 0..2000
ENCODER = MessageEncoder()


def _stamp(seq: int) -> dict:
    ns = seq * 1_000_000
    return {"sec": ns // 10**9, "nanosec": ns % 10**9}


def measurement(seq: int, flags: int = 0, plant: int = 0, stamp: int | None = None) -> tuple[str, bytes]:
    """Sample ``seq`` of plant number ``plant`` (another plant: another road under the car),
    stamped ``seq`` ms (or ``stamp`` ms)."""
    road = -0.04 if seq >= 1000 else 0.0
    return M_TOPIC, ENCODER.serialize(M_TYPE, {
        "header": {"stamp": _stamp(seq if stamp is None else stamp), "frame_id": "two_dof"}, "sequence": seq, "flags": flags,
        "sprung_height_m": 0.5 * road + 1e-3 * plant, "road_height_m": road + 1e-3 * plant,
        "deflection_m": 1e-6 * (seq % 97) + 1e-3 * plant, "tire_force_n": 3000.0, "wheel_in_contact": True,
        "travel_min_m": -0.09, "travel_max_m": 0.05})


def command(seq: int, force_n: float = 10.0) -> tuple[str, bytes]:
    return C_TOPIC, ENCODER.serialize(C_TYPE, {"header": {"stamp": _stamp(seq)}, "measurement_sequence": seq,
                                               "force_n": force_n, "rho": float("nan")})


def status(seq: int, updates: int, mode: str = "lockstep") -> tuple[str, bytes]:
    return S_TOPIC, ENCODER.serialize(S_TYPE, {"header": {"stamp": _stamp(seq)}, "strategy": "passive",
                                               "mode": mode, "updates": updates, "rho": float("nan")})


def lockstep_messages(sequences: Iterable[int], flags: dict[int, int] | None = None,
                      mode: str = "lockstep") -> list[tuple[str, bytes]]:
    """Measurement, its answer and every 100th a status, as a lockstep graph records them."""
    out = []
    for seq in sequences:
        out.append(measurement(seq, (flags or {}).get(seq, 0)))
        out.append(command(seq))
        if seq % 100 == 0:
            out.append(status(seq, seq + 1, mode))
    return out


def write_run(path: Path, messages: Sequence[tuple[str, bytes]], publishers: dict[str, int] | None = None) -> Path:
    """A bag of ``messages`` in this (receive) order, with ``publishers[topic]`` offered QoS profiles."""
    publishers = publishers or {}
    with BagWriter(path, flush_interval_s=0, chunk_size_bytes=64 * 1024) as bag:
        for topic, type_name in ((M_TOPIC, M_TYPE), (C_TOPIC, C_TYPE), (S_TOPIC, S_TYPE)):
            bag.add_topic(topic, type_name, [QosProfile()] * publishers.get(topic, 1))
        for i, (topic, data) in enumerate(messages):
            bag.write(topic, data, 1_700_000_000_000_000_000 + i * 100_000)
    return path


@pytest.fixture(scope="module")
def runs(tmp_path_factory: pytest.TempPathFactory) -> dict[str, Path]:
    folder = tmp_path_factory.mktemp("integrity")
    out: dict[str, Path] = {}
    out["complete"] = write_run(folder / "complete.mcap", lockstep_messages(range(N)))
    lost = set(range(500, 520)) | {777} | set(range(1500, 1503)) | {1900}
    out["gap"] = write_run(folder / "gap.mcap", lockstep_messages(k for k in range(N) if k not in lost))
    # Two demos on one domain: plant B starts 300 samples after plant A, both answered by
    # both controllers, and each recorder gets both streams interleaved.
    mixed = []
    for k in range(N + 300):
        for plant, seq in ((0, k), (1, k - 300)):
            if 0 <= seq < N:
                mixed += [measurement(seq, plant=plant), command(seq)]
    out["interleaved"] = write_run(folder / "interleaved.mcap", mixed)
    out["timeouts"] = write_run(folder / "timeouts.mcap", lockstep_messages(
        range(N), flags={k: TIMEOUT | FAILSAFE for k in (53, 54, 1200)}))
    return out


def test_a_complete_lockstep_run(runs) -> None:
    check = check_bag(runs["complete"], expected_duration_s=2.0)
    assert check.complete and check.verdict == "complete: samples 0..2000, 2001 commands (lockstep)"
    assert (check.mode, check.samples, check.first_sequence, check.last_sequence) == ("lockstep", N, 0, N - 1)
    assert check.missing == check.duplicates == check.backward_jumps == check.lockstep_timeouts == 0
    assert check.commands == N and check.unanswered_measurements == check.repeated_answers == 0
    assert (check.measurement_publishers, check.command_publishers) == (1, 1) and not check.foreign_publisher


def test_a_run_with_gaps_names_the_first_ranges(runs) -> None:
    check = check_bag(runs["gap"])
    assert not check.complete and check.missing == 25 and check.gaps == 4
    assert check.gap_ranges == ((500, 519), (777, 777), (1500, 1502))[:SHOWN_RANGES]
    assert check.verdict == "incomplete: 25 samples missing in 4 gaps (sequence 500-519, 777, 1500-1502, ...)"
    assert check.last_sequence == N - 1 and not check.foreign_publisher


def test_two_interleaved_plants_are_a_foreign_publisher(runs) -> None:
    check = check_bag(runs["interleaved"])
    assert not check.complete and check.foreign_publisher
    assert check.measurements == 2 * N and check.samples == N and check.duplicates == N
    assert check.conflicting_duplicates == N           # every sample differs between the two plants
    assert check.streams == 2 and check.backward_jumps > 1000
    assert check.repeated_answers == N                 # every measurement answered by two controllers
    assert "2 interleaved measurement streams (another plant publishing on /suspension/measurement?)" in check.reasons
    assert f"{N} duplicate samples, {N} sequence numbers recorded with different content" in check.reasons


def test_lockstep_timeouts(runs) -> None:
    check = check_bag(runs["timeouts"])
    assert check.lockstep_timeouts == 3 and check.failsafe_samples == 3 and check.missing == 0
    assert check.reasons == ("3 lockstep timeouts (the plant stepped without an answer)",)


def test_a_repeated_message_is_a_duplicate_but_not_a_foreign_publisher(tmp_path: Path) -> None:
    messages = lockstep_messages(range(N))
    again = measurement(330)
    messages.insert(messages.index(again) + 20, again)   # measurement 330 recorded a second time
    check = check_bag(write_run(tmp_path / "repeat.mcap", messages))
    assert check.duplicates == 1 and check.conflicting_duplicates == 0 and check.backward_jumps == 1
    assert not check.foreign_publisher and not check.complete
    assert check.reasons == ("1 duplicate samples", "the sequence went back 1 time")


def test_a_restarted_plant_is_reported_as_a_restart(tmp_path: Path) -> None:
    messages = lockstep_messages(range(800))
    messages += [item for k in range(N) for item in (measurement(k, plant=1), command(k))]
    check = check_bag(write_run(tmp_path / "restart.mcap", messages))
    assert check.streams == 2 and check.backward_jumps == 1 and check.duplicates == 800
    assert "the sequence restarted 1 time (a plant restarted?)" in check.reasons
    assert not check.foreign_publisher


def test_two_publishers_listed_in_the_bag_metadata(tmp_path: Path) -> None:
    path = write_run(tmp_path / "two_publishers.mcap", lockstep_messages(range(N)), {C_TOPIC: 2})
    check = check_bag(path)
    assert check.command_publishers == 2 and check.foreign_publisher
    assert check.reasons == ("2 publishers on /suspension/force_command when recording started",)


def test_commands_lost_repeated_or_answering_nothing(tmp_path: Path) -> None:
    messages = [m for m in lockstep_messages(range(N)) if m != command(100) and m != command(101)]
    messages += [command(5), command(N + 7)]           # a second answer, and one to no measurement
    check = check_bag(write_run(tmp_path / "commands.mcap", messages))
    assert (check.unanswered_measurements, check.repeated_answers, check.orphan_commands) == (2, 1, 1)
    assert check.reasons == ("1 command answer no recorded measurement", "2 measurements never answered",
                             "1 answer to measurements already answered (a second controller?)")


def test_a_realtime_run_may_skip_and_repeat_answers(tmp_path: Path) -> None:
    """Real time: the controller answers the newest sample at its own rate; only loss counts."""
    messages = []
    for k in range(N):
        messages.append(measurement(k, FAILSAFE if k < 5 else 0))
        if k % 3 == 0:
            messages += [command(k), command(k)]
        if k % 100 == 0:
            messages.append(status(k, k + 1, "realtime"))
    check = check_bag(write_run(tmp_path / "realtime.mcap", messages))
    assert check.mode == "realtime" and check.complete, check.verdict
    assert check.unanswered_measurements > 1000 and check.repeated_answers > 600 and check.failsafe_samples == 5


def test_start_lost_end_short_and_a_wild_sequence_number(tmp_path: Path) -> None:
    late = check_bag(write_run(tmp_path / "late.mcap", lockstep_messages(range(3, 1500))), expected_duration_s=2.0)
    assert late.first_sequence == 3 and late.gap_ranges == ((0, 2),)
    assert late.reasons == ("3 samples missing in 1 gap (sequence 0-2)",
                            "ends at t = 1.499 s (sequence 1499), expected 2 s")
    wild = lockstep_messages(range(200))
    wild.insert(100, measurement(2**64 - 1, stamp=99))
    check = check_bag(write_run(tmp_path / "wild.mcap", wild))
    assert check.last_sequence == 2**64 - 1 and check.missing == 2**64 - 1 - 200 and check.backward_jumps == 1
    assert not check.complete


def test_controller_status_from_two_controllers(tmp_path: Path) -> None:
    messages = lockstep_messages(range(N))
    messages += [status(50, 3, "realtime")]
    check = check_bag(write_run(tmp_path / "two_controllers.mcap", messages))
    assert check.controller_restarts == 1 and check.foreign_publisher
    assert "controller status in modes lockstep, realtime (two controllers?)" in check.reasons


def test_a_scrambled_sequence_is_bounded(tmp_path: Path) -> None:
    rng = np.random.default_rng(3)
    messages = [measurement(int(k)) for k in rng.permutation(N)]
    check = check_bag(write_run(tmp_path / "scrambled.mcap", messages))
    assert check.streams == MAX_STREAMS + 1 and check.missing == 0 and not check.complete
    assert any(r.startswith(f"more than {MAX_STREAMS} interleaved measurement streams") for r in check.reasons)


@pytest.fixture
def cut(tmp_path: Path, runs) -> Path:
    """The complete run cut at 60 % of its bytes (a recorder killed hard)."""
    path = tmp_path / "cut.mcap"
    path.write_bytes(runs["complete"].read_bytes()[: int(runs["complete"].stat().st_size * 0.6)])
    return path


def test_a_truncated_bag_is_incomplete(cut: Path) -> None:
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        check = check_bag(cut)
    assert not check.complete and check.reasons[0].startswith("bag damaged: ")
    assert "file ends inside" in check.verdict and "(and 1 more)" in check.verdict


def test_a_recovered_bag_and_recorder_write_errors(tmp_path: Path, cut: Path) -> None:
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        recover_bag(cut, tmp_path / "recovered.mcap")
    check = check_bag(tmp_path / "recovered.mcap")
    assert not check.bag_problems and not check.complete
    assert check.reasons[0] == f"bag recovered from the damaged {cut} (what followed its last complete chunk is lost)"
    failed = tmp_path / "write_errors.mcap"
    with BagWriter(failed) as bag:
        for topic, type_name in ((M_TOPIC, M_TYPE), (C_TOPIC, C_TYPE)):
            bag.add_topic(topic, type_name)
        for i, (topic, message) in enumerate(lockstep_messages(range(100))):
            if topic != S_TOPIC:
                bag.write(topic, message, 10**18 + i)
        bag.close({"write_errors": "7"})
    assert check_bag(failed).reasons == ("the recorder could not write 7 messages",)


def test_the_synthetic_run_is_complete(tmp_path: Path) -> None:
    path = tmp_path / "synthetic.mcap"
    write_synthetic_bag(path, simulate_step(duration_s=1.0, step_time_s=0.5))
    check = check_bag(path, expected_duration_s=1.0)
    assert check.complete and check.measurement_publishers == 0   # written without publishers' QoS


def test_analyze_exits_1_naming_each_incomplete_run(runs, tmp_path: Path, capsys) -> None:
    out = tmp_path / "report"
    bags = [str(runs[k]) for k in ("complete", "gap", "interleaved", "timeouts")]
    code = analyze_main([*bags, "--labels", "ok", "gap", "mixed", "slow", "--output", str(out), "--no-figures"])
    captured = capsys.readouterr()
    assert code == EXIT_FAILURE
    errors = [line for line in captured.err.splitlines() if line.startswith("analyze: error:")]
    assert len(errors) == 3
    assert errors[0].startswith(f"analyze: error: {runs['gap']}: incomplete run (gap): 25 samples missing")
    assert f"{runs['interleaved']}: incomplete run (mixed): " in errors[1] and "interleaved" in errors[1]
    assert errors[2] == (f"analyze: error: {runs['timeouts']}: incomplete run (slow): 3 lockstep timeouts "
                         "(the plant stepped without an answer)")
    assert "run integrity:" in captured.out and "INCOMPLETE" in captured.out
    rows = {r["label"]: r for r in csv.DictReader((out / "integrity.csv").open())}
    assert [rows[k]["complete"] for k in ("ok", "gap", "mixed", "slow")] == ["True", "False", "False", "False"]
    assert rows["gap"]["missing"] == "25" and rows["gap"]["gap_ranges"] == "500-519 777-777 1500-1502"
    assert rows["mixed"]["foreign_publisher"] == "True" and rows["slow"]["lockstep_timeouts"] == "3"
    report = (out / "report.md").read_text()
    assert "## Run integrity" in report and "**3 of 4 runs incomplete" in report
    assert "- gap (gap.mcap): incomplete: 25 samples missing" in report
    assert (out / "kpis.csv").exists()                  # the KPIs are still written, flagged


def test_analyze_allow_incomplete_reports_and_exits_0(runs, tmp_path: Path, capsys) -> None:
    code = analyze_main([str(runs["gap"]), "--allow-incomplete", "-o", str(tmp_path / "o"), "--no-figures"])
    captured = capsys.readouterr()
    assert code == EXIT_OK
    assert f"analyze: warning: {runs['gap']}: incomplete run" in captured.err and "error" not in captured.err
    assert "INCOMPLETE" in captured.out


def test_analyze_expect_duration(runs, tmp_path: Path, capsys) -> None:
    assert analyze_main([str(runs["complete"]), "--expect-duration", "2", "-o", str(tmp_path / "a"),
                         "--no-figures"]) == EXIT_OK
    assert analyze_main([str(runs["complete"]), "--expect-duration", "2.5", "-o", str(tmp_path / "b"),
                         "--no-figures"]) == EXIT_FAILURE
    assert "ends at t = 2.000 s (sequence 2000), expected 2.5 s" in capsys.readouterr().err


def test_analyze_bags_keeps_integrity_beside_the_kpis(runs, tmp_path: Path) -> None:
    result = analyze_bags([runs["complete"], runs["gap"]], tmp_path / "o", figures=False)
    assert [c.complete for c in result.integrity] == [True, False]
    assert result.incomplete == [result.integrity[1]] and len(result.kpis) == 2
    assert load_run(runs["gap"]).recorded.measurement_sequence.size == N - 25
