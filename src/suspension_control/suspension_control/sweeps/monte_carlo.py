"""The Monte Carlo sweep: the controllers on cars drawn around the nominal one (docs/sweeps.md, "Monte Carlo").

A sweep file's ``sweep:`` block of ``kind: monte_carlo`` (:func:`load_monte_carlo`) names the
nominal car, the strategies and the distributions of the parameters (:data:`PARAMETERS`).
Sample i draws each parameter from its own stream,
``numpy.random.default_rng(task_seed(seed, f"s{i:04d}/{name}"))`` (:func:`.engine.task_seed`), so a
sample's car depends on the seed and its index only, whatever the order or the worker the tasks run
in, and adding or removing a distribution leaves the other parameters' draws as they were. One task
per (sample, strategy), ``task_id`` ``s0042-lpv``; :func:`evaluate_task` gives its row:

- on the linear model (``suspension_core.linear_models``, through the sampled actuator's lag): the
  closed loop's largest pole real part (``max_pole_real_1_s``, ``stable``), the H-infinity norms of
  z_s''/z_r and z_def/z_r (NaN when unstable) and the four criterion terms of docs/method.md
  Section 2 (``design.criterion``; NaN when unstable). The LPV controller is frozen at rho_min,
  the middle and rho_max of its schedule (the largest pole of the three), its terms at rho_max
  (the comfort end, where the schedule sits away from the travel ends);
- in the time domain, the 2-DOF backend closed by the runtime (:mod:`.closed_loop`) on the
  reference step and an ISO 8608 road (its KPIs over the time after the road's 1 s fade-in): the KPIs
  of ``analysis.kpis`` (peak and RMS deflection,
  time at an end stop, RMS chassis acceleration and its ISO 2631-1 a_w, tire-load variation)
  and the controller's updates in fail-safe.

The controller is built as the node builds it, for the nominal car (its ``vehicle_file``): the
spread is the plant's. The sampled ``damping_n_s_m`` is the passive car's damper (the passive
strategy's damping); the active strategies replace the damper by the actuator. Plain Python, no ROS.
"""
from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Mapping

import numpy as np

from suspension_core.errors import ConfigError
from suspension_core.fields import MappingFields
from suspension_core.parameters import ParameterError
from suspension_core.paths import resolve_path
from suspension_core.vehicle import VehicleParameters, load_vehicle
from suspension_core.yaml_io import load_yaml_block

#: Distribution kinds and their fields.
DISTRIBUTIONS: dict[str, tuple[str, ...]] = {"uniform": ("low", "high"), "normal": ("mean", "std"),
                                             "lognormal": ("mean", "std")}
#: A normal distribution is truncated at mean +- this many standard deviations (values beyond are drawn again).
NORMAL_TRUNCATION_STD = 3.0


@dataclass(frozen=True)
class ParameterKind:
    """A sampled parameter: its bounds (``positive``: > 0; else >= 0) and what it is."""

    positive: bool
    meaning: str


#: The sampled parameters, in drawing order: the vehicle's fields, the actuator's bandwidth, the sensor noise.
PARAMETERS: dict[str, ParameterKind] = {
    "sprung_mass_kg": ParameterKind(True, "sprung mass m_s with the payload [kg]"),
    "unsprung_mass_kg": ParameterKind(True, "unsprung mass m_us [kg]"),
    "spring_stiffness_n_m": ParameterKind(True, "suspension spring k [N/m]"),
    "damping_n_s_m": ParameterKind(True, "the passive car's damper c [N s/m]"),
    "tire_stiffness_n_m": ParameterKind(True, "tire stiffness k_t [N/m]"),
    "actuator_bandwidth_hz": ParameterKind(True, "the actuator's first-order lag corner [Hz]"),
    "deflection_noise_m": ParameterKind(False, "std of the deflection measurement noise [m]"),
    "accel_noise_m_s2": ParameterKind(False, "std of the chassis acceleration measurement noise [m/s^2]"),
}
VEHICLE_PARAMETERS = ("sprung_mass_kg", "unsprung_mass_kg", "spring_stiffness_n_m", "damping_n_s_m",
                      "tire_stiffness_n_m")
#: Strategies a Monte Carlo sweep runs (the active ones; the plant here has no semi-active damper).
STRATEGIES = ("passive", "lti", "lpv", "skyhook")


@dataclass(frozen=True)
class Distribution:
    """One parameter's distribution (:func:`parse_distribution`)."""

    kind: str
    a: float   # low (uniform) or mean
    b: float   # high (uniform) or std

    def draw(self, rng: np.random.Generator) -> float:
        """One value."""
        if self.kind == "uniform":
            return float(rng.uniform(self.a, self.b))
        if self.kind == "lognormal":
            sigma2 = math.log1p((self.b / self.a) ** 2)
            return float(rng.lognormal(math.log(self.a) - 0.5 * sigma2, math.sqrt(sigma2)))
        while True:  # the truncated normal: drawn again beyond NORMAL_TRUNCATION_STD (rejection, seeded)
            value = float(rng.normal(self.a, self.b))
            if abs(value - self.a) <= NORMAL_TRUNCATION_STD * self.b:
                return value

    def describe(self) -> str:
        """In words, for the report."""
        if self.kind == "uniform":
            return f"uniform [{self.a:g}, {self.b:g}]"
        extra = f", truncated at +-{NORMAL_TRUNCATION_STD:g} std" if self.kind == "normal" else ""
        return f"{self.kind} mean {self.a:g}, std {self.b:g}{extra}"


def parse_distribution(data: Any, source: str | Path, prefix: str, positive: bool) -> Distribution:
    """A ``{distribution: uniform|normal|lognormal, ...}`` mapping, checked (ConfigError naming the field).

    Refused: ``low >= high``; ``std <= 0``; values the parameter cannot take (``positive``: <= 0, else < 0)
    inside the range; a normal whose truncated range (mean +- 3 std) reaches them (a lognormal is
    positive by construction, its mean must be > 0).
    """
    f = MappingFields(data, source, prefix)
    kind = f.choice("distribution", tuple(DISTRIBUTIONS))
    bound_text = "> 0" if positive else ">= 0"

    def allowed(value: float) -> bool:
        return value > 0.0 if positive else value >= 0.0

    if kind == "uniform":
        low, high = f.number("low"), f.number("high")
        if not low < high:
            raise ConfigError(source, f"{prefix}.high", f"must be > low ({low:g}), got {high:g}")
        if not allowed(low):
            raise ConfigError(source, f"{prefix}.low", f"the parameter must be {bound_text}, got {low:g}")
        f.finish()
        return Distribution(kind, low, high)
    mean, std = f.number("mean"), f.number("std")
    if not std > 0.0:
        raise ConfigError(source, f"{prefix}.std", f"must be > 0, got {std:g}")
    if kind == "lognormal" and not mean > 0.0:
        raise ConfigError(source, f"{prefix}.mean", f"a lognormal's mean must be > 0, got {mean:g}")
    if kind == "normal" and not allowed(mean - NORMAL_TRUNCATION_STD * std):
        raise ConfigError(source, f"{prefix}.std", f"the normal, truncated at mean - {NORMAL_TRUNCATION_STD:g} std "
                          f"= {mean - NORMAL_TRUNCATION_STD * std:g}, reaches values the parameter cannot take (it "
                          f"must be {bound_text}): a smaller std, or a lognormal or uniform distribution")
    f.finish()
    return Distribution(kind, mean, std)


@dataclass(frozen=True)
class StrategyEntry:
    """A compared strategy: its label (the task_id's suffix), the controller node's parameter values and
    its params file (full path, or empty)."""

    label: str
    values: dict
    params_file: str = ""


@dataclass(frozen=True)
class StepScenario:
    """The reference road step: at ``time_s`` by ``height_m``, simulated for ``duration_s``."""

    time_s: float = 1.0
    height_m: float = -0.04
    duration_s: float = 3.0


@dataclass(frozen=True)
class RoadScenario:
    """An ISO 8608 road: its class, speed, seed and simulated time."""

    road_class: str = "C"
    speed_m_s: float = 20.0
    seed: int = 1
    duration_s: float = 8.0


@dataclass(frozen=True)
class MonteCarloSweep:
    """A checked ``kind: monte_carlo`` sweep (:func:`load_monte_carlo`)."""

    source: str
    samples: int
    seed: int
    vehicle: VehicleParameters
    vehicle_file: str
    strategies: tuple[StrategyEntry, ...]
    distributions: dict
    nominal: dict
    force_bound_n: float
    step: StepScenario = field(default_factory=StepScenario)
    road: RoadScenario = field(default_factory=RoadScenario)

    def sample_parameters(self, index: int) -> dict[str, float]:
        """Sample ``index``'s parameters (the nominal value for each one without a distribution)."""
        from .engine import task_seed

        values = dict(self.nominal)
        for name in PARAMETERS:
            if name in self.distributions:   # one stream per (sample, parameter): independent of the others
                rng = np.random.default_rng(task_seed(self.seed, f"s{index:04d}/{name}"))
                values[name] = self.distributions[name].draw(rng)
        return values

    def tasks(self) -> list[dict[str, Any]]:
        """One task per (sample, strategy): ``task_id``, ``sample``, ``strategy`` and the sample's parameters."""
        tasks = []
        for index in range(self.samples):
            parameters = self.sample_parameters(index)
            for entry in self.strategies:
                tasks.append({"task_id": f"s{index:04d}-{entry.label}", "sample": index, "strategy": entry.label,
                              **parameters})
        return tasks

    def files(self) -> list[str]:
        """Every file the sweep reads (its vehicle file and each strategy's files), full paths."""
        names = {self.vehicle_file}
        for entry in self.strategies:
            names.update(str(v) for k, v in entry.values.items() if k.endswith("_file") and v)
            names.update([entry.params_file] if entry.params_file else [])
        return sorted(names)

    def nominal_task(self, label: str) -> dict[str, Any]:
        """The task of the nominal car for one strategy (``task_id`` ``nominal-<label>``)."""
        return {"task_id": f"nominal-{label}", "sample": -1, "strategy": label, **self.nominal}


def _strategy_entries(f: MappingFields, source: str, base: list[Path], vehicle_file: str) -> tuple[StrategyEntry, ...]:
    """The checked strategies, each controller built once (a bad entry refused here, not in every task).

    A file a strategy names (``*_file``) is resolved as the node resolves it, from the folder of the
    file that names it first (the sweep file, or its ``params_file``), and kept as a full path.
    """
    from suspension_control.runtime.configuration import PARAMETERS as CONTROLLER_PARAMETERS
    from suspension_control.runtime.configuration import build_controller

    items = f.nonempty_list("strategies")
    entries: list[StrategyEntry] = []
    for i, item in enumerate(items):
        prefix = f"sweep.strategies[{i}]"
        if not isinstance(item, Mapping):
            raise ConfigError(source, prefix, f"expected a mapping, got {type(item).__name__}")
        item = dict(item)
        label = item.pop("name", None)
        if not isinstance(label, str) or not label.replace("_", "").isalnum():
            raise ConfigError(source, f"{prefix}.name", f"expected a name of letters, digits and _, got {label!r}")
        if label in {e.label for e in entries}:
            raise ConfigError(source, f"{prefix}.name", f"{label!r} given twice")
        values: dict[str, Any] = {}
        params_file = item.pop("params_file", None)
        if params_file is not None:
            path = resolve_path(str(params_file), base, source=source, field=f"{prefix}.params_file")
            params_file = str(path)
            values.update(_resolved_files(_node_parameters(path), [path.parent], str(path),
                                          "controller_node.ros__parameters"))
        values.update(_resolved_files(item, base, source, prefix))
        values.setdefault("strategy", label)
        for name in values:
            if name not in CONTROLLER_PARAMETERS:
                raise ConfigError(source, f"{prefix}.{name}", "not a controller_node parameter "
                                  "(docs/controller.md lists them)")
        if values["strategy"] not in STRATEGIES:
            raise ConfigError(source, f"{prefix}.strategy", f"expected one of {', '.join(STRATEGIES)}, "
                              f"got {values['strategy']!r}")
        values.setdefault("vehicle_file", vehicle_file)
        for spec in CONTROLLER_PARAMETERS:   # the files read by default, named in full (the sweep's fingerprint)
            if spec.name.endswith("_file") and spec.default and spec.name not in values:
                try:
                    values[spec.name] = str(resolve_path(spec.default))
                except ConfigError:
                    pass   # a default file this install lacks: refused below if the strategy reads it
        values["mode"] = "lockstep"   # one answer per measurement, as the loop asks
        try:
            build_controller(values)
        except ParameterError as exc:
            raise ConfigError(source, f"{prefix}.{exc.field}", exc.problem) from None
        except ConfigError as exc:
            raise ConfigError(source, prefix, str(exc)) from None
        entries.append(StrategyEntry(label, values, params_file or ""))
    return tuple(entries)


def _resolved_files(values: Mapping[str, Any], base: list[Path], source: str, prefix: str) -> dict[str, Any]:
    """``values`` with each non-empty ``*_file`` resolved against ``base`` (the one path policy) to a full path."""
    out = dict(values)
    for name, value in values.items():
        if str(name).endswith("_file") and isinstance(value, str) and value:
            out[name] = str(resolve_path(value, base, source=source, field=f"{prefix}.{name}"))
    return out


def _node_parameters(path: Path) -> dict[str, Any]:
    """The ``controller_node.ros__parameters`` of a params file."""
    block = load_yaml_block(path, "controller_node")
    params = block.get("ros__parameters") if isinstance(block, Mapping) else None
    if not isinstance(params, Mapping):
        raise ConfigError(path, "controller_node.ros__parameters", "expected a mapping of parameters")
    return dict(params)


def load_monte_carlo(data: Mapping[str, Any], source: str, base: list[Path]) -> MonteCarloSweep:
    """Check a ``kind: monte_carlo`` block and build the sweep (ConfigError naming the file and the field)."""
    f = MappingFields(data, source, "sweep")
    f.choice("kind", ("monte_carlo",))
    samples = f.integer("samples", minimum=1)
    seed = f.integer("seed", minimum=0)
    vehicle_file = str(resolve_path(f.string("vehicle_file", "config/vehicle/renault_scenic.yaml"), base,
                                    source=source, field="sweep.vehicle_file"))
    vehicle = load_vehicle(vehicle_file)
    strategies = _strategy_entries(f, source, base, vehicle_file)
    nominal: dict[str, float] = {name: float(getattr(vehicle, name)) for name in VEHICLE_PARAMETERS}
    nominal_block = MappingFields(f._get("nominal", {}), source, "sweep.nominal")
    # Without a given bandwidth the nominal actuator is ideal (an infinite bandwidth: no lag).
    nominal["actuator_bandwidth_hz"] = nominal_block.number("actuator_bandwidth_hz", positive=True) \
        if "actuator_bandwidth_hz" in nominal_block.data else math.inf
    nominal["deflection_noise_m"] = nominal_block.number("deflection_noise_m", 0.0, minimum=0.0)
    nominal["accel_noise_m_s2"] = nominal_block.number("accel_noise_m_s2", 0.0, minimum=0.0)
    nominal_block.finish()
    raw = f._get("parameters", {})
    if not isinstance(raw, Mapping):
        raise ConfigError(source, "sweep.parameters", f"expected a mapping, got {type(raw).__name__}")
    distributions: dict[str, Distribution] = {}
    for name, spec in raw.items():
        if name not in PARAMETERS:
            raise ConfigError(source, f"sweep.parameters.{name}", f"unknown parameter (known: {', '.join(PARAMETERS)})")
        distributions[name] = parse_distribution(spec, source, f"sweep.parameters.{name}", PARAMETERS[name].positive)
    force_bound_n = f.number("force_bound_n", 3000.0, positive=True)
    step = _scenario(f._get("step", {}), source, "sweep.step", StepScenario)
    road = _scenario(f._get("road", {}), source, "sweep.road", RoadScenario)
    fade_in_s = _road_fade_in_s()
    if not road.duration_s > fade_in_s + 0.1:
        raise ConfigError(source, "sweep.road.duration_s", f"must be > {fade_in_s + 0.1:g} (the road's KPIs are taken "
                          f"after its {fade_in_s:g} s fade-in), got {road.duration_s:g}")
    if not 0.0 < step.time_s < step.duration_s:
        raise ConfigError(source, "sweep.step.time_s", f"must be inside (0, duration_s = {step.duration_s:g}), "
                          f"got {step.time_s:g}")
    f.finish()
    return MonteCarloSweep(source, samples, seed, vehicle, vehicle_file, strategies, distributions, nominal,
                           force_bound_n, step, road)


def _road_fade_in_s() -> float:
    """The ISO 8608 road's fade-in [s] (the car starts on a flat road): quarter_car_sim's own default."""
    import inspect

    from quarter_car_sim.roads import Iso8608Road

    return float(inspect.signature(Iso8608Road).parameters["fade_in_s"].default)


def _scenario(data: Any, source: str, prefix: str, kind: type) -> Any:
    """A scenario block (:class:`StepScenario`, :class:`RoadScenario`): its fields, defaults for the others."""
    f = MappingFields(data, source, prefix)
    values: dict[str, Any] = {}
    for name, default in ((fl.name, fl.default) for fl in dataclasses.fields(kind)):
        if name == "road_class":
            values[name] = f.choice(name, tuple("ABCDEFGH"), default)
        elif name == "seed":
            values[name] = f.integer(name, default, minimum=0)
        elif name == "height_m":
            values[name] = f.number(name, default)
        else:
            values[name] = f.number(name, default, positive=True)
    f.finish()
    return kind(**values)


# -- the task ---------------------------------------------------------------------------------------------


def sampled_vehicle(sweep: MonteCarloSweep, task: Mapping[str, Any]) -> VehicleParameters:
    """The task's car: the nominal vehicle with the sampled fields."""
    return dataclasses.replace(sweep.vehicle, **{name: float(task[name]) for name in VEHICLE_PARAMETERS})


def sampled_actuator(task: Mapping[str, Any]):
    """The task's actuator lag (None: ideal, an infinite bandwidth)."""
    from suspension_core.linear_models import ActuatorLag

    bandwidth = float(task["actuator_bandwidth_hz"])
    return None if math.isinf(bandwidth) else ActuatorLag(bandwidth)


def linear_figures(sweep: MonteCarloSweep, entry: StrategyEntry, task: Mapping[str, Any]) -> dict[str, float]:
    """The linear model's figures of one task: poles, H-infinity norms, criterion terms."""
    from suspension_control.design.criterion import TERM_NAMES, controller_terms, passive_terms
    from suspension_control.design.hinf_norm import hinf_norm
    from suspension_control.design.skyhook import skyhook_loop
    from suspension_core.controller_file import load_vertex_controllers
    from suspension_core.linear_models import actuated_car, controller_loop, passive_loop, quarter_car
    from suspension_core.skyhook import load_skyhook_parameters
    from suspension_core.state_space import StateSpace

    vehicle, actuator = sampled_vehicle(sweep, task), sampled_actuator(task)
    kind = entry.values["strategy"]
    terms_of = None
    if kind == "passive":
        loops = [passive_loop(vehicle, actuator)]
        terms_of = lambda: passive_terms(vehicle, actuator)  # noqa: E731 - the criterion's own passive terms
    elif kind == "skyhook":
        path = resolve_path(entry.values.get("skyhook_file", "config/controllers/skyhook.yaml"),
                            source=sweep.source, field="skyhook_file")
        alpha, c_sky = load_skyhook_parameters(path)
        if actuator is None:
            loops = [skyhook_loop(vehicle, alpha, c_sky)]
        else:  # the gain skyhook_loop closes on the car's states, through the lag (no gain on the lag's state)
            ideal, undamped = skyhook_loop(vehicle, alpha, c_sky), quarter_car(vehicle, 0.0)
            gain = (ideal.A[1:2] - undamped.A[1:2]) / undamped.B[1, 1]
            car = actuated_car(vehicle, 0.0, actuator)
            full_gain = np.hstack([gain, np.zeros((1, car.A.shape[0] - 4))])
            loops = [StateSpace(car.A + car.B[:, 1:] @ full_gain, car.B[:, :1], car.C, car.D[:, :1])]
    else:
        controllers = load_vertex_controllers(resolve_path(entry.values["controller_file"], source=sweep.source,
                                                           field="controller_file"))
        if kind == "lti":
            rhos: list[tuple[float, ...]] = [()]
        else:
            low, high = controllers.bounds[0]
            r_min = min(max(float(entry.values.get("rho_min", low)), low), high)
            r_max = min(max(float(entry.values.get("rho_max", high)), low), high)
            rhos = [(r_min,), (0.5 * (r_min + r_max),), (r_max,)]
        frozen = [controllers.blended(rho, form="continuous") for rho in rhos]
        loops = [controller_loop(vehicle, k, controllers.c0_n_s_per_m, controllers.inputs, actuator) for k in frozen]
        terms_of = lambda: controller_terms(vehicle, frozen[-1], controllers.c0_n_s_per_m,  # noqa: E731
                                            controllers.inputs, actuator)
    max_real = max(float(np.max(np.linalg.eigvals(loop.A).real)) for loop in loops)
    stable = max_real < 0.0
    out: dict[str, float] = {"max_pole_real_1_s": max_real, "stable": bool(stable)}
    loop = loops[-1]
    for name, row in (("hinf_zs_acc", 2), ("hinf_zdef", 1)):
        out[name] = hinf_norm(StateSpace(loop.A, loop.B, loop.C[row:row + 1], loop.D[row:row + 1]))[0] \
            if stable else math.nan
    terms = (terms_of() if terms_of is not None else _criterion_terms(loop)) if stable else [math.nan] * 4
    out.update({name: float(t) for name, t in zip(TERM_NAMES, terms)})
    return out


def _criterion_terms(loop) -> np.ndarray:
    from suspension_control.design.criterion import criterion_terms

    return criterion_terms(loop)


#: The time-domain KPIs of each scenario (analysis.kpis.RunKpis fields).
TIME_KPIS = ("peak_abs_deflection_m", "rms_deflection_m", "end_stop_time_s", "rms_accel_m_s2", "wk_rms_accel_m_s2",
             "tire_force_std_ratio", "tire_force_peak_ratio")


def time_figures(sweep: MonteCarloSweep, entry: StrategyEntry, task: Mapping[str, Any]) -> dict[str, float]:
    """The 2-DOF backend's KPIs of one task on the step and the road (``step_*``, ``road_*``)."""
    from quarter_car_sim.actuator import ActuatorLimits
    from quarter_car_sim.roads import Iso8608Road, StepRoad
    from suspension_control.analysis.kpis import compute_kpis
    from suspension_control.runtime.configuration import build_controller

    from .closed_loop import simulate_closed_loop

    vehicle = sampled_vehicle(sweep, task)
    values = dict(entry.values)
    if values["strategy"] == "passive":
        values["passive_damping_n_s_m"] = float(task["damping_n_s_m"])
    bandwidth = float(task["actuator_bandwidth_hz"])
    out: dict[str, float] = {}
    roads = {"step": (StepRoad(sweep.step.time_s, sweep.step.height_m), sweep.step.duration_s),
             "road": (Iso8608Road(sweep.road.road_class, sweep.road.speed_m_s, sweep.road.seed,
                                  length_m=sweep.road.speed_m_s * sweep.road.duration_s + 10.0),
                      sweep.road.duration_s)}
    for n, (scenario, (road, duration_s)) in enumerate(roads.items()):
        setup = build_controller(values)   # fresh, for the nominal car of its vehicle_file
        limits = ActuatorLimits(force_bound_n=sweep.force_bound_n, bandwidth_hz=0.0 if math.isinf(bandwidth)
                                else bandwidth, failsafe_damping_n_s_m=setup.settings.failsafe_damping_n_s_m)
        run, failsafe = simulate_closed_loop(
            vehicle, setup, road, duration_s, actuator=limits, deflection_noise_m=float(task["deflection_noise_m"]),
            accel_noise_m_s2=float(task["accel_noise_m_s2"]), seed=_noise_seed(sweep.seed, int(task["sample"]), n),
            label=f"{task['task_id']}-{scenario}")
        if scenario == "step":
            kpis = compute_kpis(run, step_time_s=sweep.step.time_s).as_dict()
        else:   # the road's KPIs after its fade-in (the car starts on a flat road): the stationary part
            after_fade_in = (road.start_time_s + road.fade_in_s, None)
            kpis = compute_kpis(run, step_time_s=math.nan, window_s=after_fade_in).as_dict()
        for name in TIME_KPIS:
            out[f"{scenario}_{name}"] = _finite(kpis[name])
        out[f"{scenario}_failsafe_updates"] = int(failsafe)
    return out


def _noise_seed(seed: int, sample: int, scenario: int) -> int:
    """The measurement noise's seed of a sample and scenario (the same for every strategy: common numbers)."""
    from .engine import task_seed

    return task_seed(seed, f"s{sample:04d}-noise-{scenario}")


def _finite(value: Any) -> float:
    value = float(value)
    return value if math.isfinite(value) else math.nan


def evaluate_task(sweep: MonteCarloSweep, task: Mapping[str, Any], time_domain: bool = True) -> dict[str, Any]:
    """One task's results (the engine puts them beside the task's fields in its row): the linear figures
    and (``time_domain``) the time-domain KPIs.

    An unstable loop is a result (``stable`` False, NaN norms and terms), not an error.
    """
    entry = next((e for e in sweep.strategies if e.label == task["strategy"]), None)
    if entry is None:
        raise ValueError(f"task {task['task_id']}: no strategy {task['strategy']!r} in the sweep")
    results: dict[str, Any] = linear_figures(sweep, entry, task)
    if time_domain:
        results.update(time_figures(sweep, entry, task))
    return results


def load_sweep_block(path: str | Path) -> tuple[Mapping[str, Any], str, list[Path]]:
    """The ``sweep:`` block of a sweep file, its source name and the folders relative names are looked for in."""
    block = load_yaml_block(path, "sweep", alone=True)
    if not isinstance(block, Mapping):
        raise ConfigError(path, "sweep", f"expected a mapping, got {type(block).__name__}")
    return block, str(path), [Path(path).parent]

