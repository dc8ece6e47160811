"""The design sweep's file and task function (suspension_control.sweeps.design_sweep)."""
from __future__ import annotations

from dataclasses import replace
from pathlib import Path

import pytest

from suspension_control.design.criterion import TERM_NAMES
from suspension_control.design.design_config import load_design
from suspension_control.design.study import lti_point
from suspension_control.sweeps.design_sweep import evaluate_design_task, load_design_sweep
from suspension_core.errors import ConfigError

REPO = Path(__file__).resolve().parents[3]
DESIGN = str(REPO / "config" / "design" / "lti_comfort.yaml")


def test_a_grid_point_is_the_criterion_grids_point_with_the_weight_set() -> None:
    sweep = load_design_sweep({"kind": "design", "design_file": DESIGN,
                               "grid": {"rho1": [0.3, 0.6], "weights.u_gain": {"start": 0.05, "stop": 0.2,
                                                                                "points": 3, "spacing": "log"}}},
                              "d.yaml", [])
    tasks = sweep.tasks()
    assert [t["task_id"] for t in tasks] == [f"d{i:04d}" for i in range(6)]
    spec = load_design(DESIGN)
    rho2 = float(spec.fixed["rho2"])   # an axis left out: the design file's value
    assert {t["rho2"] for t in tasks} == {rho2} and tasks[1]["weights.u_gain"] == pytest.approx(0.1)
    terms, extra = lti_point(0.3, rho2, spec.vehicle, replace(spec.weights, u_gain=0.1), spec.gamma_relaxation,
                             spec.sensors)
    row = evaluate_design_task(sweep, tasks[1])
    assert [row[n] for n in TERM_NAMES] == [float(t) for t in terms] and row["gamma"] == extra["gamma"]


@pytest.mark.parametrize("grid, field, words", [
    ({"rho3": [0.1]}, "sweep.grid.rho3", "unknown axis"),
    ({"weights.no_gain": [0.1]}, "sweep.grid.weights.no_gain", "unknown axis"),
    ({"rho1": {"start": 0.5, "stop": 0.1, "points": 3}}, "sweep.grid.rho1.stop", "must be > start"),
    ({"rho1": [0.1, -0.2]}, "sweep.grid.rho1[1]", "must be > 0"),
    ({"rho1": []}, "sweep.grid.rho1", "non-empty"),
])
def test_a_bad_axis_is_refused_naming_its_field(grid, field, words) -> None:
    with pytest.raises(ConfigError) as caught:
        load_design_sweep({"kind": "design", "design_file": DESIGN, "grid": grid}, "d.yaml", [])
    assert caught.value.field == field and words in caught.value.problem
