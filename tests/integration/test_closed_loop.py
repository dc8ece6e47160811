"""Issue 7: the closed loop on the MuJoCo multi-body plant, end to end.

Every run is a real ROS graph of three processes started with `ros2 run` (plant,
controller, recorder), in lockstep, recorded to MCAP, exactly as `make demo` runs it; the
KPIs are computed from the bags. The assertions are the behaviour docs/method.md Section 6
describes for the -4 cm road step.
"""
from __future__ import annotations

import subprocess
from pathlib import Path

import numpy as np
import pytest

from suspension_control.analysis.kpis import compute_kpis
from suspension_control.analysis.run_data import load_run
from suspension_control.cli.demo import build_run_specs, load_demo_config
from suspension_control.experiment import run_closed_loop

pytestmark = [pytest.mark.ros, pytest.mark.slow]

REPO = Path(__file__).resolve().parents[2]
DEMO_FILE = REPO / "config" / "demo" / "bump_comparison.yaml"


@pytest.fixture(scope="module")
def bump_runs(tmp_path_factory: pytest.TempPathFactory) -> dict:
    """The five strategies of the demo on the MuJoCo plant, plus a repeat of the LPV run."""
    demo = load_demo_config(DEMO_FILE)
    assert demo["backend"] == "mujoco" and demo["pacing"] == "lockstep"
    assert [run["label"] for run in demo["runs"]] == ["passive", "lti_comfort", "lti_roadholding", "lpv", "skyhook"]
    out = tmp_path_factory.mktemp("closed_loop")
    specs = build_run_specs(demo, out)
    repeat = build_run_specs(demo, out / "repeat", only={"lpv"})[0]
    runs = {}
    for key, spec in [*((s.label, s) for s in specs), ("lpv_repeat", repeat)]:
        run_closed_loop(spec)
        data = load_run(spec.bag_path, key)
        runs[key] = (data, compute_kpis(data))
    return runs


def test_every_run_is_complete(bump_runs: dict) -> None:
    from suspension_control.analysis.integrity import check_integrity

    for label, (data, kpis) in bump_runs.items():
        integrity = check_integrity(data, expected_duration_s=10.0)   # what `analyze` and the demo check
        assert integrity.complete and integrity.lockstep_timeouts == 0, f"{label}: {integrity.verdict}"
        # 10 s at 1 kHz: samples 0..10000, every one answered (lockstep, no timeout).
        assert data.sequence[0] == 0 and np.all(np.diff(data.sequence) == 1), label
        assert data.time_s[-1] == pytest.approx(10.0, abs=2e-3), label
        assert data.command_time_s.size >= data.time_s.size - 1, label
        assert data.backend == "mujoco", label


def test_lti_comfort_gives_lower_chassis_acceleration_than_passive(bump_runs: dict) -> None:
    comfort, passive = bump_runs["lti_comfort"][1], bump_runs["passive"][1]
    assert comfort.rms_accel_m_s2 < passive.rms_accel_m_s2
    assert comfort.wk_rms_accel_m_s2 < passive.wk_rms_accel_m_s2


def test_lti_roadholding_limits_deflection_more_than_lti_comfort(bump_runs: dict) -> None:
    assert (bump_runs["lti_roadholding"][1].peak_abs_deflection_m
            < bump_runs["lti_comfort"][1].peak_abs_deflection_m)


def test_lpv_limits_deflection_and_keeps_comfort(bump_runs: dict) -> None:
    lpv = bump_runs["lpv"][1]
    assert lpv.peak_abs_deflection_m < bump_runs["lti_comfort"][1].peak_abs_deflection_m
    assert lpv.rms_accel_m_s2 < bump_runs["lti_roadholding"][1].rms_accel_m_s2


def test_lpv_limits_the_step_like_road_holding_with_better_comfort(bump_runs: dict) -> None:
    """Issue 10 acceptance on the -4 cm step: LPV peak |z_def| <= 1.1 x LTI road holding, RMS z_s'' below it."""
    lpv, roadholding = bump_runs["lpv"][1], bump_runs["lti_roadholding"][1]
    assert lpv.peak_abs_deflection_m <= 1.1 * roadholding.peak_abs_deflection_m
    assert lpv.rms_accel_m_s2 < roadholding.rms_accel_m_s2


def test_lpv_schedules_toward_deflection_control_at_the_step(bump_runs: dict) -> None:
    data = bump_runs["lpv"][0]
    rho = data.rho_on_measurement_time()
    before = rho[(data.time_s > 1.0) & (data.time_s < 4.9)]
    around = rho[(data.time_s > 5.0) & (data.time_s < 5.5)]
    after = rho[data.time_s > 9.0]
    assert np.nanmin(around) < np.nanmin(before) - 0.1   # rho falls when the bump hits
    assert np.nanmean(after) == pytest.approx(np.nanmean(before), abs=0.05)  # and comes back


def test_comfort_tuned_skyhook_gives_lower_weighted_acceleration_than_passive(bump_runs: dict) -> None:
    data, skyhook = bump_runs["skyhook"]
    assert data.strategy == "skyhook"
    assert skyhook.wk_rms_accel_m_s2 < bump_runs["passive"][1].wk_rms_accel_m_s2


def test_two_lockstep_runs_give_identical_measurement_streams(bump_runs: dict) -> None:
    first, second = bump_runs["lpv"][0], bump_runs["lpv_repeat"][0]
    np.testing.assert_array_equal(first.sequence, second.sequence)
    np.testing.assert_array_equal(first.time_s, second.time_s)
    for name, values in first.signals.items():
        np.testing.assert_array_equal(values, second.signals[name], err_msg=name)
    np.testing.assert_array_equal(first.command_force_n, second.command_force_n)


def test_demo_options_two_dof_realtime_other_scenario(tmp_path: Path) -> None:
    """`demo` with another scenario, the 2-DOF plant and real-time pacing, through `ros2 run`."""
    out = subprocess.run(
        ["ros2", "run", "suspension_control", "demo", "--scenario", "config/scenarios/pothole.yaml",
         "--plant", "two_dof", "--pacing", "realtime", "--only", "passive,lpv", "--output", str(tmp_path)],
        capture_output=True, text=True, timeout=240, cwd=REPO)
    assert out.returncode == 0, out.stdout[-3000:] + out.stderr[-3000:]
    assert (tmp_path / "report" / "report.md").exists()
    for label in ("passive", "lpv"):
        data = load_run(tmp_path / "runs" / f"{label}.mcap", label)
        assert data.backend == "two_dof"
        assert data.time_s[-1] == pytest.approx(4.0, abs=0.01)
        assert np.nanmin(data.road_height_m) == pytest.approx(-0.05, abs=1e-3)  # the pothole
    assert "passive" in out.stdout and "lpv" in out.stdout
