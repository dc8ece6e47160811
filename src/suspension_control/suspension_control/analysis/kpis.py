"""Key performance indicators of a run: comfort, travel, road holding, actuator effort.

Definitions (all SI):

- ``rms_accel_m_s2``, ``peak_accel_m_s2``: RMS and peak |z_s''| over the run.
- ``wk_rms_accel_m_s2``: a_w, RMS of the ISO 2631-1 Wk-weighted z_s'' (:mod:`.iso2631`).
- ``peak_sprung_displacement_m``: peak |z_s - z_s(0)|; ``sprung_overshoot_m``: how far
  z_s goes beyond its final value, against the direction of the step (0 if it never does).
- ``settling_time_s``: from the step to the last time |z_s - z_final| exceeds the band
  ``settling_fraction * |z_final - z_s(step)|`` (z_final: mean over the last
  ``final_window_s``); NaN when z_s is still outside the band at the end.
- ``peak_abs_deflection_m``: peak |z_def|; ``end_stop_time_s``: time with the plant's
  FLAG_END_STOP set or z_def at or beyond a travel bound.
- ``tire_force_std_ratio``: std(F_tire) / F_static; ``tire_force_peak_ratio``: peak
  |F_tire - F_static| / F_static; F_static is the median tire force before the step
  (the static load (m_s + m_us) g); ``contact_loss_time_s``: time without contact.
- ``rms_actuator_force_n``: RMS of the applied force. ``mean_abs_actuator_power_w``:
  mean |F z_def'|; ``mean_actuator_power_w``: mean F z_def'. Sign: F > 0 pushes the
  chassis up and the wheel down and z_def' > 0 is extension, so F z_def' > 0 is power the
  actuator puts into the car and F z_def' < 0 power it absorbs (a damper: always < 0).
- ``final_deflection_m``: mean z_def over the last :data:`FINAL_DEFLECTION_WINDOW_S`
  (the static sag under a payload, for example).
- ``rms_deflection_m``: RMS of z_def (the travel used on a random road).

A time window (``compute_kpis(run, window_s=(t0, t1))``, either side None: open) takes
every KPI over the samples with ``t0 <= t <= t1`` (``duration_s`` and ``samples``
describe the window, the final values are those at its end), with the references of
the whole run: the step time (detected over the whole run unless given), z_s(0) and
F_static. a_w is weighted over the whole run and its RMS taken over the window, so the
Wk filter's start-up transient at the window start does not count.

Full vehicle (:func:`compute_chassis_kpis`, :class:`ChassisKpis`): each corner has the KPIs
above; the chassis (ChassisState) has

- ``rms_heave_accel_m_s2``: RMS of the heave acceleration z'' at the centre of gravity;
- ``rms_pitch_rate_rad_s``, ``rms_roll_rate_rad_s`` (and ``_deg_s``): RMS of the pitch and roll rates;
- ``peak_abs_heave_m``, ``peak_abs_pitch_rad``, ``peak_abs_roll_rad``: peak |heave|, |pitch|, |roll|;
- ``rms_seat_accel_m_s2`` and ``wk_rms_seat_accel_m_s2``: the seat's vertical acceleration, RMS
  and a_w,z (ISO 2631-1 Wk);
- ``we_rms_roll_accel_rad_s2``, ``we_rms_pitch_accel_rad_s2``: a_w of the roll (r_x) and pitch
  (r_y) accelerations weighted by ISO 2631-1 We;
- ``seat_vibration_total_m_s2``: the vibration total value ``sqrt(a_wz^2 + (0.63 a_wrx)^2 +
  (0.40 a_wry)^2)`` of ISO 2631-1 (8.2.3) over the seat-surface axes the model has (vertical,
  roll, pitch; multiplying factors of Table 1 for comfort). The chassis' longitudinal, lateral
  and yaw motion are held in the model, so the x, y and r_z terms are 0 and the seat back and
  the feet are not measured: it is the total over these three axes, not the overall value.

The rotational axes are the chassis' (a rigid body turns alike at every point), at the seat.

Plain numpy, no ROS import.
"""
from __future__ import annotations

import math
from dataclasses import asdict, dataclass
from typing import Any

import numpy as np

from .iso2631 import (SEAT_PITCH_FACTOR_M_RAD, SEAT_ROLL_FACTOR_M_RAD, SEAT_VERTICAL_FACTOR, vibration_total_value,
                      we_weighted, wk_weighted)
from .run_data import FLAG_END_STOP, ChassisData, RunData

STEP_DETECTION_THRESHOLD_M = 1e-4
#: ``final_deflection_m`` is the mean deflection over this last part of the run (or window) [s].
FINAL_DEFLECTION_WINDOW_S = 1.0


@dataclass(frozen=True)
class RunKpis:
    """KPIs of one run (see the module docstring for the definitions)."""

    label: str
    duration_s: float
    samples: int
    step_time_s: float
    rms_accel_m_s2: float
    peak_accel_m_s2: float
    wk_rms_accel_m_s2: float
    peak_sprung_displacement_m: float
    sprung_overshoot_m: float
    settling_time_s: float
    peak_abs_deflection_m: float
    end_stop_time_s: float
    tire_force_std_ratio: float
    tire_force_peak_ratio: float
    contact_loss_time_s: float
    rms_actuator_force_n: float
    mean_abs_actuator_power_w: float
    mean_actuator_power_w: float
    final_deflection_m: float
    rms_deflection_m: float

    def as_dict(self) -> dict[str, Any]:
        """Field name to value."""
        return asdict(self)


def rms(values: np.ndarray) -> float:
    """Root mean square (NaN for an empty array)."""
    values = np.asarray(values, dtype=float)
    return float(np.sqrt(np.mean(values ** 2))) if values.size else float("nan")


def detect_step_time(time_s: np.ndarray, road_height_m: np.ndarray,
                     threshold_m: float = STEP_DETECTION_THRESHOLD_M) -> float:
    """First time the road height differs from its initial value by more than ``threshold_m``
    (NaN if it never does)."""
    if road_height_m.size == 0:
        return float("nan")
    moved = np.flatnonzero(np.abs(road_height_m - road_height_m[0]) > threshold_m)
    return float(time_s[moved[0]]) if moved.size else float("nan")


def settling_time(time_s: np.ndarray, values: np.ndarray, start_time_s: float, *,
                  settling_fraction: float = 0.05, final_window_s: float = 0.5) -> float:
    """Time from ``start_time_s`` until ``values`` stays within the settling band.

    The final value is the mean over the last ``final_window_s``; the band is
    ``settling_fraction`` times the change from the value at ``start_time_s`` to the final
    value (or, when that change is nil, times the largest excursion after the start).
    Returns 0 when the signal never leaves the band and NaN when it is outside at the end.
    """
    time_s = np.asarray(time_s, dtype=float)
    values = np.asarray(values, dtype=float)
    if not 0.0 < settling_fraction < 1.0:
        raise ValueError(f"settling_fraction must be in (0, 1), got {settling_fraction}")
    after = time_s >= start_time_s
    if not math.isfinite(start_time_s) or np.count_nonzero(after) < 2:
        return float("nan")
    final = float(np.mean(values[time_s >= time_s[-1] - final_window_s]))
    initial = float(values[after][0])
    error = np.abs(values[after] - final)
    scale = abs(final - initial)
    if scale < 1e-12:
        scale = float(np.max(error))
    band = settling_fraction * scale
    outside = np.flatnonzero(error > band)
    if outside.size == 0:
        return 0.0
    last = outside[-1]
    t_after = time_s[after]
    if last == t_after.size - 1:
        return float("nan")
    return float(t_after[last + 1] - start_time_s)


#: A time window ``(t0, t1)`` [s]; a None side is open.
Window = tuple[float | None, float | None]


def check_window(window_s: Window | None) -> Window:
    """``window_s`` as ``(t0, t1)`` [s], None sides open (None: the whole run).

    Raises
    ------
    ValueError
        A bound is not finite, or ``t0 > t1``.
    """
    start, end = (None, None) if window_s is None else window_s
    for bound in (start, end):
        if bound is not None and not math.isfinite(bound):
            raise ValueError(f"window bounds must be finite, got {window_s}")
    if start is not None and end is not None and start > end:
        raise ValueError(f"window start {start:g} s is after its end {end:g} s")
    return start, end


def window_mask(time_s: np.ndarray, window_s: Window | None, tolerance_s: float = 0.0) -> np.ndarray:
    """Boolean mask of the times inside ``window_s = (t0, t1)`` (closed; None or a missing side: open).

    ``tolerance_s`` widens both ends (for grids whose times are not exact multiples).

    Raises
    ------
    ValueError
        See :func:`check_window`.
    """
    time_s = np.asarray(time_s, dtype=float)
    start, end = check_window(window_s)
    mask = np.ones(time_s.shape, bool)
    if start is not None:
        mask &= time_s >= start - tolerance_s
    if end is not None:
        mask &= time_s <= end + tolerance_s
    return mask


def _window_samples(time_s: np.ndarray, dt: float, window_s: Window | None, name: str) -> tuple[np.ndarray, float]:
    """The mask of the samples in the window, and the tolerance of its ends (ValueError: fewer than 2)."""
    if time_s.size < 2:
        raise ValueError(f"{name}: run has {time_s.size} samples; at least 2 needed")
    tolerance = 0.01 * dt  # sample times from integer-nanosecond stamps, grid from a median spacing
    keep = window_mask(time_s, window_s, tolerance)
    if np.count_nonzero(keep) < 2:
        raise ValueError(f"{name}: window {window_s} s holds {np.count_nonzero(keep)} samples of the run "
                         f"[{time_s[0]:.3f}, {time_s[-1]:.3f}] s; at least 2 needed")
    return keep, tolerance


def _weighted_rms(weighting: Any, time_s: np.ndarray, values: np.ndarray, dt: float, window_s: Window | None,
                  tolerance: float) -> float:
    """RMS over the window of ``values`` weighted (Wk, We) over the whole run; NaN at or below 200 Hz."""
    # The weightings need uniform samples: resample onto the median spacing (lockstep runs already are),
    # weight the whole run, then take the window.
    if not 1.0 / dt > 200.0:
        return float("nan")
    uniform_t = np.arange(time_s[0], time_s[-1] + 0.5 * dt, dt)
    weighted = weighting(np.interp(uniform_t, time_s, values), 1.0 / dt)
    return rms(weighted[window_mask(uniform_t, window_s, tolerance)])


def compute_kpis(run: RunData, *, step_time_s: float | None = None, settling_fraction: float = 0.05,
                 final_window_s: float = 0.5, window_s: Window | None = None) -> RunKpis:
    """All KPIs of ``run`` (see the module docstring), or of the part of it in a time window.

    Parameters
    ----------
    run : RunData
        The recorded run.
    step_time_s : float, optional
        Time of the road step [s]; by default detected from the road height (whole run).
    settling_fraction : float
        Settling band as a fraction of the step.
    final_window_s : float
        The final value of z_s (settling, overshoot) is its mean over this last part [s].
    window_s : tuple of (float or None), optional
        ``(t0, t1)`` [s]: the KPIs over ``t0 <= t <= t1`` only (None, or a None side: open).

    Raises
    ------
    ValueError
        Fewer than 2 samples in the run or the window, or an invalid window.
    """
    t_run = run.time_s
    dt = run.sample_time_s
    keep, tolerance = _window_samples(t_run, dt, window_s, str(run.path))
    step = detect_step_time(t_run, run.road_height_m) if step_time_s is None else float(step_time_s)
    # References from the whole run: the static tire load before the step, z_s(0).
    before = t_run < step if math.isfinite(step) else np.ones(t_run.shape, bool)
    tire_run = run.tire_force_n
    static_load = float(np.median(tire_run[before])) if np.count_nonzero(before) >= 10 else float(tire_run[0])
    if static_load <= 0:
        static_load = float("nan")
    z_s0 = float(run.sprung_height_m[0])
    a_w = _weighted_rms(wk_weighted, t_run, run.sprung_accel_m_s2, dt, window_s, tolerance)

    t = t_run[keep]
    accel = run.sprung_accel_m_s2[keep]
    z_s = run.sprung_height_m[keep]
    z_def = run.deflection_m[keep]
    tire = tire_run[keep]
    end_stop = (((run.flags[keep] & FLAG_END_STOP) != 0) | (z_def <= run.travel_min_m[keep])
                | (z_def >= run.travel_max_m[keep]))
    force = run.applied_force_n[keep]
    power = force * run.deflection_rate_m_s[keep]

    overshoot = 0.0
    if math.isfinite(step) and np.any(t >= step):
        final = float(np.mean(z_s[t >= t[-1] - final_window_s]))
        initial = float(z_s[t >= step][0])
        direction = np.sign(final - initial)
        if direction != 0:
            overshoot = max(0.0, float(np.max(direction * (z_s[t >= step] - final))))
    return RunKpis(
        label=run.label,
        duration_s=float(t[-1] - t[0]),
        samples=int(t.size),
        step_time_s=step,
        rms_accel_m_s2=rms(accel),
        peak_accel_m_s2=float(np.max(np.abs(accel))),
        wk_rms_accel_m_s2=a_w,
        peak_sprung_displacement_m=float(np.max(np.abs(z_s - z_s0))),
        sprung_overshoot_m=overshoot,
        settling_time_s=settling_time(t, z_s, step, settling_fraction=settling_fraction,
                                      final_window_s=final_window_s),
        peak_abs_deflection_m=float(np.max(np.abs(z_def))),
        end_stop_time_s=float(np.count_nonzero(end_stop) * dt),
        tire_force_std_ratio=float(np.std(tire) / static_load),
        tire_force_peak_ratio=float(np.max(np.abs(tire - static_load)) / static_load),
        contact_loss_time_s=float(np.count_nonzero(~run.wheel_in_contact[keep]) * dt),
        rms_actuator_force_n=rms(force),
        mean_abs_actuator_power_w=float(np.mean(np.abs(power))),
        mean_actuator_power_w=float(np.mean(power)),
        final_deflection_m=float(np.mean(z_def[t >= t[-1] - FINAL_DEFLECTION_WINDOW_S])),
        rms_deflection_m=rms(z_def),
    )


@dataclass(frozen=True)
class ChassisKpis:
    """KPIs of a full-vehicle run's chassis (see the module docstring for the definitions)."""

    label: str
    duration_s: float
    samples: int
    rms_heave_accel_m_s2: float
    rms_pitch_rate_rad_s: float
    rms_pitch_rate_deg_s: float
    rms_roll_rate_rad_s: float
    rms_roll_rate_deg_s: float
    peak_abs_heave_m: float
    peak_abs_pitch_rad: float
    peak_abs_roll_rad: float
    rms_seat_accel_m_s2: float
    wk_rms_seat_accel_m_s2: float
    we_rms_roll_accel_rad_s2: float
    we_rms_pitch_accel_rad_s2: float
    seat_vibration_total_m_s2: float

    def as_dict(self) -> dict[str, Any]:
        """Field name to value."""
        return asdict(self)


def compute_chassis_kpis(chassis: ChassisData, label: str = "", *, window_s: Window | None = None) -> ChassisKpis:
    """The chassis KPIs of a full-vehicle run, or of the part of it in a time window.

    As for :func:`compute_kpis`, the weighted accelerations (Wk, We) are filtered over the
    whole run (resampled onto the median spacing) and their RMS taken over the window; runs
    sampled at or below 200 Hz get NaN for them.

    Raises
    ------
    ValueError
        Fewer than 2 samples in the run or the window, or an invalid window.
    """
    t_run = chassis.time_s
    dt = chassis.sample_time_s
    keep, tolerance = _window_samples(t_run, dt, window_s, chassis.topic)
    a_wz = _weighted_rms(wk_weighted, t_run, chassis.seat_accel_m_s2, dt, window_s, tolerance)
    a_wrx = _weighted_rms(we_weighted, t_run, chassis.roll_accel_rad_s2, dt, window_s, tolerance)
    a_wry = _weighted_rms(we_weighted, t_run, chassis.pitch_accel_rad_s2, dt, window_s, tolerance)
    t = t_run[keep]
    pitch_rate, roll_rate = rms(chassis.pitch_rate_rad_s[keep]), rms(chassis.roll_rate_rad_s[keep])
    return ChassisKpis(
        label=label,
        duration_s=float(t[-1] - t[0]),
        samples=int(t.size),
        rms_heave_accel_m_s2=rms(chassis.heave_accel_m_s2[keep]),
        rms_pitch_rate_rad_s=pitch_rate,
        rms_pitch_rate_deg_s=math.degrees(pitch_rate),
        rms_roll_rate_rad_s=roll_rate,
        rms_roll_rate_deg_s=math.degrees(roll_rate),
        peak_abs_heave_m=float(np.max(np.abs(chassis.heave_m[keep]))),
        peak_abs_pitch_rad=float(np.max(np.abs(chassis.pitch_rad[keep]))),
        peak_abs_roll_rad=float(np.max(np.abs(chassis.roll_rad[keep]))),
        rms_seat_accel_m_s2=rms(chassis.seat_accel_m_s2[keep]),
        wk_rms_seat_accel_m_s2=a_wz,
        we_rms_roll_accel_rad_s2=a_wrx,
        we_rms_pitch_accel_rad_s2=a_wry,
        seat_vibration_total_m_s2=vibration_total_value((SEAT_VERTICAL_FACTOR, a_wz), (SEAT_ROLL_FACTOR_M_RAD, a_wrx),
                                                        (SEAT_PITCH_FACTOR_M_RAD, a_wry)),
    )
