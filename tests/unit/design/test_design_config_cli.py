"""Design files (bad input named by file and field) and the criterion executable."""
from __future__ import annotations

import csv
from pathlib import Path

import pytest
import yaml

from suspension_control.cli.criterion import main as criterion_main
from suspension_control.design.design_config import load_design
from suspension_core.errors import ConfigError

REPO = Path(__file__).resolve().parents[3]
VEHICLE = str(REPO / "config" / "vehicle" / "renault_scenic.yaml")


@pytest.mark.parametrize("name, edit, field", [
    ("lpv_polytopic", lambda d: d["scheduling"]["parameters"].update(rho1=[0.9, 0.1]), "design.scheduling.parameters.rho1"),
    ("lpv_polytopic", lambda d: d["scheduling"]["parameters"].update(rho1=[0.1, 1.2]), "design.scheduling.parameters.rho1"),
    ("lpv_polytopic", lambda d: d["scheduling"].update(rho2="2 * rho1"), "design.scheduling.rho2"),
    ("lti_comfort", lambda d: d["rho"].update(rho1=0.0), "design.rho.rho1"),
    ("lti_comfort", lambda d: d["weights"].update(zdef_cutoff_hz=0.0), "design.weights.zdef_cutoff_hz"),
    ("lti_comfort", lambda d: d["weights"].update(noise_gain=0.0), "design.weights.noise_gain"),
    ("lti_comfort", lambda d: d["weights"]["units"].update(force_unit="lbf"), "design.weights.units.force_unit"),
    ("lti_comfort", lambda d: d["weights"].update(u_gian=1.0), "design.weights.u_gian"),
    ("lti_comfort", lambda d: d["discretization"].update(sample_time_s=0.0), "design.discretization.sample_time_s"),
    ("lti_comfort", lambda d: d["discretization"].update(method="euler"), "design.discretization.method"),
    ("lti_comfort", lambda d: d.update(scheduling={"parameters": {"rho1": [0.1, 0.9]}}), "design.rho"),
    ("lti_comfort", lambda d: d.update(vehicle_file="none.yaml"), "design.vehicle_file"),
    ("lti_comfort", lambda d: d["synthesis"].update(gamma_relaxatoin=0.1), "design.synthesis.gamma_relaxatoin"),
    ("lti_comfort", lambda d: d.update(weigths=d.pop("weights")), "design.weigths"),
    ("lpv", lambda d: d["scheduling"].update(rho1=0.0), "design.scheduling.rho1"),
    ("lpv", lambda d: d["scheduling"].update(rho2={"at_min": 1.0}), "design.scheduling.rho2.at_max"),
    ("lpv", lambda d: d["scheduling"]["parameters"].update(theta=[0.0, float("nan")]), "design.scheduling.parameters.theta"),
])
def test_bad_design_names_the_field(tmp_path: Path, name, edit, field, edited_design) -> None:
    path = edited_design(tmp_path, name, edit)
    with pytest.raises(ConfigError) as err:
        load_design(path)
    assert err.value.field == field and str(path) in str(err.value)


def test_shipped_designs_load() -> None:
    lpv = load_design(REPO / "config" / "design" / "lpv.yaml")
    assert lpv.parameters == {"theta": (0.0, 1.0)} and lpv.lpv_method == "interpolated"
    # The linear map is exact at its ends (the relaxed synthesis is sensitive to rounding).
    assert lpv.rho_at({"theta": 0.0}) == (0.6, 1.0) and lpv.rho_at({"theta": 1.0}) == (0.6, 0.1)
    assert lpv.sensors.chassis_acceleration and lpv.sensors.deflection_washout_hz == 1.0
    assert lpv.weights.units.force_unit == "kN" and lpv.output == REPO / "config" / "controllers" / "lpv.yaml"
    polytopic = load_design(REPO / "config" / "design" / "lpv_polytopic.yaml")
    assert polytopic.parameters == {"rho1": (0.1, 0.9)} and polytopic.rho_at({"rho1": 0.3}) == pytest.approx((0.3, 0.7))
    assert polytopic.levels == "per_vertex" and polytopic.output is None


@pytest.mark.slow
def test_criterion_executable_writes_csv_figures_and_optima(tmp_path: Path, capsys) -> None:
    out = tmp_path / "study"
    status = criterion_main(["--design", str(REPO / "config" / "design" / "lti_comfort.yaml"), "--points", "3",
                             "--output", str(out), "--lpv", str(REPO / "config" / "controllers" / "lpv.yaml"),
                             "--skyhook", "--skyhook-output", str(out / "skyhook.yaml"), "--quiet"])
    assert status == 0
    rows = list(csv.DictReader((out / "lti_grid.csv").open()))
    assert len(rows) == 9 and float(rows[0]["gamma"]) > 0
    for png in ("jv_comfort.png", "jv_roadholding.png", "bode.png", "jv_skyhook_comfort.png"):
        assert (out / png).stat().st_size > 10_000
    optima = yaml.safe_load((out / "optima.yaml").read_text())
    assert optima["units"] == "m:kN" and not optima["failed_points"]
    # Over this coarse grid the comfort optimum still beats passive on the low-frequency comfort term.
    assert optima["lti_comfort"]["terms_over_passive"]["I_zs_0_5"] < 1.0
    from suspension_core.skyhook import load_skyhook_parameters
    alpha, c_sky = load_skyhook_parameters(out / "skyhook.yaml")
    assert 0.0 <= alpha <= 1.0 and c_sky > 0
    assert "lti_roadholding" in capsys.readouterr().out


def test_criterion_bad_design_exits_2(tmp_path: Path, capsys) -> None:
    assert criterion_main(["--design", str(tmp_path / "missing.yaml"), "--output", str(tmp_path / "o")]) == 2
    assert "missing.yaml" in capsys.readouterr().err
