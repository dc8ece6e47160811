"""The semi-active comparison demo's file: which plant actuator each run gets, the damper map the
analysis checks against, the road speed of each scenario; a bad damper_file refused in one line."""
from __future__ import annotations

from pathlib import Path

import pytest
import yaml

from suspension_control.cli.demo import build_scenario_runs, load_demo_config, scenario_speed_m_s
from suspension_core.errors import ConfigError

REPO = Path(__file__).resolve().parents[3]
DEMO_FILE = REPO / "config" / "demo" / "semi_active.yaml"
SEMI_ACTIVE = "actuator_file:=config/vehicle/actuator_semi_active.yaml"
LAGGED = "actuator_file:=config/vehicle/actuator_active_20hz.yaml"


def test_semi_active_runs_are_the_semi_labelled_ones_on_the_semi_active_plant(tmp_path: Path) -> None:
    demo = load_demo_config(DEMO_FILE)
    groups = build_scenario_runs(demo, tmp_path / "out")
    assert [g.label for g in groups] == ["step", "bump", "iso8608_c"]
    labels = [s.label for s in groups[0].specs]
    assert labels == ["passive", "lpv", "lpv_20hz", "semi_clipped_lpv", "semi_lpv", "semi_skyhook_continuous",
                      "semi_sh_add"]
    for group in groups:
        for spec in group.specs:
            plant = spec.plant.argv()
            assert (SEMI_ACTIVE in plant) == spec.label.startswith("semi_"), spec.label
            assert (LAGGED in plant) == (spec.label == "lpv_20hz"), spec.label
    # The clipped LPV: the semi_clipped params file with the LPV file and its schedule.
    clipped, = groups[0].specs[3].controllers
    argv = clipped.argv()
    assert clipped.params_file == str(REPO / "config/nodes/controller/semi_clipped.yaml")
    assert "controller_file:=config/controllers/lpv.yaml" in argv and "mode:=lockstep" in argv
    assert "schedule_comfort_fraction:=0.65" in argv and "rho_release_time_constant_s:=0.2" in argv
    # The damper map the analysis checks against: the semi-active actuator file's damper file.
    actuator = yaml.safe_load((REPO / "config/vehicle/actuator_semi_active.yaml").read_text())["actuator"]
    assert demo["damper_file"] == str(REPO / "config/vehicle" / actuator["damper_file"])
    assert all(g.damper_file == demo["damper_file"] for g in groups)
    # The bump and ISO 8608: the demo's durations; the step its own (10 s, as the bump comparison's).
    assert "duration_s:=3.0" in groups[1].specs[0].plant.argv() and "duration_s:=4.0" in groups[2].specs[0].plant.argv()
    assert not any(a.startswith("duration_s:=") for a in groups[0].specs[0].plant.argv())


def test_the_road_speed_of_each_scenario_gives_the_energy_per_km_distance() -> None:
    assert scenario_speed_m_s(REPO / "config/scenarios/step_reference.yaml") is None   # a step in time: no speed
    assert scenario_speed_m_s(REPO / "config/scenarios/bump.yaml") == 10.0
    assert scenario_speed_m_s(REPO / "config/scenarios/iso8608_class_c.yaml") == 20.0


def test_a_missing_damper_file_is_refused_naming_the_field(tmp_path: Path) -> None:
    doc = yaml.safe_load(DEMO_FILE.read_text())
    doc["demo"]["damper_file"] = str(tmp_path / "no_such_damper.yaml")
    path = tmp_path / "demo.yaml"
    path.write_text(yaml.safe_dump(doc))
    with pytest.raises(ConfigError, match=r"demo\.damper_file") as caught:
        load_demo_config(path)
    assert str(path) in str(caught.value) and "\n" not in str(caught.value)
    doc["demo"].pop("damper_file")   # optional: then the analysis checks dissipativity only
    path.write_text(yaml.safe_dump(doc))
    assert all(g.damper_file is None for g in build_scenario_runs(load_demo_config(path), tmp_path / "out"))
