"""analyze on synthetic bags written with the library: runs, tables, figures, problems."""
from __future__ import annotations

import argparse
import csv
import math
import warnings
from pathlib import Path

import numpy as np
import pytest

from suspension_control.analysis import analyze_bags, compute_kpis, load_run
from suspension_control.analysis.synthetic import simulate_step, write_synthetic_bag
from suspension_control.cli.analyze import main as analyze_main, parse_window
from suspension_control.recording import BagDamagedWarning, BagWriter, read_bag
from suspension_control.recording.cdr import MessageEncoder

PNG_MAGIC = b"\x89PNG\r\n\x1a\n"


@pytest.fixture(scope="module")
def bags(tmp_path_factory) -> dict[str, Path]:
    folder = tmp_path_factory.mktemp("runs")
    out = {}
    for label, scale in (("passive", 1.0), ("soft", 0.5)):
        out[label] = folder / f"{label}_run.mcap"
        write_synthetic_bag(out[label], simulate_step(duration_s=6.0, step_time_s=1.0, damping_scale=scale),
                            strategy=label, chunk_size_bytes=64 * 1024)  # several chunks: truncation test
    return out


def test_two_runs_of_one_strategy_keep_their_labels_apart_by_the_file_name(bags, tmp_path: Path) -> None:
    again = tmp_path / "again.mcap"
    again.write_bytes(bags["passive"].read_bytes())
    result = analyze_bags([bags["passive"], bags["soft"], again], tmp_path / "report", figures=False)
    labels = ["passive", "soft", "passive (again)"]
    assert [r.label for r in result.runs] == labels and [k.label for k in result.kpis] == labels
    assert [c.label for c in result.integrity] == labels
    rows = list(csv.DictReader((tmp_path / "report" / "kpis.csv").open()))
    assert [r["label"] for r in rows] == labels and rows[0]["wk_rms_accel_m_s2"] == rows[2]["wk_rms_accel_m_s2"]


def test_load_run_gives_the_simulated_signals(bags) -> None:
    sim = simulate_step(duration_s=6.0, step_time_s=1.0)
    run = load_run(bags["passive"])
    assert run.label == "passive" and run.strategy == "passive" and run.backend == "two_dof"
    assert np.array_equal(run.time_s, np.round(sim.time_s * 1e9) / 1e9)
    assert np.array_equal(run.deflection_m, sim.deflection_m)
    assert np.array_equal(run.command_force_n, sim.force_n)
    kpis = compute_kpis(run)
    assert kpis.step_time_s == pytest.approx(1.0)
    assert kpis.peak_abs_deflection_m == np.max(np.abs(sim.deflection_m))
    # the passive car on a -4 cm step: the chassis follows the road down
    assert kpis.peak_sprung_displacement_m > 0.04 and math.isfinite(kpis.settling_time_s)


def test_analyze_writes_report_tables_and_figures(bags, tmp_path: Path, capsys) -> None:
    out = tmp_path / "report"
    code = analyze_main([str(bags["passive"]), str(bags["soft"]), "--output", str(out)])
    assert code == 0
    printed = capsys.readouterr().out
    assert "passive" in printed and "soft" in printed and "a_w (Wk)" in printed
    for name in ("time_series", "time_series_event", "sprung_height", "sprung_accel", "deflection", "rho",
                 "force", "psd"):
        assert (out / f"{name}.png").read_bytes()[:8] == PNG_MAGIC
    rows = list(csv.DictReader((out / "kpis.csv").open()))
    assert [r["label"] for r in rows] == ["passive", "soft"]
    direct = compute_kpis(load_run(bags["soft"]))
    assert float(rows[1]["wk_rms_accel_m_s2"]) == direct.wk_rms_accel_m_s2
    assert float(rows[1]["settling_time_s"]) == direct.settling_time_s and math.isfinite(direct.settling_time_s)
    report = (out / "report.md").read_text()
    assert "![time_series](time_series.png)" in report and "| soft |" in report
    assert "![time_series_event](time_series_event.png)" in report  # zoomed on the step
    # the softer damper lets the chassis overshoot more (physics, not a fixed number)
    assert float(rows[1]["sprung_overshoot_m"]) > float(rows[0]["sprung_overshoot_m"])


def test_labels_and_unreadable_bags(bags, tmp_path: Path, capsys) -> None:
    """A bag that is not MCAP is bad input: refused before anything is analysed or written (exit 2)."""
    broken = tmp_path / "broken.mcap"
    broken.write_bytes(b"not an mcap at all")
    code = analyze_main([str(bags["passive"]), str(broken), "-o", str(tmp_path / "o"), "--labels", "A", "B"])
    assert code == 2
    assert capsys.readouterr().err == f"analyze: error: bag {broken}: not an MCAP file (bad magic)\n"
    assert not (tmp_path / "o").exists()
    assert analyze_main([str(bags["passive"]), "--labels", "x", "y"]) == 2
    assert "--labels: 2 labels for 1 bags" in capsys.readouterr().err


def test_a_bag_without_a_run_is_reported_and_the_others_analysed(bags, tmp_path: Path, capsys) -> None:
    other = tmp_path / "chatter.mcap"
    with BagWriter(other) as bag:
        bag.add_topic("/chatter", "std_msgs/msg/String")
    assert analyze_main([str(bags["passive"]), str(other), "-o", str(tmp_path / "o"), "--no-figures"]) == 1
    assert "no suspension_msgs/msg/PlantMeasurement topic" in capsys.readouterr().err
    assert analyze_main([str(other), "-o", str(tmp_path / "o2")]) == 2
    assert not (tmp_path / "o2").exists()


def test_truncated_bag_is_analysed_with_a_warning(bags, tmp_path: Path) -> None:
    data = bags["passive"].read_bytes()
    cut = tmp_path / "cut.mcap"
    cut.write_bytes(data[: int(len(data) * 0.6)])
    with pytest.warns(BagDamagedWarning, match="no footer"):
        run = load_run(cut)
    assert 0 < run.time_s.size < 6001 and any("no footer" in w for w in run.warnings)
    result = analyze_bags([cut], tmp_path / "cut_report", figures=False)
    assert len(result.kpis) == 1 and "no footer" in (tmp_path / "cut_report/report.md").read_text()


def test_bag_with_other_topic_names_and_unknown_topics(tmp_path: Path) -> None:
    """A rosbag2-style bag: remapped names, an extra topic of another type and one without schema."""
    sim = simulate_step(duration_s=1.0, step_time_s=0.5)
    encoder = MessageEncoder()
    path = tmp_path / "remapped.mcap"
    with BagWriter(path) as bag:
        bag.add_topic("/car/meas", "suspension_msgs/msg/PlantMeasurement")
        bag.add_topic("/chatter", "std_msgs/msg/String")
        for k, t in enumerate(sim.time_s):
            ns = int(round(t * 1e9))
            bag.write("/car/meas", encoder.serialize("suspension_msgs/msg/PlantMeasurement", {
                "header": {"stamp": {"sec": ns // 10**9, "nanosec": ns % 10**9}}, "sequence": k,
                "sprung_height_m": float(sim.sprung_height_m[k]), "road_height_m": float(sim.road_height_m[k]),
                "tire_force_n": float(sim.tire_force_n[k]), "wheel_in_contact": True,
                "travel_min_m": -0.09, "travel_max_m": 0.05}), 10**18 + ns)
        bag.write("/chatter", encoder.serialize("std_msgs/msg/String", {"data": "hello"}), 10**18)
    run = load_run(path)
    assert run.label == "remapped" and run.time_s.size == sim.time_s.size
    assert run.command_time_s.size == 0 and np.all(np.isnan(run.rho_on_measurement_time()))
    assert any("/chatter" in w for w in run.warnings)
    kpis = compute_kpis(run)
    assert kpis.step_time_s == pytest.approx(0.5) and kpis.rms_actuator_force_n == 0.0
    with pytest.raises(ValueError, match="topic /nope not in the bag"):
        load_run(path, measurement_topic="/nope")
    empty = tmp_path / "no_measurements.mcap"
    with BagWriter(empty) as bag:
        bag.add_topic("/chatter", "std_msgs/msg/String")
    with pytest.raises(ValueError, match="no suspension_msgs/msg/PlantMeasurement topic"):
        load_run(empty)
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        assert read_bag(empty).complete


def test_kpis_csv_appends_final_and_rms_deflection_and_keeps_the_other_columns(bags, tmp_path: Path) -> None:
    result = analyze_bags([bags["passive"]], tmp_path / "o", figures=False)
    header = (tmp_path / "o" / "kpis.csv").read_text().splitlines()[0].split(",")
    assert header == [
        "label", "duration_s", "samples", "step_time_s", "rms_accel_m_s2", "peak_accel_m_s2", "wk_rms_accel_m_s2",
        "peak_sprung_displacement_m", "sprung_overshoot_m", "settling_time_s", "peak_abs_deflection_m",
        "end_stop_time_s", "tire_force_std_ratio", "tire_force_peak_ratio", "contact_loss_time_s",
        "rms_actuator_force_n", "mean_abs_actuator_power_w", "mean_actuator_power_w", "final_deflection_m",
        "rms_deflection_m"]
    table = (tmp_path / "o" / "kpis.md").read_text().splitlines()[0]
    assert table.endswith("| mean \\|P\\| [W] | final z_def [mm] |")
    assert result.kpis[0].final_deflection_m == pytest.approx(0.0, abs=1e-4)   # back to static after the step


def test_analyze_window_option(bags, tmp_path: Path, capsys) -> None:
    out = tmp_path / "late"
    assert analyze_main([str(bags["passive"]), "--output", str(out), "--window", "2:", "--no-figures"]) == 0
    rows = list(csv.DictReader((out / "kpis.csv").open()))
    direct = compute_kpis(load_run(bags["passive"]), window_s=(2.0, None))
    assert float(rows[0]["peak_abs_deflection_m"]) == direct.peak_abs_deflection_m
    assert float(rows[0]["wk_rms_accel_m_s2"]) == direct.wk_rms_accel_m_s2
    assert int(rows[0]["samples"]) == 4001 and float(rows[0]["step_time_s"]) == pytest.approx(1.0)
    whole = compute_kpis(load_run(bags["passive"]))
    assert direct.peak_abs_deflection_m < whole.peak_abs_deflection_m           # the step is before t = 2 s
    assert "Over the window t >= 2 s" in (out / "report.md").read_text()
    assert analyze_main([str(bags["passive"]), "-o", str(tmp_path / "early"), "--window", "0:0.9",
                         "--no-figures"]) == 0
    rows = list(csv.DictReader((tmp_path / "early" / "kpis.csv").open()))
    assert int(rows[0]["samples"]) == 901 and float(rows[0]["peak_abs_deflection_m"]) == 0.0   # before the step
    capsys.readouterr()
    with pytest.raises(SystemExit) as info:
        analyze_main([str(bags["passive"]), "--window", "5:1"])
    assert info.value.code == 2 and "after its end" in capsys.readouterr().err


@pytest.mark.parametrize("text, window", [("0:9", (0.0, 9.0)), ("10:", (10.0, None)), (":5.5", (None, 5.5)),
                                          (":", (None, None))])
def test_parse_window(text: str, window) -> None:
    assert parse_window(text) == window


@pytest.mark.parametrize("text", ["5", "1:2:3", "a:3", "nan:1", "1:inf", "9:1"])
def test_parse_window_errors(text: str) -> None:
    with pytest.raises(argparse.ArgumentTypeError):
        parse_window(text)
