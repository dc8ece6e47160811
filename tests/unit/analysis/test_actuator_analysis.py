"""The actuator's analysis on synthetic bags: a semi-active run whose every force is the damper's
(passes), one with a force that pushes with the motion or lies beyond the map (caught, analyze
exits 1), the energy per km of a known power, and the ideal actuator (its power not modelled)."""
from __future__ import annotations

import csv
import math
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest

from suspension_control.analysis import analyze_bags, check_damper, compute_actuator_kpis, load_run
from suspension_control.analysis.synthetic import simulate_semi_active_step, simulate_step, write_synthetic_bag
from suspension_control.cli.analyze import main as analyze_main
from suspension_core.cli import EXIT_FAILURE, EXIT_OK, EXIT_USAGE
from suspension_core.damper import load_damper_map
from suspension_core.paths import repository_root

DAMPER_FILE = "config/vehicle/semi_active_damper.yaml"   # linear 300..4000 N s/m, 0..1.6 A into 4 Ohm
LEVEL = 0.4
BAD_SAMPLE = 700          # t = 0.7 s, 0.2 s after the step: the damper is working
SPEED_M_S = 20.0


@pytest.fixture(scope="module")
def damper():
    return load_damper_map(repository_root() / DAMPER_FILE)


@pytest.fixture(scope="module")
def semi_active(damper):
    return simulate_semi_active_step(damper, LEVEL)


@pytest.fixture(scope="module")
def bags(tmp_path_factory, semi_active) -> dict[str, Path]:
    folder = tmp_path_factory.mktemp("actuator_runs")
    forces = {"pushing": semi_active.force_n.copy(), "beyond": semi_active.force_n.copy()}
    forces["pushing"][BAD_SAMPLE] *= -1.0     # pushes with the motion: u v > 0
    forces["beyond"][BAD_SAMPLE] *= 3.0       # 3 x 1780 N s/m: beyond the hard 4000 N s/m, still dissipative
    out = {"semi_ok": folder / "semi_ok.mcap", "passive": folder / "passive.mcap"}
    write_synthetic_bag(out["semi_ok"], semi_active, strategy="semi_ok")
    write_synthetic_bag(out["passive"], simulate_step(duration_s=2.0, step_time_s=0.5), strategy="passive")
    for name, force in forces.items():
        out[f"semi_{name}"] = folder / f"semi_{name}.mcap"
        write_synthetic_bag(out[f"semi_{name}"], replace(semi_active, force_n=force), strategy=f"semi_{name}")
    return out


def test_every_force_of_the_damper_passes_and_the_pairing_is_the_step_s(bags, damper) -> None:
    run = load_run(bags["semi_ok"])
    check = check_damper(run, damper)
    assert check.semi_active and check.passed and check.checked == run.time_s.size - 1 == 2000
    assert check.not_dissipative == 0 and check.outside_map == 0 and check.max_power_w <= 0.0
    # Not vacuous: the force of step [k, k + 1] against sample k + 1's own rate pushes with the
    # motion wherever the rate changes sign within the step.
    same_sample = run.applied_force_n[1:] * run.deflection_rate_m_s[1:]
    assert np.count_nonzero(same_sample > 1e-9) > 0
    # The level's force: c = 300 + 0.4 (4000 - 300) = 1780 N s/m at the rate that started the step.
    np.testing.assert_allclose(run.applied_force_n[1:], -1780.0 * run.deflection_rate_m_s[:-1], rtol=1e-12,
                               atol=1e-9)


def test_a_force_pushing_with_the_motion_is_caught_and_analyze_exits_1(bags, tmp_path: Path, capsys) -> None:
    result = analyze_bags([bags["semi_ok"], bags["semi_pushing"]], tmp_path / "r", figures=False)
    ok, bad = result.damper_checks
    assert ok.passed and not bad.passed and bad.not_dissipative == 1
    assert bad.max_power_time_s == pytest.approx(0.7) and bad.max_power_w > 1.0
    assert bad.damper_source == "" and "map not checked" in bad.verdict
    assert result.damper_failures == [bad]
    report = (tmp_path / "r" / "report.md").read_text()
    assert "semi_pushing: FAILED: 1 of 2000 forces not dissipative" in report
    assert "semi_ok: passed: 0 of 2000 forces not dissipative" in report
    rows = {row["label"]: row for row in csv.DictReader((tmp_path / "r" / "actuator.csv").open())}
    assert rows["semi_pushing"]["not_dissipative"] == "1" and rows["semi_ok"]["not_dissipative"] == "0"

    code = analyze_main([str(bags["semi_ok"]), str(bags["semi_pushing"]), "-o", str(tmp_path / "cli"),
                         "--no-figures"])
    err = capsys.readouterr().err
    assert code == EXIT_FAILURE
    assert f"{bags['semi_pushing']}: semi-active run (semi_pushing): FAILED: 1 of 2000" in err
    assert "t = 0.700 s" in err and "semi_ok" not in err


def test_a_force_beyond_the_map_is_caught_only_against_the_map(bags, tmp_path: Path, capsys) -> None:
    common = [str(bags["semi_beyond"]), "--no-figures"]
    assert analyze_main([*common, "-o", str(tmp_path / "no_map")]) == EXIT_OK   # dissipative: nothing else known
    capsys.readouterr()
    assert analyze_main([*common, "-o", str(tmp_path / "map"), "--damper-file", DAMPER_FILE]) == EXIT_FAILURE
    err = capsys.readouterr().err
    assert f"0 of 2000 forces not dissipative, 1 outside the map of {DAMPER_FILE}" in err
    result = analyze_bags([bags["semi_beyond"]], tmp_path / "lib", figures=False, damper=DAMPER_FILE)
    check = result.damper_checks[0]
    # The force is 3 x 1780 v against the hard curve's 4000 v: beyond it by 1340 |v|.
    run = result.runs[0]
    v = run.deflection_rate_m_s[BAD_SAMPLE - 1]
    assert check.outside_map == 1 and check.max_excess_n == pytest.approx(1340.0 * abs(v), rel=1e-9)
    assert check.max_excess_time_s == pytest.approx(0.7)


def test_energy_per_km_of_the_valve_s_constant_power(bags, damper) -> None:
    # The level's current 0.4 x 1.6 A = 0.64 A into 4 Ohm: 1.6384 W over every step. Energy per km:
    # P t / (V t) x 1000 m = 1.6384 x 1000 / 20 = 81.92 J/km, whatever the duration.
    run = load_run(bags["semi_ok"])
    kpis = compute_actuator_kpis(run, speed_m_s=SPEED_M_S)
    assert damper.coil_power_w(LEVEL) == pytest.approx(1.6384, rel=1e-12)
    assert kpis.semi_active and kpis.power_modelled and kpis.steps == 2000
    assert kpis.energy_per_km_j == pytest.approx(81.92, rel=1e-12)
    assert kpis.actuator_energy_j == pytest.approx(1.6384 * 2.0, rel=1e-12)
    assert kpis.distance_m == pytest.approx(40.0, rel=1e-12)
    assert kpis.rms_actuator_power_w == pytest.approx(1.6384, rel=1e-12)
    assert kpis.rms_damper_level == pytest.approx(LEVEL, rel=1e-12)
    assert math.isnan(compute_actuator_kpis(run).energy_per_km_j)   # no speed: no distance


def test_energy_of_a_ramp_in_power_by_the_rectangle_rule(tmp_path: Path) -> None:
    # An active actuator drawing P_k = a t_k over step [k - 1, k]: E = sum_{k=1..N} a k dt^2 = a dt^2 N (N + 1) / 2.
    sim = simulate_step(duration_s=2.0, step_time_s=0.5)
    a, dt, n = 50.0, 0.001, 2000
    path = tmp_path / "ramp.mcap"
    write_synthetic_bag(path, replace(sim, actuator_power_w=a * sim.time_s), strategy="lpv")
    run = load_run(path)
    kpis = compute_actuator_kpis(run, speed_m_s=10.0)
    energy = a * dt ** 2 * n * (n + 1) / 2          # 100.05 J (the trapezoid would give 100.0)
    assert not kpis.semi_active and kpis.power_modelled
    assert kpis.actuator_energy_j == pytest.approx(energy, rel=1e-9)
    assert kpis.energy_per_km_j == pytest.approx(energy / (10.0 * n * dt) * 1000.0, rel=1e-9)
    assert kpis.peak_actuator_power_w == pytest.approx(a * 2.0, rel=1e-12)
    assert kpis.rms_actuator_power_w == pytest.approx(a * dt * math.sqrt(n * (n + 1) * (2 * n + 1) / 6 / n),
                                                      rel=1e-9)
    assert math.isnan(kpis.rms_damper_level) and not check_damper(run).semi_active
    # Over a window: the steps ending in t in [1, 2] s, k = 1000..2000.
    late = compute_actuator_kpis(run, window_s=(1.0, None))
    assert late.steps == 1001 and late.actuator_energy_j == pytest.approx(a * dt ** 2 * sum(range(1000, 2001)))


def test_the_ideal_actuator_has_no_power_and_no_actuator_table(bags, tmp_path: Path) -> None:
    result = analyze_bags([bags["passive"]], tmp_path / "ideal", figures=False, speed_m_s=SPEED_M_S)
    kpis, check = result.actuator_kpis[0], result.damper_checks[0]
    assert not kpis.power_modelled and math.isnan(kpis.actuator_energy_j) and math.isnan(kpis.energy_per_km_j)
    assert not check.semi_active and check.passed and not result.damper_failures
    assert not (tmp_path / "ideal" / "actuator.csv").exists()
    assert "Actuator and semi-active damper" not in (tmp_path / "ideal" / "report.md").read_text()


def test_bad_damper_file_and_speed_are_refused_in_one_line(bags, tmp_path: Path, capsys) -> None:
    bad = tmp_path / "bad_damper.yaml"
    bad.write_text("semi_active_damper:\n  c_min_n_s_m: 5000.0\n  c_max_n_s_m: 4000.0\n")
    common = [str(bags["semi_ok"]), "-o", str(tmp_path / "out")]
    assert analyze_main([*common, "--damper-file", str(bad)]) == EXIT_USAGE
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and str(bad) in err[0] and "semi_active_damper.c_min_n_s_m" in err[0]
    assert analyze_main([*common, "--damper-file", str(tmp_path / "none.yaml")]) == EXIT_USAGE
    assert "none.yaml" in capsys.readouterr().err
    assert analyze_main([*common, "--speed", "0"]) == EXIT_USAGE
    assert "--speed: must be a positive speed" in capsys.readouterr().err
    assert not (tmp_path / "out").exists()
