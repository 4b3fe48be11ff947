"""The scores of a run: the column registry and the assembly of one engagement's scores.

``RESULT_COLUMNS`` is the one declaration of every results column (name, kind, dtype, unit,
description), in on-disk order. The archive schema (``archive.RESULT_SCHEMA``), the README
table test, the report's units and ``regress`` read it; nothing else lists the columns.
``TIMESERIES_UNITS`` gives the unit and description of each engagement signal
(``engagement.COLUMNS``), from which the archive's time-series schema is derived.

``score_take_up`` assembles the ``score`` and ``solver`` columns of one engagement from the
signal fits of ``scoring`` (the judder band's oscillation), the reached friction gradients
of the material's curve, the linear analysis along the take-up (``stability``: the least
stable instant, how long the mode was self-excited, the consistency contract), the
mean-slope figure of ``physics.linear`` at the peak clamp load, the part of the oscillation
the vehicle's clamp-load forcing caused (against the take-up simulated without it) and the
kind of judder (``kind_scores``: ``judder_kind``, ``forced_amplitude_m_s2``), and the verdict.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from clutch_judder.simulation.engagement import COLUMNS as SIGNALS
from clutch_judder.simulation.engagement import Engagement
from clutch_judder.model.driveline import build_driveline, contact_pressure_mpa
from clutch_judder.model.forcing import build_forcing
from clutch_judder.model.friction import FrictionCurve
from clutch_judder.model.friction_surface import FrictionSurface
from clutch_judder.model.linear import TakeUpModes
from clutch_judder.scoring.fit import score_signals
from clutch_judder.scoring.kind import forced_split, judder_kind
from clutch_judder.scoring.spectrum import band_peak_amplitude
from clutch_judder.scoring.verdict import fail_reason, verdict, verdict_limits
from clutch_judder.scoring.window import takeup_window
from clutch_judder.settings import ScoringSettings, Thresholds
from clutch_judder.scoring.stability import (AGREEMENTS, stability_agreement,
                                             stability_explanation, take_up_stability)

# Column kinds: who fills the column of a result record.
RUN = "run"          # the inputs that distinguish a run (pipeline.base_fields)
OUTCOME = "outcome"  # how the run ended (pipeline.execute_run, archive.failed_record)
SCORE = "score"      # score_take_up: what the engagement measured
SOLVER = "solver"    # score_take_up: the integration's counts
KINDS = (RUN, OUTCOME, SCORE, SOLVER)
DTYPES = ("string", "float64", "int64", "int8")

# Points at which the local gradient is sampled over the reached slip range.
GRADIENT_SAMPLES = 201


@dataclass(frozen=True)
class Column:
    """One column of a table the tool writes: name, kind, dtype, unit ('' for none), meaning."""

    name: str
    kind: str
    dtype: str
    unit: str
    description: str


RESULT_COLUMNS: tuple[Column, ...] = (
    Column("run_id", RUN, "string", "", "run identifier <material>__<driver>__<variant>; "
           "a launch of a series: <series_id>__L01, __L02, ..."),
    Column("series_id", RUN, "string", "", "the run id of the launch series the row belongs "
           "to (= run_id for a single engagement)"),
    Column("launch", RUN, "int64", "1", "1-based index of the launch within its series (1 "
           "for a single engagement)"),
    Column("campaign", RUN, "string", "", "campaign name"),
    Column("material", RUN, "string", "", "material id"),
    Column("material_name", RUN, "string", "", "material display name"),
    Column("material_revision", RUN, "string", "", "material file revision"),
    Column("material_sha256", RUN, "string", "", "SHA-256 of the material file"),
    Column("driver", RUN, "string", "", "driver profile name"),
    Column("driver_shape", RUN, "string", "", "pedal release shape"),
    Column("variant", RUN, "string", "", "vehicle variant name"),
    Column("pedal_release_s", RUN, "float64", "s", "pedal release duration"),
    Column("throttle", RUN, "float64", "1", "accelerator held during take-up: 0 = governed "
           "idle, 1 = maximum governed speed"),
    Column("status", OUTCOME, "string", "", "'ok' or 'failed'"),
    Column("error", OUTCOME, "string", "", "one-line failure reason, '' when ok"),
    Column("dmu_dv_s_m", SCORE, "float64", "s/m",
           "mean friction gradient dmu/dv over the slip range reached"),
    Column("dmu_dv_min_s_m", SCORE, "float64", "s/m",
           "most negative local dmu/dv within the slip range reached"),
    Column("slip_speed_max_m_s", SCORE, "float64", "m/s", "largest slip speed of the take-up"),
    Column("dominant_frequency_hz", SCORE, "float64", "Hz",
           "dominant judder-band frequency of the primary signal"),
    Column("amplitude_m_s2", SCORE, "float64", "m/s^2", "judder amplitude of the vehicle "
           "acceleration: mean of the oscillation envelope over the slip window, at the "
           "dominant frequency"),
    Column("peak_amplitude_m_s2", SCORE, "float64", "m/s^2", "judder amplitude of the "
           "vehicle acceleration as a driver feels it: half peak-to-peak of the signal "
           "band-passed to the judder band (zero-phase Butterworth) over the take-up"),
    Column("amplitude_end_m_s2", SCORE, "float64", "m/s^2",
           "oscillation envelope at the end of the slip window"),
    Column("gearbox_frequency_hz", SCORE, "float64", "Hz",
           "dominant judder-band frequency of the gearbox speed"),
    Column("gearbox_amplitude_rpm", SCORE, "float64", "rpm",
           "judder amplitude of the gearbox input speed"),
    Column("growth_rate_1_s", SCORE, "float64", "1/s",
           "growth rate of the oscillation envelope during slip"),
    Column("transient_amplitude_m_s2", SCORE, "float64", "m/s^2", "amplitude of the "
           "oscillation excited at contact (first period of the slip window)"),
    Column("takeup_start_s", SCORE, "float64", "s", "time of first transmitted torque"),
    Column("lockup_time_s", SCORE, "float64", "s", "time of lock-up, NaN if never"),
    Column("slip_window_s", SCORE, "float64", "s", "the slip window: lock-up minus the first "
           "transmitted torque (NaN if never locked); shorter than "
           "scoring.MIN_JUDDER_WINDOW_S it holds no judder and its envelope is not judged"),
    Column("peak_clamp_load_n", SCORE, "float64", "N", "largest clamp load in the slip window "
           "(the linear analysis uses it)"),
    Column("min_clamp_load_n", SCORE, "float64", "N", "smallest clamp load during slip"),
    Column("slip_energy_j", SCORE, "float64", "J",
           "energy dissipated by clutch slip over the run"),
    Column("linear_frequency_hz", SCORE, "float64", "Hz", "judder-mode frequency of the "
           "linearised slipping driveline at peak_clamp_load_n and dmu_dv_s_m (the mode "
           "frequency the forced split fits; it moves little along a take-up, while at a "
           "strongly self-excited instant the mode can leave the band)"),
    Column("damping_ratio", SCORE, "float64", "1", "judder-mode damping ratio at the least "
           "stable of the slip window's instants, each linearised with its local dmu/dv, "
           "interface temperature, contact pressure and clamp load (eq. 5 friction damping "
           "included; scoring/stability.py); < 0 is self-excited"),
    Column("critical_dmu_dv_s_m", SCORE, "float64", "s/m", "friction gradient at which the "
           "judder mode is undamped, at peak_clamp_load_n (the strictest over the window: "
           "-c/F_n is nearest zero at the largest clamp load)"),
    Column("critical_margin_s_m", SCORE, "float64", "s/m", "smallest local margin over the "
           "slip window's instants: local dmu/dv minus the critical gradient at that "
           "instant's clamp load; < 0 is self-excited (exactly when damping_ratio < 0)"),
    Column("least_stable_critical_dmu_dv_s_m", SCORE, "float64", "s/m", "critical gradient at "
           "the clamp load of the least stable instant"),
    Column("linear_growth_rate_1_s", SCORE, "float64", "1/s", "growth rate of the judder "
           "mode at the least stable instant, Re(eigenvalue): the linear counterpart of "
           "growth_rate_1_s"),
    Column("least_stable_slip_speed_m_s", SCORE, "float64", "m/s",
           "slip speed at the take-up's least stable instant"),
    Column("least_stable_dmu_dv_s_m", SCORE, "float64", "s/m", "local dmu/dv of the friction "
           "law at the least stable instant (its slip speed, temperature and pressure)"),
    Column("least_stable_temperature_c", SCORE, "float64", "degC",
           "friction-interface temperature at the least stable instant"),
    Column("least_stable_pressure_mpa", SCORE, "float64", "MPa",
           "contact pressure at the least stable instant"),
    Column("self_excited_s", SCORE, "float64", "s", "how long during the slip window the "
           "judder mode was self-excited (local critical margin < 0)"),
    Column("self_excited_slip_min_m_s", SCORE, "float64", "m/s", "lowest slip speed at which "
           "the mode was self-excited; NaN if never"),
    Column("self_excited_slip_max_m_s", SCORE, "float64", "m/s", "highest slip speed at which "
           "the mode was self-excited; NaN if never"),
    Column("linear_buildup_np", SCORE, "float64", "Np", "largest envelope growth the linear "
           "analysis predicts over any stretch of the slip window: the integral of the "
           "local Re(eigenvalue) over time, maximised over intervals (1 Np = a factor e); 0 "
           "if never self-excited"),
    Column("mean_slope_damping_ratio", SCORE, "float64", "1", "informative: the judder-mode "
           "damping ratio from the mean slope dmu_dv_s_m at peak_clamp_load_n (what "
           "damping_ratio was before issue 18)"),
    Column("stability_agreement", SCORE, "string", "", "whether the linear answer "
           "(damping_ratio) and the simulated envelope (growth_rate_1_s) agree: " +
           ", ".join(f"'{a}'" for a in AGREEMENTS) + "; '' when not analysed "
           "(docs/stability.md)"),
    Column("stability_explanation", SCORE, "string", "", "one sentence on what the stability "
           "analysis found (stability.stability_explanation of the record)"),
    Column("judder_kind", SCORE, "string", "", "which judder the take-up shows: "
           "'self-excited' (the envelope grows, growth_rate_1_s > 0, while the judder mode "
           "is self-excited where the take-up is least stable), 'forced' (the part the "
           "clamp-load forcing caused, forced_amplitude_m_s2, is at least [thresholds] "
           "judder_floor_m_s2), 'both', 'transient' (above the floor, neither: the contact "
           "jolt decaying), 'none' (peak_amplitude_m_s2 below the floor); '' for a failed "
           "run; docs/forcing.md"),
    Column("forced_amplitude_m_s2", SCORE, "float64", "m/s^2", "judder the forcing caused: "
           "half peak-to-peak over the take-up of the band-passed difference between the "
           "vehicle acceleration and that of the same take-up simulated without the forcing; "
           "proportional to the runout at small runout; NaN when the vehicle has no forcing"),
    Column("temperature_beyond_data_c", SCORE, "float64", "degC", "how far the friction-"
           "interface temperature lay outside the material's measured temperature range "
           "(mu held at the end node there); 0 inside, or for a material without a "
           "temperature axis"),
    Column("pressure_beyond_data_mpa", SCORE, "float64", "MPa", "how far the contact "
           "pressure at peak_clamp_load_n lay outside the material's measured pressure range "
           "(mu held at the end node there); 0 inside, or for a material without a pressure "
           "axis"),
    Column("interface_temperature_max_c", SCORE, "float64", "degC", "peak friction-interface "
           "temperature of the engagement: the hotter of the flywheel and pressure-plate faces "
           "(model/thermal.py)"),
    Column("interface_temperature_min_c", SCORE, "float64", "degC", "coldest friction-"
           "interface temperature of the slip window"),
    Column("contact_pressure_max_mpa", SCORE, "float64", "MPa", "contact pressure at "
           "peak_clamp_load_n"),
    Column("verdict", SCORE, "string", "", "'pass', 'fail', or '' when not scored"),
    Column("fail_reason", SCORE, "string", "", "the verdict limits a run broke, with its "
           "values (e.g. 'damping_ratio -0.18 < 0'; '; ' between two), from "
           "scoring.fail_reason over every [thresholds] max_/min_ limit; '' when it passed "
           "or was not scored"),
    Column("n_steps", SOLVER, "int64", "1", "solver steps"),
    Column("n_rhs", SOLVER, "int64", "1", "right-hand-side evaluations"),
    Column("n_events", SOLVER, "int64", "1", "stick/slip events located"),
    Column("wall_time_s", OUTCOME, "float64", "s",
           "wall-clock time of the run (not deterministic)"),
)

# Unit and description of each engagement signal (engagement.COLUMNS); ``stuck`` is 0/1.
TIMESERIES_UNITS: dict[str, tuple[str, str]] = {
    "time_s": ("s", "time from the start of the run"),
    "pedal_travel": ("1", "pedal travel, 1 = fully pressed"),
    "throttle": ("1", "throttle position"),
    "plate_lift_mm": ("mm", "pressure plate lift; 0 = lining touches the uncompressed "
                            "cushion, < 0 = cushion compressed"),
    "clamp_load_n": ("N", "clamp load"),
    "engine_speed_rpm": ("rpm", "engine speed"),
    "disc_speed_rpm": ("rpm", "clutch disc speed"),
    "gearbox_speed_rpm": ("rpm", "gearbox input speed"),
    "wheel_speed_rpm": ("rpm", "wheel speed"),
    "vehicle_speed_m_s": ("m/s", "vehicle speed"),
    "vehicle_accel_m_s2": ("m/s^2", "vehicle acceleration"),
    "slip_speed_m_s": ("m/s", "slip speed at the mean friction radius"),
    "friction_torque_nm": ("N m", "clutch friction torque"),
    "engine_torque_nm": ("N m", "engine torque"),
    "damper_torque_nm": ("N m", "torsional damper torque"),
    "stuck": ("1", "1 while the clutch is locked up, else 0"),
    "interface_temperature_c": ("degC", "friction-interface temperature: the hotter face "
                                "(model/thermal.py)"),
    "flywheel_face_temperature_c": ("degC", "flywheel friction-face temperature "
                                    "(model/thermal.py)"),
    "plate_face_temperature_c": ("degC", "pressure-plate friction-face temperature "
                                 "(model/thermal.py)"),
}
INTEGER_SIGNALS = ("stuck",)


def columns_of(*kinds: str) -> tuple[str, ...]:
    """Names of the results columns of the given kinds, in on-disk order."""
    return tuple(c.name for c in RESULT_COLUMNS if c.kind in kinds)


def result_column(name: str) -> Column:
    """The registry entry of one results column (KeyError if there is none)."""
    for column in RESULT_COLUMNS:
        if column.name == name:
            return column
    raise KeyError(name)


def timeseries_columns() -> tuple[Column, ...]:
    """The time-series columns: ``run_id`` then every ``engagement.COLUMNS`` signal."""
    signals = tuple(Column(name, "signal", "int8" if name in INTEGER_SIGNALS else "float64",
                           *TIMESERIES_UNITS[name]) for name in SIGNALS)
    return (Column("run_id", RUN, "string", "", "run identifier"),) + signals


# --------------------------------------------------------------------------- assembly

def score_take_up(eng: Engagement, vehicle, curve: FrictionCurve | FrictionSurface,
                  scoring: ScoringSettings = ScoringSettings(),
                  thresholds: Thresholds = Thresholds()) -> dict:
    """Every ``score`` and ``solver`` column of one engagement (README "Results columns").

    ``vehicle`` is the run's ``physics.vehicle.Vehicle``; ``curve`` the friction law the run
    used (the stability columns read it at each instant's slip speed, interface temperature
    and contact pressure, ``stability.take_up_stability``; the mean slope at the interface
    temperature and contact pressure of the peak clamp load); ``scoring`` gives the judder
    band [Hz], ``thresholds`` the verdict's limits.
    """
    ts = eng.signals  # the time histories by name (arrays), not the DataFrame
    t = ts["time_s"]
    start_s, end_s, locked = takeup_window(t, ts["friction_torque_nm"], ts["stuck"])
    signals = score_signals(t, ts["vehicle_accel_m_s2"], ts["gearbox_speed_rpm"],
                            (start_s, end_s, locked), scoring.band_hz)
    inside = (t >= start_s) & (t <= end_s) if math.isfinite(start_s) else np.zeros(t.size, bool)
    slip = np.abs(ts["slip_speed_m_s"][inside])
    clamp = ts["clamp_load_n"][inside]
    torque = np.abs(ts["friction_torque_nm"][inside])
    v_lo = 0.0 if locked else float(slip.min()) if slip.size else math.nan
    v_hi = float(slip.max()) if slip.size else math.nan
    peak_clamp = float(clamp.max()) if clamp.size else math.nan
    driveline = build_driveline(vehicle.parameters)
    conditions = friction_conditions(curve, driveline, peak_clamp,
                                     _window_temperatures(ts, inside, clamp, vehicle))
    gradient, gradient_min = _reached_gradients(conditions["slice"], v_lo, v_hi)
    local = stability_scores(ts, (start_s, end_s, locked), curve, TakeUpModes(
        driveline, peak_clamp), (gradient, float(torque.mean()) if torque.size else 0.0),
        signals, vehicle)
    peak = band_peak_amplitude(t, ts["vehicle_accel_m_s2"], (start_s, end_s, locked),
                               scoring.band_hz)
    record = {
        "dmu_dv_s_m": gradient, "dmu_dv_min_s_m": gradient_min, "slip_speed_max_m_s": v_hi,
        **{name: signals[name] for name in _SIGNAL_SCORES},
        "peak_amplitude_m_s2": peak,
        "takeup_start_s": start_s, "lockup_time_s": end_s if locked else math.nan,
        "slip_window_s": end_s - start_s if locked else math.nan,
        "peak_clamp_load_n": peak_clamp,
        "min_clamp_load_n": float(clamp.min()) if clamp.size else math.nan,
        "slip_energy_j": eng.energy_j["clutch_friction_j"],
        **local,
        "temperature_beyond_data_c": conditions["temperature_beyond_data_c"],
        "pressure_beyond_data_mpa": conditions["pressure_beyond_data_mpa"],
        "interface_temperature_max_c": _skipna_max(ts["interface_temperature_c"]),
        "interface_temperature_min_c": conditions["coldest_c"],
        "contact_pressure_max_mpa": conditions["pressure_mpa"],
        **solver_counts(eng),
    }
    record.update(kind_scores(eng, (start_s, end_s, locked), record, scoring, thresholds))
    record["verdict"] = verdict(record, thresholds)
    record["stability_explanation"] = stability_explanation(record)
    record["fail_reason"] = fail_reason(record, verdict_limits(thresholds))
    return record


# The columns that are ``scoring.score_signals`` values under the same name.
_SIGNAL_SCORES = ("dominant_frequency_hz", "amplitude_m_s2", "amplitude_end_m_s2",
                  "gearbox_frequency_hz", "gearbox_amplitude_rpm", "growth_rate_1_s",
                  "transient_amplitude_m_s2")


def least_stable_damping_ratio(record) -> float:
    """The judder mode's damping ratio [-] where the take-up is least stable (< 0: the mode
    is self-excited there): the one stability input of ``judder_kind``.

    ``record``: the run's score columns so far: ``damping_ratio``, the mode at the least
    stable of the take-up's instants (``stability.take_up_stability``, issue 18 A).
    """
    return float(record["damping_ratio"])


def kind_scores(eng: Engagement, window, record, scoring: ScoringSettings,
                thresholds: Thresholds) -> dict:
    """``judder_kind`` and ``forced_amplitude_m_s2`` of one take-up (``scoring.judder_kind``).

    ``record``: the run's other score columns (``peak_amplitude_m_s2``, ``growth_rate_1_s``
    and the stability of ``least_stable_damping_ratio``). The forced part is the difference
    between the take-up and its counterfactual without the forcing
    (``Engagement.unforced_accel_m_s2``, ``scoring.forced_split``); NaN when the vehicle has
    no forcing.
    """
    ts = eng.signals
    forced = math.nan
    if eng.unforced_accel_m_s2 is not None:
        forced = forced_split(ts["time_s"], ts["vehicle_accel_m_s2"], eng.unforced_accel_m_s2,
                              window, scoring.band_hz).forced_amplitude
    kind = judder_kind(record["peak_amplitude_m_s2"], record["growth_rate_1_s"],
                       least_stable_damping_ratio(record), forced,
                       thresholds.judder_floor_m_s2)
    return {"judder_kind": kind, "forced_amplitude_m_s2": forced}


def stability_scores(ts, window, law, shared: TakeUpModes, mean_slope: tuple[float, float],
                     signals: dict, vehicle) -> dict:
    """The stability columns of one take-up: the linear analysis along it
    (``stability.take_up_stability``), the mean-slope figures at the peak clamp load
    (``mean_slope`` = (mean dmu/dv [s/m], mean transmitted torque [N m])) and the agreement
    with the envelope's growth (``signals``: ``score_signals``' result)."""
    local = take_up_stability(ts, window, law, shared,
                              vehicle.parameters.thermal.initial_temperature)
    mean = mean_slope_assessment(shared, mean_slope[0], shared.reference_clamp_n,
                                 mean_slope[1])
    return {**local,
            "linear_frequency_hz": mean["frequency_hz"],
            "critical_dmu_dv_s_m": mean["critical_dmu_dv_s_m"],
            "mean_slope_damping_ratio": mean["damping_ratio"],
            "stability_agreement": stability_agreement(
                local["damping_ratio"], signals["growth_rate_1_s"], local["linear_buildup_np"],
                signals["n_cycles"], build_forcing(vehicle.parameters.forcing).active)}


def mean_slope_assessment(shared: TakeUpModes, dmu_dv_s_m: float, peak_clamp_n: float,
                          mean_torque_nm: float) -> dict:
    """The judder mode's frequency [Hz], damping ratio and critical gradient [s/m] at the peak
    clamp load [N] with the mean gradient [s/m] and the damper stage of the mean torque [N m]
    (``linear.assess_judder``'s figures to the bit; NaN without a positive clamp load)."""
    if not peak_clamp_n > 0.0:
        return {"frequency_hz": math.nan, "damping_ratio": math.nan,
                "critical_dmu_dv_s_m": math.nan}
    mode = shared.mode(dmu_dv_s_m, peak_clamp_n, mean_torque_nm)
    return {"frequency_hz": mode.frequency_hz, "damping_ratio": mode.damping_ratio,
            "critical_dmu_dv_s_m": shared.critical_gradient(peak_clamp_n, mean_torque_nm)}


def _skipna_max(values: np.ndarray) -> float:
    """The largest value, NaN skipped (as pandas' ``Series.max``); NaN if none is left."""
    if np.isnan(values).any():
        values = values[~np.isnan(values)]
    return float(values.max()) if values.size else math.nan


def solver_counts(eng: Engagement) -> dict:
    """The ``solver`` columns: steps, right-hand-side calls and located events."""
    stats = eng.solver_stats
    return {"n_steps": stats.n_steps, "n_rhs": stats.n_rhs, "n_events": stats.n_events}


def _window_temperatures(ts, inside, clamp, vehicle) -> tuple[float, float, float]:
    """Interface temperature [degC] at the slip window's peak clamp load, and its minimum
    and maximum over the window (the vehicle's initial temperature when it is empty)."""
    temps = ts["interface_temperature_c"][inside]
    start = vehicle.parameters.thermal.initial_temperature
    if not temps.size:
        return start, start, start
    # No node can cool below both its start and the ambient (heat only flows down to it):
    # a coldest value under that is the solver's tolerance (~1e-8 K), not a temperature the
    # lining saw, and must not flag a cold start at the data's lowest temperature.
    floor = min(start, vehicle.parameters.thermal.ambient_temperature)
    return (float(temps[int(np.argmax(clamp))]), max(float(temps.min()), floor),
            float(temps.max()))


def friction_conditions(law, driveline, peak_clamp_n: float,
                        temperatures_c: tuple[float, float, float]) -> dict:
    """The friction law's mu(v) slice at the run's conditions, and how far they lay outside
    its data: ``slice``, ``coldest_c`` [degC] (the window's coldest interface),
    ``pressure_mpa`` [MPa] (at the peak clamp load; NaN without one),
    ``temperature_beyond_data_c`` [degC], ``pressure_beyond_data_mpa`` [MPa].

    The conditions: the contact pressure at the peak clamp load of the slip window, where
    the mean-slope analysis is made, and the interface temperature at that instant
    (``temperatures_c[0]``, from the thermal model); the temperature flag uses the window's
    coldest and hottest interface (``temperatures_c[1:]``), whichever lies further out. Lower
    pressures at the start of take-up, where little torque is transmitted, are not counted.
    A mu(v) law is its own slice and lies inside on both axes.
    """
    at_peak_c, coldest_c, hottest_c = temperatures_c
    pressure_mpa = (contact_pressure_mpa(peak_clamp_n, driveline)
                    if math.isfinite(peak_clamp_n) else None)
    _, beyond_t, beyond_p = law.valid_range.beyond(None, hottest_c, pressure_mpa)
    beyond_t = max(beyond_t, law.valid_range.beyond(None, coldest_c, None)[1])
    slice_pressure = pressure_mpa if pressure_mpa is not None else 0.0
    return {"slice": law.at(at_peak_c, slice_pressure), "coldest_c": coldest_c,
            "pressure_mpa": pressure_mpa if pressure_mpa is not None else math.nan,
            "temperature_beyond_data_c": beyond_t,
            "pressure_beyond_data_mpa": beyond_p if pressure_mpa is not None else math.nan}


def _reached_gradients(curve: FrictionCurve, v_lo: float, v_hi: float) -> tuple[float, float]:
    """Mean and most negative local dmu/dv [s/m] over the slip range a run reached."""
    if not (math.isfinite(v_lo) and math.isfinite(v_hi)):
        return math.nan, math.nan
    v = np.linspace(v_lo, max(v_hi, v_lo), GRADIENT_SAMPLES)
    return curve.mean_gradient(v_lo, v_hi), float(np.min(curve.dmu_dv_at(v)))
