"""Cost of the scoring fits, as a ratio against the implementation they replaced (same process).

Every take-up of issue 8's agreement set (``agreement.agreement_specs``: 27 runs) is simulated
once with the fast solver; its slip window is then scored by ``scoring.fit.score_signals`` (the
vehicle-acceleration and gearbox-speed fits and the contact transient) with

* ``current``: the package as it is, and
* ``reference``: the fitting functions as they were before the scoring-speed work (numpy grid,
  scipy Nelder-Mead), copied below verbatim from commit 907af7d and swapped into
  ``score_signals`` for the timing (``unittest.mock.patch``).

It prints the per-run cost of each (best of N passes over the set, ms per run), their ratio,
the cost on the stage-cost run of bench/README.md (centea-1999 run 6), and the largest change
of every score and every field of both fits over the set: relative, or absolute where the
reference value is below 1e-12 in magnitude. Exit code 1 if any change exceeds 1e-9 relative
(1e-12 absolute). Timing is never a test: nothing here asserts a speed.

``--set big`` takes 40 runs spread over ``big_campaign.py``'s 1,000 (every material and
driver, clamp loads staggered) instead of the agreement set, and also prints the whole
scoring stage of ``record.score_take_up`` as the package has it: ``score_signals`` plus
``band_peak_amplitude`` (the forced split, and the integration without the forcing it needs,
run only for a vehicle with forcing on,
which the campaign's is not).

    OPENBLAS_NUM_THREADS=1 python bench/bench_scoring.py [--repeats 5] [--set big]
"""

from __future__ import annotations

import argparse
import math
import sys
import tempfile
import time
from dataclasses import asdict, replace
from pathlib import Path
from unittest import mock

import numpy as np
from scipy.optimize import minimize
from threadpoolctl import threadpool_limits

import agreement
from clutch_judder.model.vehicle import load_vehicle, load_vehicle_text
from clutch_judder.scoring import fit, scan
from clutch_judder.scoring.fit import (ENVELOPE_BASIS_MIN_CYCLES, OscillationFit, _failed,
                                       _fit_result, refine_start, score_signals)
from clutch_judder.scoring.scan import (FREQ_STEPS_PER_RESOLUTION, MIN_HINGE_SAMPLES,
                                        SIGMA_GRID_POINTS, auto_trend_degree)
from clutch_judder.scoring.scan import check_window as _check_window  # the reference's name
from clutch_judder.scoring.spectrum import band_peak_amplitude
from clutch_judder.scoring.window import takeup_window
from clutch_judder.simulation.engagement import simulate

REL_TOL = 1e-9
ABS_TOL = 1e-12
STAGE_RUN = "paper-mu043-n008__normal__base"


# ---- reference implementation: copied verbatim from src/clutch_judder/scoring.py at 907af7d ----
REFERENCE_FUNCTIONS = r'''
def _trend_basis(t: np.ndarray, lockup_time_s, trend_degree: int | None, band_low_hz: float):
    """(kept-sample mask, trend design matrix on kept samples).

    Legendre polynomials in normalised time (degree ``trend_degree``, or automatic if None),
    plus a step and a ramp hinge at lock-up when at least MIN_HINGE_SAMPLES samples follow it;
    fewer post-lock-up samples are dropped.
    """
    keep = np.ones(t.size, dtype=bool)
    after = np.zeros(t.size, dtype=bool)
    if lockup_time_s is not None and np.isfinite(lockup_time_s):
        after = t > lockup_time_s
        if np.count_nonzero(after) < MIN_HINGE_SAMPLES:
            keep = ~after
            after = np.zeros(t.size, dtype=bool)
    tk = t[keep]
    half_width_s = 0.5 * (tk[-1] - tk[0])
    tau = (tk - 0.5 * (tk[-1] + tk[0])) / half_width_s
    if trend_degree is None:
        trend_degree = auto_trend_degree(2.0 * half_width_s, band_low_hz)
    columns = [np.polynomial.legendre.legvander(tau, trend_degree)]
    if np.any(after) and not np.all(after):
        a = after[keep]
        columns.append(np.column_stack([a.astype(float),
                                        np.where(a, (tk - lockup_time_s) / half_width_s, 0.0)]))
    return keep, np.hstack(columns)


def _scan(u: np.ndarray, q: np.ndarray, y_perp: np.ndarray, freqs_hz: np.ndarray,
          sigmas_1_s: np.ndarray) -> np.ndarray:
    """Residual-sum-of-squares reduction of the sinusoid on a (sigma, f) grid.

    ``q`` is an orthonormal basis of the trend, ``y_perp`` the signal with the trend projected
    out, ``u`` time from the window middle [s]. All grid nodes by a few matrix products.
    """
    env = np.exp(sigmas_1_s[:, None] * u[None, :])
    phase = 2.0 * np.pi * freqs_hz[:, None] * u[None, :]
    c, s = np.cos(phase), np.sin(phase)
    env2 = env * env
    g11, g12, g22 = env2 @ (c * c).T, env2 @ (c * s).T, env2 @ (s * s).T
    qe = (q.T[:, None, :] * env[None, :, :]).reshape(-1, u.size)
    pc = (qe @ c.T).reshape(q.shape[1], sigmas_1_s.size, freqs_hz.size)
    ps = (qe @ s.T).reshape(q.shape[1], sigmas_1_s.size, freqs_hz.size)
    g11 = g11 - np.einsum("kij,kij->ij", pc, pc)
    g12 = g12 - np.einsum("kij,kij->ij", pc, ps)
    g22 = g22 - np.einsum("kij,kij->ij", ps, ps)
    ey = env * y_perp[None, :]
    b1, b2 = ey @ c.T, ey @ s.T
    det = g11 * g22 - g12 * g12
    with np.errstate(divide="ignore", invalid="ignore"):
        reduction = (g22 * b1 * b1 - 2.0 * g12 * b1 * b2 + g11 * b2 * b2) / det
    return np.where(det > 0.0, reduction, -np.inf)


def _sinusoid_columns(u: np.ndarray, f_hz: float, sigma_1_s: float) -> np.ndarray:
    env = np.exp(sigma_1_s * u)
    phase = 2.0 * np.pi * f_hz * u
    return np.column_stack([env * np.cos(phase), env * np.sin(phase)])


def _projected_rss(u, q, y_perp, f_hz, sigma_1_s) -> float:
    """Residual sum of squares with the trend and the sinusoid at (f, sigma) fitted."""
    cols = _sinusoid_columns(u, f_hz, sigma_1_s)
    cols = cols - q @ (q.T @ cols)
    gram = cols.T @ cols
    b = cols.T @ y_perp
    det = gram[0, 0] * gram[1, 1] - gram[0, 1] ** 2
    if not det > 0.0:
        return float(y_perp @ y_perp)
    reduction = (gram[1, 1] * b[0] ** 2 - 2.0 * gram[0, 1] * b[0] * b[1]
                 + gram[0, 0] * b[1] ** 2) / det
    return float(y_perp @ y_perp - reduction)


def _refine(u, q, y_perp, f0_hz, sigma0_1_s, band_hz, sigma_max_1_s, duration_s):
    """Bounded Nelder-Mead on (f, sigma), both scaled by the window duration."""
    scale = float(y_perp @ y_perp)

    def objective(x):
        return _projected_rss(u, q, y_perp, x[0] / duration_s, x[1] / duration_s) / scale

    simplex, lower, upper = refine_start(f0_hz, sigma0_1_s, band_hz, sigma_max_1_s,
                                         duration_s)
    x0 = simplex[0]
    bounds = list(zip(lower, upper))
    result = minimize(objective, x0, method="Nelder-Mead", bounds=bounds,
                      options={"initial_simplex": simplex, "xatol": 1e-5, "fatol": 1e-11,
                               "maxiter": 400})
    return float(result.x[0] / duration_s), float(result.x[1] / duration_s)


def _linear_fit(u, trend, f_hz, sigma_1_s, y):
    """Full linear solve at fixed (f, sigma): (trend coefficients, (a_cos, a_sin), residual)."""
    design = np.hstack([trend, _sinusoid_columns(u, f_hz, sigma_1_s)])
    coef, *_ = np.linalg.lstsq(design, y, rcond=None)
    return coef[:-2], coef[-2:], y - design @ coef


def fit_oscillation(time_s, signal, band_hz=(5.0, 20.0), lockup_time_s=None,
                    trend_degree: int | None = None, max_log_envelope_change: float = 6.0
                    ) -> OscillationFit:
    """Fit trend + ``A exp(sigma (t - t_mid)) sin(2 pi f t + phi)`` over one window.

    Args:
        time_s: sample times [s], strictly increasing (need not be uniform).
        signal: samples, any unit (the amplitudes come out in it).
        band_hz: (low, high) search range of f [Hz].
        lockup_time_s: known lock-up time [s]; inside the window it places the trend's hinge.
        trend_degree: degree of the polynomial trend; None chooses it from the window length
            (module docstring).
        max_log_envelope_change: bound on |sigma| T, the natural log of the envelope's change
            across a window of duration T (6: a factor of ~400).

    Returns an ``OscillationFit``; a window that is too short (< 1.5 cycles of the band's low
    edge), has too few samples, too low a sample rate or non-finite values gives NaNs with
    ``ok=False`` and the reason. Never raises for such windows.
    """
    t = np.asarray(time_s, dtype=float)
    y = np.asarray(signal, dtype=float)
    problem = _check_window(t, y, band_hz)
    if problem:
        return _failed(problem)
    keep, trend = _trend_basis(t, lockup_time_s, trend_degree, band_hz[0])
    t, y = t[keep], y[keep]
    problem = _check_window(t, y, band_hz)
    if problem:
        return _failed(problem + " (after dropping the samples past lock-up)")
    duration_s = t[-1] - t[0]
    t_mid_s = 0.5 * (t[0] + t[-1])
    u = t - t_mid_s
    q, _ = np.linalg.qr(trend)
    y_perp = y - q @ (q.T @ y)
    if float(y_perp @ y_perp) <= 1e-24 * max(float(y @ y), 1e-300):
        return _fit_result(0.0, 0.0, 0.0, math.nan, 0.0, duration_s, t_mid_s, u,
                           "no oscillation: the signal is its trend", trend.shape[1])
    sigma_max_1_s = max_log_envelope_change / duration_s
    freqs_hz = np.arange(band_hz[0], band_hz[1] + 1e-12,
                         1.0 / (FREQ_STEPS_PER_RESOLUTION * duration_s))
    sigmas_1_s = np.linspace(-sigma_max_1_s, sigma_max_1_s, SIGMA_GRID_POINTS)
    reduction = _scan(u, q, y_perp, freqs_hz, sigmas_1_s)
    i_sigma, i_f = np.unravel_index(int(np.argmax(reduction)), reduction.shape)
    f_hz, sigma_1_s = _refine(u, q, y_perp, freqs_hz[i_f], sigmas_1_s[i_sigma], band_hz,
                              sigma_max_1_s, duration_s)
    _, (a_cos, a_sin), residual = _linear_fit(u, trend, f_hz, sigma_1_s, y)
    notes = []
    if min(abs(f_hz - band_hz[0]), abs(f_hz - band_hz[1])) < 1e-3 / duration_s:
        notes.append("frequency at band edge")
    if abs(abs(sigma_1_s) - sigma_max_1_s) < 1e-3 / duration_s:
        notes.append("growth rate at search bound")
    phase_rad = math.atan2(a_cos, a_sin) - 2.0 * math.pi * f_hz * t_mid_s
    phase_rad = math.remainder(phase_rad, 2.0 * math.pi)
    return _fit_result(f_hz, math.hypot(a_cos, a_sin), sigma_1_s, phase_rad,
                       float(np.sqrt(np.mean(residual**2))), duration_s, t_mid_s, u,
                       "; ".join(notes), trend.shape[1])


def contact_transient_amplitude(time_s, signal, fit: OscillationFit, band_hz=(5.0, 20.0),
                                lockup_time_s=None, n_periods: float = 1.0,
                                trend_degree: int | None = None,
                                max_log_envelope_change: float = 6.0) -> float:
    """Mean oscillation envelope over the first ``n_periods`` periods of the window.

    The oscillation at the fit's frequency is refitted, jointly with the trend, with an envelope
    spanned by exponentials: the fit's own rate sigma plus, on windows of at least
    ``ENVELOPE_BASIS_MIN_CYCLES`` cycles, the rates -s, 0 and +s (s the fit's growth-rate
    bound). Such an envelope can follow a decaying contact transient followed by self-excited
    growth, which one exponential cannot; shorter windows keep the single exponential (four
    envelope terms over-fit them). Returns the envelope's mean over the first periods, in the
    signal's unit; NaN if the fit is not ok or has no frequency. Pass the ``band_hz``,
    ``lockup_time_s``, ``trend_degree`` and ``max_log_envelope_change`` the fit was made with.
    """
    if not fit.ok or not np.isfinite(fit.frequency_hz):
        return math.nan
    t = np.asarray(time_s, dtype=float)
    y = np.asarray(signal, dtype=float)
    keep, trend = _trend_basis(t, lockup_time_s, trend_degree, band_hz[0])
    t, y = t[keep], y[keep]
    duration_s = t[-1] - t[0]
    u = t - 0.5 * (t[0] + t[-1])
    rates_1_s = [fit.growth_rate_1_s]
    if duration_s * fit.frequency_hz >= ENVELOPE_BASIS_MIN_CYCLES:
        bound_1_s = max_log_envelope_change / duration_s
        rates_1_s += [-bound_1_s, 0.0, bound_1_s]
    envelopes = np.exp(np.outer(u, rates_1_s))
    phase = 2.0 * np.pi * fit.frequency_hz * u
    design = np.hstack([trend, envelopes * np.cos(phase)[:, None],
                        envelopes * np.sin(phase)[:, None]])
    coef, *_ = np.linalg.lstsq(design, y, rcond=None)
    n_trend, n_env = trend.shape[1], len(rates_1_s)
    envelope = np.hypot(envelopes @ coef[n_trend:n_trend + n_env],
                        envelopes @ coef[n_trend + n_env:])
    first = t <= t[0] + n_periods / fit.frequency_hz
    return float(np.mean(envelope[first]))
'''
exec(compile(REFERENCE_FUNCTIONS, "bench_scoring_reference", "exec"))  # noqa: S102 (our own text)
# ---- end of the reference implementation ----


def big_campaign_specs(n_runs: int = 40) -> list:
    """``n_runs`` specs spread over big_campaign.py's 1,000: run 25 i + (7 i mod 25), i.e.
    every material and driver in turn, each at another clamp load."""
    import big_campaign
    from clutch_judder.campaign.expand import load_campaign

    with tempfile.TemporaryDirectory() as tmp:
        path = Path(tmp) / "bench-1000.toml"
        path.write_text(big_campaign.campaign_text(1000), encoding="utf-8")
        runs = load_campaign(path).runs
    return [runs[25 * i + (7 * i) % 25] for i in range(n_runs)]


def window_signals(which: str = "agreement") -> list[tuple]:
    """(run_id, time [s], vehicle accel [m/s^2], gearbox speed [rpm], window, band [Hz]) of
    every run of the agreement set (or of ``big_campaign_specs``), simulated with the fast
    solver."""
    out = []
    specs = agreement.agreement_specs() if which == "agreement" else big_campaign_specs()
    for spec in specs:
        sim = replace(spec.simulation, solver="fast")
        if which == "agreement":
            vehicle = load_vehicle(spec.vehicle_source, dict(spec.vehicle_overrides))
        else:
            vehicle = load_vehicle_text(spec.vehicle_text, spec.vehicle_source,
                                        dict(spec.vehicle_overrides))
        eng = simulate(vehicle, spec.material.law(), spec.driver, sim)
        ts = eng.timeseries
        t = ts["time_s"].to_numpy()
        window = takeup_window(t, ts["friction_torque_nm"].to_numpy(), ts["stuck"].to_numpy())
        out.append((spec.run_id, t, ts["vehicle_accel_m_s2"].to_numpy(),
                    ts["gearbox_speed_rpm"].to_numpy(), window, spec.scoring.band_hz))
    return out


def reference_patches():
    """Context managers that make ``score_signals`` use the reference fitting functions."""
    return (mock.patch.object(fit, "fit_oscillation", fit_oscillation),
            mock.patch.object(fit, "contact_transient_amplitude", contact_transient_amplitude))


def all_values(run) -> dict[str, float]:
    """Every score of ``score_signals`` and every field of both fits, by name."""
    _, t, accel, gearbox, window, band = run
    values = dict(score_signals(t, accel, gearbox, window, band))
    inside = (t >= window[0]) & (t <= window[1])
    lockup_s = window[1] if window[2] else None
    for name, signal in (("accel", accel), ("gearbox", gearbox)):
        result = fit.fit_oscillation(t[inside], signal[inside], band, lockup_s)
        values.update({f"{name}_fit.{k}": v for k, v in asdict(result).items()
                       if not isinstance(v, str)})
    return {k: float(v) for k, v in values.items()}


def change(new: float, old: float) -> float:
    """Relative change, absolute where |old| < ABS_TOL; 0 when both are NaN."""
    if math.isnan(new) and math.isnan(old):
        return 0.0
    if math.isnan(new) or math.isnan(old):
        return math.inf
    if abs(old) < ABS_TOL:
        return abs(new - old) * REL_TOL / ABS_TOL   # on the relative scale of the tolerance
    return abs(new - old) / abs(old)


def max_changes(runs) -> dict[str, tuple[float, str]]:
    """Largest change of each value over the runs, and the run where it happened."""
    worst: dict[str, tuple[float, str]] = {}
    for run in runs:
        new = all_values(run)
        p1, p2 = reference_patches()
        with p1, p2:
            old = all_values(run)
        for key, value in old.items():
            c = change(new[key], value)
            if c >= worst.get(key, (-1.0, ""))[0]:
                worst[key] = (c, run[0])
    return worst


def per_run_ms(runs, repeats: int, stage: bool = False) -> float:
    """Best over ``repeats`` passes of the mean ``score_signals`` time per run [ms]; with
    ``stage`` also ``band_peak_amplitude`` on the whole record (the scoring stage)."""
    best = math.inf
    for _ in range(repeats):
        start = time.process_time()
        for _, t, accel, gearbox, window, band in runs:
            scan._SCAN_CACHE.clear()   # every run a new window, as in a campaign
            score_signals(t, accel, gearbox, window, band)
            if stage:
                band_peak_amplitude(t, accel, window, band)
        best = min(best, (time.process_time() - start) / len(runs))
    return best * 1e3


def timed_pair(runs, repeats: int) -> tuple[float, float]:
    """(reference, current) per-run cost [ms], interleaved so both see the same load."""
    ref, cur = math.inf, math.inf
    for _ in range(repeats):
        p1, p2 = reference_patches()
        with p1, p2:
            ref = min(ref, per_run_ms(runs, 1))
        cur = min(cur, per_run_ms(runs, 1))
    return ref, cur


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeats", type=int, default=5)
    parser.add_argument("--set", choices=("agreement", "big"), default="agreement",
                        help="the agreement set (27 runs) or 40 runs of big_campaign.py")
    args = parser.parse_args(argv)
    with threadpool_limits(limits=1):
        runs = window_signals(args.set)
        per_run_ms(runs, 1)                      # compile / load the kernels' cache
        ref_ms, cur_ms = timed_pair(runs, args.repeats)
        stage = [r for r in runs if r[0] == STAGE_RUN][:1]
        stage_ref, stage_cur = timed_pair(stage, 4 * args.repeats) if stage else (0.0, 0.0)
        whole_ms = per_run_ms(runs, args.repeats, stage=True)
        worst = max_changes(runs)
    print(f"scoring fits per run over the {len(runs)} {args.set} runs [ms]: reference "
          f"{ref_ms:.2f}  current {cur_ms:.2f}  speed-up {ref_ms / cur_ms:.2f}x")
    if stage:
        print(f"stage-cost run {STAGE_RUN} [ms]: reference {stage_ref:.2f}  current "
              f"{stage_cur:.2f}  speed-up {stage_ref / stage_cur:.2f}x")
    print(f"scoring stage as packaged (score_signals + band_peak_amplitude) [ms]: "
          f"{whole_ms:.2f}")
    print(f"\nlargest change over the set (relative; absolute x {REL_TOL / ABS_TOL:g} where "
          f"|reference| < {ABS_TOL:g}):")
    for key, (c, run_id) in worst.items():
        print(f"  {key:40s} {c:9.2e}  {run_id}")
    bad = [k for k, (c, _) in worst.items() if not c <= REL_TOL]
    print("\nall within 1e-9" if not bad else f"\nCHANGED beyond 1e-9: {', '.join(bad)}")
    return 1 if bad else 0


if __name__ == "__main__":
    sys.exit(main())
