"""ISO 2631-1 Wk weighting: analytic formula, its discretization, the weighted RMS."""
from __future__ import annotations

import math

import numpy as np
import pytest
from scipy import signal

from suspension_control.analysis.iso2631 import (F1_HZ, F2_HZ, F3_HZ, F4_HZ, F5_HZ, F6_HZ, Q4, Q5, Q6,
                                                 wk_frequency_response, wk_sos, wk_weighted, wk_weighted_rms)


def wk_by_hand(f_hz: float) -> complex:
    """docs/method.md Section 9, written out term by term."""
    s = 2j * math.pi * f_hz
    w1, w2, w3, w4, w5, w6 = (2 * math.pi * f for f in (F1_HZ, F2_HZ, F3_HZ, F4_HZ, F5_HZ, F6_HZ))
    hh = s ** 2 / (s ** 2 + math.sqrt(2) * w1 * s + w1 ** 2)
    hl = w2 ** 2 / (s ** 2 + math.sqrt(2) * w2 * s + w2 ** 2)
    ht = (1 + s / w3) / (1 + s / (Q4 * w4) + s ** 2 / w4 ** 2)
    hs = (1 + s / (Q5 * w5) + s ** 2 / w5 ** 2) / (1 + s / (Q6 * w6) + s ** 2 / w6 ** 2) * (w5 / w6) ** 2
    return hh * hl * ht * hs


@pytest.mark.parametrize("f_hz", [0.1, 0.5, 1.0, 2.0, 4.0, 8.0, 12.5, 16.0, 31.5, 80.0])
def test_analytic_response_matches_the_formula(f_hz: float) -> None:
    assert wk_frequency_response(f_hz) == pytest.approx(wk_by_hand(f_hz), rel=1e-12)


# ISO 2631-1:1997 Table 3, Wk weighting factors (x 1000) at one-third-octave centres.
ISO_TABLE = {0.5: 418, 1.0: 482, 2.0: 531, 4.0: 967, 5.0: 1039, 8.0: 1036, 16.0: 768, 31.5: 405, 63.0: 186}


@pytest.mark.parametrize("f_hz, factor", sorted(ISO_TABLE.items()))
def test_analytic_response_matches_the_standard_table(f_hz: float, factor: int) -> None:
    assert abs(wk_frequency_response(f_hz)) == pytest.approx(factor / 1000.0, rel=0.01)


def test_discrete_filter_matches_the_analog_response_at_1_khz() -> None:
    f = np.array([0.5, 1.0, 2.0, 4.0, 8.0, 16.0, 31.5])
    _, h = signal.sosfreqz(wk_sos(1000.0), worN=f, fs=1000.0)
    assert np.abs(h) == pytest.approx(np.abs(wk_frequency_response(f)), rel=3e-3)
    # the 100 Hz corner is prewarped: still within 4 % there at 1 kHz
    _, h100 = signal.sosfreqz(wk_sos(1000.0), worN=[100.0], fs=1000.0)
    assert abs(h100[0]) == pytest.approx(abs(wk_frequency_response(100.0)), rel=0.04)


@pytest.mark.parametrize("f_hz", [1.0, 4.0, 10.0])
def test_weighted_rms_of_a_sine_is_gain_times_amplitude_over_sqrt2(f_hz: float) -> None:
    fs, amplitude = 1000.0, 2.0
    t = np.arange(0.0, 40.0, 1.0 / fs)
    weighted = wk_weighted(amplitude * np.sin(2 * np.pi * f_hz * t), fs)
    steady = weighted[t >= 20.0]  # the 0.4 Hz high pass has settled
    expected = abs(wk_frequency_response(f_hz)) * amplitude / math.sqrt(2)
    assert np.sqrt(np.mean(steady ** 2)) == pytest.approx(expected, rel=3e-3)
    assert wk_weighted_rms(np.zeros(100), fs) == 0.0


def test_sample_rate_too_low_is_refused() -> None:
    with pytest.raises(ValueError, match="above 200 Hz"):
        wk_sos(200.0)
