"""Design files (``config/design/*.yaml``) and the synthesis they describe.

A design file names the vehicle, the weights with their unit convention, either a fixed
(rho1, rho2) (LTI design) or a scheduling box (polytopic LPV design), the synthesis
options and the discretization; each block is read by a function of its own, through the
project's field validator (:class:`suspension_core.fields.MappingFields`). In a
scheduling box each rho is a scheduling parameter, a number, ``1 - rho1``, or, with a
single scheduling parameter p (any name, e.g. ``theta``), linear in it:
``{at_min: a, at_max: b}`` is a at p = min and b at p = max. Only the weight output gains
depend on (rho1, rho2) and they are linear in rho, so the generalized plant stays affine
in p and the vertex design covers every p in between (docs/method.md Sections 3 and 4).
:func:`synthesize_design` turns it into a verified
:class:`~suspension_core.controller_file.VertexControllerSet`. Plain Python, no ROS.
"""
from __future__ import annotations

from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Any, Mapping

import numpy as np

from suspension_core.controller_file import ControllerVertex, VertexControllerSet, design_hash
from suspension_core.discretize import METHODS, discretize
from suspension_core.errors import ConfigError
from suspension_core.fields import MappingFields, finite_number
from suspension_core.linear_models import ActuatorLag, actuator_problem, controller_loop
from suspension_core.paths import resolve_path
from suspension_core.polytope import polytope_weights, vertex_coordinates
from suspension_core.state_space import StateSpace
from suspension_core.vehicle import VehicleParameters, load_vehicle
from suspension_core.yaml_io import load_yaml_file

from .interpolated import output_blend_vertices, require_stable_ends, verify_interpolated
from .lmi import LEVELS, SynthesisError, SynthesisResult, synthesize_lti, synthesize_polytopic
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
#: The fields of a design file's ``design:`` mapping.
DESIGN_FIELDS: tuple[str, ...] = ("name", "vehicle_file", "rho", "scheduling", "weights", "measurement", "actuator",
                                  "synthesis", "discretization", "output")
#: The scheduled factor on the control weight W_u (``design.scheduling.u_gain_factor``, an
#: interpolated design only): the semi-active LPV's W_u(p) (docs/design.md, "Semi-active LPV").
U_GAIN_FACTOR = "u_gain_factor"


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
        The rho values linear in the single scheduling parameter: ``{rho: (at_min, at_max)}``;
        also ``u_gain_factor`` (a factor on ``weights.u_gain``) when it is scheduled.
    actuator : ActuatorLag or None
        The actuator's lag between the controller's output and the car's force (None: ideal).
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
    actuator: ActuatorLag | None = None

    def _linear_at(self, name: str, point: Mapping[str, float]) -> float:
        """The value at ``point`` of the quantity ``name`` of :attr:`linear`."""
        at_min, at_max = self.linear[name]
        (parameter, (low, high)), = self.parameters.items()
        s = (float(point[parameter]) - low) / (high - low)
        # (1 - s) a + s b: exactly a and b at the bounds (a + s (b - a) is not, and the
        # relaxed synthesis is sensitive enough for a rounding error to change the design).
        return (1.0 - s) * at_min + s * at_max

    def weights_at(self, point: Mapping[str, float]) -> WeightParameters:
        """The weights at a scheduling point: :attr:`weights`, W_u times ``u_gain_factor`` when scheduled."""
        if U_GAIN_FACTOR not in self.linear:
            return self.weights
        return replace(self.weights, u_gain=self.weights.u_gain * self._linear_at(U_GAIN_FACTOR, point))

    def plant_at(self, point: Mapping[str, float]):
        """The generalized plant at a scheduling point ``{name: value}``."""
        rho1, rho2 = self.rho_at(point)
        return generalized_plant(self.vehicle, self.weights_at(point), rho1, rho2, self.c0_n_s_per_m, self.sensors,
                                 self.actuator)

    def rho_at(self, point: Mapping[str, float]) -> tuple[float, float]:
        """(rho1, rho2) at a scheduling point ``{name: value}``."""
        values = dict(point)
        for name in self.linear:
            if name != U_GAIN_FACTOR:
                values[name] = self._linear_at(name, point)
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


def load_design(path: str | Path) -> DesignSpec:
    """Load and validate a design file.

    Input paths (``vehicle_file``) follow the one path policy (:func:`suspension_core.paths.resolve_path`,
    the design file's folder first); ``output`` is written relative to the design file's folder.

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
    design = MappingFields(data["design"], source, "design")
    # Unknown fields first: a misspelt block is named as such, not reported as a missing one.
    design.used.update(DESIGN_FIELDS)
    design.finish()
    name = design.string("name")
    vehicle = load_vehicle(resolve_path(_path_field(design, "vehicle_file"), [path.parent], source=source,
                                        field="design.vehicle_file"))
    weights = WeightParameters.from_mapping(_block(design, "weights"), source=source, prefix="design.weights")
    sensors = SensorModel.from_mapping(_block(design, "measurement"), source=source, prefix="design.measurement")
    actuator = _load_actuator(design.data.get("actuator"), source)
    scheduling = _load_scheduling(design)
    gamma_relaxation, levels = _load_synthesis(_block(design, "synthesis"), source)
    sample_time_s, discretization = _load_discretization(_block(design, "discretization"), source)
    output = _path_field(design, "output", required=False)
    return DesignSpec(name=name, vehicle=vehicle, weights=weights, parameters=scheduling.parameters,
                      fixed=scheduling.fixed, gamma_relaxation=gamma_relaxation, sample_time_s=sample_time_s,
                      discretization=discretization, output=(path.parent / output).resolve() if output else None,
                      source=source, c0_n_s_per_m=vehicle.damping_n_s_m, linear=scheduling.linear,
                      sensors=sensors, lpv_method=scheduling.method, levels=levels, actuator=actuator)


def _block(design: MappingFields, name: str) -> Any:
    """The sub-mapping ``design.<name>`` as written (``{}`` when absent or null: every field at its default)."""
    value = design.data.get(name)
    return {} if value is None else value


def _path_field(design: MappingFields, name: str, required: bool = True) -> str | None:
    """The path ``design.<name>`` as written; an optional one absent or empty is None."""
    value = design.data.get(name)
    if value is None and not required:
        return None
    if not isinstance(value, str) or (required and not value):
        raise ConfigError(design.source, f"design.{name}", "expected a path (relative to the design file)")
    return value or None


@dataclass(frozen=True)
class _Scheduling:
    """How (rho1, rho2) is given: the fields of :class:`DesignSpec` of the same names (``method`` is ``lpv_method``)."""

    parameters: dict
    fixed: dict
    linear: dict
    method: str = "polytopic"


def _load_scheduling(design: MappingFields) -> _Scheduling:
    """``design.rho`` (an LTI design) or ``design.scheduling`` (an LPV design), exactly one of them."""
    source = design.source
    given = [key for key in ("rho", "scheduling") if design.data.get(key) is not None]
    if len(given) != 1:
        raise ConfigError(source, "design.rho", "give exactly one of 'rho' (LTI design) or 'scheduling' (LPV design)")
    if given == ["rho"]:
        return _Scheduling(parameters={}, fixed=_load_fixed_rho(design.data["rho"], source), linear={})
    return _load_scheduling_box(design.data["scheduling"], source)


def _positive_rho(value: float, source: str, field: str) -> float:
    """``value`` of a rho, refused unless > 0 (a zero weight makes the problem singular)."""
    if not value > 0.0:
        raise ConfigError(source, field, f"must be > 0 (a zero weight makes the problem singular), got {value}")
    return value


def _load_fixed_rho(data: Any, source: str) -> dict[str, float]:
    """``design.rho``: ``{rho1: <number>, rho2: <number>}``, both > 0."""
    rho = MappingFields(data, source, "design.rho")
    fixed = {key: _positive_rho(rho.number(key), source, f"design.rho.{key}") for key in RHO_NAMES}
    rho.finish()
    return fixed


def _load_scheduling_box(data: Any, source: str) -> _Scheduling:
    """``design.scheduling``: the scheduling parameters and how rho1 and rho2 follow them."""
    sched = MappingFields(data, source, "design.scheduling")
    method = sched.choice("method", LPV_METHODS, "polytopic")
    sched.used.add("parameters")
    box = sched.data.get("parameters")
    if not isinstance(box, Mapping) or not box:
        raise ConfigError(source, "design.scheduling.parameters", "expected a mapping {rho1: [min, max], ...}")
    parameters = {key: _parameter_bounds(key, bounds, len(box), source) for key, bounds in box.items()}
    fixed: dict[str, Any] = {}
    linear: dict[str, tuple[float, float]] = {}
    for key in RHO_NAMES:
        sched.used.add(key)
        rule = sched.data.get(key)
        where = f"design.scheduling.{key}"
        if key in parameters:
            if rule is not None:
                raise ConfigError(source, where, "is a scheduling parameter already")
        elif rule == COMPLEMENT and key == "rho2" and "rho1" in parameters:
            fixed[key] = COMPLEMENT
        elif isinstance(rule, (int, float)) and not isinstance(rule, bool):
            fixed[key] = _positive_rho(finite_number(rule, source, where), source, where)
        elif isinstance(rule, Mapping):
            linear[key] = _linear_rho(rule, len(parameters), source, where)
        else:
            raise ConfigError(source, where,
                              f"expected a number, {{at_min: <number>, at_max: <number>}} (linear in the "
                              f"scheduling parameter) or '{COMPLEMENT}' (rho2 only, with rho1 scheduled), "
                              f"got {rule!r}")
    sched.used.add(U_GAIN_FACTOR)
    factor = sched.data.get(U_GAIN_FACTOR)
    if factor is not None:
        where = f"design.scheduling.{U_GAIN_FACTOR}"
        if method != "interpolated":
            raise ConfigError(source, where, "needs method: interpolated (the polytopic LMI needs one D12, i.e. "
                                             "one W_u, at every vertex)")
        if not isinstance(factor, Mapping):
            raise ConfigError(source, where, f"expected {{at_min: <number>, at_max: <number>}}, got {factor!r}")
        linear[U_GAIN_FACTOR] = _linear_rho(factor, len(parameters), source, where)
    sched.finish()
    unused = [key for key in parameters if key not in RHO_NAMES and not linear]
    if unused:
        raise ConfigError(source, f"design.scheduling.parameters.{unused[0]}",
                          "enters neither rho1 nor rho2: give rho1 and/or rho2 as {at_min, at_max}")
    if fixed.get("rho2") == COMPLEMENT and not parameters["rho1"][1] < 1.0:
        raise ConfigError(source, "design.scheduling.parameters.rho1",
                          "with rho2 = 1 - rho1 the upper bound must be < 1 (rho2 must stay > 0)")
    return _Scheduling(parameters=parameters, fixed=fixed, linear=linear, method=method)


def _parameter_bounds(key: Any, bounds: Any, count: int, source: str) -> tuple[float, float]:
    """``design.scheduling.parameters.<key>``: ``[min, max]`` of one scheduling parameter."""
    where = f"design.scheduling.parameters.{key}"
    if not isinstance(key, str) or not key.isidentifier():
        raise ConfigError(source, where, "expected a parameter name (rho1, rho2, or a name such as theta)")
    if key not in RHO_NAMES and count != 1:
        raise ConfigError(source, where, f"a parameter other than {', '.join(RHO_NAMES)} must be the only "
                                         "scheduling parameter (rho1 and rho2 are linear in it)")
    if not isinstance(bounds, list) or len(bounds) != 2:
        raise ConfigError(source, where, "expected [min, max] (finite numbers)")
    low, high = (finite_number(bound, source, where) for bound in bounds)
    if key in RHO_NAMES and not 0.0 < low < high:
        raise ConfigError(source, where, f"expected 0 < min < max, got {bounds}")
    if not low < high:
        raise ConfigError(source, where, f"expected min < max, got {bounds}")
    return low, high


def _linear_rho(data: Mapping, n_parameters: int, source: str, where: str) -> tuple[float, float]:
    """``{at_min: a, at_max: b}``: a rho linear in the single scheduling parameter, both ends > 0."""
    if n_parameters != 1:
        raise ConfigError(source, where, "a linear map needs exactly one scheduling parameter")
    ends = MappingFields(data, source, where)
    at_min, at_max = (_positive_rho(ends.number(end), source, f"{where}.{end}") for end in LINEAR_KEYS)
    ends.finish()
    return at_min, at_max


def _load_actuator(data: Any, source: str) -> ActuatorLag | None:
    """``design.actuator``: the actuator's lag (:class:`~suspension_core.linear_models.ActuatorLag`), None: ideal."""
    if data is None:
        return None
    fields = MappingFields(data, source, "design.actuator")
    values = {"bandwidth_hz": fields.number("bandwidth_hz"), "order": fields.integer("order", 1),
              "damping_ratio": fields.number("damping_ratio", 0.7)}
    fields.finish()
    if "damping_ratio" in data and values["order"] != 2:  # as the plant's actuator file says it
        raise ConfigError(source, "design.actuator.damping_ratio", "is for a second-order lag (order: 2)")
    problem = actuator_problem(**values)
    if problem is not None:
        raise ConfigError(source, f"design.actuator.{problem[0]}", problem[1])
    return ActuatorLag(**values)


def _load_synthesis(data: Any, source: str) -> tuple[float, str]:
    """``design.synthesis``: ``(gamma_relaxation, levels)``."""
    synthesis = MappingFields(data, source, "design.synthesis")
    levels = synthesis.choice("levels", LEVELS, "common")
    relaxation = synthesis.number("gamma_relaxation", 0.0)
    if not 0.0 <= relaxation <= 1.0:  # the message of criterion --gamma-relaxation
        raise ConfigError(source, "design.synthesis.gamma_relaxation", f"expected 0 <= value <= 1, got {relaxation}")
    synthesis.finish()
    return relaxation, levels


def _load_discretization(data: Any, source: str) -> tuple[float, str]:
    """``design.discretization``: ``(sample_time_s, method)``."""
    discretization = MappingFields(data, source, "design.discretization")
    sample_time_s = discretization.number("sample_time_s", 1e-3, positive=True)
    method = discretization.choice("method", METHODS, "tustin")
    discretization.finish()
    return sample_time_s, method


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

    plant_at = spec.plant_at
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
    if spec.actuator is not None:  # idem; in the hashed metadata (ActuatorLag.from_metadata reads it)
        synthesis["actuator"] = spec.actuator.to_dict()
    metadata: dict[str, Any] = {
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
                                spec.sensors.inputs, spec.actuator).A for v in vertices]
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
