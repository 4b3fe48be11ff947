"""Stability where the judder builds: the linear judder mode along a take-up (issue 18).

A lining whose mu(v) rises on average over the slip range but falls where the slip spends
its time is self-excited there, whatever its mean slope says. ``take_up_stability`` samples
the slip window at ``STABILITY_POINTS`` instants and linearises the slipping driveline at
each (``model.linear.local_stability``) with that instant's local dmu/dv, read from the
friction law at its slip speed, face temperatures and contact pressure, its clamp load
and the torque its damper carries. The run's ``damping_ratio`` is the value at the least
stable instant, ``critical_margin_s_m`` the smallest local margin to the critical
gradient; ``self_excited_s`` is how long that margin was negative. ``stability_agreement``
compares that linear answer with the growth the simulation shows (the consistency
contract), and ``stability_explanation`` turns a record into one sentence for the reports.
Pure functions on arrays and records.
"""

from __future__ import annotations

import math

import numpy as np

from clutch_judder.model.driveline import contact_pressure_mpa
from clutch_judder.model.linear import TakeUpModes, local_stability

# Instants at which the slip window is linearised, evenly along its (time, slip speed) path:
# ~0.05 s or ~0.5 m/s apart, finer than the growth time constants that matter (1/(1 1/s) =
# 1 s) and than a lining's slope features. The critical margin of each costs no
# eigenproblem; the mode is computed where ``modes_needed`` says.
STABILITY_POINTS = 48
# The consistency contract's growth [1/s]: an envelope growing faster than this in the
# simulation is growth, not fit scatter (issue 18: "grows faster than 1 1/s").
CONTRACT_GROWTH_1_S = 1.0
# Fewest judder-mode periods a window needs to show growth or decay in its envelope fit.
MIN_CYCLES_TO_SHOW_GROWTH = 3.0
# Smallest linear build-up [Np] that counts as growth: the amplitude times e (1 Np) over a
# stretch of the window. A mode self-excited for less than that is self-excited "briefly".
MIN_BUILDUP_NP = 1.0

# stability_agreement values
AGREE = "agree"                  # linear and simulated answers say the same
BRIEF = "brief"                  # self-excited too briefly to build up MIN_BUILDUP_NP
PARTIAL = "partial"              # builds up over a stretch, but the envelope fit over the
                                 # whole window decays (the stretch is followed by decay)
WINDOW_SHORT = "window-short"    # too few periods (or no fit) to show growth either way
FORCED = "forced"                # growth the mode does not explain, with forcing on
DISAGREE = "disagree"            # the contract is broken: the report shows both numbers
AGREEMENTS = (AGREE, BRIEF, PARTIAL, WINDOW_SHORT, FORCED, DISAGREE)

NAN_COLUMNS = ("damping_ratio", "least_stable_critical_dmu_dv_s_m", "critical_margin_s_m",
               "linear_growth_rate_1_s", "least_stable_slip_speed_m_s",
               "least_stable_dmu_dv_s_m", "least_stable_temperature_c",
               "least_stable_pressure_mpa", "self_excited_slip_min_m_s",
               "self_excited_slip_max_m_s")


def sample_times_s(time_s: np.ndarray, slip_m_s: np.ndarray, start_s: float, end_s: float,
                   n: int = STABILITY_POINTS) -> np.ndarray:
    """``n`` instants [s] over the slip window, evenly spaced along the path of (time, slip
    speed), each axis scaled by its span: as dense in slip speed where the slip falls fast
    (a hill start's last tenths of a second before lock-up) as in time where it falls
    slowly. Empty if the window is not finite."""
    if not (math.isfinite(start_s) and math.isfinite(end_s) and end_s > start_s):
        return np.empty(0)
    inside = (time_s >= start_s) & (time_s <= end_s)
    t = np.concatenate(([start_s], time_s[inside], [end_s]))
    v = np.abs(np.interp(t, time_s, slip_m_s))
    span_v = float(v.max() - v.min())
    path = np.hypot(np.diff(t) / (end_s - start_s),
                    np.diff(v) / span_v if span_v > 0.0 else 0.0)
    length = np.concatenate(([0.0], np.cumsum(path)))
    return np.interp(np.linspace(0.0, length[-1], n), length, t)


def local_gradients_s_m(law, slip_m_s: np.ndarray, temperature_c: np.ndarray,
                        pressure_mpa: np.ndarray) -> np.ndarray:
    """dmu/dv [s/m] of the friction law at each instant's slip speed, temperature, pressure
    (a mu(v) curve ignores the last two)."""
    if not law.depends_on_conditions:
        return np.asarray(law.dmu_dv_at(slip_m_s), dtype=float).reshape(slip_m_s.shape)
    return law.dmu_dv_along(slip_m_s, temperature_c, pressure_mpa)


def negative_duration_s(t_s: np.ndarray, margin: np.ndarray) -> float:
    """Time [s] during which the piecewise-linear ``margin`` over ``t_s`` is negative (each
    sign change located by linear interpolation; a NaN sample, no contact, reads as 0)."""
    m = np.where(np.isfinite(margin), margin, 0.0)
    total = 0.0
    for t0, t1, m0, m1 in zip(t_s[:-1], t_s[1:], m[:-1], m[1:]):
        if m0 < 0.0 and m1 < 0.0:
            total += t1 - t0
        elif (m0 < 0.0) != (m1 < 0.0) and m0 != m1:
            below = m0 if m0 < 0.0 else m1
            total += (t1 - t0) * below / (below - (m1 if m0 < 0.0 else m0))
    return float(total)


def largest_buildup_np(t_s: np.ndarray, growth_rate_1_s: np.ndarray) -> float:
    """The largest growth [Np] of an envelope following the local growth rates [1/s] over
    any stretch of ``t_s``: max over a < b of the integral of the rate from a to b
    (trapezoids; Kadane's maximum-sum run), 0 if the rate is never positive. NaN rates
    (no contact) count as 0."""
    rate = np.where(np.isfinite(growth_rate_1_s), growth_rate_1_s, 0.0)
    best = run = 0.0
    for step in 0.5 * (rate[1:] + rate[:-1]) * np.diff(t_s):
        run = max(run + step, 0.0)
        best = max(best, run)
    return float(best)


# The face temperatures each face's mu reads (driveline.clutch_coupling).
FACE_SIGNALS = ("flywheel_face_temperature_c", "plate_face_temperature_c")


def _finite_or(values: np.ndarray, fallback) -> np.ndarray:
    """``values`` with each NaN replaced by ``fallback`` (a number or an array alike)."""
    return np.where(np.isfinite(values), values, fallback)


def take_up_stability(ts, window, law, shared: TakeUpModes, initial_temperature_c: float
                      ) -> dict:
    """The stability columns of one take-up (README "Results columns"), without the
    agreement: the judder mode at the least stable (smallest damping ratio) of
    ``STABILITY_POINTS`` instants of the slip window ``window`` = (start_s, end_s, locked),
    the smallest local margin to the critical gradient over them (``critical_margin_s_m``:
    where the lining comes nearest self-excitation, at a high clamp load for a rising
    lining, whose damping ratio is least at the low clamp load of contact; negative exactly
    when the damping ratio is somewhere negative), and how long the mode was self-excited.

    ``ts``: the time histories by name (``Engagement.signals``: the face temperatures each
    face's mu reads, ``least_stable_temperature_c`` the hotter, ``interface_temperature_c``);
    ``law``: the friction law the run used; ``shared``: the take-up's ``TakeUpModes`` (its
    critical searches are reused); a missing temperature reads as ``initial_temperature_c``.
    """
    t = sample_times_s(ts["time_s"], ts["slip_speed_m_s"], window[0], window[1])
    out = {name: math.nan for name in NAN_COLUMNS}
    out.update(self_excited_s=math.nan, linear_buildup_np=math.nan)
    if not t.size:
        return out
    at = lambda name: np.interp(t, ts["time_s"], ts[name])  # noqa: E731
    slip, clamp, torque = (np.abs(at("slip_speed_m_s")), at("clamp_load_n"),
                           np.abs(at("friction_torque_nm")))
    temperature = _finite_or(at("interface_temperature_c"), initial_temperature_c)
    pressure = contact_pressure_mpa(np.clip(clamp, 0.0, None), shared.driveline)
    # eq. 1 with each face at its own temperature (driveline.clutch_coupling): the friction
    # damping's gradient is the mean of the two faces' local gradients
    gradient = 0.5 * sum(local_gradients_s_m(law, slip, _finite_or(at(face), temperature),
                                             pressure) for face in FACE_SIGNALS)
    margins = local_stability(shared.driveline, gradient, clamp, torque, np.zeros(t.size, bool),
                              shared)
    wanted = modes_needed(margins.margin_s_m, gradient * clamp,
                          [shared.damper_stiffness(q) for q in torque])
    local = local_stability(shared.driveline, gradient, clamp, torque, wanted, shared)
    if not np.isfinite(local.damping_ratio).any():
        return out
    i = int(np.nanargmin(local.damping_ratio))
    unstable = local.margin_s_m < 0.0
    out.update(damping_ratio=float(local.damping_ratio[i]),
               least_stable_critical_dmu_dv_s_m=float(local.critical_dmu_dv_s_m[i]),
               critical_margin_s_m=float(np.nanmin(local.margin_s_m)),
               linear_growth_rate_1_s=float(local.growth_rate_1_s[i]),
               least_stable_slip_speed_m_s=float(slip[i]),
               least_stable_dmu_dv_s_m=float(gradient[i]),
               least_stable_temperature_c=float(temperature[i]),
               least_stable_pressure_mpa=float(pressure[i]),
               self_excited_s=negative_duration_s(t, local.margin_s_m),
               linear_buildup_np=largest_buildup_np(t, local.growth_rate_1_s))
    if unstable.any():
        out.update(self_excited_slip_min_m_s=float(slip[unstable].min()),
                   self_excited_slip_max_m_s=float(slip[unstable].max()))
    return out


def modes_needed(margin_s_m: np.ndarray, friction_load_n_s_m: np.ndarray, stages) -> np.ndarray:
    """Which instants need their judder mode (an eigenproblem each): per damper stage the one
    with the smallest ``F_n dmu/dv`` [N s/m] (the least friction damping, eq. 5: the least
    stable of that stage, the damping ratio falling with it), and every instant from one
    before the first to one after the last with a negative margin (the stretch
    ``largest_buildup_np`` integrates). The critical gradient needs none."""
    load = np.where(np.isfinite(friction_load_n_s_m), friction_load_n_s_m, np.inf)
    wanted = np.zeros(load.size, dtype=bool)
    for stage in set(stages):
        in_stage = np.flatnonzero([s == stage for s in stages])
        wanted[in_stage[np.argmin(load[in_stage])]] = True
    unstable = np.flatnonzero(margin_s_m < 0.0)
    if unstable.size:
        wanted[max(unstable[0] - 1, 0):unstable[-1] + 2] = True
    return wanted & np.isfinite(friction_load_n_s_m)


def stability_agreement(damping_ratio: float, growth_rate_1_s: float,
                        linear_buildup_np: float, n_cycles: float, forced: bool) -> str:
    """Whether the linear answer and the simulated envelope agree (one of ``AGREEMENTS``;
    '' when the mode could not be analysed).

    The linear answer is the least-stable ``damping_ratio`` and ``linear_buildup_np``, the
    largest growth the local growth rates build up over a stretch of the window
    (``largest_buildup_np``); the simulated one is the envelope fit's ``growth_rate_1_s``
    over the whole window. ``WINDOW_SHORT``: the window holds fewer than
    ``MIN_CYCLES_TO_SHOW_GROWTH`` periods (or no fit). ``BRIEF``: self-excited, but too
    briefly to build up ``MIN_BUILDUP_NP``. ``AGREE``: self-excited with a build-up and a
    growing envelope, or damped throughout and no envelope growing faster than
    ``CONTRACT_GROWTH_1_S``. ``PARTIAL``: a build-up over a stretch that the decay of the
    rest of the window outweighs in the window-wide fit. ``FORCED``: an envelope growing
    faster than ``CONTRACT_GROWTH_1_S`` on a mode damped throughout, on a vehicle with
    forcing. ``DISAGREE``: the same without forcing, the contract broken.
    """
    if not math.isfinite(damping_ratio):
        return ""
    if not (math.isfinite(growth_rate_1_s) and n_cycles >= MIN_CYCLES_TO_SHOW_GROWTH):
        return WINDOW_SHORT
    if damping_ratio < 0.0:
        if not linear_buildup_np >= MIN_BUILDUP_NP:
            return BRIEF
        return AGREE if growth_rate_1_s > 0.0 else PARTIAL
    if growth_rate_1_s <= CONTRACT_GROWTH_1_S:
        return AGREE
    return FORCED if forced else DISAGREE


def _g(value: float) -> str:
    """A number to two significant figures, as the sentence shows it ('-0.006', '12')."""
    return f"{value:.2g}"


def _slip_range(low_m_s: float, high_m_s: float) -> str:
    """'between 2 and 12 m/s', or 'at 0 m/s' when both ends show as the same number."""
    low, high = _g(low_m_s), _g(high_m_s)
    return f"at {low} m/s" if low == high else f"between {low} and {high} m/s"


def stability_explanation(record) -> str:
    """One sentence saying what the stability analysis of a run found (a pure function of
    its results record: a dict or a row with the stability and growth columns), e.g.
    "grows at +5.7 1/s between 2 and 12 m/s, where dmu/dv = -0.006 s/m, past the critical
    -0.0015 s/m". '' when the mode could not be analysed."""
    zeta = float(record["damping_ratio"])
    if not math.isfinite(zeta):
        return ""
    growth = float(record["growth_rate_1_s"])
    simulated = (f"the simulated envelope grows at {growth:+.1f} 1/s" if growth > 0.0 else
                 f"the simulated envelope decays at {growth:+.1f} 1/s"
                 if math.isfinite(growth) else "the simulated envelope has no fit")
    g = _g(float(record["least_stable_dmu_dv_s_m"]))
    crit = _g(float(record["least_stable_critical_dmu_dv_s_m"]))
    if zeta < 0.0:
        where = _slip_range(float(record["self_excited_slip_min_m_s"]),
                            float(record["self_excited_slip_max_m_s"]))
        builds = growth > 0.0 and record.get("stability_agreement") != BRIEF
        lead = (f"grows at {growth:+.1f} 1/s {where}" if builds else
                f"self-excited for {float(record['self_excited_s']):.2g} s {where}")
        text = (f"{lead}, where dmu/dv = {g} s/m, past the critical {crit} s/m "
                f"(damping ratio {zeta:+.3f}, linear build-up "
                f"{float(record['linear_buildup_np']):.2g} Np)")
        if not builds:
            text += f"; {simulated}"
    else:
        text = (f"damped along the whole take-up: least stable at "
                f"{_g(float(record['least_stable_slip_speed_m_s']))} m/s, where dmu/dv = {g} "
                f"s/m, above the critical {crit} s/m (damping ratio {zeta:+.3f}); {simulated}")
    note = str(record.get("stability_agreement", "") or "")
    if note and note != AGREE:
        why = AGREEMENT_NOTES[note]
        if note == BRIEF and growth > CONTRACT_GROWTH_1_S:
            why += ": the envelope's growth is not the mode's self-excitation"
        text += f" [{note}: {why}]"
    return text


AGREEMENT_NOTES = {
    BRIEF: "self-excited too briefly to build up",
    PARTIAL: "builds up over part of the window only, the fit over the whole window decays",
    WINDOW_SHORT: "the window is too short to show growth",
    FORCED: "the envelope grows where the mode is damped: the forcing drives it",
    DISAGREE: "the linear and simulated answers disagree",
}
