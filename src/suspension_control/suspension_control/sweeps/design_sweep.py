"""The design sweep: the LTI H-infinity design over a grid of rho and weight values (docs/sweeps.md, "Design sweeps").

A ``kind: design`` block names a design file (``design.design_config``) and a ``grid``: each axis
``rho1``, ``rho2`` or ``weights.<field>`` (a field of ``design.weights.WeightParameters``, e.g.
``weights.u_gain``) is a list of values or ``{start, stop, points}`` (evenly spaced, or
``spacing: log``). A grid point is one task (``task_id`` ``d0007``, its values in the row), evaluated
by the criterion grid's own point function (``design.study.lti_point``: the synthesis at (rho1, rho2)
and the four criterion terms, with gamma); an axis left out takes the design file's value (rho: its
``fixed`` value, else 0.5). The report normalizes the terms over the sweep (``J_v`` of docs/method.md
Section 2) and gives the optimum of each reference weighting. Plain Python, no ROS.
"""
from __future__ import annotations

import dataclasses
import itertools
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Mapping

import numpy as np

from suspension_core.errors import ConfigError
from suspension_core.fields import MappingFields, finite_number
from suspension_core.paths import resolve_path

RHO_AXES = ("rho1", "rho2")
WEIGHT_PREFIX = "weights."


@dataclass(frozen=True)
class DesignSweep:
    """A checked ``kind: design`` sweep (:func:`load_design_sweep`)."""

    source: str
    design_file: str
    axes: dict   # axis name -> tuple of values, in the file's order
    defaults: dict   # the value of each rho axis left out

    def files(self) -> list[str]:
        """Every file the sweep reads: the design file and the vehicle file it names, full paths."""
        from suspension_core.yaml_io import load_yaml_file

        names = [self.design_file]
        design = load_yaml_file(self.design_file).get("design")
        vehicle = design.get("vehicle_file") if isinstance(design, Mapping) else None
        if isinstance(vehicle, str) and vehicle:
            names.append(str(resolve_path(vehicle, [Path(self.design_file).parent], source=self.design_file,
                                          field="design.vehicle_file")))
        return sorted(set(names))

    def tasks(self) -> list[dict[str, Any]]:
        """One task per grid point: ``task_id`` and every axis's value (rho1, rho2 always)."""
        names = list(self.axes)
        tasks = []
        for index, point in enumerate(itertools.product(*(self.axes[n] for n in names))):
            task: dict[str, Any] = {"task_id": f"d{index:04d}", **self.defaults}
            task.update({name: float(value) for name, value in zip(names, point)})
            tasks.append(task)
        return tasks


def _axis(data: Any, source: str, prefix: str) -> tuple[float, ...]:
    if isinstance(data, list):
        if not data:
            raise ConfigError(source, prefix, "expected a non-empty list of values")
        values = tuple(finite_number(v, source, f"{prefix}[{i}]", positive=True) for i, v in enumerate(data))
    else:
        f = MappingFields(data, source, prefix)
        start, stop = f.number("start", positive=True), f.number("stop", positive=True)
        points = f.integer("points", minimum=1)
        spacing = f.choice("spacing", ("linear", "log"), "linear")
        f.finish()
        if points > 1 and not start < stop:
            raise ConfigError(source, f"{prefix}.stop", f"must be > start ({start:g}), got {stop:g}")
        grid = np.geomspace(start, stop, points) if spacing == "log" else np.linspace(start, stop, points)
        values = tuple(float(v) for v in grid)
    if len(set(values)) != len(values):
        raise ConfigError(source, prefix, "a value is given twice")
    return values


def load_design_sweep(data: Mapping[str, Any], source: str, base: list[Path]) -> DesignSweep:
    """Check a ``kind: design`` block (ConfigError naming the file and the field); loads the design file."""
    from suspension_control.design.design_config import load_design
    from suspension_control.design.weights import WeightParameters

    f = MappingFields(data, source, "sweep")
    f.choice("kind", ("design",))
    design_file = str(resolve_path(f.string("design_file"), base, source=source, field="sweep.design_file"))
    spec = load_design(design_file)
    grid = f._get("grid", None)
    if not isinstance(grid, Mapping) or not grid:
        raise ConfigError(source, "sweep.grid", "expected a mapping of axes (rho1, rho2, weights.<field>)")
    weight_fields = {fl.name for fl in dataclasses.fields(WeightParameters) if fl.name != "units"}
    axes: dict[str, tuple[float, ...]] = {}
    for name, values in grid.items():
        if name not in RHO_AXES and not (str(name).startswith(WEIGHT_PREFIX)
                                         and str(name)[len(WEIGHT_PREFIX):] in weight_fields):
            raise ConfigError(source, f"sweep.grid.{name}", "unknown axis (known: rho1, rho2, weights.<field> "
                              f"with a field of {', '.join(sorted(weight_fields))})")
        axes[str(name)] = _axis(values, source, f"sweep.grid.{name}")
    f.finish()
    defaults = {}
    for rho in RHO_AXES:
        if rho not in axes:
            fixed = spec.fixed.get(rho, 0.5)
            defaults[rho] = float(fixed) if isinstance(fixed, (int, float)) else 0.5
    return DesignSweep(source, design_file, axes, defaults)


def evaluate_design_task(sweep: DesignSweep, task: Mapping[str, Any]) -> dict[str, Any]:
    """One grid point's results: the four criterion terms, gamma and its floor."""
    from suspension_control.design.criterion import TERM_NAMES
    from suspension_control.design.design_config import load_design
    from suspension_control.design.study import lti_point

    spec = load_design(sweep.design_file)
    overrides = {name[len(WEIGHT_PREFIX):]: float(task[name]) for name in task if name.startswith(WEIGHT_PREFIX)}
    weights = dataclasses.replace(spec.weights, **overrides)
    terms, extra = lti_point(float(task["rho1"]), float(task["rho2"]), spec.vehicle, weights,
                             spec.gamma_relaxation, spec.sensors)
    results: dict[str, Any] = {name: float(t) for name, t in zip(TERM_NAMES, terms)}
    results.update({key: float(value) for key, value in extra.items()})
    return results
