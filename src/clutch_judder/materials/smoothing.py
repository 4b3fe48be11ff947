"""Measured mu-v points made into a curve with stated scatter, and its gradient bands.

Method (``"local-quadratic"``): local quadratic regression with the tricube kernel
(Cleveland 1979's LOESS without the robustness iterations). At a speed ``v0`` the fit minimises
``sum_i w_i (mu_i - b0 - b1 u_i - b2 u_i^2)^2`` with ``u_i = (v_i - v0)/h``,
``w_i = (1 - |u_i|^3)^3`` for ``|u_i| < 1``; the curve is ``mu(v0) = b0``. Its slope dmu/dv is
the derivative of that curve - the curve the model uses, so the slope judged is the slope the
model's PCHIP through the grid shows (tested) - taken from the value weights by second-order
differences on the grid. A quadratic (not a linear) local fit reproduces any quadratic
exactly, at the ends of the range too, so a straight or gently curved lining's slope is not
biased where a linear local fit would bend it toward flat (the end effect of local linear
fits, Fan & Gijbels 1996, Ch. 3).
The half-width ``h(v0)`` is nearest-neighbour: ``NN_INFLATE`` times the distance to the k-th
nearest distinct measured speed, ``k = ceil(span m)`` of the ``m`` distinct speeds (so the fit
adapts to rigs that measure densely at low speed), interpolated by PCHIP between measured
speeds so that the curve is C1; a span above 1 widens the largest distance.
The span is fixed by the speeds alone (DEFAULT_SPAN, or a span given), or on request chosen
by leave-one-out cross-validation over a fixed candidate list.

Curve and slope are linear in the data, ``sum_i l_i(v0) mu_i``, so with independent
scatter ``sigma`` their standard errors are ``sigma ||l(v0)||`` (the hat-matrix rows).
``sigma`` is the pooled within-speed standard deviation of repeated speeds when the sweep has
repeats (``N - G`` degrees of freedom), else ``sqrt(RSS / nu)`` with the residual degrees of
freedom ``nu = n - 2 tr(L) + tr(L L^T)`` (Cleveland & Devlin 1988). Bands use Student's t
with those degrees of freedom; the smoother's bias is not in the band (standard for
pointwise bands; the bandwidth rule keeps it small against the scatter).

A table given as exact (the shipped paper laws, a supplier's fitted curve) is not smoothed:
``method="exact"`` keeps its points and evaluates the model's own PCHIP between them with
zero standard error.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from scipy.interpolate import PchipInterpolator
from scipy.optimize import brentq

from clutch_judder.model.friction import FrictionCurve

METHOD_LOCAL = "local-quadratic"
METHOD_EXACT = "exact"
METHODS = (METHOD_LOCAL, METHOD_EXACT)
MIN_DISTINCT_SPEEDS = 5     # a local quadratic needs >= 4 per window, plus one to judge it
MAX_POINTS = 2000           # the hat matrix is dense: n x (grid) floats
NN_INFLATE = 1.2            # so the k nearest distinct speeds all carry weight (> 0)
# Default span: half of the distinct speeds in every window. Fixed by the design (the speeds),
# not by the mu values, so the bands keep their stated coverage; a data-chosen span
# ("loo-cv") picks narrow windows where noise happens to look like structure and then its
# bands are too narrow (measured in docs/measured-curves.md).
DEFAULT_SPAN = 0.5
SPAN_CV = "loo-cv"
MIN_K = 4                   # distinct speeds in every window (3 parameters + 1)
GRID_POINTS = 201           # uniform evaluation grid, plus every distinct measured speed
GRID_CLEARANCE = 0.25       # of a uniform step: closest a uniform point comes to a measured one
MIN_GRID_STEP_M_S = 1e-6    # as a material table (materials.MIN_SPEED_STEP_M_S)
POINT_SLOPE_STEP_M_S = 1e-4  # secant of mean_slope at a point (the curve is C1)
SPANS_ABOVE_ONE = (1.25, 1.5, 2.0, 3.0, 5.0)   # toward a global quadratic
MAX_SPANS_BELOW_ONE = 24
EXACT_REFINE = 8            # sub-intervals per table interval for an exact table's slope


@dataclass(frozen=True)
class SmoothedCurve:
    """A mu-v curve on a grid with its scatter and standard errors.

    Attributes:
        method: ``"local-quadratic"`` or ``"exact"``.
        span: kernel span (fraction of the distinct speeds; > 1 widens) [-]; NaN if exact.
        span_rule: how the span was chosen (``"leave-one-out CV"``, ``"given"``, ``"none"``).
        speed_m_s: grid speeds, strictly increasing [m/s].
        mu: curve at the grid speeds [-].
        dmu_dv_s_m: the slope of that curve [s/m] (the one the model's PCHIP shows).
        mu_se: standard error of ``mu`` [-]; dmu_dv_se_s_m: of the slope [s/m].
        window_m_s: half-width of the data window behind each grid value [m/s].
        slope_path: cumulative length of the unit slope-weight path ``l/||l||`` along the
            grid [-] (the ``kappa0`` of simultaneous bounds over a speed range).
        sigma_mu: measurement scatter (standard deviation of one point) [-].
        sigma_source: ``"repeats"``, ``"residuals"`` or ``"exact"``.
        sigma_dof: degrees of freedom of ``sigma_mu`` (inf if exact).
        raw_speed_m_s, raw_mu: the points smoothed, in the order given [m/s], [-].
    """

    method: str
    span: float
    span_rule: str
    speed_m_s: tuple[float, ...]
    mu: tuple[float, ...]
    dmu_dv_s_m: tuple[float, ...]
    mu_se: tuple[float, ...]
    dmu_dv_se_s_m: tuple[float, ...]
    window_m_s: tuple[float, ...]
    slope_path: tuple[float, ...]
    sigma_mu: float
    sigma_source: str
    sigma_dof: float
    raw_speed_m_s: tuple[float, ...]
    raw_mu: tuple[float, ...]

    def pointwise_band(self, confidence: float = 0.9) -> dict[str, np.ndarray]:
        """Two-sided pointwise bands at ``confidence``: mu_lo/mu_hi [-], slope_lo/hi [s/m]."""
        q = t_quantile(0.5 + confidence / 2.0, self.sigma_dof)
        mu, se = np.asarray(self.mu), np.asarray(self.mu_se)
        slope, sse = np.asarray(self.dmu_dv_s_m), np.asarray(self.dmu_dv_se_s_m)
        return {"mu_lo": mu - q * se, "mu_hi": mu + q * se,
                "slope_lo": slope - q * sse, "slope_hi": slope + q * sse}

    def friction_curve(self, mu_static: float | None = None) -> FrictionCurve:
        """The model's PCHIP curve through the grid values (the exact table, if exact)."""
        if self.method == METHOD_EXACT:
            return FrictionCurve(self.raw_speed_m_s, self.raw_mu, mu_static)
        return FrictionCurve(self.speed_m_s, self.mu, mu_static)


# --------------------------------------------------------------------------- statistics

def t_quantile(probability: float, dof: float) -> float:
    """Student-t quantile with ``dof`` degrees of freedom (normal when infinite)."""
    from scipy.stats import norm, t as student_t  # ~0.5 s, first use: not at start-up

    if math.isinf(dof):
        return float(norm.ppf(probability))
    return float(student_t.ppf(probability, dof))


def simultaneous_critical_value(kappa0: float, dof: float, confidence: float) -> float:
    """One-sided critical value c with P(sup_v T(v) > c) = 1 - confidence over a range.

    Tube formula (Sun & Loader 1994, Ann. Statist. 22, 1328, one-sided form):
    ``P ~ kappa0 / (2 pi) (1 + c^2/nu)^(-nu/2) + P(t_nu > c)``, ``kappa0`` the length of the
    unit weight path over the range. ``kappa0 = 0`` (one point) gives the pointwise quantile.
    """
    from scipy.stats import norm, t as student_t

    alpha = 1.0 - confidence
    pointwise = t_quantile(confidence, dof)
    if kappa0 <= 0.0:
        return pointwise

    def excess(c: float) -> float:
        if math.isinf(dof):
            tail, density = norm.sf(c), math.exp(-c * c / 2.0)
        else:
            tail, density = student_t.sf(c, dof), (1.0 + c * c / dof) ** (-dof / 2.0)
        return kappa0 / (2.0 * math.pi) * density + tail - alpha

    return float(brentq(excess, pointwise, 60.0, xtol=1e-10))


def repeat_scatter(speed_m_s: np.ndarray, mu: np.ndarray) -> tuple[float, float]:
    """Pooled within-speed standard deviation of mu [-] and its degrees of freedom N - G.

    Repeats are points at the same speed (equal floats). Returns (nan, 0) without repeats.
    """
    _, group = np.unique(speed_m_s, return_inverse=True)
    n_groups = int(group.max()) + 1
    dof = mu.size - n_groups
    if dof < 1:
        return math.nan, 0.0
    means = np.bincount(group, weights=mu) / np.bincount(group)
    return float(math.sqrt(np.sum((mu - means[group]) ** 2) / dof)), float(dof)


def residual_scatter(mu: np.ndarray, hat: np.ndarray) -> tuple[float, float]:
    """``sqrt(RSS/nu)`` [-] and ``nu = n - 2 tr(L) + tr(L L^T)`` of a linear smoother L."""
    residual = mu - hat @ mu
    dof = mu.size - 2.0 * np.trace(hat) + float(np.sum(hat * hat))
    if dof < 1.0:
        raise ValueError(f"too few points to estimate the scatter from residuals "
                         f"({dof:.2f} residual degrees of freedom); measure repeats")
    return float(math.sqrt(np.sum(residual ** 2) / dof)), float(dof)


# --------------------------------------------------------------------------- the smoother

def nearest_neighbour_widths(distinct_m_s: np.ndarray, at_m_s: np.ndarray,
                             span: float) -> np.ndarray:
    """NN_INFLATE x the distance to the k-th nearest distinct speed [m/s], k = ceil(span m)
    (at least MIN_K); for a span above 1, span x the largest distance."""
    m = distinct_m_s.size
    distance = np.sort(np.abs(distinct_m_s[None, :] - at_m_s[:, None]), axis=1)
    if span > 1.0:
        return NN_INFLATE * span * distance[:, -1]
    k = max(MIN_K, math.ceil(span * m - 1e-9))
    return NN_INFLATE * distance[:, min(k, m) - 1]


def kernel_halfwidths(distinct_m_s: np.ndarray, at_m_s: np.ndarray, span: float) -> np.ndarray:
    """Kernel half-widths h [m/s] at ``at_m_s``: the nearest-neighbour widths at the measured
    speeds, interpolated between them by PCHIP.

    The raw nearest-neighbour width has kinks between measured speeds, which put kinks in
    the smoothed curve and noise into the model's PCHIP slope of it; interpolated, h(v) is
    C1 and so is the curve (the tricube kernel is C2). It is never below the width that
    keeps MIN_K distinct speeds in the window.
    """
    at_knots = nearest_neighbour_widths(distinct_m_s, distinct_m_s, span)
    smooth = PchipInterpolator(distinct_m_s, at_knots)(np.clip(at_m_s, distinct_m_s[0],
                                                               distinct_m_s[-1]))
    floor = nearest_neighbour_widths(distinct_m_s, at_m_s, MIN_K / distinct_m_s.size)
    return np.maximum(smooth, floor)


def equivalent_kernels(speed_m_s: np.ndarray, at_m_s: np.ndarray,
                       halfwidth_m_s: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Weights l0 [-] and l1 [s/m] with b0(v0) = l0 @ mu and b1(v0)/h = l1 @ mu.

    Rows are the evaluation speeds, columns the points: the local quadratic tricube fit of
    the module docstring written as a linear map (its hat-matrix rows). The curve is b0;
    its slope is taken from l0 (curve_slope_weights), not from the local coefficient b1.
    """
    u = (speed_m_s[None, :] - at_m_s[:, None]) / halfwidth_m_s[:, None]
    w = np.clip(1.0 - np.abs(u) ** 3, 0.0, None) ** 3
    moments = [np.sum(w * u ** k, axis=1) for k in range(5)]
    gram = np.stack([np.stack(moments[r:r + 3], axis=-1) for r in range(3)], axis=1)
    inverse = np.linalg.inv(gram)

    def row(j: int) -> np.ndarray:        # e_j' G^-1 [1, u, u^2]' w: coefficient j's weights
        c = inverse[:, j, :, None]
        return (c[:, 0] + c[:, 1] * u + c[:, 2] * u * u) * w

    return row(0), row(1) / halfwidth_m_s[:, None]


def curve_slope_weights(value_weights: np.ndarray, grid_m_s: np.ndarray) -> np.ndarray:
    """Weights [s/m] of d mu/dv of the smoothed curve on the grid: second-order differences
    (exact for quadratics, ends included) of its value weights along the grid."""
    return np.gradient(value_weights, grid_m_s, axis=0, edge_order=2)


def candidate_spans(n_distinct: int) -> tuple[float, ...]:
    """Spans tried by cross-validation: k/m for up to 24 k in [4, m], then 1.25 ... 5."""
    ks = np.unique(np.round(np.geomspace(MIN_K, n_distinct, MAX_SPANS_BELOW_ONE)))
    return tuple(float(k) / n_distinct for k in ks) + SPANS_ABOVE_ONE


def loo_cv_score(speed_m_s: np.ndarray, mu: np.ndarray, span: float) -> float:
    """Leave-one-out mean squared prediction error [-^2]: mean(((mu - mu_hat)/(1 - L_ii))^2)."""
    distinct = np.unique(speed_m_s)
    hat, _ = equivalent_kernels(speed_m_s, speed_m_s,
                                kernel_halfwidths(distinct, speed_m_s, span))
    leverage = np.diag(hat)
    if np.any(leverage > 1.0 - 1e-9):
        return math.inf
    return float(np.mean(((mu - hat @ mu) / (1.0 - leverage)) ** 2))


def choose_span(speed_m_s: np.ndarray, mu: np.ndarray) -> float:
    """The candidate span of least leave-one-out error (ties: the wider, smoother one)."""
    spans = candidate_spans(np.unique(speed_m_s).size)
    scores = [loo_cv_score(speed_m_s, mu, span) for span in spans]
    best = min(scores)
    return max(span for span, score in zip(spans, scores) if score <= best * (1 + 1e-12))


def evaluation_grid(speed_m_s: np.ndarray) -> np.ndarray:
    """Every measured speed plus a uniform grid of GRID_POINTS over their range [m/s].

    Uniform points within GRID_CLEARANCE of a step from a measured speed are left out, and
    no two grid speeds are closer than MIN_GRID_STEP_M_S: a near-duplicate knot (0.3 and
    0.30000000000000004) would make the model's PCHIP slope there meaningless.
    """
    measured = np.unique(speed_m_s)
    uniform = np.linspace(measured[0], measured[-1], GRID_POINTS)
    step = uniform[1] - uniform[0]
    gap = np.min(np.abs(uniform[:, None] - measured[None, :]), axis=1)
    grid = np.unique(np.concatenate([measured, uniform[gap > GRID_CLEARANCE * step]]))
    keep = [0]
    for i in range(1, grid.size):
        if grid[i] - grid[keep[-1]] >= MIN_GRID_STEP_M_S:
            keep.append(i)
    return grid[keep]


def unit_path_length(weights: np.ndarray) -> np.ndarray:
    """Cumulative chord length of the rows of ``weights`` normalised to unit length [-]."""
    norms = np.linalg.norm(weights, axis=1, keepdims=True)
    unit = weights / np.where(norms > 0.0, norms, 1.0)
    steps = np.linalg.norm(np.diff(unit, axis=0), axis=1)
    return np.concatenate([[0.0], np.cumsum(steps)])


def _as_points(speed_m_s, mu) -> tuple[np.ndarray, np.ndarray]:
    speed = np.asarray(speed_m_s, dtype=float)
    values = np.asarray(mu, dtype=float)
    if speed.ndim != 1 or speed.shape != values.shape:
        raise ValueError("speeds and mu must be 1-D arrays of the same length")
    if not (np.all(np.isfinite(speed)) and np.all(np.isfinite(values))):
        raise ValueError("speeds and mu must be finite")
    if speed.size and speed.min() < 0.0:
        raise ValueError("slip speeds must not be negative")
    return speed, values


def _scatter(speed: np.ndarray, mu: np.ndarray, hat: np.ndarray) -> tuple[float, str, float]:
    """(sigma [-], source, dof): from repeats when they give any scatter, else residuals."""
    sigma, dof = repeat_scatter(speed, mu)
    if dof >= 1 and sigma > 0.0:
        return sigma, "repeats", dof
    sigma, dof = residual_scatter(mu, hat)
    return sigma, "residuals", dof


def _span(speed: np.ndarray, mu: np.ndarray, bandwidth: float | str) -> float:
    """The span [-]: given (a positive number) or ``"loo-cv"``."""
    if bandwidth == SPAN_CV:
        return choose_span(speed, mu)
    if isinstance(bandwidth, bool) or not isinstance(bandwidth, (int, float)) \
            or not (math.isfinite(bandwidth) and bandwidth > 0.0):
        raise ValueError(f"bandwidth must be a positive span or {SPAN_CV!r}, got {bandwidth!r}")
    return float(bandwidth)


def smooth_curve(speed_m_s, mu, *, method: str = METHOD_LOCAL,
                 bandwidth: float | str = DEFAULT_SPAN) -> SmoothedCurve:
    """Smooth measured points into a curve with its scatter and standard errors.

    Args:
        speed_m_s: slip speeds of the points, any order, repeats allowed [m/s].
        mu: friction coefficient of each point [-].
        method: ``"local-quadratic"`` (module docstring) or ``"exact"`` (no smoothing).
        bandwidth: the span [-] (fraction of the distinct speeds in each window; > 1 wider),
            default DEFAULT_SPAN; ``"loo-cv"`` chooses it by leave-one-out cross-validation
            (data-chosen: its bands cover less than stated, docs/measured-curves.md).

    Raises:
        ValueError: unknown method, bad points, fewer than 5 distinct speeds, more than 2000
            points, or no degrees of freedom left for the scatter.
    """
    if method not in METHODS:
        raise ValueError(f"unknown smoothing method {method!r}; known: {', '.join(METHODS)}")
    speed, values = _as_points(speed_m_s, mu)
    if method == METHOD_EXACT:
        return exact_curve(speed, values)
    distinct = np.unique(speed)
    if distinct.size < MIN_DISTINCT_SPEEDS:
        raise ValueError(f"smoothing needs at least {MIN_DISTINCT_SPEEDS} distinct speeds, "
                         f"got {distinct.size}")
    if speed.size > MAX_POINTS:
        raise ValueError(f"smoothing takes at most {MAX_POINTS} points, got {speed.size}")
    span = _span(speed, values, bandwidth)
    hat, _ = equivalent_kernels(speed, speed, kernel_halfwidths(distinct, speed, span))
    sigma, source, dof = _scatter(speed, values, hat)
    grid = evaluation_grid(speed)
    halfwidth = kernel_halfwidths(distinct, grid, span)
    l0, _ = equivalent_kernels(speed, grid, halfwidth)
    l1 = curve_slope_weights(l0, grid)
    return SmoothedCurve(
        method=METHOD_LOCAL, span=span,
        span_rule="leave-one-out CV" if bandwidth == SPAN_CV else "given",
        speed_m_s=_tup(grid), mu=_tup(l0 @ values), dmu_dv_s_m=_tup(l1 @ values),
        mu_se=_tup(sigma * np.linalg.norm(l0, axis=1)),
        dmu_dv_se_s_m=_tup(sigma * np.linalg.norm(l1, axis=1)),
        window_m_s=_tup(halfwidth), slope_path=_tup(unit_path_length(l1)),
        sigma_mu=sigma, sigma_source=source, sigma_dof=dof,
        raw_speed_m_s=_tup(speed), raw_mu=_tup(values))


def mean_slope(curve: SmoothedCurve, v_lo_m_s: float, v_hi_m_s: float) -> tuple[float, float]:
    """Mean gradient (mu(v_hi) - mu(v_lo)) / (v_hi - v_lo) [s/m] and its standard error.

    The slope at the point for a range under POINT_SLOPE_STEP_M_S. The curve is re-evaluated
    from its raw points
    and span, so the error accounts for the correlation of mu(v_lo) and mu(v_hi).
    """
    if not v_lo_m_s <= v_hi_m_s:
        raise ValueError(f"empty speed range [{v_lo_m_s}, {v_hi_m_s}] m/s")
    if curve.method == METHOD_EXACT:
        friction = curve.friction_curve()
        return friction.mean_gradient(v_lo_m_s, v_hi_m_s), 0.0
    speed, mu = np.asarray(curve.raw_speed_m_s), np.asarray(curve.raw_mu)
    if v_hi_m_s - v_lo_m_s < POINT_SLOPE_STEP_M_S:     # the slope at a point: a tiny secant
        middle = 0.5 * (v_lo_m_s + v_hi_m_s)
        v_lo_m_s = max(speed.min(), middle - POINT_SLOPE_STEP_M_S / 2)
        v_hi_m_s = min(speed.max(), v_lo_m_s + POINT_SLOPE_STEP_M_S)
    at = np.array([v_lo_m_s, v_hi_m_s])
    l0, _ = equivalent_kernels(speed, at, kernel_halfwidths(np.unique(speed), at, curve.span))
    weights = (l0[1] - l0[0]) / (v_hi_m_s - v_lo_m_s)
    return float(weights @ mu), float(curve.sigma_mu * np.linalg.norm(weights))


def exact_curve(speed_m_s, mu) -> SmoothedCurve:
    """An exact table as a SmoothedCurve: its own points, PCHIP between, zero error.

    The grid holds every table point unchanged plus EXACT_REFINE - 1 points inside each
    interval, where the PCHIP slope (the model's own, model/friction.py) is evaluated.
    """
    speed, values = _as_points(speed_m_s, mu)
    curve = FrictionCurve(_tup(speed), _tup(values))          # validates increasing speeds
    fractions = np.arange(EXACT_REFINE) / EXACT_REFINE
    inner = (speed[:-1, None] + np.diff(speed)[:, None] * fractions[None, :]).ravel()
    grid = np.concatenate([inner, speed[-1:]])
    interval = np.minimum(np.searchsorted(speed, grid, side="right") - 1, speed.size - 2)
    mu_grid = np.asarray(curve.mu_at(grid), dtype=float)
    mu_grid[::EXACT_REFINE] = values                           # the table's own numbers
    zeros = _tup(np.zeros(grid.size))
    return SmoothedCurve(
        method=METHOD_EXACT, span=math.nan, span_rule="none", speed_m_s=_tup(grid),
        mu=_tup(mu_grid), dmu_dv_s_m=_tup(curve.dmu_dv_at(grid)), mu_se=zeros,
        dmu_dv_se_s_m=zeros, window_m_s=_tup(np.diff(speed)[interval]), slope_path=zeros,
        sigma_mu=0.0, sigma_source="exact", sigma_dof=math.inf,
        raw_speed_m_s=_tup(speed), raw_mu=_tup(values))


def slice_curve(law, temperature_c: float, pressure_mpa: float) -> SmoothedCurve:
    """A mu(v, T, p) law's table at fixed T [degC] and p [MPa] as an exact curve: the law's
    mu at each of its tabulated slip speeds there (linear in T and p between the nodes, held
    at the end nodes outside), PCHIP between (``exact_curve``). At a (T, p) node it is that
    node's curve; between nodes its slopes follow the blended table, within the difference
    of a PCHIP of blended values from the blend of the nodes' PCHIPs."""
    speeds = np.asarray(law.speed_m_s, dtype=float)
    return exact_curve(speeds, np.asarray(law.mu_at(speeds, temperature_c, pressure_mpa)))


def _tup(values) -> tuple[float, ...]:
    return tuple(float(v) for v in np.asarray(values, dtype=float).ravel())
