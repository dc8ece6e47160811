"""The actuator between chassis and wheel: active (bound, lag, power) or a semi-active damper.

**Active** (:class:`Actuator`). A force command goes through, in order: rejection of a
non-finite value (NaN, inf: counted, the fail-safe force is used instead), the fail-safe
when there is no fresh command, the force bound (clip to +-``force_bound_n``, counted as
saturated) and a lag of bandwidth ``bandwidth_hz`` (``bandwidth_hz = 0``: no lag), both
discretized exactly over one sample with the command held:

- first order, ``F <- a F + (1 - a) F_cmd``, ``a = exp(-2 pi f_c dt)``;
- second order, ``F'' = w^2 (F_cmd - F) - 2 zeta w F'``, ``w = 2 pi f_c`` (the design's
  :class:`suspension_core.linear_models.ActuatorLag`): its state advanced by the matrix
  exponential with the command held (:func:`suspension_core.discretize.discretize`, ``zoh``);
  the force applied stays within the bound (an overshoot is cut there).

The force applied over a sample is the lag's output at its end. The fail-safe force is the
passive damping law ``-c z_def'`` with the vehicle's ``c`` (unless
``failsafe_damping_n_s_m`` says otherwise). When commands return after a fail-safe, the
command is rate-limited: it may change by at most ``2 force_bound_n dt / resume_ramp_time_s``
per sample until it has caught up with the controller's, so a controller that comes back
(restarted, resumed, or answering again) cannot jump the force from the fail-safe value to
its bound in one sample. With an ``efficiency`` the actuator reports the power it draws:
the mechanical power ``P_m = u v`` (``v = z_def'`` at the start of the sample, ``u`` the
force applied; ``P_m > 0``: the actuator does work on the suspension) is drawn as
``P_m / efficiency``, and when it absorbs (``P_m < 0``) ``P_m * regeneration_efficiency``
comes back (negative: regenerated; 0: dissipated). Without one (today's ideal actuator of
the node parameters) the power is 0.

**Semi-active** (:class:`SemiActiveDamper`). A controllable damper
(:class:`suspension_core.damper.DamperMap`): its level (0 softest .. 1 hardest) follows the
command with the first-order time constant ``response_time_s`` (``level <- b level + (1 - b)
level_cmd``, ``b = exp(-dt / response_time_s)``), and the force applied is the map's
``u(level, v)`` at the deflection rate at the start of the sample: always inside the map and
dissipative (``u v <= 0``). The command is the damping coefficient or the valve current of
the :class:`ForceRequest` (as the map's ``command`` says); when that is NaN, the force
requested is projected on the map at the present rate (``DamperMap.level_for_force``: a
request to push with the motion gets the softest setting, one beyond the hard curve the
hardest). The fail-safe is a fixed level, the one giving the vehicle's passive damping as
nearly as the map can (:meth:`~suspension_core.damper.DamperMap.passive_level`); commands returning after it are rate-limited
to a level change of ``dt / resume_ramp_time_s`` per sample. The power drawn is the valve's
``i^2 R`` at the level.

The actuator file (:func:`load_actuator_file`, an ``actuator:`` block; docs/plant.md,
"Actuators: ideal, lagged, semi-active") chooses either; :func:`make_actuator` builds one
for a corner. The energy over a run is the analysis' to integrate from the recorded power.
Plain Python, no ROS.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, replace
from pathlib import Path
from typing import Any, Mapping, Optional, Union


from suspension_core.damper import DamperMap, DamperValve, load_damper_map
from suspension_core.discretize import discretize
from suspension_core.errors import ConfigError
from suspension_core.fields import MappingFields, finite_number, refuse_unknown_fields
from suspension_core.linear_models import ACTUATOR_ORDERS, ActuatorLag, actuator_problem
from suspension_core.paths import resolve_path
from suspension_core.yaml_io import load_yaml_block

#: The kinds of actuator an actuator file describes.
ACTUATOR_KINDS = ("active", "semi_active")
_TOP_KEY = "actuator"


class ForceRequest(float):
    """A force command [N] that also carries the semi-active command it came with.

    The float is the controller's force (``ForceCommand.force_n``); ``damping_n_s_m`` and
    ``damper_current_a`` are the message's semi-active fields (NaN: not used). A plain
    float is a force request alone. An active actuator uses the force only.
    """

    __slots__ = ("damping_n_s_m", "damper_current_a")

    def __new__(cls, force_n: float, damping_n_s_m: float = math.nan,
                damper_current_a: float = math.nan) -> "ForceRequest":
        request = super().__new__(cls, force_n)
        request.damping_n_s_m = float(damping_n_s_m)
        request.damper_current_a = float(damper_current_a)
        return request

    def __repr__(self) -> str:
        return (f"ForceRequest({float(self)!r}, damping_n_s_m={self.damping_n_s_m!r}, "
                f"damper_current_a={self.damper_current_a!r})")


#: What :meth:`Actuator.apply` and :meth:`SemiActiveDamper.apply` take: a force, with or
#: without a semi-active command, or None (no fresh command: the fail-safe).
Command = Optional[Union[float, ForceRequest]]


def _check_lag(bandwidth_hz: float, order: int, damping_ratio: float, source: str | Path) -> None:
    """ConfigError naming ``source`` and the field if the lag is not one the design can take too."""
    problem = actuator_problem(bandwidth_hz, order, damping_ratio)
    if problem is not None:
        raise ConfigError(source, f"{_TOP_KEY}.{problem[0]}", problem[1])


@dataclass(frozen=True)
class ActuatorLimits:
    """Active actuator parameters.

    Attributes
    ----------
    force_bound_n : float
        Largest force magnitude the actuator can give [N] (> 0).
    bandwidth_hz : float
        Corner frequency of the lag [Hz] (the natural frequency of a second-order lag);
        0 for an ideal actuator.
    failsafe_damping_n_s_m : float
        Damping c of the fail-safe law ``F = -c z_def'`` [N s/m] (>= 0).
    resume_ramp_time_s : float
        After a fail-safe, the time a command change of ``2 force_bound_n`` takes at the
        rate limit [s] (>= 0; 0: no rate limit).
    order : int
        Order of the lag: 1 or 2.
    damping_ratio : float
        Damping ratio of the second-order lag (> 0).
    efficiency : float or None
        Mechanical power out over power drawn when the actuator does work, in (0, 1];
        None: the power is not modelled (reported as 0).
    regeneration_efficiency : float
        Power recovered over mechanical power absorbed, in [0, 1] (0: dissipated).
    """

    force_bound_n: float = 3000.0
    bandwidth_hz: float = 0.0
    failsafe_damping_n_s_m: float = 1500.0
    resume_ramp_time_s: float = 0.1
    order: int = 1
    damping_ratio: float = 0.7
    efficiency: Optional[float] = None
    regeneration_efficiency: float = 0.0

    def __post_init__(self) -> None:
        self.validate("<actuator>")

    def validate(self, source: str | Path) -> None:
        """Raise :class:`ConfigError` naming ``source`` and the field if a value is invalid."""
        finite_number(self.force_bound_n, source, "actuator.force_bound_n", positive=True)
        for name in ("bandwidth_hz", "failsafe_damping_n_s_m", "resume_ramp_time_s"):
            finite_number(getattr(self, name), source, f"actuator.{name}", minimum=0.0)
        if isinstance(self.order, bool) or self.order not in ACTUATOR_ORDERS:
            raise ConfigError(source, "actuator.order", f"expected 1 or 2, got {self.order!r}")
        if self.bandwidth_hz > 0.0:
            _check_lag(self.bandwidth_hz, self.order, self.damping_ratio, source)
        if self.efficiency is not None:
            finite_number(self.efficiency, source, "actuator.efficiency", positive=True, maximum=1.0)
        finite_number(self.regeneration_efficiency, source, "actuator.regeneration_efficiency", minimum=0.0,
                      maximum=1.0)

    @classmethod
    def from_mapping(cls, data: Mapping[str, Any], source: str | Path = "<mapping>") -> "ActuatorLimits":
        """Build from a mapping of these fields; unknown or invalid fields raise :class:`ConfigError`."""
        if not isinstance(data, Mapping):
            raise ConfigError(source, "actuator", f"expected a mapping, got {type(data).__name__}")
        refuse_unknown_fields(data, set(cls.__dataclass_fields__), source, "actuator")
        try:
            return cls(**dict(data))
        except ConfigError as exc:
            raise ConfigError(source, exc.field, exc.problem) from None


@dataclass(frozen=True)
class ActuatorOutput:
    """What the actuator did over one sample.

    Attributes
    ----------
    applied_force_n : float
        Force applied over the sample, after bound and lag (or the damper's map) [N].
    rejected : bool
        The command was not finite and was replaced by the fail-safe force.
    failsafe : bool
        The fail-safe force was used (no fresh command, or a rejected one).
    saturated : bool
        The command (or fail-safe force) exceeded the bound, or asked for a force or a
        setting outside the damper's map, and was clipped.
    power_w : float
        Power drawn over the sample [W] (< 0: regenerated; 0 when not modelled).
    damper_level : float
        Semi-active: the damper's setting over the sample, 0 softest .. 1 hardest; NaN active.
    """

    applied_force_n: float
    rejected: bool
    failsafe: bool
    saturated: bool
    power_w: float = 0.0
    damper_level: float = math.nan


def _resume_ramp(target: float, previous: float, max_step: float) -> tuple[float, bool]:
    """``target`` moved at most ``max_step`` from ``previous``, and whether it was limited (not caught up)."""
    change = target - previous
    if abs(change) > max_step:
        return previous + math.copysign(max_step, change), True
    return target, False


def _second_order_step(bandwidth_hz: float, damping_ratio: float,
                       sample_time_s: float) -> tuple[tuple[float, float, float], tuple[float, float, float]]:
    """One sample of the second-order :class:`~suspension_core.linear_models.ActuatorLag` with the command
    held (zero-order hold: exact), as the rows ``(a_1, a_2, b)`` giving each new state of ``(F, F' / w)``
    from the old two and the command."""
    step = discretize(ActuatorLag(bandwidth_hz, 2, damping_ratio).state_space(), sample_time_s, "zoh")
    return tuple(tuple(map(float, (*step.A[i], step.B[i, 0]))) for i in range(2))


class Actuator:
    """The active actuator's state and counters (see the module docstring).

    Parameters
    ----------
    limits : ActuatorLimits
        Bound, lag, fail-safe damping, resume ramp and power model.
    sample_time_s : float
        Sample period of the plant [s].

    Attributes
    ----------
    force_n : float
        The force applied over the last sample [N].
    power_w : float
        The power drawn over the last sample [W] (0 when not modelled).
    damper_level : float
        NaN (an active actuator has no damper setting).
    """

    damper_level = math.nan

    def __init__(self, limits: ActuatorLimits, sample_time_s: float) -> None:
        self.limits = limits
        self.sample_time_s = float(sample_time_s)
        lagged = limits.bandwidth_hz > 0.0
        self._lag = math.exp(-2.0 * math.pi * limits.bandwidth_hz * sample_time_s) if lagged else 0.0
        self._second_order = _second_order_step(limits.bandwidth_hz, limits.damping_ratio, self.sample_time_s) \
            if lagged and limits.order == 2 else None
        self._efficiency = limits.efficiency
        self._regeneration = limits.regeneration_efficiency
        ramp_s = limits.resume_ramp_time_s
        self.max_resume_step_n = 2.0 * limits.force_bound_n * self.sample_time_s / ramp_s if ramp_s > 0.0 else math.inf
        self.reset()

    def reset(self) -> None:
        """Zero force, power and counters."""
        self.force_n = 0.0
        self._lag_state_n = 0.0   # the second-order lag's second state, F' / w
        self.power_w = 0.0
        self.rejected_commands = 0
        self.failsafe_steps = 0
        self.saturated_steps = 0
        self.ramped_steps = 0
        self._target_n = 0.0
        self._resuming = False

    def failsafe_force_n(self, deflection_rate_m_s: float) -> float:
        """The fail-safe passive damping force ``-c z_def'`` (before bound and lag)."""
        return -self.limits.failsafe_damping_n_s_m * deflection_rate_m_s

    def power_drawn_w(self, force_n: float, deflection_rate_m_s: float) -> float:
        """The power drawn to apply ``force_n`` at ``deflection_rate_m_s`` (see the module docstring) [W]."""
        if self._efficiency is None:
            return 0.0
        mechanical_w = force_n * deflection_rate_m_s
        return mechanical_w / self._efficiency if mechanical_w > 0.0 else mechanical_w * self._regeneration

    def apply(self, command_n: Command, deflection_rate_m_s: float) -> ActuatorOutput:
        """Turn a command into the force applied over the next sample.

        Parameters
        ----------
        command_n : float, ForceRequest or None
            The controller's force; None when there is no fresh command (fail-safe).
        deflection_rate_m_s : float
            Latest measured deflection rate, for the fail-safe law and the power.
        """
        rejected = command_n is not None and not math.isfinite(command_n)
        failsafe = command_n is None or rejected
        if rejected:
            self.rejected_commands += 1
        target = self.failsafe_force_n(deflection_rate_m_s) if failsafe else float(command_n)
        bound = self.limits.force_bound_n
        saturated = abs(target) > bound
        if saturated:
            target = math.copysign(bound, target)
            self.saturated_steps += 1
        if failsafe:
            self.failsafe_steps += 1
            self._resuming = True
        elif self._resuming:  # commands are back after a fail-safe: rate-limited until caught up
            target, self._resuming = _resume_ramp(target, self._target_n, self.max_resume_step_n)
            self.ramped_steps += self._resuming
        self._target_n = target
        if self._second_order is None:
            self.force_n = self._lag * self.force_n + (1.0 - self._lag) * target
        else:
            (a, b, c), (d, e, f) = self._second_order
            force, rate = self.force_n, self._lag_state_n
            force, rate = a * force + b * rate + c * target, d * force + e * rate + f * target
            if abs(force) > bound:  # the overshoot of an underdamped lag stops at the bound
                force, rate = math.copysign(bound, force), 0.0
                if not saturated:
                    saturated = True
                    self.saturated_steps += 1
            self.force_n, self._lag_state_n = force, rate
        if self._efficiency is not None:
            self.power_w = self.power_drawn_w(self.force_n, deflection_rate_m_s)
        return ActuatorOutput(self.force_n, rejected, failsafe, saturated, self.power_w)


class SemiActiveDamper:
    """The semi-active damper's state and counters (see the module docstring); an :class:`Actuator`'s interface.

    Parameters
    ----------
    damper : DamperMap
        The damper's map, command and response time.
    sample_time_s : float
        Sample period of the plant [s].
    failsafe_damping_n_s_m : float
        The passive damping the fail-safe level approximates [N s/m] (the vehicle's ``c``).
    resume_ramp_time_s : float
        After a fail-safe, the time a level change from 0 to 1 takes at the rate limit [s]
        (0: no rate limit).

    Attributes
    ----------
    force_n, power_w, damper_level : float
        The force [N], the valve's power [W] and the level over the last sample (before
        the first: 0 N, and the fail-safe level and its power).
    failsafe_level : float
        The fixed level of the fail-safe.
    """

    def __init__(self, damper: DamperMap, sample_time_s: float, failsafe_damping_n_s_m: float,
                 resume_ramp_time_s: float = 0.1) -> None:
        self.damper = damper
        self.sample_time_s = float(sample_time_s)
        self.failsafe_level = damper.passive_level(failsafe_damping_n_s_m)
        self._valve = DamperValve(damper, self.sample_time_s, self.failsafe_level)
        self.max_resume_step = self.sample_time_s / resume_ramp_time_s if resume_ramp_time_s > 0.0 else math.inf
        self.reset()

    def reset(self) -> None:
        """Zero force and counters; the level at the fail-safe's."""
        self.force_n = 0.0
        self.damper_level = self._valve.level = self.failsafe_level
        self.power_w = self.damper.coil_power_w(self.damper_level)
        self.rejected_commands = 0
        self.failsafe_steps = 0
        self.saturated_steps = 0
        self.ramped_steps = 0
        self._target = self.failsafe_level
        self._resuming = False

    def commanded_level(self, command: float | ForceRequest, rate_m_s: float) -> Optional[tuple[float, bool]]:
        """The level a command asks for at ``rate_m_s`` and whether it lay outside the map (clipped);
        None if the command is not finite (:meth:`suspension_core.damper.DamperValve.commanded_level`)."""
        return self._valve.commanded_level(float(command), getattr(command, "damping_n_s_m", math.nan),
                                           getattr(command, "damper_current_a", math.nan), rate_m_s)

    def apply(self, command_n: Command, deflection_rate_m_s: float) -> ActuatorOutput:
        """Set the damper from a command and give the force over the next sample (the map's, at this rate).

        Parameters
        ----------
        command_n : float, ForceRequest or None
            The controller's command (a float: a force request); None when there is no
            fresh command (fail-safe).
        deflection_rate_m_s : float
            Latest measured deflection rate: the damper's force is the map's at this rate.
        """
        asked = None if command_n is None else self.commanded_level(command_n, deflection_rate_m_s)
        rejected = command_n is not None and asked is None
        failsafe = asked is None
        saturated = False
        if rejected:
            self.rejected_commands += 1
        if failsafe:
            target = self.failsafe_level
            self.failsafe_steps += 1
            self._resuming = True
        else:
            target, saturated = asked
            if saturated:
                self.saturated_steps += 1
            if self._resuming:  # commands are back after a fail-safe: rate-limited until caught up
                target, self._resuming = _resume_ramp(target, self._target, self.max_resume_step)
                self.ramped_steps += self._resuming
        self._target = target
        self.force_n = self._valve.advance(target, deflection_rate_m_s)
        level = self.damper_level = self._valve.level
        self.power_w = self.damper.coil_power_w(level)
        return ActuatorOutput(self.force_n, rejected, failsafe, saturated, self.power_w, level)


@dataclass(frozen=True)
class ActuatorFile:
    """An actuator file's ``actuator:`` block, checked (:func:`load_actuator_file`).

    Attributes
    ----------
    kind : str
        ``active`` or ``semi_active``.
    source : str
        The file.
    active : ActuatorLimits or None
        Active: the bound, lag and power model (``bandwidth_hz`` 0 when left out: no lag);
        the fail-safe damping and the resume ramp are the corner's (:meth:`build`).
    damper : DamperMap or None
        Semi-active: the damper's map (``damper_file``).
    """

    kind: str
    source: str
    active: Optional[ActuatorLimits] = None
    damper: Optional[DamperMap] = None

    @classmethod
    def from_mapping(cls, data: Any, source: str | Path = "<mapping>") -> "ActuatorFile":
        """Validate and build from the ``actuator:`` mapping; ConfigError naming the file and the field.

        Refused: an unknown kind or field, ``bandwidth_hz <= 0``, an order other than 1 or 2
        (or one given without a bandwidth), ``damping_ratio`` without order 2 or <= 0, an
        efficiency outside (0, 1], a regeneration efficiency outside [0, 1]; a damper file
        that is missing or whose map is bad (the error names the damper file).
        """
        f = MappingFields(data, source, _TOP_KEY)
        kind = f.choice("kind", ACTUATOR_KINDS)
        if kind == "semi_active":
            damper_file = f.string("damper_file")
            f.finish()
            base = [Path(source).parent] if source and not str(source).startswith("<") else []
            path = resolve_path(damper_file, base, source=source, field=f"{_TOP_KEY}.damper_file")
            return cls(kind, str(source), damper=load_damper_map(path))
        force_bound_n = f.number("force_bound_n", positive=True)
        lagged = "bandwidth_hz" in data
        bandwidth_hz = f.number("bandwidth_hz", positive=True) if lagged else 0.0   # left out: no lag
        if "order" in data and not lagged:
            raise ConfigError(source, f"{_TOP_KEY}.order", "needs bandwidth_hz (no bandwidth: no lag)")
        order = f.integer("order", 1)
        if "damping_ratio" in data and order != 2:
            raise ConfigError(source, f"{_TOP_KEY}.damping_ratio", "is for a second-order lag (order: 2)")
        damping_ratio = f.number("damping_ratio", 0.7)
        if lagged:
            _check_lag(bandwidth_hz, order, damping_ratio, source)
        efficiency = f.number("efficiency", 1.0, positive=True, maximum=1.0)
        regeneration = f.number("regeneration_efficiency", 0.0, minimum=0.0, maximum=1.0)
        f.finish()
        limits = ActuatorLimits(force_bound_n, bandwidth_hz, order=order, damping_ratio=damping_ratio,
                                efficiency=efficiency, regeneration_efficiency=regeneration)
        return cls(kind, str(source), limits)

    def build(self, sample_time_s: float, failsafe_damping_n_s_m: float,
              resume_ramp_time_s: float = 0.1) -> "Actuator | SemiActiveDamper":
        """The actuator of one corner: its fail-safe damping ``c`` (the vehicle's) and resume ramp."""
        if self.kind == "semi_active":
            return SemiActiveDamper(self.damper, sample_time_s, failsafe_damping_n_s_m, resume_ramp_time_s)
        return Actuator(replace(self.active, failsafe_damping_n_s_m=failsafe_damping_n_s_m,
                                resume_ramp_time_s=resume_ramp_time_s), sample_time_s)


def load_actuator_file(path: str | Path) -> ActuatorFile:
    """Load the ``actuator:`` block of an actuator file (ConfigError naming the file and the field)."""
    return ActuatorFile.from_mapping(load_yaml_block(path, _TOP_KEY), source=path)


def make_actuator(actuator_file: Optional[ActuatorFile], sample_time_s: float, *, failsafe_damping_n_s_m: float,
                  resume_ramp_time_s: float, force_bound_n: float = 3000.0,
                  bandwidth_hz: float = 0.0) -> "Actuator | SemiActiveDamper":
    """The actuator of one corner: from ``actuator_file``, or (None) the ideal actuator of the node
    parameters ``force_bound_n`` and ``bandwidth_hz`` (first-order lag, no power model)."""
    if actuator_file is not None:
        return actuator_file.build(sample_time_s, failsafe_damping_n_s_m, resume_ramp_time_s)
    return Actuator(ActuatorLimits(force_bound_n=force_bound_n, bandwidth_hz=bandwidth_hz,
                                   failsafe_damping_n_s_m=failsafe_damping_n_s_m,
                                   resume_ramp_time_s=resume_ramp_time_s), sample_time_s)
