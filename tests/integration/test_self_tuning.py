"""Issue 10: the self-tuning LPV controller on the MuJoCo plant, scenario by scenario.

Comfort in cruise (ISO 8608 class C), a payload the car must carry, and a cruise that ends
in a -4 cm step, each run as `make demo` runs it (a ROS graph of three `ros2 run`
processes in lockstep, recorded to MCAP) and judged from the bags. bench/self_tuning.py
prints the same figures with the Skyhook ratio.
"""
from __future__ import annotations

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


def _runs(tmp_path_factory: pytest.TempPathFactory, scenario: str, labels: set[str]) -> dict:
    demo = load_demo_config(DEMO_FILE)
    demo["scenario_file"] = str(REPO / "config" / "scenarios" / f"{scenario}.yaml")
    out = tmp_path_factory.mktemp(scenario)
    runs = {}
    for spec in build_run_specs(demo, out, only=labels):
        run_closed_loop(spec)
        data = load_run(spec.bag_path, spec.label)
        # Every sample answered and recorded: the figures below are of the whole run.
        assert np.all(np.diff(data.sequence) == 1) and data.sequence[0] == 0, spec.label
        runs[spec.label] = data
    return runs


@pytest.fixture(scope="module")
def iso_c(tmp_path_factory: pytest.TempPathFactory) -> dict:
    return _runs(tmp_path_factory, "iso8608_class_c", {"passive", "lti_comfort", "lpv"})


@pytest.fixture(scope="module")
def payload(tmp_path_factory: pytest.TempPathFactory) -> dict:
    return _runs(tmp_path_factory, "payload_100kg", {"passive", "lti_comfort", "lti_roadholding", "lpv", "skyhook"})


@pytest.fixture(scope="module")
def cruise_pothole(tmp_path_factory: pytest.TempPathFactory) -> dict:
    return _runs(tmp_path_factory, "cruise_pothole", {"lti_comfort", "lti_roadholding", "lpv"})


def test_lpv_gives_comfort_in_cruise(iso_c: dict) -> None:
    """ISO 8608 class C at 20 m/s: LPV a_w <= min(passive, 1.10 x LTI comfort)."""
    a_w = {label: compute_kpis(data).wk_rms_accel_m_s2 for label, data in iso_c.items()}
    assert a_w["lpv"] <= min(a_w["passive"], 1.10 * a_w["lti_comfort"]), a_w
    rho = iso_c["lpv"].rho_on_measurement_time()
    assert np.nanmean(rho[iso_c["lpv"].time_s > 2.0]) > 0.8  # it stays near its comfort end


def test_every_strategy_carries_a_payload(payload: dict) -> None:
    """payload_100kg: no end-stop contact; LPV |final_deflection_m| <= 1.25 x passive."""
    kpis = {label: compute_kpis(data, step_time_s=1.0) for label, data in payload.items()}
    for label, k in kpis.items():
        assert k.end_stop_time_s == 0.0, label
        assert k.final_deflection_m < 0.0, label  # the car sags under the load
    assert abs(kpis["lpv"].final_deflection_m) <= 1.25 * abs(kpis["passive"].final_deflection_m)
    for label in ("lti_comfort", "lti_roadholding"):
        assert abs(kpis[label].final_deflection_m) <= 1.25 * abs(kpis["passive"].final_deflection_m), label


def test_lpv_gives_comfort_then_limits_the_event(cruise_pothole: dict) -> None:
    """cruise_pothole: LPV a_w over 0-9 s within 5 % of LTI comfort, peak |z_def| after 10 s within 10 % of LTI
    road holding."""
    cruise = {label: compute_kpis(data, step_time_s=10.0, window_s=(0.0, 9.0))
              for label, data in cruise_pothole.items()}
    event = {label: compute_kpis(data, step_time_s=10.0, window_s=(10.0, None))
             for label, data in cruise_pothole.items()}
    assert cruise["lpv"].wk_rms_accel_m_s2 <= 1.05 * cruise["lti_comfort"].wk_rms_accel_m_s2
    assert event["lpv"].peak_abs_deflection_m <= 1.10 * event["lti_roadholding"].peak_abs_deflection_m
    data = cruise_pothole["lpv"]
    rho = data.rho_on_measurement_time()
    assert np.nanmin(rho[(data.time_s >= 10.0) & (data.time_s < 10.5)]) < 0.2  # toward deflection control
