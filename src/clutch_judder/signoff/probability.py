"""Probability criteria: "P(a run is outside its limit) < p_max at a confidence", pure.

A run of the material is *outside* when its measure is beyond the per-run limit
(``column > limit`` for bound "max", ``column < limit`` for "min"), and also when it failed
or its measure is not finite: a sign-off passes on evidence (as
``robustness.requirement_from_results``). With x of n runs outside, the criterion holds when
the exact one-sided upper Clopper-Pearson bound of the fraction at ``confidence``,
``beta.ppf(confidence, x + 1, n - x)`` (``robustness.clopper_pearson_upper``), lies below
``p_max``. The runs are treated as independent Bernoulli trials: meaningful over a sampled
(robustness) campaign, where each run is one draw of the scatter.

With no run outside, the bound is ``1 - (1 - confidence)^(1/n)``, so the criterion can hold
only once ``n > ln(1 - confidence) / ln(1 - p_max)`` (230 runs for 1 % at 90 %).
"""

from __future__ import annotations

import math

import numpy as np
import pandas as pd

from clutch_judder.campaign.robustness import clopper_pearson_upper, probability_requirement

# Largest run count runs_needed searches (p_max = 1e-6 at 99.9 % needs ~6.9 million).
MAX_RUNS_SEARCHED = 10**9


def outside_mask(values: np.ndarray, ok: np.ndarray, limit: float, bound: str) -> np.ndarray:
    """Per run: outside the limit, failed (``ok`` False) or not measurable (NaN) [bool]."""
    values = np.asarray(values, dtype=float)
    measurable = np.asarray(ok, dtype=bool) & np.isfinite(values)
    with np.errstate(invalid="ignore"):
        beyond = values > limit if bound == "max" else values < limit
    return ~measurable | beyond


def runs_needed(x: int, p_max: float, confidence: float) -> int | None:
    """The fewest runs n with ``clopper_pearson_upper(x, n, confidence) < p_max``: how many
    runs would show the requirement if only these x were ever outside. None beyond
    ``MAX_RUNS_SEARCHED``. For x = 0 this is the closed form floor(ln(1-c)/ln(1-p)) + 1."""
    if x == 0:
        n = math.floor(math.log(1.0 - confidence) / math.log1p(-p_max)) + 1
        return n if n <= MAX_RUNS_SEARCHED else None
    low, high = x + 1, 2 * (x + 1)
    while clopper_pearson_upper(x, high, confidence) >= p_max:  # upper bound falls with n
        low, high = high, 2 * high
        if high > MAX_RUNS_SEARCHED:
            return None
    while low < high:
        mid = (low + high) // 2
        if clopper_pearson_upper(x, mid, confidence) < p_max:
            high = mid
        else:
            low = mid + 1
    return low


def evaluate(values: np.ndarray, ok: np.ndarray, limit: float, bound: str, p_max: float,
             confidence: float) -> dict:
    """The requirement over runs with measures ``values`` (``ok``: the run completed).

    Returns ``robustness.probability_requirement``'s dict (upper_bound, p_max, confidence,
    x, n, passed) plus limit, bound, ``fraction`` x/n, ``n_unmeasured`` (failed or NaN runs,
    counted outside), ``needed_without`` (runs needed with none outside) and
    ``needed_with_these`` (runs needed if only these x are ever outside; None when the
    observed fraction is already at or above p_max, or beyond the search).
    """
    outside = outside_mask(values, ok, limit, bound)
    x, n = int(outside.sum()), int(outside.size)
    result = probability_requirement(x, n, p_max, confidence)
    unmeasured = ~(np.asarray(ok, dtype=bool) & np.isfinite(np.asarray(values, dtype=float)))
    fraction = x / n if n else math.nan
    with_these = runs_needed(x, p_max, confidence) if n and fraction < p_max else None
    return {**result, "limit": limit, "bound": bound, "fraction": fraction,
            "n_unmeasured": int(unmeasured.sum()),
            "needed_without": runs_needed(0, p_max, confidence),
            "needed_with_these": with_these if x else None}


def evaluate_runs(runs: pd.DataFrame, column: str, limit: float, bound: str, p_max: float,
                  confidence: float) -> tuple[dict, tuple[str, ...]]:
    """``evaluate`` over the rows of a results table, and the ids of the runs outside."""
    values = pd.to_numeric(runs[column], errors="coerce").to_numpy(float)
    ok = (runs["status"] == "ok").to_numpy()
    outside = outside_mask(values, ok, limit, bound)
    ids = tuple(str(r) for r in runs["run_id"].to_numpy()[outside])
    return evaluate(values, ok, limit, bound, p_max, confidence), ids
