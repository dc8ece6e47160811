"""The actuator between chassis and wheel: force bound, first-order lag, fail-safe.

A force command goes through, in order: rejection of a non-finite value (NaN, inf:
counted, the fail-safe force is used instead), the fail-safe when there is no fresh
command, the force bound (clip to +-``force_bound_n``, counted as saturated) and a
first-order lag of bandwidth ``bandwidth_hz`` (exact discretization over one sample:
``F <- a F + (1 - a) F_cmd``, ``a = exp(-2 pi f_c dt)``; ``bandwidth_hz = 0`` means no
lag). The fail-safe force is the passive damping law ``-c z_def'`` with the vehicle's
``c`` (unless ``failsafe_damping_n_s_m`` says otherwise).

When commands return after a fail-safe, the command is rate-limited: it may change by at
most ``2 force_bound_n dt / resume_ramp_time_s`` per sample until it has caught up with
the controller's, so a controller that comes back (restarted, resumed, or answering
again) cannot jump the force from the fail-safe value to its bound in one sample.
Plain Python, no ROS.
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Mapping

from suspension_core.errors import ConfigError
from suspension_core.fields import finite_number, refuse_unknown_fields


@dataclass(frozen=True)
class ActuatorLimits:
    """Actuator parameters.

    Attributes
    ----------
    force_bound_n : float
        Largest force magnitude the actuator can give [N] (> 0).
    bandwidth_hz : float
        Corner frequency of the first-order lag [Hz]; 0 for an ideal actuator.
    failsafe_damping_n_s_m : float
        Damping c of the fail-safe law ``F = -c z_def'`` [N s/m] (>= 0).
    resume_ramp_time_s : float
        After a fail-safe, the time a command change of ``2 force_bound_n`` takes at the
        rate limit [s] (>= 0; 0: no rate limit).
    """

    force_bound_n: float = 3000.0
    bandwidth_hz: float = 0.0
    failsafe_damping_n_s_m: float = 1500.0
    resume_ramp_time_s: float = 0.1

    def __post_init__(self) -> None:
        self.validate("<actuator>")

    def validate(self, source: str | Path) -> None:
        """Raise :class:`ConfigError` naming ``source`` and the field if a value is invalid."""
        finite_number(self.force_bound_n, source, "actuator.force_bound_n", positive=True)
        for name in ("bandwidth_hz", "failsafe_damping_n_s_m", "resume_ramp_time_s"):
            finite_number(getattr(self, name), source, f"actuator.{name}", minimum=0.0)

    @classmethod
    def from_mapping(cls, data: Mapping[str, Any], source: str | Path = "<mapping>") -> "ActuatorLimits":
        """Build from an ``actuator:`` mapping; unknown or invalid fields raise :class:`ConfigError`."""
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
        Force applied over the sample, after bound and lag [N].
    rejected : bool
        The command was not finite and was replaced by the fail-safe force.
    failsafe : bool
        The fail-safe force was used (no fresh command, or a rejected one).
    saturated : bool
        The command (or fail-safe force) exceeded the bound and was clipped.
    """

    applied_force_n: float
    rejected: bool
    failsafe: bool
    saturated: bool


class Actuator:
    """The actuator's state and counters (see the module docstring).

    Parameters
    ----------
    limits : ActuatorLimits
        Bound, bandwidth and fail-safe damping.
    sample_time_s : float
        Sample period of the plant [s].
    """

    def __init__(self, limits: ActuatorLimits, sample_time_s: float) -> None:
        self.limits = limits
        self.sample_time_s = float(sample_time_s)
        self._lag = math.exp(-2.0 * math.pi * limits.bandwidth_hz * sample_time_s) if limits.bandwidth_hz > 0.0 else 0.0
        ramp_s = limits.resume_ramp_time_s
        self.max_resume_step_n = 2.0 * limits.force_bound_n * self.sample_time_s / ramp_s if ramp_s > 0.0 else math.inf
        self.reset()

    def reset(self) -> None:
        """Zero force and counters."""
        self.force_n = 0.0
        self.rejected_commands = 0
        self.failsafe_steps = 0
        self.saturated_steps = 0
        self.ramped_steps = 0
        self._target_n = 0.0
        self._resuming = False

    def failsafe_force_n(self, deflection_rate_m_s: float) -> float:
        """The fail-safe passive damping force ``-c z_def'`` (before bound and lag)."""
        return -self.limits.failsafe_damping_n_s_m * deflection_rate_m_s

    def apply(self, command_n: float | None, deflection_rate_m_s: float) -> ActuatorOutput:
        """Turn a command into the force applied over the next sample.

        Parameters
        ----------
        command_n : float or None
            The controller's force; None when there is no fresh command (fail-safe).
        deflection_rate_m_s : float
            Latest measured deflection rate, for the fail-safe law.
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
            change = target - self._target_n
            if abs(change) > self.max_resume_step_n:
                target = self._target_n + math.copysign(self.max_resume_step_n, change)
                self.ramped_steps += 1
            else:
                self._resuming = False
        self._target_n = target
        self.force_n = self._lag * self.force_n + (1.0 - self._lag) * target
        return ActuatorOutput(self.force_n, rejected, failsafe, saturated)
