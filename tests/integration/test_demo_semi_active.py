"""`ros2 run suspension_control demo --config config/demo/semi_active.yaml`, end to end and short.

Real processes over DDS on the MuJoCo quarter car in lockstep: the passive car, the LPV through
the 20 Hz actuator and two semi-active strategies on the semi-active damper, on the bump; then
`analyze`. Every semi-active run's bag, read with the project's reader, holds only forces the
damper can give: each force of step [k, k + 1] dissipative against sample k's deflection rate and
inside the damper's map there; and the demo's analysis reports that check and the energy per km.
"""
from __future__ import annotations

import csv
import math
import subprocess
from pathlib import Path

import numpy as np
import pytest

from suspension_control.analysis.run_data import load_run
from suspension_control.recording.reader import read_bag
from suspension_core.damper import load_damper_map

pytestmark = [pytest.mark.ros, pytest.mark.slow]

REPO = Path(__file__).resolve().parents[2]
DEMO_FILE = REPO / "config" / "demo" / "semi_active.yaml"
DAMPER_FILE = "config/vehicle/semi_active_damper.yaml"   # the damper_file of actuator_semi_active.yaml
BUMP = "config/scenarios/bump.yaml"                      # at 10 m/s, the bump from t = 1 s to 1.1 s
DURATION_S = 1.5
RUNS = ("passive", "lpv_20hz", "semi_lpv", "semi_skyhook_continuous")
SEMI_ACTIVE = [label for label in RUNS if label.startswith("semi_")]


@pytest.fixture(scope="module")
def demo_run(tmp_path_factory: pytest.TempPathFactory) -> tuple[Path, subprocess.CompletedProcess]:
    out = tmp_path_factory.mktemp("semi_active_demo") / "out"
    result = subprocess.run(["ros2", "run", "suspension_control", "demo", "--config", str(DEMO_FILE),
                             "--scenario", BUMP, "--duration", str(DURATION_S), "--only", ",".join(RUNS),
                             "--output", str(out)], capture_output=True, text=True, timeout=400, cwd=REPO)
    assert result.returncode == 0, result.stdout[-3000:] + result.stderr[-3000:]
    return out / "bump", result


@pytest.mark.parametrize("label", SEMI_ACTIVE)
def test_every_recorded_force_of_a_semi_active_run_is_the_damper_s(demo_run, label: str) -> None:
    folder, _ = demo_run
    damper = load_damper_map(REPO / DAMPER_FILE)
    bag_path = folder / "runs" / f"{label}.mcap"
    assert read_bag(bag_path).complete
    run = load_run(bag_path)
    n = round(DURATION_S * 1000) + 1
    assert run.time_s.size == n and np.array_equal(run.sequence, np.arange(n))   # every sample, in order
    v, u = run.deflection_rate_m_s[:-1], run.applied_force_n[1:]   # the rate that started each step, its force
    assert np.all(u * v <= 1e-9), np.max(u * v)
    ranges = np.array([damper.force_range_n(rate) for rate in v.tolist()])
    low, high = ranges.min(axis=1), ranges.max(axis=1)
    assert np.all((low - 1e-6 <= u) & (u <= high + 1e-6))
    # The strategy, not the fail-safe, set the damper: the level moves over the map and the valve draws i^2 R.
    level = run.damper_level[1:]
    assert np.all(np.isfinite(level)) and level.min() < 0.1 and level.max() > 0.5, (level.min(), level.max())
    np.testing.assert_allclose(run.actuator_power_w[1:], [damper.coil_power_w(x) for x in level], rtol=1e-12)
    assert not np.any(run.flags[20:] & 1)   # no plant fail-safe once the controller's recovery is over
    # The bump pushes the wheel up: the damper takes energy out of the car then.
    assert np.sum(u * v) * 1e-3 < -1.0


def test_the_demo_s_analysis_reports_the_check_and_the_energy_per_km(demo_run) -> None:
    folder, result = demo_run
    report = (folder / "report" / "report.md").read_text()
    for label in SEMI_ACTIVE:
        line = f"- {label}: passed: 0 of {round(DURATION_S * 1000)} forces not dissipative, 0 outside the map of "
        assert line in report, report[-3000:]
        assert f"{label}: passed: 0 of" in result.stdout
    assert "semi-active damper:" in result.stdout
    rows = {row["label"]: row for row in csv.DictReader((folder / "report" / "actuator.csv").open())}
    assert set(rows) == set(RUNS)
    for label in RUNS:
        assert float(rows[label]["speed_m_s"]) == 10.0   # the bump scenario's road speed
    # The passive run's ideal actuator models no power; the 20 Hz actuator draws power (no regeneration),
    # the semi-active damper its valve's.
    assert rows["passive"]["power_modelled"] == "False" and math.isnan(float(rows["passive"]["energy_per_km_j"]))
    lagged = float(rows["lpv_20hz"]["energy_per_km_j"])
    assert rows["lpv_20hz"]["semi_active"] == "False" and lagged > 0.0
    for label in SEMI_ACTIVE:
        assert rows[label]["semi_active"] == "True" and 0.0 < float(rows[label]["energy_per_km_j"]) < lagged
        assert 0.0 < float(rows[label]["rms_damper_level"]) <= 1.0
