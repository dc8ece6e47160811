"""ISO 2631-1 frequency weightings: Wk (vertical, seated) and We (rotational), and the
axis multiplying factors for comfort at the seat.

``Wk = Hh Hl Ht Hs`` (docs/method.md Section 9), with w_i = 2 pi f_i::

    Hh = s^2 / (s^2 + sqrt(2) w1 s + w1^2)                       high pass, f1 = 0.4 Hz
    Hl = w2^2 / (s^2 + sqrt(2) w2 s + w2^2)                      low pass,  f2 = 100 Hz
    Ht = (1 + s/w3) / (1 + s/(Q4 w4) + s^2/w4^2)                 f3 = f4 = 12.5 Hz, Q4 = 0.63
    Hs = (1 + s/(Q5 w5) + s^2/w5^2) / (1 + s/(Q6 w6) + s^2/w6^2) (w5/w6)^2
                                                                 f5 = 2.37 Hz, Q5 = 0.91, f6 = 3.35 Hz, Q6 = 0.91

``We = Hh Hl Ht`` (ISO 2631-1 Annex A; the parameters are those of ISO 8041): the same band
limits, the transition with ``f3 = f4 = 1 Hz``, ``Q4 = 0.63``, and no upward step. It weights
angular accelerations [rad/s^2] (roll r_x, pitch r_y, yaw r_z); for comfort at the seat ISO
2631-1 (8.2.2, Table 1) multiplies them by ``k = 0.63 m/rad`` (r_x) and ``0.40 m/rad`` (r_y),
which makes them comparable with the translational a_w [m/s^2].

The discrete filter is the bilinear transform of each second-order section, prewarped
at that section's own characteristic frequency, so each corner (in particular the
100 Hz low pass, close to Nyquist at 1 kHz) lands where the analog one is. Plain numpy/scipy.
"""
from __future__ import annotations

import math

import numpy as np

F1_HZ, F2_HZ, F3_HZ, F4_HZ, F5_HZ, F6_HZ = 0.4, 100.0, 12.5, 12.5, 2.37, 3.35
Q4, Q5, Q6 = 0.63, 0.91, 0.91
#: We (rotational): the a-v transition's frequencies [Hz] and quality factor; band limits F1_HZ, F2_HZ.
WE_F3_HZ, WE_F4_HZ, WE_Q4 = 1.0, 1.0, 0.63
#: ISO 2631-1 Table 1 (comfort, seated, supporting seat surface): multiplying factors of the
#: We-weighted roll (r_x) and pitch (r_y) accelerations [m/rad], and of the Wk-weighted vertical one.
SEAT_ROLL_FACTOR_M_RAD = 0.63
SEAT_PITCH_FACTOR_M_RAD = 0.40
SEAT_VERTICAL_FACTOR = 1.0

#: An analog second-order section ``(b, a, prewarp_rad_s)``, polynomials in s (highest power first).
Section = tuple[np.ndarray, np.ndarray, float]


def _band_limits() -> list[Section]:
    # High pass at f1 and low pass at f2, both Butterworth (Q = 1/sqrt(2)): the same in every weighting.
    w1, w2 = 2.0 * math.pi * F1_HZ, 2.0 * math.pi * F2_HZ
    sqrt2 = math.sqrt(2.0)
    high_pass = (np.array([1.0, 0.0, 0.0]), np.array([1.0, sqrt2 * w1, w1 ** 2]), w1)
    low_pass = (np.array([0.0, 0.0, w2 ** 2]), np.array([1.0, sqrt2 * w2, w2 ** 2]), w2)
    return [high_pass, low_pass]


def _transition(f3_hz: float, f4_hz: float, q4: float) -> Section:
    # Acceleration-velocity transition (1 + s/w3) / (1 + s/(Q4 w4) + s^2/w4^2).
    w3, w4 = 2.0 * math.pi * f3_hz, 2.0 * math.pi * f4_hz
    return (np.array([0.0, 1.0 / w3, 1.0]), np.array([1.0 / w4 ** 2, 1.0 / (q4 * w4), 1.0]), w4)


def wk_analog_sections() -> list[Section]:
    """The four analog sections of Wk as ``(b, a, prewarp_rad_s)``, polynomials in s (highest power first)."""
    w5, w6 = 2.0 * math.pi * F5_HZ, 2.0 * math.pi * F6_HZ
    gain = (w5 / w6) ** 2
    step = (gain * np.array([1.0 / w5 ** 2, 1.0 / (Q5 * w5), 1.0]),
            np.array([1.0 / w6 ** 2, 1.0 / (Q6 * w6), 1.0]), math.sqrt(w5 * w6))
    return [*_band_limits(), _transition(F3_HZ, F4_HZ, Q4), step]


def we_analog_sections() -> list[Section]:
    """The three analog sections of We (band limits and a-v transition), as :func:`wk_analog_sections`."""
    return [*_band_limits(), _transition(WE_F3_HZ, WE_F4_HZ, WE_Q4)]


def _frequency_response(sections: list[Section], frequency_hz: np.ndarray | float) -> np.ndarray:
    s = 2j * math.pi * np.asarray(frequency_hz, dtype=float)
    response = np.ones_like(s)
    for b, a, _ in sections:
        response = response * np.polyval(b, s) / np.polyval(a, s)
    return response


def wk_frequency_response(frequency_hz: np.ndarray | float) -> np.ndarray:
    """Analytic complex gain of Wk at ``frequency_hz``."""
    return _frequency_response(wk_analog_sections(), frequency_hz)


def we_frequency_response(frequency_hz: np.ndarray | float) -> np.ndarray:
    """Analytic complex gain of We at ``frequency_hz``."""
    return _frequency_response(we_analog_sections(), frequency_hz)


def _bilinear_section(b: np.ndarray, a: np.ndarray, prewarp_rad_s: float, fs_hz: float) -> np.ndarray:
    # s = c (1 - z^-1) / (1 + z^-1), c chosen so the analog and digital responses agree at prewarp.
    c = prewarp_rad_s / math.tan(prewarp_rad_s / (2.0 * fs_hz))
    minus = np.array([1.0, -1.0])
    plus = np.array([1.0, 1.0])
    basis = [np.polymul(plus, plus), np.polymul(minus, plus) * c, np.polymul(minus, minus) * c * c]
    # b = [b2, b1, b0] for b2 s^2 + b1 s + b0
    num = b[2] * basis[0] + b[1] * basis[1] + b[0] * basis[2]
    den = a[2] * basis[0] + a[1] * basis[1] + a[0] * basis[2]
    return np.concatenate([num / den[0], den / den[0]])


def _sos(name: str, sections: list[Section], fs_hz: float) -> np.ndarray:
    if not fs_hz > 2.0 * F2_HZ:
        raise ValueError(f"{name} weighting needs a sample rate above {2 * F2_HZ:g} Hz, got {fs_hz:g} Hz")
    return np.vstack([_bilinear_section(b, a, w, fs_hz) for b, a, w in sections])


def wk_sos(fs_hz: float) -> np.ndarray:
    """Second-order sections (scipy ``sos`` layout) of the discrete Wk filter at ``fs_hz``.

    Raises
    ------
    ValueError
        When ``fs_hz`` is not above 2 x 100 Hz (the low-pass corner must lie below Nyquist).
    """
    return _sos("Wk", wk_analog_sections(), fs_hz)


def we_sos(fs_hz: float) -> np.ndarray:
    """Second-order sections of the discrete We filter at ``fs_hz`` (raises as :func:`wk_sos`)."""
    return _sos("We", we_analog_sections(), fs_hz)


def wk_weighted(acceleration_m_s2: np.ndarray, fs_hz: float) -> np.ndarray:
    """The Wk-weighted acceleration (same length; the filter starts at rest)."""
    from scipy import signal  # about 0.7 s to import: only when filtering

    return signal.sosfilt(wk_sos(fs_hz), np.asarray(acceleration_m_s2, dtype=float))


def wk_weighted_rms(acceleration_m_s2: np.ndarray, fs_hz: float) -> float:
    """a_w: the RMS of the Wk-weighted acceleration [m/s^2]."""
    weighted = wk_weighted(acceleration_m_s2, fs_hz)
    return float(np.sqrt(np.mean(weighted ** 2))) if weighted.size else float("nan")



def we_weighted(angular_acceleration_rad_s2: np.ndarray, fs_hz: float) -> np.ndarray:
    """The We-weighted angular acceleration [rad/s^2] (same length; the filter starts at rest)."""
    from scipy import signal

    return signal.sosfilt(we_sos(fs_hz), np.asarray(angular_acceleration_rad_s2, dtype=float))


def vibration_total_value(*weighted_rms: tuple[float, float]) -> float:
    """ISO 2631-1 (8.2.3) vibration total value ``sqrt(sum (k_i a_wi)^2)`` of ``(k_i, a_wi)`` pairs."""
    return float(math.sqrt(sum((k * a) ** 2 for k, a in weighted_rms)))
