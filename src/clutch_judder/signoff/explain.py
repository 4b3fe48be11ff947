"""One sentence per criterion, in physical terms, of why it holds or fails.

Sentences are plain text (the report escapes them) built from the archive's results rows
and, for gradient criteria, from the curve's gradient assessment (signoff/gradients.py):
slip speeds in m/s, slopes in s/m, clamp loads in N, amplitudes in m/s^2. Pure.
"""

from __future__ import annotations

import math

import pandas as pd

from clutch_judder.materials.gradient import (HOLDS, NEGATIVE_BEYOND_NOISE, WITHIN_NOISE,
                                              GradientAssessment)
from clutch_judder.signoff.policy import Criterion

STABILITY_COLUMNS = ("damping_ratio", "critical_margin_s_m", "dmu_dv_s_m", "dmu_dv_min_s_m")
MAX_RUNS_NAMED = 3


def runs_text(run_ids: tuple[str, ...], n_runs: int) -> str:
    """``2 of 12 runs: a, b`` (at most MAX_RUNS_NAMED named)."""
    if not run_ids:
        return ""
    named = ", ".join(run_ids[:MAX_RUNS_NAMED])
    more = f" and {len(run_ids) - MAX_RUNS_NAMED} more" if len(run_ids) > MAX_RUNS_NAMED else ""
    return f"{len(run_ids)} of {n_runs} runs: {named}{more}"


def _range(a: GradientAssessment) -> str:
    lo, hi = a.interval_m_s
    return f"between {lo:.2g} and {hi:.2g} m/s"


def gradient_sentence(crit: Criterion, a: GradientAssessment, row: pd.Series,
                      sigma_mu: float) -> str:
    """Why a gradient criterion holds or fails for its worst run (slopes in s/m); for a
    mu(v, T, p) lining, at which of the conditions the run visited."""
    text = _gradient_reason(crit, a, row, sigma_mu)
    if math.isfinite(a.temperature_c) and math.isfinite(a.pressure_mpa):
        text += (f" Worst condition: mu(v) at {a.temperature_c:.0f} degC and "
                 f"{a.pressure_mpa:.3g} MPa, visited by run {row['run_id']}.")
    return text


def _gradient_reason(crit: Criterion, a: GradientAssessment, row: pd.Series,
                     sigma_mu: float) -> str:
    """``gradient_sentence`` without the condition."""
    clamp = float(row["peak_clamp_load_n"])
    conf = f"{a.confidence:.0%}"
    if crit.curve_gradient == "mean":
        where, what = f"over {a.range_m_s[0]:.2g}-{a.range_m_s[1]:.2g} m/s", "the mean slope"
        physics = "a falling mu(v) gives negative friction damping (eq. 5)"
    else:
        where, what = _range(a), "the slope"
        physics = (f"this vehicle's judder mode becomes self-excited below "
                   f"{a.limit_s_m:+.4f} s/m at {clamp:,.0f} N (eq. 20)")
    if a.classification == NEGATIVE_BEYOND_NOISE:
        return (f"{where} {what} is {a.worst_slope_s_m:+.4f} s/m ({conf} upper bound "
                f"{a.slope_bound_s_m:+.4f} s/m); {physics}. It would pass with a slope of "
                f"{a.needed_slope_s_m:+.4f} s/m there, i.e. mu rising {a.mu_rise_needed:.4f} "
                f"more across that range.")
    if a.classification == WITHIN_NOISE:
        return (f"{where} {what} {a.worst_slope_s_m:+.4f} s/m is {-a.margin_s_m:.4f} s/m "
                f"below the limit {a.limit_s_m:+.4f} s/m, but only within the measurement "
                f"noise (sigma_mu {sigma_mu:.2g}; {conf} upper bound "
                f"{a.slope_bound_s_m:+.4f} s/m): not failed. It would be shown to hold at "
                f"{a.needed_slope_confident_s_m:+.4f} s/m.")
    return (f"{what} stays at or above {a.limit_s_m:+.4f} s/m over {a.range_m_s[0]:.2g}-"
            f"{a.range_m_s[1]:.2g} m/s (worst {a.worst_slope_s_m:+.4f} s/m at "
            f"{a.worst_speed_m_s:.2g} m/s).")


def _row(results: pd.DataFrame, run_id: str) -> pd.Series | None:
    hits = results[results["run_id"] == run_id]
    return hits.iloc[0] if len(hits) else None


def _f(row: pd.Series, column: str) -> float:
    return float(row[column])


def _stability_sentence(crit: Criterion, row: pd.Series, value: float) -> str:
    dmu, crit_s_m, clamp = _f(row, "dmu_dv_s_m"), _f(row, "critical_dmu_dv_s_m"), \
        _f(row, "peak_clamp_load_n")
    reach = f"0-{_f(row, 'slip_speed_max_m_s'):.1f} m/s"
    if crit.column == "damping_ratio":
        state = "self-excited" if value < 0 else "damped"
        return (f"the judder mode is {state} (zeta = {value:+.3f}): the mean gradient "
                f"{dmu:+.4f} s/m over {reach} against the critical {crit_s_m:+.4f} s/m at "
                f"{clamp:,.0f} N; it needs a mean gradient above {crit_s_m:+.4f} s/m.")
    return (f"the mean gradient {dmu:+.4f} s/m over {reach} is {value:+.4f} s/m from the "
            f"critical {crit_s_m:+.4f} s/m at {clamp:,.0f} N; the policy needs "
            f"{crit.threshold:+.4f} s/m, i.e. a mean gradient of at least "
            f"{crit_s_m + crit.threshold:+.4f} s/m.")


def column_sentence(crit: Criterion, results: pd.DataFrame, run_id: str,
                    value: float) -> str:
    """Why a column criterion holds or fails in its worst run."""
    row = _row(results, run_id)
    if row is None or not math.isfinite(value):
        return ""
    if crit.column in ("damping_ratio", "critical_margin_s_m") and not crit.subtract:
        return _stability_sentence(crit, row, value)
    if "amplitude" in crit.column and crit.reference:
        return (f"the judder amplitude ({crit.column}) is {value:.2f} x that of "
                f"{crit.reference} with the same driver and clamp load (limit "
                f"{crit.threshold:g} x).")
    if "amplitude" in crit.column:
        peak = row.get("peak_amplitude_m_s2", math.nan)
        return (f"the vehicle judders at {value:.3g} m/s^2 ({crit.column}) at "
                f"{_f(row, 'dominant_frequency_hz'):.2f} Hz (limit {crit.threshold:g} m/s^2; "
                f"band-passed peak {float(peak):.3g} m/s^2).")
    return f"{crit.measure_text()} = {value:.4g} {crit.unit} (limit {crit.threshold_text()})."


def _percent(fraction: float) -> str:
    """A probability [-] as ``4.07 %``."""
    return f"{100.0 * fraction:.3g} %"


def probability_sentence(crit: Criterion, found: dict) -> str:
    """Why a probability criterion holds or fails: the upper bound it showed, from how many
    runs, against p_max, and how many runs would show the requirement."""
    sign, word, none = (">", "exceed", "none exceeding") if crit.bound == "max" else \
        ("<", "fall below", "none below")
    unit = "" if crit.unit == "1" else f" {crit.unit}"
    conf, x, n = f"{100.0 * crit.confidence:g} %", found["x"], found["n"]
    if n == 0:
        return (f"no run to judge P({crit.column} {sign} {crit.threshold:g}{unit}) on; it "
                f"needs n >= {found['needed_without']} runs with {none} it.")
    text = (f"P({crit.column} {sign} {crit.threshold:g}{unit}) <= "
            f"{_percent(found['upper_bound'])} at {conf} confidence ({x} of {n} runs {word} "
            "it)")
    if found["passed"]:
        return text + f"; the requirement is < {_percent(crit.p_max)}: shown."
    text += (f"; the requirement is < {_percent(crit.p_max)}: it would need n >= "
             f"{found['needed_without']} runs with {none} it to show it")
    if x and found["needed_with_these"] is not None:
        text += f" (or n >= {found['needed_with_these']} with {x} {none.split()[1]} it)"
    elif x and found["fraction"] >= crit.p_max:
        text += (f"; the observed share {_percent(found['fraction'])} is itself not below "
                 f"{_percent(crit.p_max)}, so more runs alike would not show it")
    return text + "."


def disagreement_note(criteria) -> str:
    """Why both matter when amplitude criteria pass and stability criteria fail (or back)."""
    amplitude = [c for c in criteria if "amplitude" in c.measure]
    stability = [c for c in criteria if any(col in c.measure for col in STABILITY_COLUMNS)]
    if not amplitude or not stability:
        return ""
    amp_ok, stab_ok = all(c.passed for c in amplitude), all(c.passed for c in stability)
    if amp_ok and not stab_ok:
        return ("The amplitude criteria pass but the stability criteria fail: the judder "
                "mode has negative damping, yet these take-ups lock up within a few of its "
                "cycles, before the oscillation has grown. A longer slip (a slower or "
                "hesitant driver, a hill start, a worn or hot clutch with lower clamp load) "
                "gives it the time to grow: the stability criteria judge that risk, the "
                "amplitude criteria what this campaign's drivers feel. Both must hold.")
    if stab_ok and not amp_ok:
        return ("The stability criteria pass but the amplitude criteria fail: the judder "
                "mode is damped, yet the take-up excites it strongly (the contact transient "
                "and the engagement ramp force it), so the driver feels it even though it "
                "does not grow. Both must hold.")
    return ""


def classification_label(classification: str) -> str:
    """A short label for the report's gradient table."""
    return {NEGATIVE_BEYOND_NOISE: "negative beyond noise", WITHIN_NOISE: "within noise",
            HOLDS: "holds"}.get(classification, classification)


RAD_S_PER_RPM = math.pi / 30.0


def _targets(criteria, policy, results: pd.DataFrame) -> list[dict]:
    """Per failing criterion that sets a slope target: its id, the slope it asks for
    [s/m], over which slip-speed range [m/s], whether a mean or a local slope, and the slope
    the material has there now [s/m]."""
    thresholds = {c.id: c.threshold for c in policy.criteria}
    found = []
    for c in criteria:
        if c.passed:
            continue
        g = c.gradient
        if g:
            local = "min" in c.measure or "local" in c.id
            found.append({"id": c.id, "needed": g["needed_slope_s_m"],
                          "now": g["worst_slope_s_m"], "range": tuple(g["interval_m_s"]),
                          "what": "local slope" if local else "mean slope"})
            continue
        row = _row(results, c.run_id) if c.run_id else None
        base_id = c.id.split("[")[0]
        if row is None or c.measure not in ("damping_ratio", "critical_margin_s_m"):
            continue
        critical, mean = _f(row, "critical_dmu_dv_s_m"), _f(row, "dmu_dv_s_m")
        margin = float(thresholds.get(base_id, 0.0)) if c.measure == "critical_margin_s_m" \
            else 0.0
        found.append({"id": c.id, "needed": critical + margin, "now": mean,
                      "range": (0.0, _f(row, "slip_speed_max_m_s")), "what": "mean slope"})
    return [t for t in found if math.isfinite(t["needed"]) and math.isfinite(t["now"])]


def binding_requirement(criteria, policy, results: pd.DataFrame,
                        radius_m: float | None, radius_source: str = "") -> str:
    """The one target a supplier works to: of the failing criteria's slope targets, the
    one that asks the largest rise over the slope the material has now, in s/m over m/s
    and, at the friction radius ``radius_m`` [m] (``radius_source`` says whose), per rpm
    over rpm (the rig's unit: dmu/dn = dmu/dv x R pi/30). '' when no failing criterion
    sets a slope target."""
    targets = _targets(criteria, policy, results)
    if not targets:
        return ""
    binding = max(targets, key=lambda t: (t["needed"] - t["now"], t["id"]))
    lo, hi = binding["range"]
    text = (f"Binding requirement ({binding['id']}): a {binding['what']} dmu/dv of at least "
            f"{binding['needed']:+.4f} s/m over {lo:.3g}-{hi:.3g} m/s slip (now "
            f"{binding['now']:+.4f} s/m)")
    if radius_m is not None and radius_m > 0:
        per_rpm = binding["needed"] * radius_m * RAD_S_PER_RPM
        rpm = [v / (radius_m * RAD_S_PER_RPM) for v in (lo, hi)]
        text += (f"; at R = {1e3 * radius_m:.4g} mm{radius_source}: {per_rpm:+.3g} per rpm "
                 f"over {rpm[0]:,.0f}-{rpm[1]:,.0f} rpm")
    others = [t for t in targets if t is not binding]
    if others:
        text += ("; it asks the largest rise of the slope, the others less: "
                 + ", ".join(f"{t['id']} {t['needed']:+.4f} s/m ({t['what']})" for t in others))
    return text + "."
