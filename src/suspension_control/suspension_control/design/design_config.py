"""Design files (``config/design/*.yaml``) and the synthesis they describe.

A design file names the vehicle, the weights with their unit convention, either a fixed
(rho1, rho2) (LTI design) or a scheduling box (polytopic LPV design), the synthesis
options and the discretization. In a scheduling box each rho is a scheduling parameter,
a number, ``1 - rho1``, or, with a single scheduling parameter p (any name, e.g.
``theta``), linear in it: ``{at_min: a, at_max: b}`` is a at p = min and b at p = max.
Only the weight output gains depend on (rho1, rho2) and they are linear in rho, so the
generalized plant stays affine in p and the vertex design covers every p in between. :func:`synthesize_design` turns it into a verified
:class:`~.controller_file.VertexControllerSet`. Plain Python, no ROS.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Mapping

import numpy as np

from suspension_core.errors import ConfigError
from suspension_core.vehicle import VehicleParameters, load_vehicle
from suspension_core.yaml_io import load_yaml_file

from suspension_core.controller_file import ControllerVertex, VertexControllerSet, design_hash
from suspension_core.state_space import StateSpace
from suspension_core.discretize import METHODS, discretize
from .interpolated import output_blend_vertices, require_stable_ends, verify_interpolated
from .lmi import LEVELS, SynthesisError, SynthesisResult, synthesize_lti, synthesize_polytopic
from suspension_core.linear_models import controller_loop
from suspension_core.polytope import polytope_weights, vertex_coordinates
from .static_load import MIN_STATIC_STIFFNESS_FRACTION, static_stiffness_n_m
from .weights import SensorModel, WeightParameters, generalized_plant, implemented_controller

RHO_NAMES: tuple[str, str] = ("rho1", "rho2")
#: The only dependent-rho expression supported besides a fixed number and a linear map.
COMPLEMENT = "1 - rho1"
#: Keys of a rho given as linear in the (single) scheduling parameter.
LINEAR_KEYS: tuple[str, str] = ("at_min", "at_max")
#: How an LPV design builds its vertex controllers: one polytopic LMI with common X, Y
#: (``polytopic``), or an LTI design per vertex, blended by outputs and verified
#: (``interpolated``, :mod:`.interpolated`).
LPV_METHODS: tuple[str, ...] = ("polytopic", "interpolated")


@dataclass(frozen=True)
class DesignSpec:
    """A parsed design file.

    Attributes
    ----------
    name : str
        Name written into the controller file.
    vehicle : VehicleParameters
    weights : WeightParameters
    parameters : dict
        Scheduling parameters ``{name: (min, max)}`` in vertex-bit order; empty for LTI.
    fixed : dict
        The rho values that are neither scheduling parameters nor linear maps: a number,
        or ``"1 - rho1"``.
    gamma_relaxation : float
        Relative gamma relaxation of the re-solve (0 = minimal-gamma controllers).
    sample_time_s : float
    discretization : str
    output : Path or None
        Where ``synthesize`` writes the controller file by default.
    source : str
        The design file.
    linear : dict
        The rho values linear in the single scheduling parameter: ``{rho: (at_min, at_max)}``.
    """

    name: str
    vehicle: VehicleParameters
    weights: WeightParameters
    parameters: dict
    fixed: dict
    gamma_relaxation: float = 0.0
    sample_time_s: float = 1e-3
    discretization: str = "tustin"
    output: Path | None = None
    source: str = "<mapping>"
    c0_n_s_per_m: float = field(default=float("nan"))
    linear: dict = field(default_factory=dict)
    sensors: SensorModel = field(default_factory=SensorModel)
    lpv_method: str = "polytopic"
    levels: str = "common"

    def rho_at(self, point: Mapping[str, float]) -> tuple[float, float]:
        """(rho1, rho2) at a scheduling point ``{name: value}``."""
        values = dict(point)
        for name, (at_min, at_max) in self.linear.items():
            (parameter, (low, high)), = self.parameters.items()
            s = (float(point[parameter]) - low) / (high - low)
            # (1 - s) a + s b: exactly a and b at the bounds (a + s (b - a) is not, and the
            # relaxed synthesis is sensitive enough for a rounding error to change the design).
            values[name] = (1.0 - s) * at_min + s * at_max
        for name, rule in self.fixed.items():
            if rule != COMPLEMENT:
                values[name] = float(rule)
        for name, rule in self.fixed.items():
            if rule == COMPLEMENT:
                values[name] = 1.0 - values["rho1"]
        return values["rho1"], values["rho2"]

    def scheduling_metadata(self) -> dict[str, Any]:
        """The scheduling part of the controller-file metadata (hashed)."""
        meta: dict[str, Any] = {
            "parameters": {k: [float(a), float(b)] for k, (a, b) in self.parameters.items()},
            "fixed": {k: (v if isinstance(v, str) else float(v)) for k, v in self.fixed.items()}}
        if self.linear:  # only when used, so the hashes of the other designs are unchanged
            (parameter,) = self.parameters
            meta["linear"] = {k: {"parameter": parameter, "at_min": float(a), "at_max": float(b)}
                              for k, (a, b) in self.linear.items()}
        if self.lpv_method != "polytopic":
            meta["method"] = self.lpv_method
        return meta


def _number(data: Mapping, key: str, source: str, prefix: str, default: float | None = None) -> float:
    if key not in data:
        if default is None:
            raise ConfigError(source, prefix + key, "missing")
        return default
    value = data[key]
    if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(value):
        raise ConfigError(source, prefix + key, f"expected a finite number, got {value!r}")
    return float(value)


def load_design(path: str | Path) -> DesignSpec:
    """Load and validate a design file.

    Raises
    ------
    ConfigError
        Naming the file and the field (unknown field, bad number, rho out of (0, inf),
        empty or inverted bounds, unknown discretization, ill-posed weights).
    """
    path = Path(path)
    source = str(path)
    data = load_yaml_file(path)
    if not isinstance(data, Mapping) or not isinstance(data.get("design"), Mapping):
        raise ConfigError(source, "design", "missing top-level 'design:' mapping")
    d = data["design"]
    known = {"name", "vehicle_file", "rho", "scheduling", "weights", "measurement", "synthesis", "discretization",
             "output"}
    unknown = sorted(set(d) - known)
    if unknown:
        raise ConfigError(source, f"design.{unknown[0]}", f"unknown field (known: {', '.join(sorted(known))})")
    name = d.get("name")
    if not isinstance(name, str) or not name:
        raise ConfigError(source, "design.name", "expected a non-empty string")
    vehicle_file = d.get("vehicle_file")
    if not isinstance(vehicle_file, str):
        raise ConfigError(source, "design.vehicle_file", "expected a path (relative to the design file)")
    vehicle = load_vehicle((path.parent / vehicle_file).resolve())
    weights = WeightParameters.from_mapping(d.get("weights", {}), source=source, prefix="design.weights")
    sensors = SensorModel.from_mapping(d.get("measurement", {}) or {}, source=source, prefix="design.measurement")
    lpv_method = "polytopic"
    parameters: dict[str, tuple[float, float]] = {}
    fixed: dict[str, Any] = {}
    linear: dict[str, tuple[float, float]] = {}
    if ("rho" in d) == ("scheduling" in d):
        raise ConfigError(source, "design.rho", "give exactly one of 'rho' (LTI design) or 'scheduling' (LPV design)")
    if "rho" in d:
        rho = d["rho"]
        if not isinstance(rho, Mapping) or set(rho) != set(RHO_NAMES):
            raise ConfigError(source, "design.rho", "expected {rho1: <number>, rho2: <number>}")
        for key in RHO_NAMES:
            fixed[key] = _number(rho, key, source, "design.rho.")
    else:
        sched = d["scheduling"]
        if not isinstance(sched, Mapping) or not isinstance(sched.get("parameters"), Mapping) or not sched["parameters"]:
            raise ConfigError(source, "design.scheduling.parameters", "expected a mapping {rho1: [min, max], ...}")
        unknown = sorted(set(sched) - {"parameters", "method", *RHO_NAMES})
        if unknown:
            raise ConfigError(source, f"design.scheduling.{unknown[0]}", "unknown field")
        lpv_method = sched.get("method", "polytopic")
        if lpv_method not in LPV_METHODS:
            raise ConfigError(source, "design.scheduling.method",
                              f"unknown method {lpv_method!r} (known: {', '.join(LPV_METHODS)})")

        sched_params = sched["parameters"]
        for key, bounds in sched_params.items():
            where = f"design.scheduling.parameters.{key}"
            if not isinstance(key, str) or not key.isidentifier():
                raise ConfigError(source, where, "expected a parameter name (rho1, rho2, or a name such as theta)")
            if key not in RHO_NAMES and len(sched_params) != 1:
                raise ConfigError(source, where, f"a parameter other than {', '.join(RHO_NAMES)} must be the only "
                                                 "scheduling parameter (rho1 and rho2 are linear in it)")
            if (not isinstance(bounds, list) or len(bounds) != 2
                    or any(isinstance(b, bool) or not isinstance(b, (int, float)) or not math.isfinite(b) for b in bounds)):
                raise ConfigError(source, where, "expected [min, max] (finite numbers)")
            if key in RHO_NAMES and not 0.0 < bounds[0] < bounds[1]:
                raise ConfigError(source, where, f"expected 0 < min < max, got {bounds}")
            if not bounds[0] < bounds[1]:
                raise ConfigError(source, where, f"expected min < max, got {bounds}")
            parameters[key] = (float(bounds[0]), float(bounds[1]))
        for key in RHO_NAMES:
            if key in parameters:
                if key in sched:
                    raise ConfigError(source, f"design.scheduling.{key}", "is a scheduling parameter already")
                continue
            rule = sched.get(key)
            where = f"design.scheduling.{key}"
            if rule == COMPLEMENT and key == "rho2" and "rho1" in parameters:
                fixed[key] = COMPLEMENT
            elif isinstance(rule, (int, float)) and not isinstance(rule, bool) and math.isfinite(rule):
                fixed[key] = float(rule)
            elif isinstance(rule, Mapping):
                if len(parameters) != 1:
                    raise ConfigError(source, where, "a linear map needs exactly one scheduling parameter")
                extra = sorted(set(rule) - set(LINEAR_KEYS), key=str)
                if extra:
                    raise ConfigError(source, f"{where}.{extra[0]}",
                                      f"unknown field (known: {', '.join(LINEAR_KEYS)})")
                ends = tuple(_number(rule, end, source, where + ".") for end in LINEAR_KEYS)
                for end, value in zip(LINEAR_KEYS, ends):
                    if not value > 0.0:
                        raise ConfigError(source, f"{where}.{end}",
                                          f"must be > 0 (a zero weight makes the problem singular), got {value}")
                linear[key] = ends
            else:
                raise ConfigError(source, where,
                                  f"expected a number, {{at_min: <number>, at_max: <number>}} (linear in the "
                                  f"scheduling parameter) or '{COMPLEMENT}' (rho2 only, with rho1 scheduled), "
                                  f"got {rule!r}")
        unused = [key for key in parameters if key not in RHO_NAMES and not linear]
        if unused:
            raise ConfigError(source, f"design.scheduling.parameters.{unused[0]}",
                              "enters neither rho1 nor rho2: give rho1 and/or rho2 as {at_min, at_max}")
    for key, value in fixed.items():
        if isinstance(value, float) and not value > 0.0:
            raise ConfigError(source, f"design.rho.{key}", f"must be > 0 (a zero weight makes the problem singular), got {value}")
    if fixed.get("rho2") == COMPLEMENT and not parameters["rho1"][1] < 1.0:
        raise ConfigError(source, "design.scheduling.parameters.rho1",
                          "with rho2 = 1 - rho1 the upper bound must be < 1 (rho2 must stay > 0)")
    synthesis = d.get("synthesis", {}) or {}
    if not isinstance(synthesis, Mapping) or set(synthesis) - {"gamma_relaxation", "levels"}:
        raise ConfigError(source, "design.synthesis", "expected a mapping {gamma_relaxation, levels}")
    levels = synthesis.get("levels", "common")
    if levels not in LEVELS:
        raise ConfigError(source, "design.synthesis.levels", f"unknown levels {levels!r} (known: {', '.join(LEVELS)})")
    relax = _number(synthesis, "gamma_relaxation", source, "design.synthesis.", 0.0)
    if not 0.0 <= relax <= 1.0:
        raise ConfigError(source, "design.synthesis.gamma_relaxation", f"expected 0 <= value <= 1, got {relax}")
    disc = d.get("discretization", {}) or {}
    if not isinstance(disc, Mapping) or set(disc) - {"sample_time_s", "method"}:
        raise ConfigError(source, "design.discretization", "expected a mapping {sample_time_s, method}")
    sample_time = _number(disc, "sample_time_s", source, "design.discretization.", 1e-3)
    if not sample_time > 0.0:
        raise ConfigError(source, "design.discretization.sample_time_s", f"must be > 0, got {sample_time}")
    method = disc.get("method", "tustin")
    if method not in METHODS:
        raise ConfigError(source, "design.discretization.method", f"unknown method {method!r} (known: {', '.join(METHODS)})")
    output = d.get("output")
    if output is not None and not isinstance(output, str):
        raise ConfigError(source, "design.output", "expected a path (relative to the design file)")
    return DesignSpec(name=name, vehicle=vehicle, weights=weights, parameters=parameters, fixed=fixed,
                      gamma_relaxation=relax, sample_time_s=sample_time, discretization=method,
                      output=(path.parent / output).resolve() if output else None, source=source,
                      c0_n_s_per_m=vehicle.damping_n_s_m, linear=linear, sensors=sensors, lpv_method=lpv_method,
                      levels=levels)


def synthesize_design(spec: DesignSpec) -> tuple[VertexControllerSet, SynthesisResult]:
    """Run the synthesis of a design and package the verified controllers.

    The stored controllers are the implemented ones (:func:`.weights.implemented_controller`):
    from the physical measurements ``spec.sensors.inputs`` to u_hinf.

    Raises
    ------
    IllPosedProblemError, SynthesisError
        From the synthesis or the verification (nothing is returned for a non-optimal or
        unverified result).
    """
    names = tuple(spec.parameters)
    bounds = np.array([spec.parameters[k] for k in names], dtype=float).reshape(-1, 2)
    corners = vertex_coordinates(bounds)

    def plant_at(point: Mapping[str, float]):
        rho1, rho2 = spec.rho_at(point)
        return generalized_plant(spec.vehicle, spec.weights, rho1, rho2, spec.c0_n_s_per_m, spec.sensors)

    plants = [plant_at(dict(zip(names, corner))) for corner in corners]
    check = None
    if spec.lpv_method == "interpolated":
        result, check = _synthesize_interpolated(spec, names, bounds, plants, plant_at)
    else:
        result = synthesize_polytopic(plants, gamma_relaxation=spec.gamma_relaxation, levels=spec.levels)
    implemented = [implemented_controller(k, spec.sensors) for k in result.controllers]
    _check_static_load(spec, implemented)
    vertices = tuple(
        ControllerVertex(coordinates=corner.copy(),
                         continuous=StateSpace.from_system(k),
                         discrete=StateSpace.from_system(
                             discretize(k, spec.sample_time_s, spec.discretization)))
        for corner, k in zip(corners, implemented))
    synthesis: dict[str, Any] = {
        "method": ("LMI (Scherer-Gahinet-Chilali), one LTI design per vertex, outputs blended"
                   if spec.lpv_method == "interpolated" else
                   "LMI (Scherer-Gahinet-Chilali), common X and Y over the vertices"),
        "solver": "cvxpy + Clarabel", "gamma_relaxation": spec.gamma_relaxation}
    if spec.levels != "common":
        synthesis["levels"] = spec.levels
        synthesis["vertex_gammas"] = result.conditioning.get("vertex_gammas")
    if spec.sensors != SensorModel():  # only when used, so the hashes of the other designs are unchanged
        synthesis["measurement"] = spec.sensors.to_dict()
    metadata = {
        "vehicle": spec.vehicle.to_dict(),
        "weights": spec.weights.to_dict(),
        "scheduling": spec.scheduling_metadata(),
        "synthesis": synthesis,
        "unit_convention": {"length_unit": spec.weights.units.length_unit, "force_unit": spec.weights.units.force_unit,
                            "meaning": "units the weight values are written in; the matrices are SI"},
        "gamma_optimal": result.gamma_optimal,
        "closed_loop_norms": list(result.closed_loop_norms),
        "solver_status": result.status,
        "vertex_rho": [list(spec.rho_at(dict(zip(names, c)))) for c in corners],
        "design_file": Path(spec.source).name,
    }
    if check is not None:
        metadata["verification"] = {
            "frozen_grid_points": int(check.rho.size),
            "frozen_max_real_eig": float(np.max(check.max_real_eig)),
            "frozen_norms": {f"{r:.4g}": float(v) for r, v in zip(check.norm_rho, check.norms)},
            "common_lyapunov_margin": check.lyapunov_margin,
            "rate_of_rho": "any (one Lyapunov matrix for every vertex loop)",
        }
    controllers = VertexControllerSet(
        name=spec.name, parameter_names=names, bounds=bounds, vertices=vertices,
        sample_time_s=spec.sample_time_s, discretization=spec.discretization, c0_n_s_per_m=spec.c0_n_s_per_m,
        gamma=result.gamma, design_hash=design_hash(metadata, spec.sample_time_s, spec.discretization,
                                                    spec.c0_n_s_per_m, spec.sensors.inputs),
        metadata=metadata, inputs=spec.sensors.inputs)
    return controllers, result


def _check_static_load(spec: DesignSpec, controllers: list) -> None:
    """Refuse a design that cannot carry a payload (static stiffness below 0.8 k at a vertex).

    The stiffness is affine in the vertex weights at DC, so the vertices bound every blend.
    """
    k = spec.vehicle.spring_stiffness_n_m
    for i, controller in enumerate(controllers):
        stiffness = static_stiffness_n_m(spec.vehicle, controller, spec.c0_n_s_per_m, spec.sensors.inputs)
        if not stiffness >= MIN_STATIC_STIFFNESS_FRACTION * k:
            raise ConfigError(spec.source, "design.measurement.deflection_washout_hz",
                              f"vertex {i}: the controlled car keeps {stiffness:.4g} N/m of static stiffness, "
                              f"below {MIN_STATIC_STIFFNESS_FRACTION:g} x k = {MIN_STATIC_STIFFNESS_FRACTION * k:.4g} "
                              "N/m: it cannot carry a payload (a washout on the deflection, > 0, keeps the whole "
                              "spring)")


def _synthesize_interpolated(spec: DesignSpec, names, bounds, plants, plant_at):
    """One LTI design per vertex, output-blended, verified (:mod:`.interpolated`)."""
    if len(names) != 1:
        raise ConfigError(spec.source, "design.scheduling.parameters",
                          "an interpolated design schedules exactly one parameter")
    vertex_results = [synthesize_lti(p, gamma_relaxation=spec.gamma_relaxation) for p in plants]
    try:
        require_stable_ends([r.controllers[0] for r in vertex_results])
    except SynthesisError as exc:
        raise ConfigError(spec.source, "design.scheduling", f"interpolated design rejected: {exc}") from exc
    vertices = output_blend_vertices([r.controllers[0] for r in vertex_results])
    physical = [controller_loop(spec.vehicle, implemented_controller(v, spec.sensors), spec.c0_n_s_per_m,
                                spec.sensors.inputs).A for v in vertices]
    (name,) = names
    low, high = float(bounds[0, 0]), float(bounds[0, 1])
    try:
        check = verify_interpolated(lambda r: plant_at({name: r}),
                                    lambda r: polytope_weights(np.array([r]), bounds), vertices, physical, (low, high))
    except SynthesisError as exc:
        raise ConfigError(spec.source, "design.scheduling.method", f"interpolated design rejected: {exc}") from exc
    result = SynthesisResult(
        gamma=float(max(r.gamma for r in vertex_results)),
        gamma_optimal=float(max(r.gamma_optimal for r in vertex_results)),
        controllers=vertices, closed_loop_norms=[float(r.closed_loop_norms[0]) for r in vertex_results],
        status="optimal", setup_time_s=sum(r.setup_time_s for r in vertex_results),
        solve_time_s=sum(r.solve_time_s for r in vertex_results),
        conditioning={"max_controller_pole_rad_s": max(r.conditioning["max_controller_pole_rad_s"]
                                                       for r in vertex_results)})
    return result, check
