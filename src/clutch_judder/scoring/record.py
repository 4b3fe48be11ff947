"""The scores of one engagement: the registered score producers and their assembly.

``score_take_up`` fills the ``score`` and ``solver`` columns of ``scoring.columns`` by running
the registered producers in order (``SCORE_PRODUCERS``). Each producer declares the columns
it fills and returns exactly those; it reads the take-up (``TakeUp``: the engagement, the
model the run integrated, the judder window and what several producers share) and the
record of the producers before it. The built-in producers: the reached friction gradients
of the material's curve, the signal fits of ``scoring.fit`` (the judder band's
oscillation), the band-passed peak amplitude, the take-up window, the linear analysis along
the take-up (``stability``: the least stable instant, how long the mode was self-excited,
the consistency contract) with the mean-slope figure of ``model.linear`` at the peak clamp
load, the friction data's range and the interface temperatures, the solver counts, the kind
of judder (``kind_scores``: the part of the oscillation the clamp-load forcing caused,
against the take-up simulated without it), the verdict, the stability sentence and the fail
reason.

A new score column: declare it (``columns.register_column`` or an entry in
``RESULT_COLUMNS``, with its default for older archives) and register its producer
(``register_score_producer``); neither ``score_take_up`` nor the archive changes.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Callable

import numpy as np

from clutch_judder.model.driveline import Driveline, Model, contact_pressure_mpa
from clutch_judder.model.friction import FrictionCurve
from clutch_judder.model.linear import TakeUpModes
from clutch_judder.scoring.columns import SCORE, SOLVER, result_column
from clutch_judder.scoring.fit import score_signals
from clutch_judder.scoring.kind import forced_split, judder_kind
from clutch_judder.scoring.spectrum import band_peak_amplitude
from clutch_judder.scoring.stability import (NAN_COLUMNS, stability_agreement,
                                             stability_explanation, take_up_stability)
from clutch_judder.scoring.verdict import fail_reason, verdict, verdict_limits
from clutch_judder.scoring.window import takeup_window
from clutch_judder.settings import ScoringSettings, Thresholds
from clutch_judder.simulation.engagement import Engagement

# Points at which the local gradient is sampled over the reached slip range.
GRADIENT_SAMPLES = 201


# --------------------------------------------------------------------------- the take-up

@dataclass(frozen=True)
class TakeUp:
    """What a score producer reads: one engagement, the model it ran and the settings, with
    the quantities several producers share, computed once (``take_up``).

    ``window``: (take-up start [s], lock-up or end [s], locked); ``inside``: the samples of
    that window; ``slip`` [m/s], ``clamp`` [N], ``torque`` [N m]: the slip speed, clamp load
    and friction torque inside it (magnitudes); ``v_lo``, ``v_hi``: the reached slip range
    [m/s]; ``peak_clamp_n``: the largest clamp load inside it [N]; ``signals``:
    ``score_signals``' fits; ``conditions``: ``friction_conditions``; ``modes``: the
    ``TakeUpModes`` of the driveline at the peak clamp load.
    """

    eng: Engagement
    model: Model
    scoring: ScoringSettings
    thresholds: Thresholds
    window: tuple[float, float, bool]
    inside: np.ndarray
    slip: np.ndarray
    clamp: np.ndarray
    torque: np.ndarray
    v_lo: float
    v_hi: float
    peak_clamp_n: float
    signals: dict
    conditions: dict
    modes: TakeUpModes

    @property
    def ts(self) -> dict:
        """The time histories by name (``Engagement.signals``: arrays)."""
        return self.eng.signals

    @property
    def driveline(self) -> Driveline:
        """The driveline the run integrated (``Engagement.model``)."""
        return self.model.driveline


def take_up(eng: Engagement, scoring: ScoringSettings, thresholds: Thresholds) -> TakeUp:
    """The ``TakeUp`` of one engagement; ``eng.model`` is the model the run integrated."""
    if eng.model is None:
        raise ValueError("the engagement carries no model (Engagement.model): score an "
                         "engagement that simulation.engagement.simulate returned")
    ts = eng.signals
    t = ts["time_s"]
    start_s, end_s, locked = takeup_window(t, ts["friction_torque_nm"], ts["stuck"])
    signals = score_signals(t, ts["vehicle_accel_m_s2"], ts["gearbox_speed_rpm"],
                            (start_s, end_s, locked), scoring.band_hz)
    inside = (t >= start_s) & (t <= end_s) if math.isfinite(start_s) else np.zeros(t.size, bool)
    slip = np.abs(ts["slip_speed_m_s"][inside])
    clamp = ts["clamp_load_n"][inside]
    peak_clamp = float(clamp.max()) if clamp.size else math.nan
    model = eng.model
    conditions = friction_conditions(model.law, model.driveline, peak_clamp,
                                     _window_temperatures(ts, inside, clamp, model))
    return TakeUp(
        eng=eng, model=model, scoring=scoring, thresholds=thresholds,
        window=(start_s, end_s, locked), inside=inside, slip=slip, clamp=clamp,
        torque=np.abs(ts["friction_torque_nm"][inside]),
        v_lo=0.0 if locked else float(slip.min()) if slip.size else math.nan,
        v_hi=float(slip.max()) if slip.size else math.nan, peak_clamp_n=peak_clamp,
        signals=signals, conditions=conditions, modes=TakeUpModes(model.driveline, peak_clamp))


# --------------------------------------------------------------------------- the registry

@dataclass(frozen=True)
class ScoreProducer:
    """A registered score producer: ``fill(take_up, record)`` returns exactly ``columns``
    (``record``: the columns of the producers before it, by name)."""

    name: str
    columns: tuple[str, ...]
    fill: Callable[[TakeUp, dict], dict]


SCORE_PRODUCERS: list[ScoreProducer] = []


def register_score_producer(name: str, columns, fill: Callable[[TakeUp, dict], dict],
                            before: str | None = None) -> ScoreProducer:
    """Register ``fill`` as the producer of ``columns`` (each a ``score`` or ``solver``
    column of ``RESULT_COLUMNS`` that no other producer fills); it runs after the producers
    registered so far, or just before the one named ``before``. Returns the entry
    (``unregister_score_producer`` removes it). A bad declaration is a ``ValueError``."""
    columns = tuple(columns)
    for column in columns:
        try:
            kind = result_column(column).kind
        except KeyError:
            raise ValueError(f"producer {name!r}: {column!r} is not a results column "
                             "(register the Column first)") from None
        if kind not in (SCORE, SOLVER):
            raise ValueError(f"producer {name!r}: {column!r} is a {kind} column, not a "
                             "score or solver column")
    taken = {c: p.name for p in SCORE_PRODUCERS for c in p.columns}
    clash = [f"{c} ({taken[c]})" for c in columns if c in taken]
    if clash or any(p.name == name for p in SCORE_PRODUCERS) or len(set(columns)) < len(columns):
        raise ValueError(f"producer {name!r}: name or columns already registered {clash}")
    producer = ScoreProducer(name, columns, fill)
    names = [p.name for p in SCORE_PRODUCERS]
    SCORE_PRODUCERS.insert(names.index(before) if before is not None else len(names), producer)
    return producer


def unregister_score_producer(name: str) -> None:
    """Remove the producer registered as ``name`` (a test's toy producer); KeyError if none."""
    for producer in SCORE_PRODUCERS:
        if producer.name == name:
            SCORE_PRODUCERS.remove(producer)
            return
    raise KeyError(name)


def score_take_up(eng: Engagement, scoring: ScoringSettings = ScoringSettings(),
                  thresholds: Thresholds = Thresholds()) -> dict:
    """Every ``score`` and ``solver`` column of one engagement (README "Results columns"):
    the registered producers' columns, in their order.

    ``eng``: the engagement, carrying the model the run integrated (``Engagement.model``:
    its driveline, forcing, thermal network and friction law, which the stability columns
    read at each instant's slip speed, interface temperature and contact pressure);
    ``scoring`` gives the judder band [Hz], ``thresholds`` the verdict's limits.
    """
    context = take_up(eng, scoring, thresholds)
    record: dict = {}
    for producer in SCORE_PRODUCERS:
        values = producer.fill(context, record)
        if values.keys() != set(producer.columns):
            raise ValueError(f"score producer {producer.name!r} returned "
                             f"{sorted(values)}, declared {sorted(producer.columns)}")
        record.update(values)
    return record


# --------------------------------------------------------------------------- the producers

def _gradients(tu: TakeUp, record: dict) -> dict:
    """The friction gradients over the reached slip range, and its top."""
    gradient, gradient_min = _reached_gradients(tu.conditions["slice"], tu.v_lo, tu.v_hi)
    return {"dmu_dv_s_m": gradient, "dmu_dv_min_s_m": gradient_min,
            "slip_speed_max_m_s": tu.v_hi}


# The columns that are ``fit.score_signals`` values under the same name (a measured launch's
# row takes the same ones: logs/scoring.py).
SIGNAL_SCORES = ("dominant_frequency_hz", "amplitude_m_s2", "amplitude_end_m_s2",
                 "gearbox_frequency_hz", "gearbox_amplitude_rpm", "growth_rate_1_s",
                 "transient_amplitude_m_s2")


def _signal_fit(tu: TakeUp, record: dict) -> dict:
    """The judder band's oscillation fits (``score_signals``)."""
    return {name: tu.signals[name] for name in SIGNAL_SCORES}


def _peak_amplitude(tu: TakeUp, record: dict) -> dict:
    """The band-passed peak amplitude of the vehicle acceleration [m/s^2]."""
    return {"peak_amplitude_m_s2": band_peak_amplitude(
        tu.ts["time_s"], tu.ts["vehicle_accel_m_s2"], tu.window, tu.scoring.band_hz)}


def _window(tu: TakeUp, record: dict) -> dict:
    """The take-up window, its clamp loads and the slip energy."""
    start_s, end_s, locked = tu.window
    return {"takeup_start_s": start_s, "lockup_time_s": end_s if locked else math.nan,
            "slip_window_s": end_s - start_s if locked else math.nan,
            "peak_clamp_load_n": tu.peak_clamp_n,
            "min_clamp_load_n": float(tu.clamp.min()) if tu.clamp.size else math.nan,
            "slip_energy_j": tu.eng.energy_j["clutch_friction_j"]}


STABILITY_COLUMNS = (*NAN_COLUMNS, "self_excited_s", "linear_buildup_np",
                     "linear_frequency_hz", "critical_dmu_dv_s_m", "mean_slope_damping_ratio",
                     "stability_agreement")


def _stability(tu: TakeUp, record: dict) -> dict:
    """The stability columns (``stability_scores``) at the mean gradient of ``record``."""
    mean_torque = float(tu.torque.mean()) if tu.torque.size else 0.0
    return stability_scores(tu.ts, tu.window, tu.model, tu.modes,
                            (record["dmu_dv_s_m"], mean_torque), tu.signals)


def _friction_data(tu: TakeUp, record: dict) -> dict:
    """How far the run lay outside the friction data, and its interface temperatures."""
    conditions = tu.conditions
    return {"temperature_beyond_data_c": conditions["temperature_beyond_data_c"],
            "pressure_beyond_data_mpa": conditions["pressure_beyond_data_mpa"],
            "interface_temperature_max_c": _skipna_max(tu.ts["interface_temperature_c"]),
            "interface_temperature_min_c": conditions["coldest_c"],
            "contact_pressure_max_mpa": conditions["pressure_mpa"]}


def _solver(tu: TakeUp, record: dict) -> dict:
    """The integration's counts (``solver_counts``)."""
    return solver_counts(tu.eng)


def _kind(tu: TakeUp, record: dict) -> dict:
    """The kind of judder and its forced part (``kind_scores``)."""
    return kind_scores(tu.eng, tu.window, record, tu.scoring, tu.thresholds)


def _verdict(tu: TakeUp, record: dict) -> dict:
    """'pass' or 'fail' against the run's limits (``scoring.verdict.verdict``)."""
    return {"verdict": verdict(record, tu.thresholds)}


def _explanation(tu: TakeUp, record: dict) -> dict:
    """One sentence on the stability (``stability.stability_explanation``)."""
    return {"stability_explanation": stability_explanation(record)}


def _fail_reason(tu: TakeUp, record: dict) -> dict:
    """The limits the run broke, with values (``scoring.verdict.fail_reason``)."""
    return {"fail_reason": fail_reason(record, verdict_limits(tu.thresholds))}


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


def stability_scores(ts, window, model: Model, shared: TakeUpModes,
                     mean_slope: tuple[float, float], signals: dict) -> dict:
    """The stability columns of one take-up: the linear analysis along it
    (``stability.take_up_stability`` with the model's friction law and initial interface
    temperature), the mean-slope figures at the peak clamp load (``mean_slope`` = (mean
    dmu/dv [s/m], mean transmitted torque [N m])) and the agreement with the envelope's
    growth (``signals``: ``score_signals``' result; the model's forcing)."""
    local = take_up_stability(ts, window, model.law, shared, model.thermal.initial_c)
    mean = mean_slope_assessment(shared, mean_slope[0], shared.reference_clamp_n,
                                 mean_slope[1])
    return {**local,
            "linear_frequency_hz": mean["frequency_hz"],
            "critical_dmu_dv_s_m": mean["critical_dmu_dv_s_m"],
            "mean_slope_damping_ratio": mean["damping_ratio"],
            "stability_agreement": stability_agreement(
                local["damping_ratio"], signals["growth_rate_1_s"], local["linear_buildup_np"],
                signals["n_cycles"], model.forcing.active)}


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


def _window_temperatures(ts, inside, clamp, model: Model) -> tuple[float, float, float]:
    """Interface temperature [degC] at the slip window's peak clamp load, and its minimum
    and maximum over the window (the model's initial temperature when it is empty)."""
    temps = ts["interface_temperature_c"][inside]
    start = model.thermal.initial_c
    if not temps.size:
        return start, start, start
    # No node can cool below both its start and the ambient (heat only flows down to it):
    # a coldest value under that is the solver's tolerance (~1e-8 K), not a temperature the
    # lining saw, and must not flag a cold start at the data's lowest temperature.
    floor = min(start, model.thermal.ambient_c)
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


# The built-in producers, in the order they run (and their columns' order in a record).
for _name, _columns, _fill in (
        ("friction gradients", ("dmu_dv_s_m", "dmu_dv_min_s_m", "slip_speed_max_m_s"),
         _gradients),
        ("signal fit", SIGNAL_SCORES, _signal_fit),
        ("peak amplitude", ("peak_amplitude_m_s2",), _peak_amplitude),
        ("window", ("takeup_start_s", "lockup_time_s", "slip_window_s", "peak_clamp_load_n",
                    "min_clamp_load_n", "slip_energy_j"), _window),
        ("stability", STABILITY_COLUMNS, _stability),
        ("friction data", ("temperature_beyond_data_c", "pressure_beyond_data_mpa",
                           "interface_temperature_max_c", "interface_temperature_min_c",
                           "contact_pressure_max_mpa"), _friction_data),
        ("solver counts", ("n_steps", "n_rhs", "n_events"), _solver),
        ("judder kind", ("judder_kind", "forced_amplitude_m_s2"), _kind),
        ("verdict", ("verdict",), _verdict),
        ("stability explanation", ("stability_explanation",), _explanation),
        ("fail reason", ("fail_reason",), _fail_reason)):
    register_score_producer(_name, _columns, _fill)
del _name, _columns, _fill
