"""Full-vehicle bags (four corners and the chassis) through the analysis: reading, chassis KPIs
against analytic values, the 7-DOF car on a bump, the report and the analyze command; the
quarter car's analysis as before."""
from __future__ import annotations

import csv
import math
from pathlib import Path

import numpy as np
import pytest

from suspension_control.analysis import (analyze_bags, analyze_full_vehicle_bags, compute_chassis_kpis, compute_kpis,
                                         is_full_vehicle_bag, load_full_vehicle_run, load_run)
from suspension_control.analysis.iso2631 import we_frequency_response, wk_frequency_response
from suspension_control.analysis.run_data import RunDataError
from suspension_control.analysis.synthetic import (bump_roads, default_full_vehicle, rigid_chassis_motion,
                                                   simulate_full_vehicle, simulate_step, write_full_vehicle_bag,
                                                   write_synthetic_bag)
from suspension_control.cli.analyze import main as analyze_main
from suspension_control.recording import BagWriter, MessageDecoder, read_bag
from suspension_core.full_vehicle import CORNERS

PNG_MAGIC = b"\x89PNG\r\n\x1a\n"
PITCH_AMPLITUDE_RAD = math.radians(0.5)
PITCH_FREQUENCY_HZ = 1.5
SPEED_M_S = 10.0


def pitch_only(duration_s: float = 10.0):
    """theta = A sin(w t): 15 whole periods in 10 s at 1 kHz, no heave, no roll."""
    t = np.arange(int(round(duration_s * 1000)) + 1) * 1e-3
    w = 2 * math.pi * PITCH_FREQUENCY_HZ
    a = PITCH_AMPLITUDE_RAD
    zeros = np.zeros_like(t)
    return rigid_chassis_motion((zeros, zeros, zeros), (a * np.sin(w * t), a * w * np.cos(w * t),
                                                        -a * w ** 2 * np.sin(w * t)), (zeros, zeros, zeros), t)


@pytest.fixture(scope="module")
def car():
    return default_full_vehicle()


@pytest.fixture(scope="module")
def bags(tmp_path_factory, car) -> dict[str, Path]:
    folder = tmp_path_factory.mktemp("full_vehicle")
    t = np.arange(3001) * 1e-3
    roads = bump_roads(car, t, speed_m_s=SPEED_M_S, start_time_s=0.5, sides=("left",))
    out = {"pitch": folder / "pitch.mcap"}
    write_full_vehicle_bag(out["pitch"], pitch_only(), strategy="pitch")
    for label, scale in (("passive", 1.0), ("soft", 0.5)):
        out[label] = folder / f"{label}.mcap"
        write_full_vehicle_bag(out[label], simulate_full_vehicle(roads, t, car, damping_scale=scale), strategy=label)
    out["quarter_car"] = folder / "quarter_car.mcap"
    write_synthetic_bag(out["quarter_car"], simulate_step(duration_s=3.0, step_time_s=1.0), strategy="passive")
    return out


def test_pitch_only_motion_gives_the_analytic_rates_and_no_roll(bags, car) -> None:
    run = load_full_vehicle_run(bags["pitch"])
    assert run.label == "pitch" and list(run.corners) == list(CORNERS) and run.warnings == []
    k = compute_chassis_kpis(run.chassis, run.label)
    w = 2 * math.pi * PITCH_FREQUENCY_HZ
    rate_rms = PITCH_AMPLITUDE_RAD * w / math.sqrt(2)
    assert k.rms_pitch_rate_rad_s == pytest.approx(rate_rms, rel=2e-4)
    assert k.rms_pitch_rate_deg_s == pytest.approx(math.degrees(rate_rms), rel=2e-4)
    assert k.peak_abs_pitch_rad == pytest.approx(PITCH_AMPLITUDE_RAD, rel=1e-4)
    roll = (k.rms_roll_rate_rad_s, k.rms_roll_rate_deg_s, k.peak_abs_roll_rad, k.we_rms_roll_accel_rad_s2)
    assert roll == (0.0, 0.0, 0.0, 0.0)
    assert k.rms_heave_accel_m_s2 == 0.0 and k.peak_abs_heave_m == 0.0
    # Weighted over the whole run, RMS once the 0.4 Hz high pass has settled: gain x amplitude / sqrt 2.
    steady = compute_chassis_kpis(run.chassis, run.label, window_s=(5.0, None))
    accel_rms = PITCH_AMPLITUDE_RAD * w ** 2 / math.sqrt(2)
    assert steady.we_rms_pitch_accel_rad_s2 == pytest.approx(abs(we_frequency_response(PITCH_FREQUENCY_HZ))
                                                             * accel_rms, rel=3e-3)
    seat_x = car.seat_position_m()[0]  # the seat 3 cm ahead of the centre of gravity: z'' = -x theta''
    assert steady.wk_rms_seat_accel_m_s2 == pytest.approx(abs(wk_frequency_response(PITCH_FREQUENCY_HZ))
                                                          * abs(seat_x) * accel_rms, rel=3e-3)
    assert steady.seat_vibration_total_m_s2 == pytest.approx(
        math.hypot(steady.wk_rms_seat_accel_m_s2, 0.40 * steady.we_rms_pitch_accel_rad_s2), rel=1e-12)


def test_pitch_only_motion_moves_the_corners_by_their_distance_from_the_centre_of_gravity(bags, car) -> None:
    run = load_full_vehicle_run(bags["pitch"])
    kpis = {c: compute_kpis(r) for c, r in run.corners.items()}
    for corner in CORNERS:
        x, _ = car.corner_position_m(corner)
        assert kpis[corner].peak_abs_deflection_m == pytest.approx(abs(x) * PITCH_AMPLITUDE_RAD, rel=1e-4)
    # no roll: the left and right corners of an axle move alike
    assert kpis["front_left"].rms_accel_m_s2 == kpis["front_right"].rms_accel_m_s2
    assert kpis["rear_left"].wk_rms_accel_m_s2 == kpis["rear_right"].wk_rms_accel_m_s2
    # pitch > 0 is nose down: the front goes down as the rear goes up
    front, rear = run.corners["front_left"].deflection_m, run.corners["rear_left"].deflection_m
    assert np.all(np.sign(front[1:]) == -np.sign(rear[1:])) or np.all((front * rear)[1:] <= 0)


def test_the_corners_read_back_as_simulated_and_the_rear_meets_the_bump_later(bags, car) -> None:
    t = np.arange(3001) * 1e-3
    sim = simulate_full_vehicle(bump_roads(car, t, speed_m_s=SPEED_M_S, start_time_s=0.5, sides=("left",)), t, car)
    run = load_full_vehicle_run(bags["passive"])
    assert is_full_vehicle_bag(bags["passive"]) and not is_full_vehicle_bag(bags["quarter_car"])
    for corner in CORNERS:
        assert np.array_equal(run.corners[corner].deflection_m, sim.corners[corner].deflection_m)
        assert np.array_equal(run.corners[corner].sprung_accel_m_s2, sim.corners[corner].sprung_accel_m_s2)
    assert np.array_equal(run.chassis.roll_rate_rad_s, sim.chassis["roll_rate_rad_s"])
    steps = {c: compute_kpis(r).step_time_s for c, r in run.corners.items()}
    assert steps["front_left"] == pytest.approx(0.5, abs=5e-3)  # the road 0.1 mm up (the detection threshold)
    assert steps["rear_left"] - steps["front_left"] == pytest.approx(car.wheelbase_m / SPEED_M_S, abs=1.5e-3)
    assert math.isnan(steps["front_right"]) and math.isnan(steps["rear_right"])  # the bump is on the left only
    roll, pitch = run.chassis.roll_rad, run.chassis.pitch_rad
    first = np.flatnonzero(np.abs(roll) > 1e-4)[0]
    assert roll[first] > 0  # the left side goes up first
    assert pitch[np.flatnonzero(np.abs(pitch) > 1e-4)[0]] < 0  # the front wheel rises first: nose up
    k = compute_chassis_kpis(run.chassis, run.label)
    assert k.rms_roll_rate_rad_s > 0 and k.we_rms_roll_accel_rad_s2 > 0 and k.seat_vibration_total_m_s2 > 0


def test_analysis_writes_chassis_and_corner_tables_figures_and_the_report(bags, tmp_path) -> None:
    out = tmp_path / "report"
    result = analyze_full_vehicle_bags([bags["passive"], bags["soft"]], out)
    assert result.errors == [] and [r.label for r in result.runs] == ["passive", "soft"]
    assert len(result.integrity) == 10 and not result.incomplete
    for name in ("chassis.png", "chassis_event.png", "seat_accel.png", "front_left/time_series.png",
                 "rear_left/time_series_event.png", "rear_right/psd.png"):
        assert (out / name).read_bytes()[:8] == PNG_MAGIC, name
    chassis_rows = list(csv.DictReader((out / "chassis_kpis.csv").open()))
    assert [r["label"] for r in chassis_rows] == ["passive", "soft"]
    direct = compute_chassis_kpis(load_full_vehicle_run(bags["soft"]).chassis, "soft")
    assert float(chassis_rows[1]["rms_roll_rate_rad_s"]) == direct.rms_roll_rate_rad_s
    assert float(chassis_rows[1]["seat_vibration_total_m_s2"]) == direct.seat_vibration_total_m_s2
    corner_rows = list(csv.DictReader((out / "corner_kpis.csv").open()))
    assert [(r["corner"], r["label"]) for r in corner_rows] == [(c, s) for c in CORNERS for s in ("passive", "soft")]
    soft_rear_left = compute_kpis(load_full_vehicle_run(bags["soft"]).corners["rear_left"])
    assert float(corner_rows[5]["wk_rms_accel_m_s2"]) == soft_rear_left.wk_rms_accel_m_s2
    report = (out / "report.md").read_text()
    for heading in ("# Full-vehicle run comparison", "## Run integrity", "## Chassis KPIs", "## Corner KPIs",
                    "### front_left", "### rear_right", "](front_left/time_series.png)", "](chassis.png)"):
        assert heading in report, heading
    assert "| passive chassis |" in report and "| soft rear_right |" in report


def test_the_command_analyses_full_vehicle_bags_and_refuses_a_mix(bags, tmp_path, capsys) -> None:
    out = tmp_path / "cli"
    assert analyze_main([str(bags["passive"]), str(bags["soft"]), "-o", str(out), "--no-figures"]) == 0
    printed = capsys.readouterr().out
    assert printed.startswith("chassis:") and "rear_right:" in printed and "RMS pitch rate [deg/s]" in printed
    assert (out / "chassis_kpis.csv").exists() and not list(out.glob("*.png"))
    mixed = tmp_path / "mixed"
    assert analyze_main([str(bags["passive"]), str(bags["quarter_car"]), "-o", str(mixed)]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and str(bags["quarter_car"]) in err[0] and "quarter-car run cannot be compared" in err[0]
    assert not mixed.exists()
    # the library's quarter-car entry point names a full-vehicle bag instead of reading one corner
    result = analyze_bags([bags["pitch"]], tmp_path / "qc", figures=False)
    assert not result.runs and "full-vehicle run" in result.errors[0] and str(bags["pitch"]) in result.errors[0]


def _copy(source: Path, target: Path, keep) -> None:
    bag = read_bag(source)
    decode = MessageDecoder(bag.topics.values()).decode
    with BagWriter(target, overwrite=True) as copy:
        for topic in bag.topics.values():
            if keep(topic.name, None):
                copy.add_topic(topic.name, topic.type_name)
        for m in bag.messages:
            if keep(m.topic, lambda: decode(m)):
                copy.write(m.topic, m.data, m.log_time_ns)


def test_lost_chassis_samples_make_the_run_incomplete(bags, tmp_path, capsys) -> None:
    lossy = tmp_path / "lossy.mcap"
    _copy(bags["pitch"], lossy, lambda topic, message: not (
        topic == "/suspension/chassis_state" and message is not None and 100 <= message().sequence < 110))
    result = analyze_full_vehicle_bags([lossy], tmp_path / "lossy", figures=False)
    assert [c.label for c in result.incomplete] == ["pitch chassis"]
    assert "10 samples missing in 1 gap (sequence 100-109)" in result.incomplete[0].verdict
    assert analyze_main([str(lossy), "-o", str(tmp_path / "cli"), "--no-figures"]) == 1
    assert "incomplete run (pitch chassis)" in capsys.readouterr().err


def test_a_missing_corner_is_named(bags, tmp_path) -> None:
    three = tmp_path / "three_corners.mcap"
    _copy(bags["pitch"], three, lambda topic, message: not topic.startswith("/rear_right/"))
    with pytest.raises(RunDataError, match="corner rear_right: no suspension_msgs/msg/PlantMeasurement topic "
                                           r"\(expected /rear_right/suspension/measurement\)"):
        load_full_vehicle_run(three)


# The quarter car's kpis.md for this run, as the analysis wrote it before it read full vehicles.
QUARTER_CAR_KPIS_MD = """\
| run | RMS z_s'' [m/s²] | peak \\|z_s''\\| [m/s²] | a_w (Wk) [m/s²] | peak \\|Δz_s\\| [mm] | overshoot z_s [mm] | \
settling [s] | peak \\|z_def\\| [mm] | end stop [s] | std F_t / F_static | peak ΔF_t / F_static | no contact [s] | \
RMS force [N] | mean \\|P\\| [W] | final z_def [mm] |
|---|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|
| passive | 1.178 | 11.20 | 0.926 | 63.6 | 23.0 | 1.491 | 46.3 | 0.000 | 0.1232 | 1.000 | 0.018 | 288.4 | 55.44 | -0.4 |
"""


def test_a_quarter_car_bag_is_analysed_as_before(bags, tmp_path) -> None:
    out = tmp_path / "quarter_car"
    assert analyze_main([str(bags["quarter_car"]), "-o", str(out), "--no-figures"]) == 0
    assert sorted(p.name for p in out.iterdir()) == ["integrity.csv", "kpis.csv", "kpis.md", "report.html", "report.md"]
    assert (out / "kpis.md").read_text() == QUARTER_CAR_KPIS_MD
    assert "# Run comparison" in (out / "report.md").read_text()
    run = load_run(bags["quarter_car"])
    assert run.warnings == [] and compute_kpis(run).settling_time_s == 1.491
