"""Scheduling of the LPV controllers: rho1 from the measured suspension deflection
(:class:`DeflectionScheduler`), or the damper's saturation for the semi-active LPV
(:class:`SaturationScheduler`).

docs/method.md Section 5: rho1 = rho_max (comfort) while |z_def| is far from the travel bound
on its side, decreasing to rho_min (deflection control) as z_def approaches that bound.
With the bound on the side of z_def written b (``deflection_max_m`` for z_def >= 0,
``-deflection_min_m`` for z_def < 0) and the ratio r = |z_def| / b:

    rho1 = rho_max                                   for r <= comfort_fraction
    rho1 = rho_max - (rho_max - rho_min) * s         between, s = (r - comfort) / (limit - comfort)
    rho1 = rho_min                                   for r >= limit_fraction

With ``lead_time_s`` = tau > 0 the schedule reads the deflection expected tau ahead,
``z_def + tau z_def'`` (both measured), instead of z_def: at a road step the deflection
rate arrives before the deflection, so the controller reaches deflection control before
the travel is used, while on a random road (small rates) it stays at comfort.

What rho1 and rho2 are along the scheduled value is part of the design: here "rho1" stands
for the controller file's one scheduling parameter (rho1 itself on the method's polytope,
theta for the shipped file, config/design/lpv.yaml). An optional first-order filter
(separate time constants toward deflection control and back toward comfort) and an
optional rate limit smooth it; the shipped file is verified stable for any rate of
variation, so they only shape the response.

Plain Python, no ROS.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

from suspension_core.damper import DamperMap


@dataclass(frozen=True)
class ScheduleSettings:
    """Parameters of the deflection schedule.

    Attributes
    ----------
    rho_min, rho_max : float
        Range of rho1 (deflection control at rho_min, comfort at rho_max).
    deflection_min_m, deflection_max_m : float
        Travel bounds of z_def (min < 0 < max).
    comfort_fraction : float
        |z_def| / bound at and below which rho1 = rho_max.
    limit_fraction : float
        |z_def| / bound at and above which rho1 = rho_min (> comfort_fraction).
    attack_time_constant_s : float
        First-order filter time constant while rho1 decreases (toward deflection
        control); 0 = no filter.
    release_time_constant_s : float
        First-order filter time constant while rho1 increases (back to comfort); 0 = none.
    rate_limit_per_s : float
        Largest |d rho1 / dt| [1/s]; 0 = no limit.
    lead_time_s : float
        The schedule reads ``z_def + lead_time_s z_def'`` [s]; 0 = the deflection alone.
    """

    rho_min: float = 0.1
    rho_max: float = 0.9
    deflection_min_m: float = -0.09
    deflection_max_m: float = 0.05
    comfort_fraction: float = 0.3
    limit_fraction: float = 0.7
    attack_time_constant_s: float = 0.0
    release_time_constant_s: float = 0.0
    rate_limit_per_s: float = 0.0
    lead_time_s: float = 0.0

    def validate(self) -> None:
        """Raise ``ValueError`` naming the field when the settings are inconsistent."""
        values = {name: getattr(self, name) for name in self.__dataclass_fields__}
        for name, value in values.items():
            if not math.isfinite(value):
                raise ValueError(f"{name}: must be finite, got {value}")
        if not self.rho_min < self.rho_max:
            raise ValueError(f"rho_min ({self.rho_min}) must be < rho_max ({self.rho_max})")
        if not self.deflection_min_m < 0.0 < self.deflection_max_m:
            raise ValueError("travel bounds must satisfy deflection_min_m < 0 < deflection_max_m")
        if not 0.0 <= self.comfort_fraction < self.limit_fraction <= 1.0:
            raise ValueError(f"need 0 <= comfort_fraction ({self.comfort_fraction}) < limit_fraction "
                             f"({self.limit_fraction}) <= 1")
        for name in ("attack_time_constant_s", "release_time_constant_s", "rate_limit_per_s", "lead_time_s"):
            if values[name] < 0.0:
                raise ValueError(f"{name}: must be >= 0, got {values[name]}")


def rho_from_deflection(deflection_m: float, settings: ScheduleSettings, deflection_rate_m_s: float = 0.0) -> float:
    """The unfiltered schedule rho1(z_def) (see the module docstring).

    Parameters
    ----------
    deflection_m : float
        Measured suspension deflection z_def [m].
    settings : ScheduleSettings
        Schedule parameters.
    deflection_rate_m_s : float
        Measured deflection rate [m/s] (used with ``settings.lead_time_s``).

    Returns
    -------
    float
        rho1 in [rho_min, rho_max].
    """
    deflection_m = deflection_m + settings.lead_time_s * deflection_rate_m_s
    if deflection_m >= 0.0:
        ratio = deflection_m / settings.deflection_max_m
    else:
        ratio = deflection_m / settings.deflection_min_m
    if ratio <= settings.comfort_fraction:
        return settings.rho_max
    if ratio >= settings.limit_fraction:
        return settings.rho_min
    s = (ratio - settings.comfort_fraction) / (settings.limit_fraction - settings.comfort_fraction)
    return settings.rho_max - (settings.rho_max - settings.rho_min) * s


class DeflectionScheduler:
    """rho1 from the deflection, with the optional filter and rate limit (stateful).

    Parameters
    ----------
    settings : ScheduleSettings
        Schedule parameters (validated here).
    sample_time_s : float
        Update period [s].
    """

    def __init__(self, settings: ScheduleSettings, sample_time_s: float) -> None:
        settings.validate()
        if not sample_time_s > 0.0:
            raise ValueError(f"sample_time_s must be > 0, got {sample_time_s}")
        self.settings = settings
        self.sample_time_s = sample_time_s
        # Backward-Euler first-order filter gains: stable for any time constant.
        self._attack_gain = sample_time_s / (settings.attack_time_constant_s + sample_time_s)
        self._release_gain = sample_time_s / (settings.release_time_constant_s + sample_time_s)
        self._max_step = settings.rate_limit_per_s * sample_time_s if settings.rate_limit_per_s > 0 else math.inf
        # rho_from_deflection with its constants precomputed (one update runs with cold
        # caches every 1 ms: fewer lookups matter); the unit tests check both agree.
        self._inverse_max = 1.0 / settings.deflection_max_m
        self._inverse_min = 1.0 / settings.deflection_min_m
        self._comfort = settings.comfort_fraction
        self._limit = settings.limit_fraction
        self._rho_min = settings.rho_min
        self._rho_max = settings.rho_max
        self._slope = (settings.rho_max - settings.rho_min) / (settings.limit_fraction - settings.comfort_fraction)
        self._lead = settings.lead_time_s
        self.rho = settings.rho_max

    def reset(self, rho: float | None = None) -> None:
        """Restart the filter at ``rho`` (rho_max, comfort, by default)."""
        self.rho = self.settings.rho_max if rho is None else min(max(rho, self.settings.rho_min),
                                                                  self.settings.rho_max)

    def update(self, deflection_m: float, deflection_rate_m_s: float = 0.0) -> float:
        """Advance one sample with the measured deflection (and rate); return the new rho1."""
        deflection_m += self._lead * deflection_rate_m_s
        ratio = deflection_m * (self._inverse_max if deflection_m >= 0.0 else self._inverse_min)
        if ratio <= self._comfort:
            target = self._rho_max
        elif ratio >= self._limit:
            target = self._rho_min
        else:
            target = self._rho_max - self._slope * (ratio - self._comfort)
        rho = self.rho
        gain = self._attack_gain if target < rho else self._release_gain
        step = gain * (target - rho)
        if step > self._max_step:
            step = self._max_step
        elif step < -self._max_step:
            step = -self._max_step
        self.rho = rho + step
        return self.rho


@dataclass(frozen=True)
class SaturationSettings:
    """Parameters of the damper-saturation schedule (the semi-active LPV, config/design/semi_lpv.yaml).

    The scheduled value runs from ``rho_min`` (the last request was realizable: the
    controller's nominal W_u) to ``rho_max`` (it was not: W_u large, the controller gives up
    using the damper); both must lie in the controller file's parameter bounds.

    Attributes
    ----------
    rho_min, rho_max : float
        Range of the scheduling parameter (the file's ``saturation`` [0, 1]).
    deadband_n : float
        Shortfall of the damper [N] at and below which the value is ``rho_min``: a damper gives
        nothing at rest, so a small request near zero rate is not a saturation.
    saturation_force_n : float
        Shortfall [N] at and above which the value is ``rho_max`` (> ``deadband_n``); linear between.
    attack_time_constant_s : float
        First-order filter time constant toward ``rho_max`` [s]; 0 = none.
    release_time_constant_s : float
        First-order filter time constant back toward ``rho_min`` [s]; 0 = none.
    """

    rho_min: float = 0.0
    rho_max: float = 1.0
    deadband_n: float = 10.0
    saturation_force_n: float = 200.0
    attack_time_constant_s: float = 0.005
    release_time_constant_s: float = 0.02

    def validate(self) -> None:
        """Raise ``ValueError`` naming the field when the settings are inconsistent."""
        for name in self.__dataclass_fields__:
            value = getattr(self, name)
            if not math.isfinite(value):
                raise ValueError(f"{name}: must be finite, got {value}")
        if not self.rho_min < self.rho_max:
            raise ValueError(f"rho_min ({self.rho_min}) must be < rho_max ({self.rho_max})")
        if not 0.0 <= self.deadband_n < self.saturation_force_n:
            raise ValueError(f"need 0 <= deadband_n ({self.deadband_n}) < saturation_force_n "
                             f"({self.saturation_force_n})")
        for name in ("attack_time_constant_s", "release_time_constant_s"):
            if getattr(self, name) < 0.0:
                raise ValueError(f"{name}: must be >= 0, got {getattr(self, name)}")


class SaturationScheduler:
    """The semi-active LPV's parameter: how far the last force request was from what the damper could give.

    After each sample the strategy records its request (:meth:`record_request`, the whole
    force it asked for and the deflection rate it was computed at); the damper's map gives the
    nearest force it can produce there (:meth:`~suspension_core.damper.DamperMap.level_for_force`,
    then ``force_n``), and the shortfall ``|F_request - F_damper|`` sets the target: ``rho_min``
    up to ``deadband_n``, ``rho_max`` from ``saturation_force_n``, linear between. :meth:`update`
    (called with the measurements at the start of the next sample, as
    :class:`DeflectionScheduler`'s) moves the value toward that target through a first-order
    filter (separate time constants up and down). Without a filter a saturated request would
    flip the controller to its saturated end (a realizable request, -c0 z_def'), the next
    request back to the nominal end, and so on every sample; filtered, the value settles where
    the request is at the edge of what the damper can give.

    Parameters
    ----------
    settings : SaturationSettings
        Schedule parameters (validated here).
    damper : suspension_core.damper.DamperMap
        The damper the requests are projected on (the plant's).
    sample_time_s : float
        Update period [s].
    """

    def __init__(self, settings: SaturationSettings, damper: DamperMap, sample_time_s: float) -> None:
        settings.validate()
        if not sample_time_s > 0.0:
            raise ValueError(f"sample_time_s must be > 0, got {sample_time_s}")
        self.settings = settings
        self.damper = damper
        self.sample_time_s = sample_time_s
        # Backward-Euler first-order filter gains: stable for any time constant.
        self._attack_gain = sample_time_s / (settings.attack_time_constant_s + sample_time_s)
        self._release_gain = sample_time_s / (settings.release_time_constant_s + sample_time_s)
        self._slope = (settings.rho_max - settings.rho_min) / (settings.saturation_force_n - settings.deadband_n)
        self.rho = settings.rho_min
        self.target = settings.rho_min
        #: The damper's shortfall on the last recorded request [N].
        self.shortfall_n = 0.0

    def reset(self, rho: float | None = None) -> None:
        """Restart at ``rho`` (``rho_min``, a realizable request, by default), no saturation recorded."""
        low, high = self.settings.rho_min, self.settings.rho_max
        self.rho = low if rho is None else min(max(rho, low), high)
        self.target = self.rho
        self.shortfall_n = 0.0

    def shortfall(self, force_n: float, deflection_rate_m_s: float) -> float:
        """``|F_request - F_damper|``: how far ``force_n`` is from the damper's nearest force at that rate [N]."""
        damper = self.damper
        achievable = damper.force_n(damper.level_for_force(force_n, deflection_rate_m_s), deflection_rate_m_s)
        return abs(force_n - achievable)

    def target_of(self, shortfall_n: float) -> float:
        """The unfiltered schedule: the value for a damper shortfall [N]."""
        s = self.settings
        if not shortfall_n > s.deadband_n:  # NaN too: no saturation known
            return s.rho_min
        return min(s.rho_min + self._slope * (shortfall_n - s.deadband_n), s.rho_max)

    def record_request(self, force_n: float, deflection_rate_m_s: float) -> float:
        """Record the whole force requested this sample at this deflection rate; return the damper's shortfall [N].

        The next :meth:`update` moves toward the value of this shortfall.
        """
        self.shortfall_n = self.shortfall(force_n, deflection_rate_m_s)
        self.target = self.target_of(self.shortfall_n)
        return self.shortfall_n

    def update(self, deflection_m: float, deflection_rate_m_s: float = 0.0) -> float:
        """Advance one sample toward the last recorded request's value; return the new value.

        The measurements are not used (the interface of :class:`DeflectionScheduler`): the
        value depends on the previous request only.
        """
        rho, target = self.rho, self.target
        gain = self._attack_gain if target > rho else self._release_gain
        self.rho = rho + gain * (target - rho)
        return self.rho
