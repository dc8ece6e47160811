"""KPIs of synthetic signals against values computed by hand."""
from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest

from suspension_control.analysis import (compute_kpis, detect_step_time, rms, settling_time, wk_frequency_response,
                                         wk_weighted, wk_weighted_rms)
from suspension_control.analysis.kpis import FLAG_END_STOP, check_window
from suspension_control.analysis.run_data import RunData


def test_rms_of_a_sine_over_whole_periods() -> None:
    t = np.arange(0.0, 2.0, 1e-3)
    assert rms(3.0 * np.sin(2 * np.pi * 5.0 * t)) == pytest.approx(3.0 / math.sqrt(2), rel=1e-9)
    assert math.isnan(rms(np.zeros(0)))


@pytest.mark.parametrize("fraction", [0.02, 0.05])
def test_settling_time_of_an_exponential(fraction: float) -> None:
    dt, t0, tau, amplitude = 1e-3, 1.0, 0.3, -0.04
    t = np.arange(0.0, t0 + 12 * tau, dt)
    y = np.where(t >= t0, amplitude * (1 - np.exp(-(t - t0) / tau)), 0.0)
    expected = tau * math.log(1.0 / fraction)  # |y - A| = |A| e^{-t/tau} = fraction |A|
    assert settling_time(t, y, t0, settling_fraction=fraction, final_window_s=0.01) == pytest.approx(expected, abs=2 * dt)


def test_settling_time_edge_cases() -> None:
    t = np.arange(0.0, 1.0, 1e-3)
    assert settling_time(t, np.zeros_like(t), 0.5) == 0.0                 # never leaves the band
    ringing = np.where(t > 0.5, np.sin(2 * np.pi * 5.0 * (t - 0.5) + np.pi / 2 - 2 * np.pi * 5.0 * 0.499), 0.0)
    assert abs(ringing[-1]) > 0.99                                           # ends on a crest
    assert math.isnan(settling_time(t, ringing, 0.5, final_window_s=0.2))    # still ringing at the end
    ramp = np.where(t > 0.5, t - 0.5, 0.0)
    assert math.isnan(settling_time(t, ramp, float("nan")))
    with pytest.raises(ValueError, match="settling_fraction"):
        settling_time(t, ramp, 0.5, settling_fraction=1.5)


def test_step_time_is_found_in_the_road_height() -> None:
    t = np.arange(0.0, 3.0, 1e-3)
    road = np.where(t >= 1.234, -0.04, 0.0)
    assert detect_step_time(t, road) == pytest.approx(1.234, abs=1e-9)
    assert math.isnan(detect_step_time(t, np.zeros_like(t)))


def _run(n: int = 4000, dt: float = 1e-3) -> RunData:
    t = np.arange(n) * dt
    zeros = np.zeros(n)
    signals = {name: zeros.copy() for name in (
        "deflection_m", "deflection_rate_m_s", "sprung_accel_m_s2", "sprung_height_m", "unsprung_height_m",
        "road_height_m", "tire_force_n", "applied_force_n")}
    signals["travel_min_m"] = np.full(n, -0.09)
    signals["travel_max_m"] = np.full(n, 0.05)
    return RunData(Path("hand.mcap"), "hand", t, np.arange(n), signals, np.ones(n, bool), np.zeros(n, np.int64))


def test_kpis_of_hand_made_signals() -> None:
    run = _run()
    t = run.time_s
    static = 3458.0
    run.signals["sprung_accel_m_s2"] = 2.0 * np.sin(2 * np.pi * 4.0 * t)
    run.signals["tire_force_n"] = static + 300.0 * np.sin(2 * np.pi * 2.0 * t)
    rate = 0.1 * np.cos(2 * np.pi * 1.0 * t)
    run.signals["deflection_rate_m_s"] = rate
    run.signals["applied_force_n"] = -1500.0 * rate                       # a damper: absorbs power
    run.signals["deflection_m"] = np.where((t > 1.0) & (t < 1.05), -0.095, 0.01)  # 50 ms beyond -0.09
    run.flags[(t >= 2.0) & (t < 2.02)] = FLAG_END_STOP                      # 20 ms flagged by the plant
    run.wheel_in_contact[(t >= 3.0) & (t < 3.007)] = False
    kpis = compute_kpis(run, step_time_s=0.0)
    assert kpis.rms_accel_m_s2 == pytest.approx(2.0 / math.sqrt(2), rel=1e-6)
    assert kpis.peak_accel_m_s2 == pytest.approx(2.0, rel=1e-4)
    assert kpis.peak_abs_deflection_m == pytest.approx(0.095)
    assert kpis.end_stop_time_s == pytest.approx(0.049 + 0.020, abs=1.5e-3)
    assert kpis.contact_loss_time_s == pytest.approx(0.007, abs=1e-9)
    # F_static: with the step at 0 no sample comes before it, so the first sample is the static load
    assert kpis.tire_force_std_ratio == pytest.approx(300.0 / math.sqrt(2) / static, rel=1e-3)
    assert kpis.tire_force_peak_ratio == pytest.approx(300.0 / static, rel=1e-3)
    assert kpis.rms_actuator_force_n == pytest.approx(150.0 / math.sqrt(2), rel=1e-6)
    assert kpis.mean_actuator_power_w == pytest.approx(-1500.0 * 0.01 / 2, rel=1e-6)   # -c <v^2>
    assert kpis.mean_abs_actuator_power_w == pytest.approx(1500.0 * 0.01 / 2, rel=1e-6)
    gain_4hz = 1.0  # |Wk(4 Hz)| = 0.967 (ISO table): a_w a little below the RMS
    assert 0.9 * gain_4hz * kpis.rms_accel_m_s2 < kpis.wk_rms_accel_m_s2 < gain_4hz * kpis.rms_accel_m_s2


def test_step_response_kpis() -> None:
    run = _run(n=6000)
    t = run.time_s
    t0, tau, step = 1.0, 0.25, -0.04
    run.signals["road_height_m"] = np.where(t >= t0, step, 0.0)
    # an underdamped chassis response: overshoot known in closed form
    wn, zeta = 2 * np.pi * 1.5, 0.3
    wd = wn * math.sqrt(1 - zeta ** 2)
    s = np.clip(t - t0, 0.0, None)
    response = 1 - np.exp(-zeta * wn * s) * (np.cos(wd * s) + zeta / math.sqrt(1 - zeta ** 2) * np.sin(wd * s))
    run.signals["sprung_height_m"] = np.where(t >= t0, step * response, 0.0)
    kpis = compute_kpis(run)
    assert kpis.step_time_s == pytest.approx(t0)
    overshoot = abs(step) * math.exp(-zeta * math.pi / math.sqrt(1 - zeta ** 2))
    assert kpis.sprung_overshoot_m == pytest.approx(overshoot, rel=1e-3)
    assert kpis.peak_sprung_displacement_m == pytest.approx(abs(step) + overshoot, rel=1e-3)
    # settling: the last crossing of the 5 % band, found on the dense signal directly
    err = np.abs(run.sprung_height_m - step)
    last_out = t[(t >= t0) & (err > 0.05 * abs(step))][-1]
    assert kpis.settling_time_s == pytest.approx(last_out + 1e-3 - t0, abs=1e-9)
    assert 0 < kpis.settling_time_s < 4 / (zeta * wn)
    assert tau  # (kept: documents the time constant of the exponential test above)


def test_final_deflection_is_the_mean_over_the_last_second() -> None:
    run = _run(n=4000)                                   # t = 0 .. 3.999 s
    t = run.time_s
    run.signals["deflection_m"] = -0.01 * t
    kpis = compute_kpis(run)
    last = t >= t[-1] - 1.0                              # 2.999 .. 3.999 s
    assert kpis.final_deflection_m == pytest.approx(-0.01 * np.mean(t[last]), rel=1e-12)
    assert kpis.final_deflection_m == pytest.approx(-0.01 * 3.499, rel=1e-9)
    # over a window: the last second of the window
    assert compute_kpis(run, window_s=(None, 2.0)).final_deflection_m == pytest.approx(-0.01 * 1.5, rel=1e-9)


def test_kpis_over_a_time_window() -> None:
    run = _run(n=10001)                                  # t = 0 .. 10 s
    t = run.time_s
    run.signals["sprung_accel_m_s2"] = np.where(t < 5.0, 2.0, 0.5) * np.sin(2 * np.pi * 4.0 * t)
    z_def = np.zeros_like(t)
    z_def[(t >= 1.0) & (t < 1.01)] = -0.05               # an early peak ...
    z_def[(t >= 7.0) & (t < 7.01)] = 0.02                # ... and a later, smaller one
    run.signals["deflection_m"] = z_def
    run.signals["tire_force_n"] = np.full_like(t, 3458.0)
    whole = compute_kpis(run, step_time_s=0.5)
    assert whole.peak_abs_deflection_m == pytest.approx(0.05)
    late = compute_kpis(run, step_time_s=0.5, window_s=(5.0, None))
    assert late.peak_abs_deflection_m == pytest.approx(0.02)
    assert late.samples == 5001 and late.duration_s == pytest.approx(5.0) and late.step_time_s == 0.5
    assert late.rms_accel_m_s2 == pytest.approx(0.5 / math.sqrt(2), rel=1e-3)
    early = compute_kpis(run, step_time_s=0.5, window_s=(0.0, 4.5))
    assert early.samples == 4501 and early.rms_accel_m_s2 == pytest.approx(2.0 / math.sqrt(2), rel=1e-3)
    # (None, None) and no window are the same
    assert compute_kpis(run, step_time_s=0.5, window_s=(None, None)) == whole


def test_windowed_a_w_is_weighted_over_the_whole_run() -> None:
    """A steady 4 Hz sine: a_w over [5, 8] s is |Wk(4 Hz)| A / sqrt 2 (the filter is in steady
    state there); weighting only the window's samples would count the filter's start-up."""
    run = _run(n=10001)
    t = run.time_s
    amplitude = 2.0
    run.signals["sprung_accel_m_s2"] = amplitude * np.sin(2 * np.pi * 4.0 * t)
    kpis = compute_kpis(run, window_s=(5.0, 8.0))
    expected = abs(wk_frequency_response(4.0)) * amplitude / math.sqrt(2)
    assert kpis.wk_rms_accel_m_s2 == pytest.approx(expected, rel=2e-3)
    window = (t >= 5.0) & (t <= 8.0)
    weighted = wk_weighted(run.sprung_accel_m_s2, 1000.0)
    assert kpis.wk_rms_accel_m_s2 == pytest.approx(rms(weighted[window]), rel=1e-12)
    window_only = wk_weighted_rms(run.sprung_accel_m_s2[window], 1000.0)
    assert abs(window_only - expected) > 5 * abs(kpis.wk_rms_accel_m_s2 - expected)


def test_window_errors() -> None:
    run = _run(n=2000)
    with pytest.raises(ValueError, match="holds 0 samples"):
        compute_kpis(run, window_s=(5.0, None))
    with pytest.raises(ValueError, match="after its end"):
        compute_kpis(run, window_s=(1.5, 1.0))
    with pytest.raises(ValueError, match="finite"):
        compute_kpis(run, window_s=(float("nan"), 1.0))
    assert check_window(None) == (None, None) and check_window((1.0, None)) == (1.0, None)


def test_rms_deflection_of_a_sine_and_over_a_window() -> None:
    # z_def = A sin(2 pi f t) over whole periods: RMS A / sqrt(2); over a window of constant z_def: |z_def|.
    run = _run(n=4000)
    t = run.time_s
    run.signals["deflection_m"] = np.where(t < 3.0, 0.02 * np.sin(2 * np.pi * 2.0 * t), -0.01)
    assert compute_kpis(run, window_s=(None, 2.9995)).rms_deflection_m == pytest.approx(0.02 / math.sqrt(2), rel=1e-9)
    assert compute_kpis(run, window_s=(3.0, None)).rms_deflection_m == pytest.approx(0.01, rel=1e-12)
