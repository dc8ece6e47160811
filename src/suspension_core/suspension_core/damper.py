"""The controllable (semi-active) damper: the forces it can give, and the command that sets them.

A semi-active damper only dissipates: at a deflection rate ``v = z_def'`` its force (in the
actuator's convention: positive pushes the chassis up and the wheel down, so ``u = -F_c``)
lies between its softest and its hardest curve, both opposing ``v``::

    u(level, v) = u_soft(v) + level (u_hard(v) - u_soft(v)),    0 <= level <= 1,
    u_soft(v) v <= 0,  u_hard(v) v <= 0,  |u_soft(v)| <= |u_hard(v)|

The map is either linear (``c_min_n_s_m``, ``c_max_n_s_m``: ``u = -c v``, ``c`` between them,
``level = (c - c_min) / (c_max - c_min)``) or two force-velocity curves from a test bench
(``force_velocity_map``: rates and the forces at the softest and hardest setting, both
through 0 at rate 0 and each non-increasing in the rate, so the damper dissipates and never
pushes against its own motion). The damper is set by a damping coefficient [N s/m] (the
linear map's ``c``; for a curve map, the level whose force at the present rate is
``-c v``) or by a current [A] (``current_min_a``..``current_max_a``, the level linear in the
current), as ``command`` says. ``response_time_s`` is the first-order time constant with
which the damper's level follows the command (the valve's dynamics, applied by the plant).

Loaded from the ``semi_active_damper:`` block of a YAML file (``config/vehicle/
semi_active_damper.yaml``) by :func:`load_damper_map`. Plain Python + numpy, no ROS.
"""
from __future__ import annotations

import math
from bisect import bisect_right
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Mapping

import numpy as np

from suspension_core.errors import ConfigError
from suspension_core.fields import MappingFields, finite_number, refuse_unknown_fields
from suspension_core.yaml_io import load_yaml_block

_TOP_KEY = "semi_active_damper"
#: How a semi-active damper is set: a damping coefficient, or its valve current.
COMMANDS = ("damping", "current")


@dataclass(frozen=True)
class DamperMap:
    """A controllable damper's force range and command (see the module docstring).

    Attributes
    ----------
    rate_m_s : tuple of float
        Deflection rates of the curves, increasing, spanning 0 (a linear map: ``(-1, 0, 1)``).
    soft_force_n, hard_force_n : tuple of float
        The force at each rate at the softest and the hardest setting (actuator convention).
    command : str
        ``damping`` or ``current``.
    current_min_a, current_max_a : float
        The current range (``current``): the softest and the hardest setting.
    response_time_s : float
        First-order time constant of the level after a command [s] (0: at once).
    coil_resistance_ohm : float
        The valve coil's resistance: the electrical power drawn is ``i^2 R`` [Ohm].
    linear : bool
        The map is ``u = -c v`` between ``c_min`` and ``c_max`` (exact beyond the rates).
    name, source : str
        Label, and the file it was loaded from.
    """

    rate_m_s: tuple[float, ...]
    soft_force_n: tuple[float, ...]
    hard_force_n: tuple[float, ...]
    command: str = "damping"
    current_min_a: float = 0.0
    current_max_a: float = 1.0
    response_time_s: float = 0.0
    coil_resistance_ohm: float = 0.0
    linear: bool = False
    name: str = "damper"
    source: str = "<mapping>"

    @classmethod
    def linear_map(cls, c_min_n_s_m: float, c_max_n_s_m: float, **options: Any) -> "DamperMap":
        """The linear damper ``u = -c v``, ``c_min <= c <= c_max``."""
        return cls((-1.0, 0.0, 1.0), (c_min_n_s_m, 0.0, -c_min_n_s_m), (c_max_n_s_m, 0.0, -c_max_n_s_m),
                   linear=True, **options)

    @property
    def c_min_n_s_m(self) -> float:
        """The softest setting's damping at small rates (the slope of the soft curve at 0) [N s/m]."""
        return self._slope_at_zero(self.soft_force_n)

    @property
    def c_max_n_s_m(self) -> float:
        """The hardest setting's damping at small rates [N s/m]."""
        return self._slope_at_zero(self.hard_force_n)

    def _slope_at_zero(self, forces: tuple[float, ...]) -> float:
        i = min(max(bisect_right(self.rate_m_s, 0.0), 1), len(self.rate_m_s) - 1)
        return -(forces[i] - forces[i - 1]) / (self.rate_m_s[i] - self.rate_m_s[i - 1])

    def _curve(self, forces: tuple[float, ...], rate_m_s: float) -> float:
        """Piecewise linear in the rate, extended with the end segments' slopes."""
        xs = self.rate_m_s
        i = min(max(bisect_right(xs, rate_m_s) - 1, 0), len(xs) - 2)
        return forces[i] + (forces[i + 1] - forces[i]) / (xs[i + 1] - xs[i]) * (rate_m_s - xs[i])

    def force_range_n(self, rate_m_s: float) -> tuple[float, float]:
        """The softest and the hardest force at ``rate_m_s`` (both opposing it, the hard one the larger)."""
        return self._curve(self.soft_force_n, rate_m_s), self._curve(self.hard_force_n, rate_m_s)

    def force_n(self, level: float, rate_m_s: float) -> float:
        """The force at setting ``level`` (clipped to [0, 1]) and rate ``rate_m_s``."""
        soft, hard = self.force_range_n(rate_m_s)
        level = min(max(level, 0.0), 1.0)
        return soft + level * (hard - soft)

    def level_for_force(self, force_n: float, rate_m_s: float) -> float:
        """The setting whose force at ``rate_m_s`` is nearest to ``force_n`` (the projection onto the map).

        A request the damper cannot give (pushing with the motion, or beyond the hard curve)
        gets the nearest it can: the softest setting, or the hardest. At rate 0 every setting
        gives 0: the softest is returned.
        """
        soft, hard = self.force_range_n(rate_m_s)
        span = hard - soft
        if span == 0.0:
            return 0.0
        return min(max((force_n - soft) / span, 0.0), 1.0)

    def level_for_damping(self, damping_n_s_m: float, rate_m_s: float) -> float:
        """The setting for a damping coefficient ``c``: the linear map's ``(c - c_min) / (c_max - c_min)``,
        a curve map's level whose force at ``rate_m_s`` is ``-c v`` (at rate 0, that of the curves' slopes)."""
        if self.linear or rate_m_s == 0.0:
            c_min, c_max = self.c_min_n_s_m, self.c_max_n_s_m
            return min(max((damping_n_s_m - c_min) / (c_max - c_min), 0.0), 1.0) if c_max > c_min else 0.0
        return self.level_for_force(-damping_n_s_m * rate_m_s, rate_m_s)

    def level_for_current(self, current_a: float) -> float:
        """The setting for a valve current (linear from ``current_min_a`` to ``current_max_a``, clipped)."""
        span = self.current_max_a - self.current_min_a
        return min(max((current_a - self.current_min_a) / span, 0.0), 1.0)

    def current_for_level(self, level: float) -> float:
        """The valve current of setting ``level`` [A]."""
        return self.current_min_a + min(max(level, 0.0), 1.0) * (self.current_max_a - self.current_min_a)

    def damping_for_level(self, level: float, rate_m_s: float) -> float:
        """The damping coefficient equivalent to setting ``level`` at ``rate_m_s``: ``-u / v`` (at rate 0: slopes)."""
        if self.linear or rate_m_s == 0.0:
            return self.c_min_n_s_m + min(max(level, 0.0), 1.0) * (self.c_max_n_s_m - self.c_min_n_s_m)
        return -self.force_n(level, rate_m_s) / rate_m_s

    def passive_level(self, damping_n_s_m: float) -> float:
        """The fixed setting nearest the passive damper ``u = -c v``: the fail-safe of plant and controller alike.

        A linear map: ``(c - c_min) / (c_max - c_min)``, clipped. A curve map: the least-squares
        fit of ``u(level, v)`` to ``-c v`` over rates spread uniformly across the map's rate span,
        clipped to [0, 1] (a valve in fail-safe holds one setting, whatever the rate).
        """
        if self.linear:
            return self.level_for_damping(damping_n_s_m, 0.0)
        rates = np.linspace(self.rate_m_s[0], self.rate_m_s[-1], 401)
        soft = np.interp(rates, self.rate_m_s, self.soft_force_n)
        span = np.interp(rates, self.rate_m_s, self.hard_force_n) - soft
        level = float(np.dot(-damping_n_s_m * rates - soft, span) / np.dot(span, span))
        return min(max(level, 0.0), 1.0)

    def coil_power_w(self, level: float) -> float:
        """Electrical power of the valve at setting ``level`` (``i^2 R``) [W]."""
        return self.current_for_level(level) ** 2 * self.coil_resistance_ohm

    @classmethod
    def from_mapping(cls, data: Any, source: str | Path = "<mapping>") -> "DamperMap":
        """Validate and build from the ``semi_active_damper:`` mapping; ConfigError naming the field.

        Refused: ``c_min_n_s_m > c_max_n_s_m`` (or either < 0), both a linear range and a
        curve map (or neither), a curve that is not dissipative (``u v > 0`` somewhere, or not 0
        at rate 0), that is not monotonic in the rate, a hard curve softer than the soft one, an
        empty current range, a negative response time.
        """
        f = MappingFields(data, source, _TOP_KEY)
        name = f.string("name", _TOP_KEY)
        command = f.choice("command", COMMANDS, "damping")
        options = dict(command=command, current_min_a=f.number("current_min_a", 0.0),
                       current_max_a=f.number("current_max_a", 1.0),
                       response_time_s=f.number("response_time_s", 0.0, minimum=0.0),
                       coil_resistance_ohm=f.number("coil_resistance_ohm", 0.0, minimum=0.0),
                       name=name, source=str(source))
        if options["current_max_a"] <= options["current_min_a"]:
            raise ConfigError(source, f"{_TOP_KEY}.current_max_a", f"must be > current_min_a "
                              f"({options['current_min_a']}), got {options['current_max_a']}")
        has_linear = "c_min_n_s_m" in data or "c_max_n_s_m" in data
        has_map = "force_velocity_map" in data
        if has_linear == has_map:
            raise ConfigError(source, _TOP_KEY, "give either c_min_n_s_m and c_max_n_s_m (a linear damper) or "
                              "force_velocity_map, not both or neither")
        if has_linear:
            c_min = f.number("c_min_n_s_m", minimum=0.0)
            c_max = f.number("c_max_n_s_m", minimum=0.0)
            if c_min > c_max:
                raise ConfigError(source, f"{_TOP_KEY}.c_min_n_s_m", f"must be <= c_max_n_s_m ({c_max}), got {c_min}")
            f.finish()
            return cls.linear_map(c_min, c_max, **options)
        f.used.add("force_velocity_map")
        f.finish()
        rates, soft, hard = _read_force_velocity_map(data["force_velocity_map"], source)
        return cls(rates, soft, hard, **options)


def _read_force_velocity_map(block: Any, source: str | Path) -> tuple[tuple[float, ...], ...]:
    """The rates and the soft and hard forces of a ``force_velocity_map:`` block, checked."""
    prefix = f"{_TOP_KEY}.force_velocity_map"
    if not isinstance(block, Mapping):
        raise ConfigError(source, prefix, "expected a mapping with rate_m_s, soft_force_n and hard_force_n")
    refuse_unknown_fields(block, ("rate_m_s", "soft_force_n", "hard_force_n"), source, prefix)
    columns = []
    for key in ("rate_m_s", "soft_force_n", "hard_force_n"):
        values = block.get(key)
        if not isinstance(values, list) or len(values) < 2:
            raise ConfigError(source, f"{prefix}.{key}", "expected a list of at least 2 numbers")
        columns.append(np.array([finite_number(v, source, f"{prefix}.{key}[{i}]") for i, v in enumerate(values)]))
    rates, soft, hard = columns
    for key, column in (("soft_force_n", soft), ("hard_force_n", hard)):
        if len(column) != len(rates):
            raise ConfigError(source, f"{prefix}.{key}", f"has {len(column)} values, rate_m_s has {len(rates)}")
    if np.any(np.diff(rates) <= 0.0):
        i = int(np.argmax(np.diff(rates) <= 0.0))
        raise ConfigError(source, f"{prefix}.rate_m_s", f"must increase strictly (points {i} and {i + 1} do not)")
    if not rates[0] < 0.0 < rates[-1]:
        raise ConfigError(source, f"{prefix}.rate_m_s", "must span 0 (compression < 0 < extension)")
    for key, column in (("soft_force_n", soft), ("hard_force_n", hard)):
        bad = np.nonzero(column * rates > 0.0)[0]
        if bad.size:
            i = int(bad[0])
            raise ConfigError(source, f"{prefix}.{key}", f"not dissipative: force {column[i]:.6g} N at rate "
                              f"{rates[i]:.6g} m/s pushes with the motion (u v > 0)")
        at_zero = float(np.interp(0.0, rates, column))
        if abs(at_zero) > 1e-9 * max(1.0, float(np.max(np.abs(column)))):
            raise ConfigError(source, f"{prefix}.{key}", f"not dissipative: {at_zero:.6g} N at rate 0 (must be 0)")
        if np.any(np.diff(column) > 0.0):
            i = int(np.argmax(np.diff(column) > 0.0))
            raise ConfigError(source, f"{prefix}.{key}", "not monotonic: the force must not increase with the rate "
                              f"(points {i} and {i + 1})")
    weaker = np.nonzero(np.abs(hard) < np.abs(soft))[0]
    if weaker.size:
        i = int(weaker[0])
        raise ConfigError(source, f"{prefix}.hard_force_n", f"softer than soft_force_n at rate {rates[i]:.6g} m/s "
                          f"(|{hard[i]:.6g}| < |{soft[i]:.6g}| N)")
    # Beyond the ends the curves go on with their end segments' slopes: the hard one must stay the stronger.
    for end, (a, b) in (("first", (0, 1)), ("last", (-2, -1))):
        soft_slope = abs((soft[b] - soft[a]) / (rates[b] - rates[a]))
        hard_slope = abs((hard[b] - hard[a]) / (rates[b] - rates[a]))
        if hard_slope < soft_slope:
            raise ConfigError(source, f"{prefix}.hard_force_n", f"softer than soft_force_n beyond the {end} rate: its "
                              f"end segment's slope {hard_slope:.6g} N s/m is below the soft curve's {soft_slope:.6g}")
    return tuple(map(float, rates)), tuple(map(float, soft)), tuple(map(float, hard))


class DamperValve:
    """The damper's setting in time: the command read as a level, the valve's first-order response, the force.

    The one model of how a semi-active damper follows its command, shared by the plant
    (:class:`quarter_car_sim.actuator.SemiActiveDamper`, which adds the fail-safe, the resume
    ramp and its counters) and the offline closed loop of the semi-active design
    (:mod:`suspension_control.design.semi_active`).

    Parameters
    ----------
    damper : DamperMap
        The map, its command kind and response time.
    sample_time_s : float
        The step over which a command is held [s].
    level : float
        The setting at the start (e.g. :meth:`DamperMap.passive_level`).

    Attributes
    ----------
    level : float
        The setting over the last step.
    """

    #: A commanded value counts as outside the map beyond this fraction of its range (rounding).
    TOLERANCE = 1e-9

    def __init__(self, damper: DamperMap, sample_time_s: float, level: float) -> None:
        self.damper = damper
        tau = damper.response_time_s
        #: The part of the old level left after one step: exact for a command held over it.
        self.lag = math.exp(-sample_time_s / tau) if tau > 0.0 else 0.0
        self.level = level

    def commanded_level(self, force_n: float, damping_n_s_m: float, damper_current_a: float,
                        rate_m_s: float) -> tuple[float, bool] | None:
        """The setting a command asks for at ``rate_m_s``, and whether it lay outside the map (clipped).

        The map's own command field (``damping_n_s_m`` or ``damper_current_a``, as its ``command``
        says) when it is not NaN; otherwise ``force_n`` projected on the map. None when the value
        used is not finite.
        """
        damper = self.damper
        by_current = damper.command == "current"
        setting = damper_current_a if by_current else damping_n_s_m
        if not math.isnan(setting):
            if not math.isfinite(setting):
                return None
            if by_current:
                raw = (setting - damper.current_min_a) / (damper.current_max_a - damper.current_min_a)
                return damper.level_for_current(setting), not -self.TOLERANCE <= raw <= 1.0 + self.TOLERANCE
            if damper.linear or rate_m_s == 0.0:
                c_min, c_max = damper.c_min_n_s_m, damper.c_max_n_s_m
                slack = self.TOLERANCE * max(c_max, 1.0)
                return damper.level_for_damping(setting, rate_m_s), not c_min - slack <= setting <= c_max + slack
            force_n = -setting * rate_m_s
        elif not math.isfinite(force_n):
            return None
        soft, hard = damper.force_range_n(rate_m_s)
        low, high = min(soft, hard), max(soft, hard)
        slack = self.TOLERANCE * max(high - low, 1.0)
        return damper.level_for_force(force_n, rate_m_s), not low - slack <= force_n <= high + slack

    def advance(self, target_level: float, rate_m_s: float) -> float:
        """One step toward ``target_level`` (the valve's response); the force over it at ``rate_m_s`` [N]."""
        self.level = self.lag * self.level + (1.0 - self.lag) * target_level
        return self.damper.force_n(self.level, rate_m_s)


def load_damper_map(path: str | Path) -> DamperMap:
    """Load a :class:`DamperMap` from the ``semi_active_damper:`` block of a YAML file (ConfigError naming the field)."""
    return DamperMap.from_mapping(load_yaml_block(path, _TOP_KEY), source=path)


def dissipative(force_n: float, rate_m_s: float, tolerance_w: float = 0.0) -> bool:
    """Whether ``force_n`` at ``rate_m_s`` takes energy out of the suspension (``u v <= tolerance``)."""
    return force_n * rate_m_s <= tolerance_w and math.isfinite(force_n)
