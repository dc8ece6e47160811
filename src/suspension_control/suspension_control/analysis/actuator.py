"""The actuator of a run: the power it drew, the energy per km, and, for a semi-active damper,
whether every force it applied was one the damper can give.

A run is **semi-active** when its plant recorded a damper setting (``damper_level`` finite in
some ``PlantMeasurement``: the plant's ``actuator_file`` is a semi-active damper; an active
actuator records NaN). Measurement k + 1 describes the step [k, k + 1] (docs/plant.md,
"Actuators: ideal, lagged, semi-active"): its ``applied_force_n`` is the damper's force at the
deflection rate ``v`` of measurement k, its ``actuator_power_w`` the power drawn over that step.
So the checks pair each force with the rate of the sample before it (consecutive sequence
numbers only; sample 0 describes no step):

- **dissipative**: ``u v <= DISSIPATIVE_TOLERANCE_W`` (1e-9 W). The plant's force is the map's
  at exactly the recorded rate (both doubles in the CDR, no float32 anywhere), so ``u v <= 0``
  holds exactly; the tolerance only admits rounding of a product near 0. Paired with its own
  sample's rate a damper force has the wrong sign wherever the rate crosses zero (docs/plant.md):
  that pairing is not a check.
- **inside the map** (when the damper's map is given, ``analyze --damper-file``): ``u`` between
  the soft and the hard force of :meth:`suspension_core.damper.DamperMap.force_range_n` at ``v``,
  widened by ``MAP_TOLERANCE_N`` (1e-6 N): the plant computes ``u`` from the same map in double
  precision, so rounding (about 1e-12 N at 10 kN) is all that separates it from the bounds, and a
  wrong map or an unprojected active force is off by newtons.

The bag does not say which map the plant used (no message carries its parameters, and the
analysis does not read the plant's actuator files: docs/architecture.md): the caller names it.

KPIs (:class:`ActuatorKpis`), over the steps whose end sample lies in the window:

- ``rms_actuator_power_w``, ``peak_actuator_power_w``: RMS and largest ``|actuator_power_w|``;
- ``actuator_energy_j``: ``sum P_k dt`` over the steps (rectangle rule: P_k holds over its step);
- ``energy_per_km_j``: that energy over the distance driven in the same time, ``speed * N dt``
  [J per km] (NaN without a speed: a step in the road height has none);
- ``rms_damper_level``: RMS of the damper's setting (NaN for an active actuator).

The ideal actuator (``actuator_file: ""``) does not model its power and records 0: a run that is
not semi-active and whose every recorded power is 0 gets NaN for the power KPIs (``power_modelled``
False), not a free actuator. Plain numpy, no ROS import.
"""
from __future__ import annotations

import math
from dataclasses import asdict, dataclass
from pathlib import Path
from typing import Any

import numpy as np

from suspension_core.damper import DamperMap

from .kpis import Window, _window_samples, rms
from .run_data import RunData

#: ``u v`` above this is not dissipative [W].
DISSIPATIVE_TOLERANCE_W = 1e-9
#: A force beyond the map's soft or hard force at its rate by more than this is outside the map [N].
MAP_TOLERANCE_N = 1e-6


@dataclass(frozen=True)
class DamperCheck:
    """The dissipativity and map check of a run's damper forces (see the module docstring).

    ``checked`` counts the force-rate pairs (consecutive samples, the later one semi-active);
    times are those of the force's sample [s]; ``damper_source`` is the map's file ("" when no
    map was given: ``outside_map`` is then 0 and not checked).
    """

    label: str
    semi_active: bool
    checked: int
    not_dissipative: int
    max_power_w: float
    max_power_time_s: float
    damper_source: str
    outside_map: int
    max_excess_n: float
    max_excess_time_s: float
    path: Path = Path()

    @property
    def passed(self) -> bool:
        """True when every force checked is dissipative and inside the map."""
        return not self.not_dissipative and not self.outside_map

    @property
    def verdict(self) -> str:
        """One line: what was checked and what failed."""
        if not self.semi_active:
            return "not semi-active (no damper level recorded): not checked"
        parts = [f"{self.not_dissipative} of {self.checked} forces not dissipative"
                 + (f" (largest u v {self.max_power_w:.6g} W at t = {self.max_power_time_s:.3f} s)"
                    if self.not_dissipative else "")]
        if self.damper_source:
            parts.append(f"{self.outside_map} outside the map of {self.damper_source}"
                         + (f" (by up to {self.max_excess_n:.6g} N at t = {self.max_excess_time_s:.3f} s)"
                            if self.outside_map else ""))
        else:
            parts.append("map not checked (no damper file given)")
        return ("passed: " if self.passed else "FAILED: ") + ", ".join(parts)

    def as_dict(self) -> dict[str, Any]:
        """Field name to value."""
        return asdict(self)


def _signal(run: RunData, name: str) -> np.ndarray:
    """A recorded signal, NaN throughout when the run has none (a run built without it)."""
    values = run.signals.get(name)
    return values if values is not None else np.full(run.time_s.shape, np.nan)


def is_semi_active(run: RunData) -> bool:
    """True when the plant recorded a damper setting in some sample (``damper_level`` finite)."""
    return bool(np.any(np.isfinite(_signal(run, "damper_level"))))


def _step_pairs(run: RunData) -> np.ndarray:
    """Indices k of the samples whose successor k + 1 is the next sample (the step [k, k + 1] recorded)."""
    sequence = run.sequence.astype(np.uint64, copy=False)
    if sequence.size < 2:
        return np.zeros(0, dtype=np.intp)
    return np.flatnonzero(sequence[1:] == sequence[:-1] + np.uint64(1))


def check_damper(run: RunData, damper: DamperMap | None = None, *,
                 tolerance_w: float = DISSIPATIVE_TOLERANCE_W, tolerance_n: float = MAP_TOLERANCE_N) -> DamperCheck:
    """Check that every force of a semi-active run is dissipative and (given ``damper``) inside its map.

    Parameters
    ----------
    run : RunData
        The recorded run (over its whole length: a check, not a KPI of a window).
    damper : DamperMap, optional
        The plant's damper map; None checks dissipativity only.
    tolerance_w, tolerance_n : float
        See :data:`DISSIPATIVE_TOLERANCE_W` and :data:`MAP_TOLERANCE_N`.
    """
    source = (damper.source or damper.name) if damper is not None else ""
    if not is_semi_active(run):
        return DamperCheck(run.label, False, 0, 0, math.nan, math.nan, source, 0, math.nan, math.nan, run.path)
    k = _step_pairs(run)
    k = k[np.isfinite(_signal(run, "damper_level")[k + 1])]
    rate, force, time = run.deflection_rate_m_s[k], run.applied_force_n[k + 1], run.time_s[k + 1]
    power = force * rate
    bad = ~(power <= tolerance_w)  # NaN counts as a violation
    worst = int(np.nanargmax(power)) if power.size and not np.all(np.isnan(power)) else -1
    outside, excess_max, excess_time = 0, math.nan, math.nan
    if damper is not None and k.size:
        ranges = np.array([damper.force_range_n(v) for v in rate.tolist()], dtype=float)
        low, high = ranges.min(axis=1), ranges.max(axis=1)
        excess = np.maximum(low - force, force - high)  # > 0: beyond the nearer bound
        excess = np.where(np.isfinite(force), excess, math.inf)
        outside = int(np.count_nonzero(excess > tolerance_n))
        i = int(np.argmax(excess))
        excess_max, excess_time = float(excess[i]), float(time[i])
    return DamperCheck(run.label, True, int(k.size), int(np.count_nonzero(bad)),
                       float(power[worst]) if worst >= 0 else math.nan,
                       float(time[worst]) if worst >= 0 else math.nan,
                       source, outside, excess_max, excess_time, run.path)


@dataclass(frozen=True)
class ActuatorKpis:
    """The power, energy and damper KPIs of a run (see the module docstring)."""

    label: str
    semi_active: bool
    power_modelled: bool
    steps: int
    rms_actuator_power_w: float
    peak_actuator_power_w: float
    actuator_energy_j: float
    speed_m_s: float
    distance_m: float
    energy_per_km_j: float
    rms_damper_level: float

    def as_dict(self) -> dict[str, Any]:
        """Field name to value."""
        return asdict(self)


def compute_actuator_kpis(run: RunData, *, speed_m_s: float | None = None,
                          window_s: Window | None = None) -> ActuatorKpis:
    """The actuator KPIs of ``run`` over the steps that end in ``window_s`` (None: the whole run).

    Parameters
    ----------
    run : RunData
    speed_m_s : float, optional
        The car's speed [m/s] (the scenario's road speed): the distance for ``energy_per_km_j``.
    window_s : tuple of (float or None), optional
        As for :func:`.kpis.compute_kpis`.

    Raises
    ------
    ValueError
        Fewer than 2 samples in the run or the window, a bad window, or a speed that is not > 0.
    """
    if speed_m_s is not None and not (math.isfinite(speed_m_s) and speed_m_s > 0.0):
        raise ValueError(f"speed must be > 0 m/s, got {speed_m_s}")
    dt = run.sample_time_s
    keep, _ = _window_samples(run.time_s, dt, window_s, str(run.path))
    keep = keep.copy()
    keep[0] = False  # sample 0 describes no step
    recorded_power = _signal(run, "actuator_power_w")
    power = recorded_power[keep]
    level = _signal(run, "damper_level")[keep]
    semi_active = is_semi_active(run)
    # A bag recorded without the field (NaN) has no power either.
    modelled = semi_active or bool(np.any(np.isfinite(recorded_power[1:]) & (recorded_power[1:] != 0.0)))
    steps = int(np.count_nonzero(keep))
    nan = math.nan
    energy = float(np.sum(power) * dt) if modelled else nan
    distance = speed_m_s * steps * dt if speed_m_s is not None else nan
    finite_level = level[np.isfinite(level)]
    return ActuatorKpis(
        label=run.label, semi_active=semi_active, power_modelled=modelled, steps=steps,
        rms_actuator_power_w=rms(power) if modelled else nan,
        peak_actuator_power_w=float(np.max(np.abs(power))) if modelled and power.size else nan,
        actuator_energy_j=energy, speed_m_s=float(speed_m_s) if speed_m_s is not None else nan,
        distance_m=float(distance), energy_per_km_j=energy / distance * 1000.0 if distance > 0 else nan,
        rms_damper_level=rms(finite_level) if finite_level.size else nan)


__all__ = ["DISSIPATIVE_TOLERANCE_W", "MAP_TOLERANCE_N", "ActuatorKpis", "DamperCheck", "check_damper",
           "compute_actuator_kpis", "is_semi_active"]
