"""ISO 2631-1 We weighting (rotational): the analog formula, the standard's tables, its discretization."""
from __future__ import annotations

import math

import numpy as np
import pytest
from scipy import signal

from suspension_control.analysis.iso2631 import (SEAT_PITCH_FACTOR_M_RAD, SEAT_ROLL_FACTOR_M_RAD,
                                                 vibration_total_value, we_frequency_response, we_sos, we_weighted,
                                                 wk_frequency_response)


def we_by_hand(f_hz: float) -> complex:
    """We = Hh Hl Ht: band limits 0.4 Hz and 100 Hz (Q = 1/sqrt 2), a-v transition f3 = f4 = 1 Hz,
    Q4 = 0.63, no upward step (ISO 2631-1 Annex A, parameters of ISO 8041), written out term by term."""
    s = 2j * math.pi * f_hz
    w1, w2, w3, w4 = (2 * math.pi * f for f in (0.4, 100.0, 1.0, 1.0))
    hh = s ** 2 / (s ** 2 + w1 / (1 / math.sqrt(2)) * s + w1 ** 2)
    hl = w2 ** 2 / (s ** 2 + w2 / (1 / math.sqrt(2)) * s + w2 ** 2)
    ht = (1 + s / w3) / (1 + s / (0.63 * w4) + s ** 2 / w4 ** 2)
    return hh * hl * ht


@pytest.mark.parametrize("f_hz", [0.1, 0.5, 1.0, 2.0, 4.0, 10.0, 31.5, 80.0])
def test_analytic_response_matches_the_defining_transfer_function(f_hz: float) -> None:
    assert we_frequency_response(f_hz) == pytest.approx(we_by_hand(f_hz), rel=1e-12)


# ISO 2631-1:1997 Table 4, We weighting factors (x 1000) at one-third-octave centres.
WE_TABLE = {0.5: 862, 0.63: 939, 0.8: 941, 1.0: 880, 1.25: 772, 2.0: 512, 4.0: 253, 8.0: 125, 10.0: 100,
            16.0: 62.5, 31.5: 31.6, 80.0: 10.5}


@pytest.mark.parametrize("f_hz, factor", sorted(WE_TABLE.items()))
def test_analytic_response_matches_the_standard_table(f_hz: float, factor: float) -> None:
    assert abs(we_frequency_response(f_hz)) == pytest.approx(factor / 1000.0, rel=0.005)


def test_reference_gains_of_iso_8041() -> None:
    # The value at the reference frequency 100 rad/s (15.915 Hz): We 0.06287, Wk 0.7718.
    f_ref = 100.0 / (2 * math.pi)
    assert abs(we_frequency_response(f_ref)) == pytest.approx(0.06287, abs=5e-6)
    assert abs(wk_frequency_response(f_ref)) == pytest.approx(0.7718, abs=5e-5)


def test_discrete_filter_matches_the_analog_response_at_1_khz() -> None:
    f = np.array([0.5, 1.0, 2.0, 4.0, 10.0, 31.5])
    _, h = signal.sosfreqz(we_sos(1000.0), worN=f, fs=1000.0)
    assert np.abs(h) == pytest.approx(np.abs(we_frequency_response(f)), rel=3e-3)


@pytest.mark.parametrize("f_hz", [1.0, 10.0])
def test_weighted_rms_of_a_sine_is_gain_times_amplitude_over_sqrt2(f_hz: float) -> None:
    fs, amplitude = 1000.0, 3.0  # rad/s^2
    t = np.arange(0.0, 40.0, 1.0 / fs)
    steady = we_weighted(amplitude * np.sin(2 * np.pi * f_hz * t), fs)[t >= 20.0]
    expected = abs(we_frequency_response(f_hz)) * amplitude / math.sqrt(2)
    assert np.sqrt(np.mean(steady ** 2)) == pytest.approx(expected, rel=3e-3)


def test_vibration_total_value_with_the_seat_factors() -> None:
    assert (SEAT_ROLL_FACTOR_M_RAD, SEAT_PITCH_FACTOR_M_RAD) == (0.63, 0.40)  # ISO 2631-1 Table 1, comfort
    assert vibration_total_value((1.0, 0.3), (0.63, 0.4), (0.40, 0.5)) == pytest.approx(
        math.sqrt(0.3 ** 2 + (0.63 * 0.4) ** 2 + (0.40 * 0.5) ** 2), rel=1e-15)


def test_sample_rate_too_low_is_refused() -> None:
    with pytest.raises(ValueError, match="We weighting needs a sample rate above 200 Hz"):
        we_sos(150.0)
