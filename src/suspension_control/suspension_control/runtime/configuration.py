"""The controller's parameters and how they build a strategy and a supervised runtime.

:data:`PARAMETERS` is the controller node's one parameter table (name, default, range,
description, whether and how it may change at run time): the node declares it, checks
values at start and at run time against it, and ``docs/controller.md`` shows it.
:func:`build_controller` turns a mapping of parameter values into a ready
:class:`ControllerSetup`, checking everything (files included): a bad value raises
:class:`~suspension_core.parameters.ParameterError` naming the parameter, a bad file
:class:`~suspension_core.errors.ConfigError` naming the file and field. The strategy is
built by its entry of :data:`STRATEGY_BUILDERS`. A change at run time is a new
:func:`build_controller` on the updated values, run by a :class:`BackgroundBuilder` (in a
thread of its own, waited for at most ``load_timeout_s``) and handed to the running
:class:`~suspension_control.runtime.supervisor.ControllerRuntime` for a bumpless
transfer.

Safety parameters (the safety net: any process on the ROS domain may call the parameter
services) are either read-only at run time or may only move in their conservative
direction, inside an envelope fixed at start by the params file
(:func:`suspension_core.parameters.runtime_envelope`):

- read-only: ``force_limit_n`` (it also bounds the fail-safe force, and the actuator is
  the car's only damper, so a lower bound is not safer in every state) and
  ``failsafe_damping_n_s_m`` (the safe state is the one validated at start);
- at most the start value (tighter checks, sooner fail-safe): ``stale_timeout_s``,
  ``deflection_margin_m``, ``max_deflection_rate_m_s``, ``max_sprung_accel_m_s2``,
  ``divergence_force_factor``;
- at least the start value (longer in fail-safe, smoother transfers):
  ``recovery_samples``, ``transfer_time_s``.

The worst such a change can do is keep the car in the fail-safe passive law, which a
bad measurement does as well.

Relative file names are found by the one path policy,
:func:`suspension_core.paths.resolve_path`: the working folder, then the repository root
(``$SUSPENSION_ROOT``). Plain Python, no ROS.
"""
from __future__ import annotations

import math
import re
import threading
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Callable, Mapping, Optional, TypeVar

from suspension_control.runtime.blended_controller import ANTI_WINDUP_MODES
from suspension_control.runtime.realtime import GC_MODES
from suspension_control.runtime.scheduling import (DeflectionScheduler, SaturationScheduler, SaturationSettings,
                                                   ScheduleSettings)
from suspension_control.runtime.strategies import (HinfStrategy, LeakyIntegrator, PassiveStrategy, SemiAddStrategy,
                                                   SemiClippedStrategy, SemiLpvStrategy, SemiShAddStrategy,
                                                   SemiSkyhookContinuousStrategy, SemiSkyhookTwoStateStrategy,
                                                   SkyhookStrategy, Strategy, load_semi_active_gains)
from suspension_control.runtime.supervisor import RuntimeSettings
from suspension_core.controller_file import load_vertex_controllers
from suspension_core.damper import DamperMap, load_damper_map
from suspension_core.errors import ConfigError
from suspension_core.parameters import AT_LEAST_START, AT_MOST_START, ParameterError, ParameterSpec, ParameterTable
from suspension_core.paths import resolve_path
from suspension_core.skyhook import load_skyhook_parameters, skyhook_force
from suspension_core.tables import load_suspension_tables
from suspension_core.vehicle import VehicleParameters, load_vehicle

MODES = ("realtime", "lockstep")


@dataclass
class ControllerSetup:
    """What :func:`build_controller` makes of the parameter values.

    Attributes
    ----------
    strategy : Strategy
        The strategy, fresh.
    settings : RuntimeSettings
        Limits and fault handling.
    vehicle : VehicleParameters
    controller_file : str
        The vertex-controller file in use, as the parameter names it ("" for passive and skyhook).
    controller_path : Path or None
        The file that was loaded (the parameter resolved by the path policy).
    notes : list of str
        Choices made (e.g. the anti-windup mode picked by ``auto``), for the log.
    """

    strategy: Optional[Strategy]
    settings: RuntimeSettings
    vehicle: VehicleParameters
    controller_file: str = ""
    controller_path: Optional[Path] = None
    notes: list[str] = field(default_factory=list)


#: ``builder(values, setup) -> strategy``: one strategy from the checked parameter values
#: (``setup`` holds the settings and vehicle, and takes the notes for the log).
StrategyBuilder = Callable[[Mapping[str, Any], ControllerSetup], Strategy]

_Loaded = TypeVar("_Loaded")


def _locate(values: Mapping[str, Any], name: str) -> Path:
    """The file the parameter ``name`` names (the one path policy); ParameterError if there is none."""
    try:
        return resolve_path(values[name], source=f"parameter '{name}'", field=name)
    except ConfigError as exc:
        raise ParameterError(name, exc.problem) from None


def _load(values: Mapping[str, Any], name: str, load: Callable[[Path], _Loaded],
          label: str = "parameter '{name}' ({source})") -> tuple[Path, _Loaded]:
    """``load`` the file of parameter ``name``; its ConfigError named by ``label`` (the parameter and the file)."""
    path = _locate(values, name)
    try:
        return path, load(path)
    except ConfigError as exc:
        raise ConfigError(label.format(name=name, source=exc.source), exc.field, exc.problem) from None


def _refusal(exc: ValueError, parameters: Mapping[str, str]) -> ParameterError:
    """A settings check's ``ValueError`` as the ParameterError of the first parameter it names.

    ``parameters`` maps the settings' field names to the node's parameter names.
    """
    text = str(exc)
    for field_name, parameter in parameters.items():
        if re.search(rf"\b{field_name}\b", text):
            prefix = f"{field_name}: "
            return ParameterError(parameter, text[len(prefix):] if text.startswith(prefix) else text)
    return ParameterError(next(iter(parameters.values())), text)


def _build_passive(v: Mapping[str, Any], setup: ControllerSetup) -> PassiveStrategy:
    damper = None
    if v["passive_damper"] == "table":
        damper = _load(v, "damper_table_file", load_suspension_tables)[1].damper_force_n
    return PassiveStrategy(float(v["passive_damping_n_s_m"]), damper)


def _build_skyhook(v: Mapping[str, Any], setup: ControllerSetup) -> SkyhookStrategy:
    alpha, c_sky_n_s_per_m = _load(v, "skyhook_file", load_skyhook_parameters)[1]

    def law(chassis_velocity_m_s: float, deflection_rate_m_s: float) -> float:
        return skyhook_force(chassis_velocity_m_s, deflection_rate_m_s, alpha, c_sky_n_s_per_m)

    estimator = LeakyIntegrator(float(v["velocity_estimator_time_constant_s"]), setup.settings.sample_time_s)
    return SkyhookStrategy(law, estimator)


#: The schedule's settings (:class:`ScheduleSettings` fields) -> the node parameters that set them.
#: SaturationSettings field -> controller parameter (the semi-active LPV's schedule).
SATURATION_PARAMETERS: dict[str, str] = {
    "deadband_n": "saturation_deadband_n", "saturation_force_n": "saturation_force_n",
    "attack_time_constant_s": "saturation_attack_time_constant_s",
    "release_time_constant_s": "saturation_release_time_constant_s"}
SCHEDULE_PARAMETERS: dict[str, str] = {
    "rho_min": "rho_min", "rho_max": "rho_max", "comfort_fraction": "schedule_comfort_fraction",
    "limit_fraction": "schedule_limit_fraction", "attack_time_constant_s": "rho_attack_time_constant_s",
    "release_time_constant_s": "rho_release_time_constant_s", "rate_limit_per_s": "rho_rate_limit_per_s",
    "lead_time_s": "schedule_lead_time_s"}


def _build_hinf(v: Mapping[str, Any], setup: ControllerSetup) -> HinfStrategy:
    """lti (a one-vertex file) and lpv (a file with one scheduling parameter, scheduled by the deflection)."""
    return _hinf_law(v, setup, v["strategy"])


def _hinf_law(v: Mapping[str, Any], setup: ControllerSetup, name: Optional[str],
              scheduler: Optional[SaturationScheduler] = None) -> HinfStrategy:
    """The H-infinity law of ``controller_file``: ``name`` lti or lpv, or None (the file's kind decides).

    An lpv law is scheduled by the deflection (:class:`DeflectionScheduler`), or by ``scheduler`` when given.
    """
    settings = setup.settings
    if not v["controller_file"]:
        raise ParameterError("controller_file", f"strategy '{v['strategy']}' needs a vertex-controller file")
    path, vertex_set = _load(v, "controller_file", load_vertex_controllers, "controller file {source}")
    source = f"controller file {path}"
    if name is None:
        name = "lti" if vertex_set.n_params == 0 else "lpv"
    if name == "lti" and vertex_set.n_params != 0:
        raise ConfigError(source, "parameter_names", f"strategy 'lti' needs a one-vertex file, this one has "
                                                     f"{len(vertex_set.vertices)} vertices over "
                                                     f"{', '.join(vertex_set.parameter_names)}")
    if name == "lpv" and vertex_set.n_params != 1:
        raise ConfigError(source, "parameter_names", f"strategy 'lpv' needs a file with one scheduling parameter "
                                                     f"(rho1, or e.g. theta with rho1 and rho2 linear in it), this "
                                                     f"one has parameters {list(vertex_set.parameter_names)}")
    if not math.isclose(vertex_set.sample_time_s, settings.sample_time_s, rel_tol=1e-9):
        raise ConfigError(source, "sample_time_s", f"{vertex_set.sample_time_s} s differs from the node's "
                                                   f"sample_time_s {settings.sample_time_s} s")
    if name == "lpv" and scheduler is None:
        schedule = ScheduleSettings(deflection_min_m=settings.deflection_min_m,
                                    deflection_max_m=settings.deflection_max_m,
                                    **{key: float(v[parameter]) for key, parameter in SCHEDULE_PARAMETERS.items()})
        try:
            scheduler = DeflectionScheduler(schedule, settings.sample_time_s)
        except ValueError as exc:
            raise _refusal(exc, SCHEDULE_PARAMETERS) from None
    try:
        strategy = HinfStrategy(vertex_set, scheduler, v["anti_windup"],
                                divergence_force_n=float(v["divergence_force_factor"]) * settings.force_limit_n)
    except ValueError as exc:  # the file does not fit these parameters (schedule range, anti-windup mode)
        raise ParameterError("controller_file", f"{path} with anti_windup {v['anti_windup']!r}: {exc}") from None
    setup.notes.append(f"controller inputs: {', '.join(vertex_set.inputs)}")
    setup.notes.append(strategy.anti_windup_note)
    setup.controller_file = str(v["controller_file"])  # as given: the name the status and reports show
    setup.controller_path = path
    return strategy


def damper_map(v: Mapping[str, Any]) -> DamperMap:
    """The :class:`~suspension_core.damper.DamperMap` of ``damper_file`` (the semi-active strategies' actuator)."""
    return _load(v, "damper_file", load_damper_map)[1]


def _chassis_velocity_estimator(v: Mapping[str, Any], setup: ControllerSetup) -> LeakyIntegrator:
    return LeakyIntegrator(float(v["velocity_estimator_time_constant_s"]), setup.settings.sample_time_s)


def _build_semi_clipped(v: Mapping[str, Any], setup: ControllerSetup) -> SemiClippedStrategy:
    damper = damper_map(v)
    return SemiClippedStrategy(_hinf_law(v, setup, None), damper)


def _build_semi_lpv(v: Mapping[str, Any], setup: ControllerSetup) -> SemiLpvStrategy:
    damper = damper_map(v)
    settings = SaturationSettings(rho_min=float(v["rho_min"]), rho_max=float(v["rho_max"]),
                                  **{key: float(v[parameter]) for key, parameter in SATURATION_PARAMETERS.items()})
    try:
        settings.validate()
    except ValueError as exc:
        raise _refusal(exc, {"rho_min": "rho_min", "rho_max": "rho_max", **SATURATION_PARAMETERS}) from None
    scheduler = SaturationScheduler(settings, damper, setup.settings.sample_time_s)
    return SemiLpvStrategy(_hinf_law(v, setup, "lpv", scheduler), damper)


def _build_semi_skyhook_two_state(v: Mapping[str, Any], setup: ControllerSetup) -> SemiSkyhookTwoStateStrategy:
    return SemiSkyhookTwoStateStrategy(damper_map(v), _chassis_velocity_estimator(v, setup))


def _build_semi_skyhook_continuous(v: Mapping[str, Any], setup: ControllerSetup) -> SemiSkyhookContinuousStrategy:
    damper = damper_map(v)
    gains = _load(v, "semi_active_file", load_semi_active_gains)[1]
    return SemiSkyhookContinuousStrategy(damper, _chassis_velocity_estimator(v, setup), gains.c_sky_n_s_m)


def _build_semi_add(v: Mapping[str, Any], setup: ControllerSetup) -> SemiAddStrategy:
    return SemiAddStrategy(damper_map(v))


def _build_semi_sh_add(v: Mapping[str, Any], setup: ControllerSetup) -> SemiShAddStrategy:
    damper = damper_map(v)
    gains = _load(v, "semi_active_file", load_semi_active_gains)[1]
    return SemiShAddStrategy(damper, _chassis_velocity_estimator(v, setup), gains.alpha_s)


#: Strategy name -> its builder: the values of the ``strategy`` parameter.
STRATEGY_BUILDERS: dict[str, StrategyBuilder] = {
    "passive": _build_passive,
    "skyhook": _build_skyhook,
    "lti": _build_hinf,
    "lpv": _build_hinf,
    # Semi-active: the damper's setting (runtime.strategies.SemiActiveStrategy), docs/controller.md.
    "semi_clipped": _build_semi_clipped,
    "semi_lpv": _build_semi_lpv,
    "semi_skyhook_two_state": _build_semi_skyhook_two_state,
    "semi_skyhook_continuous": _build_semi_skyhook_continuous,
    "semi_add": _build_semi_add,
    "semi_sh_add": _build_semi_sh_add,
}
STRATEGY_NAMES: tuple[str, ...] = tuple(STRATEGY_BUILDERS)

PARAMETERS = ParameterTable("controller_node", (
    ParameterSpec("strategy", "lpv", "Control law: passive, skyhook, lti (one-vertex file) or lpv (scheduled file); "
                  "semi-active (semi_*: set the damper of damper_file): semi_clipped (lti or lpv file projected on "
                  "the damper), semi_lpv (an LPV file scheduled on the damper's saturation), semi_skyhook_two_state, "
                  "semi_skyhook_continuous, semi_add, semi_sh_add",
                  choices=STRATEGY_NAMES),
    ParameterSpec("controller_file", "", "Vertex-controller file (YAML) for lti, lpv, semi_clipped and semi_lpv; "
                  "ignored otherwise"),
    ParameterSpec("vehicle_file", "config/vehicle/renault_scenic.yaml",
                  "Vehicle YAML: travel bounds for the schedule and the input checks, reference damping",
                  runtime=False),
    ParameterSpec("mode", "realtime", "realtime: own 1 kHz loop on the steady clock; lockstep: one update per "
                  "measurement, answered as it arrives", choices=MODES, runtime=False),
    ParameterSpec("sample_time_s", 1e-3, "Update period [s]; must equal the controller file's sample time",
                  1e-4, 0.1, runtime=False),
    # Relative names: /suspension/... in the root namespace, /<ns>/suspension/... under -r __ns:=/<ns>
    # (one controller per corner of the full vehicle, docs/full-vehicle.md).
    ParameterSpec("measurement_topic", "suspension/measurement", "PlantMeasurement topic (relative: in the node's "
                  "namespace)", runtime=False),
    ParameterSpec("command_topic", "suspension/force_command", "ForceCommand topic (relative: in the node's namespace)",
                  runtime=False),
    ParameterSpec("status_topic", "suspension/controller_status", "ControllerStatus topic (relative: in the node's "
                  "namespace)", runtime=False),
    ParameterSpec("status_rate_hz", 10.0, "ControllerStatus rate [Hz] (of sim time in lockstep, of loop updates in "
                  "real time)", 0.1, 100.0,
                  runtime=False),
    ParameterSpec("force_limit_n", 3000.0, "Force bound of the command, +- [N]; read-only at run time (safety: it "
                  "also bounds the fail-safe damping force, the actuator being the car's only damper)", 1.0, 1e5,
                  runtime=False),
    ParameterSpec("failsafe_damping_n_s_m", 1500.0, "Damping of the fail-safe passive law [N s/m]; read-only at run "
                  "time (safety: the safe state validated at start)", 0.0, 1e5, runtime=False),
    ParameterSpec("stale_timeout_s", 0.02, "Stale input [s]: no measurement for this long (real-time mode, steady "
                  "clock), or a sequence jump of more plant time than this (stale_timeout_s / sample_time_s samples, "
                  "both modes); at run time only lowered (the start value is the bound)", 1e-3, 10.0,
                  envelope=AT_MOST_START),
    ParameterSpec("deflection_margin_m", 0.02, "A deflection beyond a travel bound by more than this is "
                  "out of range [m]; at run time only lowered (the start value is the bound)", 0.0, 1.0,
                  envelope=AT_MOST_START),
    ParameterSpec("max_deflection_rate_m_s", 5.0, "Largest plausible |deflection rate| [m/s]; at run time only "
                  "lowered (the start value is the bound)", 0.01, 100.0, envelope=AT_MOST_START),
    ParameterSpec("max_sprung_accel_m_s2", 200.0, "Largest plausible |chassis acceleration| [m/s^2]; at run time "
                  "only lowered (the start value is the bound)", 1.0, 1e5, envelope=AT_MOST_START),
    ParameterSpec("recovery_samples", 20, "Consecutive good samples before the strategy takes over (at start, and "
                  "after a fault); at run time only raised (the start value is the bound)", 1, 100000,
                  envelope=AT_LEAST_START),
    ParameterSpec("transfer_time_s", 0.1, "Bumpless transfer duration on a law change, at start and on recovery "
                  "[s]; the transfer adds at most 2 force_limit_n sample_time_s / transfer_time_s per sample; at run "
                  "time only raised (the start value is the bound)", 0.0, 5.0, envelope=AT_LEAST_START),
    ParameterSpec("divergence_force_factor", 10.0, "An H-infinity state output |C x| beyond this times "
                  "force_limit_n means its state diverged; at run time only lowered (the start value is the bound)",
                  1.0, 1e6, envelope=AT_MOST_START),
    ParameterSpec("load_timeout_s", 5.0, "A run-time change whose files are not loaded and law not built within "
                  "this time is refused (the law in use stays) [s]", 1e-3, 60.0, runtime=False),
    ParameterSpec("anti_windup", "auto", "Saturation handling of the H-infinity state: conditioned (Hanus), observer "
                  "(Kalman-gain observer form), none, or auto (conditioned if the file allows it, else observer)",
                  choices=ANTI_WINDUP_MODES),
    ParameterSpec("rho_min", 0.1, "Schedule: rho1 near a travel bound (deflection control)", 0.0, 10.0),
    ParameterSpec("rho_max", 0.9, "Schedule: rho1 far from the bounds (comfort)", 0.0, 10.0),
    ParameterSpec("schedule_comfort_fraction", 0.3, "Schedule: |z_def| / bound on its side at and below which "
                  "rho1 = rho_max", 0.0, 1.0),
    ParameterSpec("schedule_limit_fraction", 0.7, "Schedule: |z_def| / bound on its side at and above which "
                  "rho1 = rho_min", 0.0, 1.0),
    ParameterSpec("rho_attack_time_constant_s", 0.0, "Schedule filter time constant toward rho_min [s] (0: none)",
                  0.0, 10.0),
    ParameterSpec("rho_release_time_constant_s", 0.0, "Schedule filter time constant back toward rho_max [s] "
                  "(0: none)", 0.0, 10.0),
    ParameterSpec("rho_rate_limit_per_s", 0.0, "Schedule rate limit |d rho1/dt| [1/s] (0: none)", 0.0, 1e4),
    ParameterSpec("schedule_lead_time_s", 0.0, "Schedule: reads z_def + lead z_def' (the deflection expected this "
                  "far ahead) [s] (0: z_def alone)", 0.0, 1.0),
    ParameterSpec("saturation_deadband_n", 10.0, "semi_lpv schedule: a damper shortfall on the last request at and "
                  "below this is none (the parameter goes to rho_min) [N]", 0.0, 1e5),
    ParameterSpec("saturation_force_n", 200.0, "semi_lpv schedule: a shortfall at and above this is full saturation "
                  "(rho_max), linear between [N]", 0.0, 1e5),
    ParameterSpec("saturation_attack_time_constant_s", 0.005, "semi_lpv schedule: filter time constant toward "
                  "rho_max [s] (0: none)", 0.0, 10.0),
    ParameterSpec("saturation_release_time_constant_s", 0.02, "semi_lpv schedule: filter time constant back toward "
                  "rho_min [s] (0: none)", 0.0, 10.0),
    ParameterSpec("passive_damper", "linear", "Passive strategy: linear damper or the nonlinear damper table",
                  choices=("linear", "table")),
    ParameterSpec("passive_damping_n_s_m", 1500.0, "Passive strategy, linear: damping c [N s/m]", 0.0, 1e5),
    ParameterSpec("damper_table_file", "config/vehicle/suspension_tables.yaml",
                  "Passive strategy, table: suspension tables YAML (its damper curve is used)"),
    ParameterSpec("skyhook_file", "config/controllers/skyhook.yaml", "Skyhook strategy: tuned parameters (YAML)"),
    ParameterSpec("velocity_estimator_time_constant_s", 1.0, "Skyhook (and semi_skyhook_*, semi_sh_add): time "
                  "constant of the leaky integrator estimating the chassis velocity from its acceleration [s]",
                  0.01, 100.0),
    ParameterSpec("damper_file", "config/vehicle/semi_active_damper.yaml", "Semi-active strategies: the damper "
                  "map (YAML, semi_active_damper: block; the plant's damper) they set, by damping or current as "
                  "its command says"),
    ParameterSpec("semi_active_file", "config/controllers/semi_active.yaml", "Semi-active strategies: tuned gains "
                  "(YAML: c_sky_n_s_m of semi_skyhook_continuous, alpha_s of semi_sh_add)"),
    # Real-time options of the loop thread (runtime/realtime.py); the defaults change nothing.
    ParameterSpec("realtime_priority", 0, "Real-time mode: SCHED_FIFO priority of the loop thread (1-99; 0: "
                  "SCHED_OTHER); not permitted, the loop runs SCHED_OTHER and the log says why", 0, 99,
                  runtime=False),
    ParameterSpec("realtime_cpus", "", "Real-time mode: CPUs the loop thread is pinned to, as taskset -c lists them "
                  "(1, 0,1, 0-3; \"\": any)", runtime=False),
    ParameterSpec("realtime_lock_memory", False, "Real-time mode: lock the process's memory, current and future "
                  "(mlockall); needs CAP_IPC_LOCK or a high enough RLIMIT_MEMLOCK", runtime=False),
    ParameterSpec("realtime_gc", "automatic", "Real-time mode: garbage collector (process-wide): automatic; idle "
                  "(heap frozen at start, young collections in the loop's spare time); never (frozen, no collection "
                  "while the loop runs)", choices=GC_MODES, runtime=False),
    ParameterSpec("realtime_spin_margin_s", 0.0, "Real-time mode: sleep until this long before each deadline, then "
                  "spin on the steady clock [s] (0: sleep to the deadline)", 0.0, 0.01, runtime=False),
))


#: :class:`RuntimeSettings` fields -> the parameters that set them (the travel bounds: the vehicle).
_SETTINGS_PARAMETERS: dict[str, str] = {
    **{name: name for name in RuntimeSettings.__dataclass_fields__},
    "deflection_min_m": "vehicle_file", "deflection_max_m": "vehicle_file"}


def build_controller(values: Mapping[str, Any], vehicle: Optional[VehicleParameters] = None) -> ControllerSetup:
    """Check the parameter values and build the strategy and the runtime settings.

    Parameters
    ----------
    values : Mapping
        Parameter name -> value (missing ones take their default).
    vehicle : VehicleParameters, optional
        Already loaded vehicle (otherwise ``vehicle_file`` is read).

    Raises
    ------
    ParameterError
        A value is unknown, of the wrong type, out of range, or names no file.
    ConfigError
        A file is invalid, or does not fit the parameters; naming the file and the field.
    """
    v = PARAMETERS.check(values)
    if vehicle is None:
        vehicle = _load(v, "vehicle_file", load_vehicle)[1]
    settings = RuntimeSettings(
        sample_time_s=float(v["sample_time_s"]), force_limit_n=float(v["force_limit_n"]),
        failsafe_damping_n_s_m=float(v["failsafe_damping_n_s_m"]),
        deflection_min_m=vehicle.deflection_min_m, deflection_max_m=vehicle.deflection_max_m,
        deflection_margin_m=float(v["deflection_margin_m"]),
        max_deflection_rate_m_s=float(v["max_deflection_rate_m_s"]),
        max_sprung_accel_m_s2=float(v["max_sprung_accel_m_s2"]),
        recovery_samples=int(v["recovery_samples"]), transfer_time_s=float(v["transfer_time_s"]))
    try:
        settings.validate()
    except ValueError as exc:
        raise _refusal(exc, _SETTINGS_PARAMETERS) from None
    setup = ControllerSetup(strategy=None, settings=settings, vehicle=vehicle)
    setup.strategy = STRATEGY_BUILDERS[v["strategy"]](v, setup)
    return setup


def jump_limit_samples(values: Mapping[str, Any]) -> int:
    """Largest sequence step still in order: ``stale_timeout_s`` in sample times (at least 1).

    A jump of more plant time than that between two measurements is a stale input (see
    :mod:`suspension_control.runtime.sequence`).
    """
    return max(1, round(float(values["stale_timeout_s"]) / float(values["sample_time_s"])))


class BackgroundBuilder:
    """:func:`build_controller` for run-time changes: in a thread of its own, waited for at most a timeout.

    The caller (the parameter service) waits; the control loop, in its own thread, goes on
    with the law in use. A build that does not finish in time is refused and left to end
    in the background (a thread cannot be stopped; the bounded file loader bounds its
    work), and until it has ended every new build is refused, so that at most one runs.

    Parameters
    ----------
    timeout_s : float
        Longest wait for one build [s] (the ``load_timeout_s`` parameter).
    """

    def __init__(self, timeout_s: float) -> None:
        if not timeout_s > 0.0:
            raise ValueError(f"timeout_s must be > 0, got {timeout_s}")
        self.timeout_s = float(timeout_s)
        self._late: Optional[threading.Thread] = None
        self._late_since = 0.0
        self._late_what = ""

    @property
    def busy(self) -> bool:
        """True while a build that timed out is still running."""
        return self._late is not None and self._late.is_alive()

    def build(self, values: Mapping[str, Any], what: str = "parameters", **options: Any) -> ControllerSetup:
        """``build_controller(values, **options)``, refused naming ``what`` when it cannot be done now.

        Raises
        ------
        ConfigError
            The build's own refusal (:class:`~suspension_core.parameters.ParameterError`
            or :class:`~suspension_core.errors.ConfigError`), as is.
        TimeoutError
            The build took longer than ``timeout_s``, or a previous one that timed out is
            still running; the message names ``what``.
        RuntimeError
            Any other failure of the build, as one line naming ``what``.
        """
        if self.busy:
            raise TimeoutError(f"{what}: refused: the change of {self._late_what}, refused after load_timeout_s "
                               f"({self.timeout_s:g} s), is still loading "
                               f"({time.monotonic() - self._late_since:.1f} s so far): retry later")
        outcome: dict[str, Any] = {}
        done = threading.Event()

        def work() -> None:
            try:
                outcome["setup"] = build_controller(values, **options)
            except BaseException as exc:  # noqa: BLE001 - handed to the waiting caller
                outcome["error"] = exc
            finally:
                done.set()

        thread = threading.Thread(target=work, name="controller-build", daemon=True)
        started = time.monotonic()
        thread.start()
        if not done.wait(self.timeout_s):
            self._late, self._late_since, self._late_what = thread, started, what
            raise TimeoutError(f"{what}: not loaded and built within load_timeout_s ({self.timeout_s:g} s): "
                               "refused, the law in use stays")
        error = outcome.get("error")
        if isinstance(error, ConfigError):
            raise error
        if error is not None:
            raise RuntimeError(f"{what}: {type(error).__name__}: {' '.join(str(error).split())}") from error
        return outcome["setup"]
