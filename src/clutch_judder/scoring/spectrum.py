"""The judder band's spectrum and band-pass: the amplitude spectrum of a detrended window
(``band_spectrum``, for the report's plot) and the zero-phase Butterworth band-pass of a whole
record with its half peak-to-peak over the take-up window (``band_peak_amplitude``, the
amplitude "a driver feels"). Frequencies in Hz, amplitudes in the signal's unit.
"""

from __future__ import annotations

import functools
import math
from dataclasses import dataclass

import numpy as np

from clutch_judder.scoring.scan import check_window, trend_basis


@dataclass(frozen=True)
class BandSpectrum:
    """Amplitude spectrum of a detrended, Hann-windowed window (for plots, not for scoring).

    Attributes:
        frequency_hz: frequencies from 0 to min(Nyquist, 2 x band top) [Hz].
        amplitude: amplitude spectrum, scaled so a steady sine of amplitude A peaks near A.
        peak_frequency_hz, peak_amplitude: the largest in-band value (NaN if none).
    """

    frequency_hz: np.ndarray
    amplitude: np.ndarray
    peak_frequency_hz: float
    peak_amplitude: float



def band_spectrum(time_s, signal, band_hz=(5.0, 20.0), lockup_time_s=None,
                  resolution_hz: float = 0.05, trend_degree: int | None = None) -> BandSpectrum:
    """Amplitude spectrum of the detrended, Hann-windowed window, zero-padded to
    ``resolution_hz`` [Hz] bin spacing (interpolated display, not true resolution, ~1/T).

    Detrending uses the fit's trend (polynomial + lock-up hinge). Non-uniform samples are
    linearly resampled to the median step. For the report's plot; the score is the fit.
    """
    t = np.asarray(time_s, dtype=float)
    y = np.asarray(signal, dtype=float)
    problem = check_window(t, y, band_hz)
    if problem:
        empty = np.array([])
        return BandSpectrum(empty, empty, math.nan, math.nan)
    keep, trend = trend_basis(t, lockup_time_s, trend_degree, band_hz[0])
    t, y = t[keep], y[keep]
    coef, *_ = np.linalg.lstsq(trend, y, rcond=None)
    detrended = y - trend @ coef
    dt_s = float(np.median(np.diff(t)))
    uniform_t = np.arange(t[0], t[-1] + 0.5 * dt_s, dt_s)
    x = np.interp(uniform_t, t, detrended) * np.hanning(uniform_t.size)
    n_fft = max(uniform_t.size, int(2 ** math.ceil(math.log2(1.0 / (dt_s * resolution_hz)))))
    freqs_hz = np.fft.rfftfreq(n_fft, dt_s)
    amplitude = 2.0 * np.abs(np.fft.rfft(x, n_fft)) / np.sum(np.hanning(uniform_t.size))
    shown = freqs_hz <= 2.0 * band_hz[1]
    freqs_hz, amplitude = freqs_hz[shown], amplitude[shown]
    in_band = (freqs_hz >= band_hz[0]) & (freqs_hz <= band_hz[1])
    if not np.any(in_band):
        return BandSpectrum(freqs_hz, amplitude, math.nan, math.nan)
    i_peak = np.flatnonzero(in_band)[int(np.argmax(amplitude[in_band]))]
    return BandSpectrum(freqs_hz, amplitude, float(freqs_hz[i_peak]), float(amplitude[i_peak]))



BAND_PASS_ORDER = 4   # Butterworth order of each band edge (24 dB/octave outside the band)


def band_peak_amplitude(time_s, signal, window, band_hz=(5.0, 20.0),
                        order: int = BAND_PASS_ORDER) -> float:
    """Half peak-to-peak of ``signal`` band-passed to ``band_hz`` over the take-up window.

    The amplitude "a driver feels" in the judder band, the second way of measuring it beside
    the fit's envelope mean: the whole record is filtered forward and backward (zero phase,
    so the peaks are not shifted in time) with a Butterworth band-pass of ``order`` per edge,
    and ``(max - min) / 2`` is taken over ``window`` = (start_s, end_s, locked) from
    ``takeup_window``. Filtering the whole record keeps the filter's start-up transient away
    from the take-up. Units are those of ``signal`` (m/s^2 for the vehicle acceleration);
    NaN when the window is empty or the sampling cannot resolve the band.
    """
    passed = band_passed(time_s, signal, window, band_hz, order)
    if passed is None:
        return math.nan
    filtered = passed[0][passed[1]]
    return float(0.5 * (filtered.max() - filtered.min()))


def band_passed(time_s, signal, window, band_hz=(5.0, 20.0), order: int = BAND_PASS_ORDER):
    """(the whole record band-passed, zero phase; the mask of ``window``'s samples), or None
    when the window is empty or the sampling cannot resolve the band
    (``band_peak_amplitude``)."""
    start_s, end_s = window[0], window[1]
    t = np.asarray(time_s, dtype=float)
    x = np.asarray(signal, dtype=float)
    if not (np.isfinite(start_s) and np.isfinite(end_s)) or t.size < 16:
        return None
    rate_hz = 1.0 / float(np.median(np.diff(t)))
    if not band_hz[1] < 0.5 * rate_hz:
        return None
    sos, zi = _band_pass_design(order, float(band_hz[0]), float(band_hz[1]), rate_hz)
    inside = (t >= start_s) & (t <= end_s)
    if inside.sum() < 2 or x.size <= 3 * (2 * sos.shape[0] + 1):
        return None
    return _sosfiltfilt(sos, zi, x), inside


@functools.lru_cache(maxsize=16)
def _band_pass_design(order: int, low_hz: float, high_hz: float, rate_hz: float):
    """The Butterworth band-pass of ``band_passed`` as second-order sections and its
    step-response initial state ``sosfilt_zi``, designed once per (order, band [Hz], sample
    rate [Hz]): a campaign's runs share one output rate, and the design (~2 ms) and the
    initial state (~0.4 ms) cost more than the filtering. Not to be written to."""
    from scipy.signal import butter, sosfilt_zi

    sos = butter(order, (low_hz, high_hz), btype="bandpass", fs=rate_hz, output="sos")
    return sos, sosfilt_zi(sos)


def _sosfiltfilt(sos: np.ndarray, zi: np.ndarray, x: np.ndarray) -> np.ndarray:
    """``scipy.signal.sosfiltfilt(sos, x)`` of a 1-D record (odd extension by 3 x the taps,
    forward then backward from the ends' steady states) with ``zi = sosfilt_zi(sos)`` given:
    scipy's operations in scipy's order, the same bits (tests/unit/test_scoring.py)."""
    from scipy.signal import sosfilt

    n_taps = 2 * sos.shape[0] + 1 - min(int((sos[:, 2] == 0).sum()), int((sos[:, 5] == 0).sum()))
    edge = 3 * n_taps
    ext = np.concatenate((2 * x[0:1] - x[edge:0:-1], x, 2 * x[-1:] - x[-2:-(edge + 2):-1]))
    y, _ = sosfilt(sos, ext, zi=zi * ext[0:1])
    y, _ = sosfilt(sos, y[::-1], zi=zi * y[-1:])
    return y[::-1][edge:-edge]

