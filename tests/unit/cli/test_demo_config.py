"""The demo file: inputs found by the one path policy, outputs relative to the repository root."""
from __future__ import annotations

from pathlib import Path

import pytest
import yaml

from suspension_control.cli.demo import build_run_specs, load_demo_config
from suspension_core.errors import ConfigError

REPO = Path(__file__).resolve().parents[3]
DEMO_FILE = REPO / "config" / "demo" / "bump_comparison.yaml"


def test_shipped_demo_file_resolves_every_input(tmp_path: Path) -> None:
    demo = load_demo_config(DEMO_FILE)
    inputs = [demo["scenario_file"], demo["plant"]["params_file"], demo["recorder"]["params_file"],
              *(run["controller_params"] for run in demo["runs"]), *demo["controller_files"].values()]
    assert all(Path(p).is_absolute() and Path(p).is_file() for p in inputs)
    assert all(not Path(target).is_absolute() for target in demo["controller_files"])  # outputs: as written
    spec, = build_run_specs(demo, tmp_path, only={"passive"})
    assert f"scenario_file:={REPO / 'config' / 'scenarios' / 'step_reference.yaml'}" in spec.plant.argv()
    assert spec.bag_path == tmp_path / "runs" / "passive.mcap"


@pytest.mark.parametrize("edit, field", [
    (lambda d: d.update(scenario_file="config/scenarios/none.yaml"), "demo.scenario_file"),
    (lambda d: d["plant"].update(params_file="none.yaml"), "demo.plant.params_file"),
    (lambda d: d["recorder"].pop("params_file"), "demo.recorder.params_file"),
    (lambda d: d["runs"][1].update(controller_params="none.yaml"), "demo.runs[1].controller_params"),
    (lambda d: d["controller_files"].update({"config/controllers/lpv.yaml": "none.yaml"}),
     "demo.controller_files.config/controllers/lpv.yaml"),
])
def test_a_missing_input_is_named_by_file_and_field(tmp_path: Path, edit, field) -> None:
    doc = yaml.safe_load(DEMO_FILE.read_text())
    edit(doc["demo"])
    path = tmp_path / "demo.yaml"
    path.write_text(yaml.safe_dump(doc))
    with pytest.raises(ConfigError) as err:
        load_demo_config(path)
    assert err.value.field == field and str(path) in str(err.value)
