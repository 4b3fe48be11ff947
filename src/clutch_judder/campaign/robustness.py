"""Robustness: parameter distributions, reproducible sampling, and the statistics of a
sampled campaign (issue 12).

A campaign's ``[robustness]`` table (campaign/sampling.py validates it) declares distributions of
driver parameters, vehicle part tolerances (vehicle override keys, in the vehicle file's
unit) and a material scatter ``material.mu_scale`` (mu(v) x scale, dimensionless). The
samples come from a scrambled Sobol sequence or Latin hypercube (``scipy.stats.qmc``)
seeded by the campaign, mapped through each distribution's inverse CDF, so the same file
gives the same samples bit for bit.

Statistics (pure functions): the probability that a results metric exceeds its threshold,
with an exact Clopper-Pearson interval, and the parameters that drive the metric, ranked by
the absolute Spearman rank correlation. ``write_outputs`` writes ``robustness.json`` and
``samples.parquet`` (run id, sample number, one column per parameter) atomically.
"""

from __future__ import annotations

import json
import math
import warnings
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pandas as pd

from clutch_judder.atomicfile import atomic_file, atomic_write_text

METHODS = ("sobol", "lhs")
DISTRIBUTIONS = ("normal", "uniform")
PARAMETER_PREFIXES = ("driver.", "vehicle.", "material.")
MATERIAL_PARAMETERS = ("material.mu_scale",)
JSON_NAME = "robustness.json"
SAMPLES_NAME = "samples.parquet"
SAMPLE_ID_PREFIX = "s"
# Uniforms are kept inside [U_EPS, 1 - U_EPS] so that an unbounded ppf stays finite.
U_EPS = 1e-12


@dataclass(frozen=True)
class Distribution:
    """One parameter's distribution, in the parameter's own unit.

    ``kind`` "normal": mean and sd, truncated to [low, high] when either bound is given
    (``None`` = unbounded side); "uniform": on [low, high].
    """

    kind: str
    mean: float | None = None
    sd: float | None = None
    low: float | None = None
    high: float | None = None

    def ppf(self, u: np.ndarray) -> np.ndarray:
        """Inverse CDF at the uniforms ``u`` in (0, 1)."""
        from scipy import stats  # on first use: a campaign without [robustness] needs none

        if self.kind == "uniform":
            return stats.uniform.ppf(u, loc=self.low, scale=self.high - self.low)
        if self.low is None and self.high is None:
            return stats.norm.ppf(u, loc=self.mean, scale=self.sd)
        a = -np.inf if self.low is None else (self.low - self.mean) / self.sd
        b = np.inf if self.high is None else (self.high - self.mean) / self.sd
        return stats.truncnorm.ppf(u, a, b, loc=self.mean, scale=self.sd)

    def centre(self) -> float:
        """A representative value: the mean, or the midpoint of a uniform."""
        return self.mean if self.kind == "normal" else 0.5 * (self.low + self.high)


def distribution_problem(dist: Distribution) -> tuple[str, str] | None:
    """(field, reason) of the first fault of a distribution, or None if it is sound."""
    if dist.kind not in DISTRIBUTIONS:
        return "dist", f"unknown distribution {dist.kind!r}; choose one of {', '.join(DISTRIBUTIONS)}"
    if dist.kind == "uniform":
        for key in ("low", "high"):
            if getattr(dist, key) is None:
                return key, "a uniform distribution needs low and high"
        for key in ("mean", "sd"):
            if getattr(dist, key) is not None:
                return key, "only used with dist = 'normal'"
    else:
        for key in ("mean", "sd"):
            if getattr(dist, key) is None:
                return key, "a normal distribution needs mean and sd"
        if dist.sd <= 0.0:
            return "sd", f"must be positive, got {dist.sd:g}"
    if dist.low is not None and dist.high is not None and dist.low >= dist.high:
        return "low", f"{dist.low:g} is not below high = {dist.high:g}"
    return None


@dataclass(frozen=True)
class Parameter:
    """A sampled parameter: its dotted path (``driver.throttle``) and distribution."""

    path: str
    distribution: Distribution


@dataclass(frozen=True)
class RobustnessSettings:
    """A campaign's ``[robustness]`` table.

    ``samples``: number of draws per matrix cell; ``seed``: seed of the scrambled sequence;
    ``method``: "sobol" or "lhs"; ``confidence``: level of the interval (0 < c < 1);
    ``metric``: a results column; ``threshold``: its limit (default: the campaign's
    ``[thresholds] max_<metric>``), a run exceeds it when metric > threshold; ``p_max``:
    the study's requirement "P(exceed) < p_max at ``confidence``" (one-sided upper
    Clopper-Pearson bound, ``probability_requirement``), None when the study states none.
    """

    samples: int
    seed: int
    method: str
    confidence: float
    metric: str
    threshold: float
    parameters: tuple[Parameter, ...]
    p_max: float | None = None


def unit_samples(n: int, dimensions: int, method: str, seed: int) -> np.ndarray:
    """``n`` x ``dimensions`` scrambled quasi-random uniforms in (0, 1), reproducible."""
    from scipy.stats import qmc

    if method == "sobol":
        engine = qmc.Sobol(d=dimensions, scramble=True, seed=seed)
    elif method == "lhs":
        engine = qmc.LatinHypercube(d=dimensions, scramble=True, seed=seed)
    else:
        raise ValueError(f"unknown sampling method {method!r}; choose one of {', '.join(METHODS)}")
    with warnings.catch_warnings():  # Sobol warns when n is not a power of two
        warnings.simplefilter("ignore", UserWarning)
        u = engine.random(n)
    return np.clip(u, U_EPS, 1.0 - U_EPS)


def draw(settings: RobustnessSettings) -> np.ndarray:
    """The samples: ``samples`` x ``len(parameters)`` values, each in its parameter's unit."""
    params = settings.parameters
    u = unit_samples(settings.samples, len(params), settings.method, settings.seed)
    return np.column_stack([p.distribution.ppf(u[:, j]) for j, p in enumerate(params)])


def sample_label(index: int, n: int) -> str:
    """``s0001``: 1-based sample number, zero-padded to at least 4 digits."""
    return f"{SAMPLE_ID_PREFIX}{index + 1:0{max(4, len(str(n)))}d}"


# --------------------------------------------------------------------------- statistics

def clopper_pearson(x: int, n: int, confidence: float) -> tuple[float, float]:
    """Exact two-sided Clopper-Pearson interval of a binomial proportion x/n [-]."""
    from scipy import stats

    if n <= 0:
        return math.nan, math.nan
    alpha = 1.0 - confidence
    low = 0.0 if x == 0 else float(stats.beta.ppf(alpha / 2.0, x, n - x + 1))
    high = 1.0 if x == n else float(stats.beta.ppf(1.0 - alpha / 2.0, x + 1, n - x))
    return low, high


def clopper_pearson_upper(x: int, n: int, confidence: float) -> float:
    """Exact one-sided upper Clopper-Pearson bound of a binomial proportion x/n [-]."""
    from scipy import stats

    if n <= 0:
        return math.nan
    return 1.0 if x == n else float(stats.beta.ppf(confidence, x + 1, n - x))


def exceedances(metric: np.ndarray, threshold: float) -> tuple[int, int]:
    """(x, n): how many finite values exceed ``threshold``, of how many finite values."""
    values = np.asarray(metric, dtype=float)
    finite = values[np.isfinite(values)]
    return int((finite > threshold).sum()), int(finite.size)


def rank_drivers(samples: pd.DataFrame, metric: np.ndarray) -> list[dict]:
    """Spearman rank correlation [-] of each sample column with ``metric``, with its
    two-sided p-value, sorted by |rho| (largest first; undefined ones, as None, last)."""
    from scipy import stats

    metric = np.asarray(metric, dtype=float)
    rows = []
    for column in samples.columns:
        x = samples[column].to_numpy(float)
        rho, p = (math.nan, math.nan)
        if len(x) >= 3 and np.ptp(x) > 0 and np.ptp(metric) > 0:
            result = stats.spearmanr(x, metric)
            rho, p = float(result.statistic), float(result.pvalue)
        rows.append({"parameter": str(column), "spearman_rho": _finite_or_none(rho),
                     "p_value": _finite_or_none(p)})
    return sorted(rows, key=lambda r: (r["spearman_rho"] is None,
                                       -abs(r["spearman_rho"] or 0.0), r["parameter"]))


def _finite_or_none(value: float) -> float | None:
    return value if math.isfinite(value) else None


def probability_requirement(x: int, n: int, p_max: float, confidence: float) -> dict:
    """Sign-off check "P(exceed) < p_max at ``confidence``": passes when the one-sided upper
    Clopper-Pearson bound lies below ``p_max``. Returns upper bound, p_max, passed."""
    upper = clopper_pearson_upper(x, n, confidence)
    return {"upper_bound": upper, "p_max": p_max, "confidence": confidence,
            "x": x, "n": n, "passed": bool(n > 0 and upper < p_max)}


def requirement_from_results(results: pd.DataFrame, metric: str, threshold: float,
                             p_max: float, confidence: float) -> dict:
    """"P(metric > threshold) < p_max at ``confidence``" over every run of ``results``.

    A sign-off passes on evidence: a failed run, or one whose metric is not finite, counts
    as an exceedance. Returns ``probability_requirement``'s dict.
    """
    values = pd.to_numeric(results[metric], errors="coerce").to_numpy(float)
    ok = (results["status"] == "ok").to_numpy() & np.isfinite(values)
    x = int((~ok).sum() + (values[ok] > threshold).sum())
    return probability_requirement(x, len(results), p_max, confidence)


def summary(settings: RobustnessSettings, samples: pd.DataFrame, results: pd.DataFrame) -> dict:
    """The ``robustness.json`` content: p_exceed over the ok runs, its two-sided interval,
    and the drivers. ``samples`` is indexed by run id with one column per parameter; runs
    without a sample (added unsampled, e.g. by sign-off) are not counted."""
    ok = results[(results["status"] == "ok") & results["run_id"].isin(samples.index)]
    ok = ok.set_index("run_id")
    ok = ok[np.isfinite(pd.to_numeric(ok[settings.metric], errors="coerce").to_numpy(float))]
    metric = pd.to_numeric(ok[settings.metric]).to_numpy(float)
    x, n = exceedances(metric, settings.threshold)
    low, high = clopper_pearson(x, n, settings.confidence)
    drivers = rank_drivers(samples.loc[ok.index], metric)
    content = {"p_exceed": x / n if n else None, "ci_low": _finite_or_none(low),
               "ci_high": _finite_or_none(high), "confidence": settings.confidence, "n": n,
               "x": x, "threshold": settings.threshold, "metric": settings.metric,
               "drivers": drivers}
    if settings.p_max is not None:
        requirement = probability_requirement(x, n, settings.p_max, settings.confidence)
        content["requirement"] = {**requirement,
                                  "upper_bound": _finite_or_none(requirement["upper_bound"])}
    return content


def parameter_units(paths, vehicle_text: str) -> dict[str, str]:
    """The unit of each sampled parameter: a ``vehicle.<section>.<key>`` its vehicle file's
    ``unit`` (the unit its samples are in); a driver field [s] when its name ends ``_s``,
    else dimensionless ('1'); ``material.mu_scale`` '1'. '' where the file names none."""
    import tomllib

    try:
        vehicle = tomllib.loads(vehicle_text or "")
    except tomllib.TOMLDecodeError:
        vehicle = {}
    units = {}
    for path in paths:
        kind, _, rest = path.partition(".")
        if kind == "vehicle":
            section, _, key = rest.rpartition(".")
            entry = vehicle.get(section, {}).get(key) if section else None
            units[path] = str(entry.get("unit", "")) if isinstance(entry, dict) else ""
        else:
            units[path] = "s" if kind == "driver" and rest.endswith("_s") else "1"
    return units


def write_outputs(directory: str | Path, settings: RobustnessSettings,
                  samples: pd.DataFrame, results: pd.DataFrame,
                  units: dict[str, str] | None = None) -> Path:
    """Write ``samples.parquet`` then ``robustness.json`` into ``directory``, atomically.

    ``samples``: columns run_id, sample, then one per parameter; ``units``: each
    parameter's unit (``parameter_units``), stored as ``parameter_units``. Returns the JSON
    path.
    """
    directory = Path(directory)
    with atomic_file(directory / SAMPLES_NAME) as handle:
        samples.to_parquet(handle, index=False)
    content = summary(settings, samples.drop(columns="sample").set_index("run_id"), results)
    if units:
        content["parameter_units"] = dict(units)
    return atomic_write_text(directory / JSON_NAME, json.dumps(content, indent=2) + "\n")


def read_outputs(directory: str | Path) -> tuple[dict, pd.DataFrame] | None:
    """(robustness.json content, samples frame) of an archive, or None without them."""
    directory = Path(directory)
    if not (directory / JSON_NAME).is_file() or not (directory / SAMPLES_NAME).is_file():
        return None
    content = json.loads((directory / JSON_NAME).read_text(encoding="utf-8"))
    return content, pd.read_parquet(directory / SAMPLES_NAME)
