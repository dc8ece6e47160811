"""The full vehicle's demo file: corner controllers in their namespaces, a node for the vehicle,
several scenarios; bad input refused in one line naming the file and field, before any process starts."""
from __future__ import annotations

from pathlib import Path

import pytest
import yaml

from suspension_control.cli import demo as demo_cli
from suspension_control.cli.demo import build_scenario_runs, load_demo_config
from suspension_control.experiment import NodeSpec, RunError, RunSpec, compose_argv, controller_role
from suspension_core.errors import ConfigError
from suspension_core.full_vehicle import CORNERS

REPO = Path(__file__).resolve().parents[3]
DEMO_FILE = REPO / "config" / "demo" / "full_vehicle.yaml"
NAMESPACES = ["/front_left", "/front_right", "/rear_left", "/rear_right"]


def _demo_file(tmp_path: Path, edit=None) -> Path:
    """The shipped full-vehicle demo file in ``tmp_path``, its plant params file there too (the
    corner namespaces the plant declares), after ``edit`` of its ``demo:`` mapping."""
    doc = yaml.safe_load(DEMO_FILE.read_text())
    plant = tmp_path / "vehicle_plant.yaml"
    plant.write_text(yaml.safe_dump({"vehicle_plant_node": {"ros__parameters": {"corner_namespaces": NAMESPACES}}}))
    doc["demo"]["plant"]["params_file"] = str(plant)
    for run in doc["demo"]["runs"]:  # a node for the vehicle: any params file there is stands in
        if "controller" in run and not (REPO / run["controller"]["params_file"]).is_file():
            run["controller"]["params_file"] = str(plant)
    if edit is not None:
        edit(doc["demo"])
    path = tmp_path / "demo.yaml"
    path.write_text(yaml.safe_dump(doc))
    return path


def test_corner_runs_start_one_controller_per_corner_in_its_namespace(tmp_path: Path) -> None:
    demo = load_demo_config(_demo_file(tmp_path))
    groups = build_scenario_runs(demo, tmp_path / "out")
    assert [g.label for g in groups] == ["speed_bump", "iso8608_c"]
    assert [s.label for s in groups[0].specs] == ["passive", "lti_comfort", "lpv", "modal_skyhook"]
    lpv = groups[0].specs[2]
    assert [c.namespace for c in lpv.controllers] == NAMESPACES
    front = str(REPO / "config/nodes/controller/full_vehicle/front_lpv.yaml")
    rear = str(REPO / "config/nodes/controller/full_vehicle/rear_lpv.yaml")
    assert [c.params_file for c in lpv.controllers] == [front, front, rear, rear]
    assert lpv.controllers[2].argv()[:9] == ["ros2", "run", "suspension_control", "controller_node", "--ros-args",
                                             "-r", "__ns:=/rear_left", "--params-file", rear]
    assert "mode:=lockstep" in lpv.controllers[0].argv()
    # The vehicle's node: one controller, in the root namespace.
    modal, = groups[0].specs[3].controllers
    assert (modal.executable, modal.namespace) == ("modal_skyhook_node", None)
    assert not any(arg.startswith("mode:=") for arg in modal.argv())     # lockstep only: no pacing parameter
    assert "wait_for_chassis_subscribers:=2" in groups[0].specs[3].plant.argv()   # it reads the chassis state
    assert "wait_for_chassis_subscribers:=1" in lpv.plant.argv()                  # the recorder alone
    # Each scenario its own folder; the ISO road's duration from the demo file, the bump's its own.
    assert lpv.bag_path == tmp_path / "out" / "speed_bump" / "runs" / "lpv.mcap"
    assert "duration_s:=6.0" in groups[1].specs[0].plant.argv()
    assert not any(arg.startswith("duration_s:=") for arg in groups[0].specs[0].plant.argv())
    assert groups[0].expected_duration_s == 4.0 and groups[1].expected_duration_s == 6.0
    # The vehicle's plant has one backend: no backend parameter.
    assert not any(arg.startswith("backend:=") for arg in lpv.plant.argv())
    # The recorder takes every corner's three topics and the chassis state, with their types.
    rec = lpv.recorder.argv()
    topics = next(a for a in rec if a.startswith("topics:="))
    assert all(f'"/{c}/suspension/{t}"' in topics for c in CORNERS
               for t in ("measurement", "force_command", "controller_status"))
    assert '"/suspension/chassis_state"' in topics
    types = yaml.safe_load(next(a for a in rec if a.startswith("types:=")).split(":=", 1)[1])
    assert len(types) == len(yaml.safe_load(topics.split(":=", 1)[1])) == 13


def test_duration_option_applies_to_every_scenario(tmp_path: Path) -> None:
    demo = load_demo_config(_demo_file(tmp_path))
    demo["duration_s"] = 0.5   # what --duration sets
    groups = build_scenario_runs(demo, tmp_path, {"passive"})
    assert all("duration_s:=0.5" in g.specs[0].plant.argv() and g.expected_duration_s == 0.5 for g in groups)


def test_composed_corner_run_names_each_controller_with_its_namespace(tmp_path: Path) -> None:
    demo = load_demo_config(_demo_file(tmp_path))
    spec = build_scenario_runs(demo, tmp_path, {"lpv"}, composed=True)[0].specs[0]
    argv = compose_argv(spec.nodes())
    nodes = [i for i, a in enumerate(argv) if a == "--node"]
    assert [argv[i + 1] for i in nodes] == ["vehicle_plant_node", *["controller_node"] * 4, "recorder"]
    assert [argv[i + 2:i + 4] for i in nodes[1:5]] == [["-r", f"__ns:={ns}"] for ns in NAMESPACES]


def test_a_run_has_one_controller_or_names_several() -> None:
    node = NodeSpec("suspension_control", "controller_node")
    one = RunSpec("one", node, node, node, Path("a.mcap"), Path("logs"))   # a NodeSpec: a list of one
    assert one.controllers == [node] and one.controller is node
    four = RunSpec("four", node, [node] * 4, node, Path("a.mcap"), Path("logs"))
    with pytest.raises(ValueError, match="4 controller nodes"):
        four.controller
    with pytest.raises(RunError, match="at least one controller"):
        RunSpec("none", node, [], node, Path("a.mcap"), Path("logs"))


def _missing_corner(demo: dict) -> None:
    del demo["runs"][1]["corner_params"]["rear_left"]


def _missing_corner_file(demo: dict) -> None:
    demo["runs"][2]["corner_params"]["rear_right"] = "no_such_rear_params.yaml"


@pytest.mark.parametrize("edit, field", [
    (lambda d: d["runs"][0].pop("corner_params"), "demo.runs[0]"),                 # a run without controllers
    (lambda d: d["runs"][0].update(controller_params="config/nodes/controller/passive.yaml"), "demo.runs[0]"),
    (_missing_corner, "demo.runs[1].corner_params.rear_left"),
    (_missing_corner_file, "demo.runs[2].corner_params.rear_right"),
    (lambda d: d["runs"][0]["corner_params"].update(front_middle="x.yaml"), "demo.runs[0].corner_params.front_middle"),
    (lambda d: d["runs"][3]["controller"].pop("executable"), "demo.runs[3].controller.executable"),
    (lambda d: d["corners"].update(rear_left="/rear"), "demo.corners.rear_left"),       # not ending in rear_left
    (lambda d: d["corners"].update(rear_right="rear_right"), "demo.corners.rear_right"),          # relative
    (lambda d: d["corners"].update(front_right="/front_left"), "demo.corners.front_right"),  # another corner's
    (lambda d: d["corners"].update(front_left="/car2//front_left"), "demo.corners.front_left"),
    (lambda d: d["corners"].update({c: f"/car2/{c}" for c in CORNERS}), "demo.corners.front_left"),  # not the plant's
    (lambda d: d.pop("corners"), "demo.corners"),
    (lambda d: d["scenarios"][1].update(duration_s=-1), "demo.scenarios[1].duration_s"),
    (lambda d: d["scenarios"][1].update(scenario_file="none.yaml"), "demo.scenarios[1].scenario_file"),
    (lambda d: d.update(scenario_file="config/scenarios/bump.yaml"), "demo.scenario_file"),   # and scenarios
    (lambda d: d["runs"][1].update(label="passive"), "demo.runs[1].label"),
    (lambda d: d["progress"].pop("counted_topic"), "demo.progress.counted_topic"),
])
def test_bad_input_is_named_by_file_and_field(tmp_path: Path, edit, field) -> None:
    path = _demo_file(tmp_path, edit)
    with pytest.raises(ConfigError) as err:
        load_demo_config(path)
    assert err.value.field == field and str(path) in str(err.value)


@pytest.mark.parametrize("edit, field", [
    (lambda d: d["runs"][0].pop("corner_params"), "demo.runs[0]"),
    (_missing_corner_file, "demo.runs[2].corner_params.rear_right"),
])
def test_the_demo_refuses_bad_input_in_one_line_before_any_process(tmp_path: Path, capsys, edit, field) -> None:
    path = _demo_file(tmp_path, edit)
    code = demo_cli.main(["--config", str(path), "--output", str(tmp_path / "out")])
    out, err = capsys.readouterr()
    # Nothing started: no output folder (the runs' logs go there), not even the demo's first line.
    assert code == 2 and not (tmp_path / "out").exists() and out == ""
    assert err.count("\n") == 1 and err.startswith(f"demo: error: {path}: field '{field}'"), err


def test_corner_namespaces_are_checked_by_the_one_rule_then_against_the_plant(tmp_path: Path) -> None:
    with pytest.raises(ConfigError, match="must be absolute and end in 'rear_left'"):
        load_demo_config(_demo_file(tmp_path, lambda d: d["corners"].update(rear_left="/rear")))
    with pytest.raises(ConfigError, match=r"namespace /car2/front_left but the plant .* = '/front_left'"):
        load_demo_config(_demo_file(tmp_path, lambda d: d["corners"].update({c: f"/car2/{c}" for c in CORNERS})))


def _nested_corners(demo: dict) -> None:
    demo["corners"] = {c: f"/car2/{c}" for c in CORNERS}
    demo["plant"].setdefault("overrides", {})["corner_namespaces"] = [f"/car2/{c}" for c in CORNERS]


def test_nested_corner_namespaces_start_the_controllers_there_with_their_logs_in_the_log_folder(
        tmp_path: Path) -> None:
    demo = load_demo_config(_demo_file(tmp_path, _nested_corners))
    spec = build_scenario_runs(demo, tmp_path / "out", {"lpv"})[0].specs[0]
    assert [c.namespace for c in spec.controllers] == [f"/car2/{c}" for c in CORNERS]
    logs = [spec.log_path(controller_role(c)) for c in spec.controllers]
    # In the run's log folder itself (a nested namespace names no folder under it), one file per corner.
    assert [log.parent for log in logs] == [spec.log_dir] * 4
    assert [log.name for log in logs] == [f"lpv-controller-car2-{c}.log" for c in CORNERS]
    assert spec.log_path("plant").name == "lpv-plant.log"


def test_a_log_that_cannot_be_written_fails_the_demo_in_one_line(tmp_path: Path, capsys) -> None:
    out = tmp_path / "out"
    (out / "speed_bump").mkdir(parents=True)
    (out / "speed_bump" / "logs").write_text("a file where the run's log folder goes")
    code = demo_cli.main(["--config", str(_demo_file(tmp_path)), "--output", str(out), "--only", "passive",
                          "--domain-id", "env"])
    err = capsys.readouterr().err
    assert code == 1 and err.count("\n") == 1, err
    assert err.startswith("[demo] FAILED: ") and str(out / "speed_bump" / "logs") in err, err


def test_plant_option_is_refused_for_the_vehicle_plant(tmp_path: Path, capsys) -> None:
    code = demo_cli.main(["--config", str(_demo_file(tmp_path)), "--plant", "two_dof"])
    assert code == 2 and "has one backend" in capsys.readouterr().err


@pytest.mark.skipif(not (REPO / "config/nodes/controller/full_vehicle/modal_skyhook.yaml").is_file(),
                    reason="config/nodes/controller/full_vehicle/modal_skyhook.yaml is not there")
def test_shipped_full_vehicle_demo_file_resolves_every_input() -> None:
    demo = load_demo_config(DEMO_FILE)
    assert list(demo["corners"].values()) == NAMESPACES
    inputs = [demo["plant"]["params_file"], *(s["scenario_file"] for s in demo["scenarios"]),
              *demo["controller_files"].values()]
    for run in demo["runs"]:
        inputs += list(run["corner_params"].values()) if "corner_params" in run else [run["controller"]["params_file"]]
    assert all(Path(p).is_absolute() and Path(p).is_file() for p in inputs)
