"""Unit tests of the take-up scorer: known sines on engagement ramps, ramps and lock-up corners
with no oscillation, growth versus decay, the slip window, spectra and verdicts."""

from __future__ import annotations

import math

import numpy as np
import pytest

from clutch_judder.scoring import spectrum

from clutch_judder.scoring.fit import contact_transient_amplitude, fit_oscillation, score_signals
from clutch_judder.scoring.scan import auto_trend_degree
from clutch_judder.scoring.spectrum import band_spectrum
from clutch_judder.scoring.verdict import verdict
from clutch_judder.scoring.window import takeup_window
from clutch_judder.settings import Thresholds

RATE_HZ = 1000.0
BAND_HZ = (5.0, 20.0)


def _time(duration_s: float, t0_s: float = 0.0) -> np.ndarray:
    return t0_s + np.arange(round(duration_s * RATE_HZ) + 1) / RATE_HZ


def _engagement_ramp(t: np.ndarray, rise_m_s2: float = 2.0) -> np.ndarray:
    """A convex-then-flattening rise of ``rise_m_s2`` over the window: not a polynomial."""
    x = (t - t[0]) / (t[-1] - t[0])
    return rise_m_s2 * (1.0 - np.exp(-2.0 * x)) / (1.0 - math.exp(-2.0)) + 0.3 * x**2


@pytest.mark.parametrize("frequency_hz", [5.0, 7.0, 12.0, 20.0])
@pytest.mark.parametrize("n_cycles", [4, 10, 20])
def test_known_sine_on_a_ramp_is_recovered(frequency_hz, n_cycles):
    rng = np.random.default_rng(1234)
    amplitude = 0.2
    t = _time(n_cycles / frequency_hz, t0_s=1.3)
    y = (_engagement_ramp(t) + amplitude * np.sin(2 * np.pi * frequency_hz * t + 0.7)
         + rng.normal(0.0, 0.01, t.size))
    # 4 cycles of 20 Hz (0.2 s) is shorter than 1.5 cycles of 5 Hz: score it in a band whose
    # low edge such a window can resolve (the 5-20 Hz band refuses it, tested below).
    band_hz = BAND_HZ if t[-1] - t[0] >= 1.5 / BAND_HZ[0] else (10.0, 25.0)
    fit = fit_oscillation(t, y, band_hz)
    assert fit.ok, fit.reason
    assert fit.amplitude == pytest.approx(amplitude, rel=0.02)
    assert abs(fit.frequency_hz - frequency_hz) < 0.1
    assert abs(fit.growth_rate_1_s) < 0.5
    assert fit.amplitude_rms == pytest.approx(fit.amplitude / math.sqrt(2.0))
    assert fit.n_cycles == pytest.approx(n_cycles, rel=0.02)


def test_phase_is_referred_to_the_callers_time_axis():
    t = _time(1.0, t0_s=2.0)
    y = _engagement_ramp(t) + 0.1 * np.sin(2 * np.pi * 7.0 * t + 1.1)
    fit = fit_oscillation(t, y)
    assert math.remainder(fit.phase_rad - 1.1, 2 * math.pi) == pytest.approx(0.0, abs=0.01)


@pytest.mark.parametrize("samples_after_corner", [0, 2])
def test_ramp_ending_in_lockup_corner_has_no_judder(samples_after_corner):
    rng = np.random.default_rng(7)
    lockup_s = 0.8
    t = _time(lockup_s + samples_after_corner / RATE_HZ)
    y = np.where(t <= lockup_s, 2.0 * t / lockup_s, 2.0) + rng.normal(0.0, 0.002, t.size)
    fit = fit_oscillation(t, y, BAND_HZ, lockup_time_s=lockup_s)
    assert fit.ok, fit.reason
    assert fit.amplitude < 0.005


def test_step_corner_inside_the_window_scores_low():
    rng = np.random.default_rng(11)
    t = _time(0.8)
    lockup_s = 0.76
    ramp = 2.0 * t / lockup_s
    y = np.where(t <= lockup_s, ramp, 1.5) + rng.normal(0.0, 0.002, t.size)
    hinged = fit_oscillation(t, y, BAND_HZ, lockup_time_s=lockup_s)
    assert hinged.ok, hinged.reason
    assert hinged.amplitude < 0.005
    # The hinge is what makes it low: without the lock-up time the corner leaks into the fit.
    assert fit_oscillation(t, y, BAND_HZ).amplitude > 0.005


def test_signal_that_is_its_trend_has_zero_amplitude():
    t = _time(0.6)
    fit = fit_oscillation(t, 1.0 + 2.0 * t - 0.5 * t**2)
    assert fit.ok
    assert fit.amplitude == 0.0


@pytest.mark.parametrize("sigma_1_s", [3.0, -3.0])
def test_growing_and_decaying_oscillations_are_told_apart(sigma_1_s):
    rng = np.random.default_rng(5)
    t = _time(1.0)
    t_mid = 0.5
    y = (_engagement_ramp(t)
         + 0.1 * np.exp(sigma_1_s * (t - t_mid)) * np.sin(2 * np.pi * 7.0 * t + 0.2)
         + rng.normal(0.0, 0.005, t.size))
    fit = fit_oscillation(t, y)
    assert fit.ok, fit.reason
    assert math.copysign(1.0, fit.growth_rate_1_s) == math.copysign(1.0, sigma_1_s)
    assert fit.growth_rate_1_s == pytest.approx(sigma_1_s, rel=0.10)
    assert fit.amplitude == pytest.approx(0.1, rel=0.03)
    assert fit.amplitude_start == pytest.approx(0.1 * math.exp(-sigma_1_s * t_mid), rel=0.05)
    assert fit.amplitude_end == pytest.approx(0.1 * math.exp(sigma_1_s * t_mid), rel=0.05)


def test_contact_transient_is_measured_beside_late_growth():
    """A large decaying contact transient plus a small self-excited growth: the single-exponential
    fit sees the growth; the contact-transient amplitude still reports the large start."""
    rng = np.random.default_rng(17)
    t = _time(1.0)
    f_hz = 7.0
    transient = 0.3 * np.exp(-8.0 * t)
    growth = 0.01 * np.exp(4.0 * t)
    y = (_engagement_ramp(t) + (transient + growth) * np.sin(2 * np.pi * f_hz * t)
         + rng.normal(0.0, 0.005, t.size))
    fit = fit_oscillation(t, y)
    start = contact_transient_amplitude(t, y, fit)
    first_period = t <= 1.0 / f_hz
    true_mean_envelope = float(np.mean((transient + growth)[first_period]))
    assert start == pytest.approx(true_mean_envelope, rel=0.10)
    assert fit.growth_rate_1_s > 0.0
    assert start > 2.0 * fit.amplitude_start


@pytest.mark.parametrize("sigma_1_s", [4.0, -4.0])
def test_contact_transient_matches_a_single_exponential(sigma_1_s):
    t = _time(0.6)
    envelope = 0.1 * np.exp(sigma_1_s * t)
    y = _engagement_ramp(t) + envelope * np.sin(2 * np.pi * 9.0 * t + 2.0)
    fit = fit_oscillation(t, y)
    expected = float(np.mean(envelope[t <= 1.0 / 9.0]))
    assert contact_transient_amplitude(t, y, fit) == pytest.approx(expected, rel=0.03)


def test_contact_transient_is_nan_for_a_failed_fit():
    t = _time(0.1)
    fit = fit_oscillation(t, np.sin(t))
    assert math.isnan(contact_transient_amplitude(t, np.sin(t), fit))


def _torque_and_stuck():
    t = _time(3.0)
    torque = np.where(t > 1.0, 200.0 * (t - 1.0), 0.0)
    stuck = np.zeros(t.size)
    stuck[(t >= 1.30) & (t < 1.31)] = 1.0   # a 10 ms stick inside stick-slip: not a lock-up
    stuck[t >= 1.80] = 1.0
    return t, torque, stuck


def test_takeup_window_from_torque_and_stuck_history():
    t, torque, stuck = _torque_and_stuck()
    start_s, end_s, locked = takeup_window(t, torque, stuck, torque_threshold_nm=1.0)
    assert start_s == pytest.approx(1.0 + 1.0 / 200.0, abs=1.5 / RATE_HZ)
    assert end_s == pytest.approx(1.80, abs=0.5 / RATE_HZ)
    assert locked


def test_takeup_window_without_lockup_ends_at_the_last_sample():
    t, torque, stuck = _torque_and_stuck()
    stuck[t >= 1.80] = 0.0
    start_s, end_s, locked = takeup_window(t, torque, stuck)
    assert end_s == t[-1]
    assert not locked
    assert start_s < 1.01


def test_takeup_window_without_torque_is_nan():
    t = _time(1.0)
    start_s, end_s, locked = takeup_window(t, np.zeros(t.size), np.zeros(t.size))
    assert math.isnan(start_s) and math.isnan(end_s) and not locked


def test_takeup_window_rejects_mismatched_arrays():
    with pytest.raises(ValueError):
        takeup_window(np.arange(3.0), np.arange(4.0), np.zeros(3))


@pytest.mark.parametrize("time_s, signal, needle", [
    (_time(0.2), np.sin(40 * _time(0.2)), "cycles"),
    (np.linspace(0.0, 1.0, 10), np.zeros(10), "samples"),
    (np.linspace(0.0, 1.0, 40), np.zeros(40), "sample rate"),
    (_time(1.0), np.full(_time(1.0).size, np.nan), "non-finite"),
])
def test_unfittable_windows_give_nan_and_a_reason(time_s, signal, needle):
    fit = fit_oscillation(time_s, signal, BAND_HZ)
    assert not fit.ok
    assert needle in fit.reason
    assert math.isnan(fit.amplitude) and math.isnan(fit.frequency_hz)


def test_band_spectrum_peaks_at_the_sine():
    t = _time(2.0)
    y = _engagement_ramp(t) + 0.2 * np.sin(2 * np.pi * 7.0 * t)
    spectrum = band_spectrum(t, y, BAND_HZ)
    assert abs(spectrum.peak_frequency_hz - 7.0) < 0.1
    assert spectrum.peak_amplitude == pytest.approx(0.2, rel=0.05)
    assert spectrum.frequency_hz.shape == spectrum.amplitude.shape
    assert spectrum.frequency_hz[-1] <= 2 * BAND_HZ[1]


def test_score_signals_on_a_synthetic_takeup():
    rng = np.random.default_rng(3)
    t, torque, stuck = _torque_and_stuck()
    window = takeup_window(t, torque, stuck)
    slip = (t >= window[0]) & (t <= window[1])
    judder = 0.15 * np.sin(2 * np.pi * 7.0 * t)
    accel = np.where(slip, 2.0 * (t - 1.0) + judder, 1.6) + rng.normal(0.0, 0.005, t.size)
    gearbox = np.where(slip, 800.0 * (t - 1.0) + 20.0 * np.cos(2 * np.pi * 7.0 * t), 640.0)
    scores = score_signals(t, accel, gearbox, window, BAND_HZ)
    assert set(scores) == {"dominant_frequency_hz", "amplitude_m_s2", "amplitude_end_m_s2",
                           "growth_rate_1_s",
                           "transient_amplitude_m_s2", "gearbox_frequency_hz",
                           "gearbox_amplitude_rpm", "n_cycles", "fit_ok"}
    assert scores["fit_ok"] is True
    assert scores["dominant_frequency_hz"] == pytest.approx(7.0, abs=0.1)
    assert scores["amplitude_m_s2"] == pytest.approx(0.15, rel=0.02)
    assert scores["transient_amplitude_m_s2"] == pytest.approx(0.15, rel=0.1)
    assert scores["gearbox_amplitude_rpm"] == pytest.approx(20.0, rel=0.02)
    assert scores["n_cycles"] == pytest.approx(0.8 * 7.0, rel=0.02)


def test_headline_amplitude_is_the_window_mean_of_a_growing_envelope():
    # A 7 Hz oscillation growing at 4 /s over 1 s on an engagement ramp: the headline is the
    # mean of A(t) over the window, A_mid sinh(x)/x with x = sigma T / 2 (here 1.3605 A_mid);
    # the end amplitude is A_mid e^x.
    t = _time(1.0)
    a_mid, sigma = 0.05, 4.0
    u = t - 0.5
    accel = 2.0 * t + a_mid * np.exp(sigma * u) * np.sin(2 * np.pi * 7.0 * t)
    scores = score_signals(t, accel, 100.0 * t, (t[0], t[-1], False), BAND_HZ)
    assert scores["growth_rate_1_s"] == pytest.approx(sigma, rel=0.05)
    assert scores["amplitude_m_s2"] == pytest.approx(a_mid * np.sinh(2.0) / 2.0, rel=0.03)
    assert scores["amplitude_end_m_s2"] == pytest.approx(a_mid * np.exp(2.0), rel=0.05)


def test_score_signals_without_a_window_is_nan():
    t = _time(1.0)
    scores = score_signals(t, np.zeros(t.size), np.zeros(t.size), (math.nan, math.nan, False),
                           BAND_HZ)
    assert scores["fit_ok"] is False
    assert math.isnan(scores["amplitude_m_s2"])
    assert math.isnan(scores["transient_amplitude_m_s2"])


@pytest.mark.parametrize("amplitude, damping, expected", [
    (0.1, 0.02, "pass"),
    (0.3, 0.0, "pass"),       # limits are inclusive
    (0.31, 0.02, "fail"),
    (0.1, -0.01, "fail"),
    (math.nan, 0.02, "fail"),
    (0.1, math.nan, "fail"),
])
def test_verdict(amplitude, damping, expected):
    limits = Thresholds(max_amplitude_m_s2=0.3, min_damping_ratio=0.0)
    scores = {"amplitude_m_s2": amplitude, "damping_ratio": damping,
              "peak_amplitude_m_s2": math.nan}       # not judged: no max_peak_amplitude_m_s2
    assert verdict(scores, limits) == expected


@pytest.mark.parametrize("peak, expected", [(0.15, "pass"), (0.151, "fail"),
                                            (math.nan, "fail")])
def test_verdict_judges_the_peak_amplitude_when_its_limit_is_set(peak, expected):
    scores = {"amplitude_m_s2": 0.1, "damping_ratio": 0.02, "peak_amplitude_m_s2": peak}
    assert verdict(scores, Thresholds(max_peak_amplitude_m_s2=0.15)) == expected
    assert verdict(scores, Thresholds()) == "pass"


@pytest.mark.parametrize("duration_s, degree", [(0.3, 3), (0.4, 3), (0.5, 4), (1.0, 8),
                                                  (4.0, 8)])
def test_trend_degree_grows_with_the_window(duration_s, degree):
    assert auto_trend_degree(duration_s, 5.0) == degree


# --------------------------------------------------------------------------- band-passed peak

def test_band_peak_amplitude_recovers_a_sine_on_a_ramp_beside_an_out_of_band_shuffle():
    """Synthetic truth: a 7 Hz sine of 0.05 m/s^2 on a ramp, with a 1.4 Hz shuffle of
    3 m/s^2 (60x larger, below the band): the band-passed half peak-to-peak over the window
    is the sine's amplitude within 3 %."""
    from clutch_judder.scoring.spectrum import band_peak_amplitude

    t = np.arange(0.0, 6.0, 1e-3)
    accel = 0.3 * t + 0.05 * np.sin(2 * np.pi * 7.0 * t) + 3.0 * np.sin(2 * np.pi * 1.4 * t)
    peak = band_peak_amplitude(t, accel, (2.0, 4.0, True), (5.0, 20.0))
    assert peak == pytest.approx(0.05, rel=0.03)


def test_band_peak_amplitude_of_a_growing_oscillation_is_its_largest_half_swing():
    from clutch_judder.scoring.spectrum import band_peak_amplitude

    t = np.arange(0.0, 6.0, 1e-3)
    envelope = 0.02 * np.exp(0.8 * (t - 2.0))
    accel = envelope * np.sin(2 * np.pi * 8.0 * t)
    peak = band_peak_amplitude(t, accel, (2.0, 4.0, True), (5.0, 20.0))
    assert peak == pytest.approx(0.02 * np.exp(1.6), rel=0.05)   # the envelope at the end


def test_band_peak_amplitude_is_nan_without_a_window_or_a_resolvable_band():
    from clutch_judder.scoring.spectrum import band_peak_amplitude

    t = np.arange(0.0, 2.0, 1e-3)
    assert math.isnan(band_peak_amplitude(t, np.sin(t), (math.nan, math.nan, False)))
    coarse = np.arange(0.0, 2.0, 0.04)                       # 25 Hz: Nyquist below 20 Hz
    assert math.isnan(band_peak_amplitude(coarse, np.sin(coarse), (0.5, 1.5, True)))


@pytest.mark.parametrize("rate_hz, n_samples", [(1000.0, 9001), (250.0, 400), (2000.0, 5000)])
def test_zero_phase_band_pass_is_scipys_sosfiltfilt_bit_for_bit(rate_hz, n_samples):
    from scipy.signal import butter, sosfiltfilt

    rng = np.random.default_rng(n_samples)
    t = np.arange(n_samples) / rate_hz
    x = np.sin(2 * np.pi * 8.0 * t) + 0.3 * t + 0.1 * rng.standard_normal(n_samples)
    rate_hz = 1.0 / float(np.median(np.diff(t)))          # the rate band_passed designs for
    sos, zi = spectrum._band_pass_design(4, 5.0, 20.0, rate_hz)
    expected = sosfiltfilt(butter(4, [5.0, 20.0], btype="bandpass", fs=rate_hz, output="sos"), x)
    assert np.array_equal(spectrum._sosfiltfilt(sos, zi, x), expected)
    passed, inside = spectrum.band_passed(t, x, (t[10], t[-10], True))
    assert np.array_equal(passed, expected) and inside.sum() == n_samples - 19
