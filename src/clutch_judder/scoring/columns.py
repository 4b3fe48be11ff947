"""The column registry: every column of the tables the tool writes, declared once.

``RESULT_COLUMNS`` declares every results column (name, kind, dtype, unit, description and
the value an archive written before the column existed reads it with), in on-disk order.
The archive schema (``archive.schema.result_schema``), the archive reader's fill-in of a
missing column, the README table test, the report's units and ``regress`` read it; nothing
else lists the columns. ``TIMESERIES_SIGNALS`` declares each engagement signal
(``engagement.COLUMNS``) the same way, from which the archive's time-series schema is derived.

Extending: ``register_column`` adds a column (a new score: with a producer,
``scoring.record.register_score_producer``); the archive's schemas are derived from the
registry when asked (``registry_version`` tells a cache when to derive them again).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

from clutch_judder.scoring.stability import AGREEMENTS
from clutch_judder.simulation.engagement import COLUMNS as SIGNALS

# Column kinds: who fills the column of a result record.
RUN = "run"          # the inputs that distinguish a run (pipeline.base_fields)
OUTCOME = "outcome"  # how the run ended (pipeline.execute_run, archive.schema.failed_record)
SCORE = "score"      # a score producer (scoring.record): what the engagement measured
SOLVER = "solver"    # a score producer (scoring.record): the integration's counts
SIGNAL = "signal"    # a time-series column
KINDS = (RUN, OUTCOME, SCORE, SOLVER)
DTYPES = ("string", "float64", "int64", "int8")


@dataclass(frozen=True)
class CopyOf:
    """A column's default rule: an archive written before the column existed reads it as a
    copy of the column ``source`` (which must be declared before it)."""

    source: str


@dataclass(frozen=True)
class Column:
    """One column of a table the tool writes: name, kind, dtype, unit ('' for none), meaning.

    ``default``: what an archive written before the column existed reads in it: a value of
    the column's dtype (the same in every row), or a rule (``CopyOf``); None: the column is
    required, and a file without it is an error.
    """

    name: str
    kind: str
    dtype: str
    unit: str
    description: str
    default: Any = None


RESULT_COLUMNS: list[Column] = [
    Column("run_id", RUN, "string", "", "run identifier <material>__<driver>__<variant>; "
           "a launch of a series: <series_id>__L01, __L02, ..."),
    Column("series_id", RUN, "string", "", "the run id of the launch series the row belongs "
           "to (= run_id for a single engagement)",
           default=CopyOf("run_id")),
    Column("launch", RUN, "int64", "1", "1-based index of the launch within its series (1 "
           "for a single engagement)",
           default=1),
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
           "scoring.MIN_JUDDER_WINDOW_S it holds no judder and its envelope is not judged",
           default=math.nan),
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
           "the clamp load of the least stable instant",
           default=math.nan),
    Column("linear_growth_rate_1_s", SCORE, "float64", "1/s", "growth rate of the judder "
           "mode at the least stable instant, Re(eigenvalue): the linear counterpart of "
           "growth_rate_1_s",
           default=math.nan),
    Column("least_stable_slip_speed_m_s", SCORE, "float64", "m/s",
           "slip speed at the take-up's least stable instant",
           default=math.nan),
    Column("least_stable_dmu_dv_s_m", SCORE, "float64", "s/m", "local dmu/dv of the friction "
           "law at the least stable instant (its slip speed, temperature and pressure)",
           default=math.nan),
    Column("least_stable_temperature_c", SCORE, "float64", "degC",
           "friction-interface temperature at the least stable instant",
           default=math.nan),
    Column("least_stable_pressure_mpa", SCORE, "float64", "MPa",
           "contact pressure at the least stable instant",
           default=math.nan),
    Column("self_excited_s", SCORE, "float64", "s", "how long during the slip window the "
           "judder mode was self-excited (local critical margin < 0)",
           default=math.nan),
    Column("self_excited_slip_min_m_s", SCORE, "float64", "m/s", "lowest slip speed at which "
           "the mode was self-excited; NaN if never",
           default=math.nan),
    Column("self_excited_slip_max_m_s", SCORE, "float64", "m/s", "highest slip speed at which "
           "the mode was self-excited; NaN if never",
           default=math.nan),
    Column("linear_buildup_np", SCORE, "float64", "Np", "largest envelope growth the linear "
           "analysis predicts over any stretch of the slip window: the integral of the "
           "local Re(eigenvalue) over time, maximised over intervals (1 Np = a factor e); 0 "
           "if never self-excited",
           default=math.nan),
    Column("mean_slope_damping_ratio", SCORE, "float64", "1", "informative: the judder-mode "
           "damping ratio from the mean slope dmu_dv_s_m at peak_clamp_load_n (what "
           "damping_ratio was before issue 18)",
           default=CopyOf("damping_ratio")),
    Column("stability_agreement", SCORE, "string", "", "whether the linear answer "
           "(damping_ratio) and the simulated envelope (growth_rate_1_s) agree: " +
           ", ".join(f"'{a}'" for a in AGREEMENTS) + "; '' when not analysed "
           "(docs/stability.md)",
           default=""),
    Column("stability_explanation", SCORE, "string", "", "one sentence on what the stability "
           "analysis found (stability.stability_explanation of the record)",
           default=""),
    Column("judder_kind", SCORE, "string", "", "which judder the take-up shows: "
           "'self-excited' (the envelope grows, growth_rate_1_s > 0, while the judder mode "
           "is self-excited where the take-up is least stable), 'forced' (the part the "
           "clamp-load forcing caused, forced_amplitude_m_s2, is at least [thresholds] "
           "judder_floor_m_s2), 'both', 'transient' (above the floor, neither: the contact "
           "jolt decaying), 'none' (peak_amplitude_m_s2 below the floor); '' for a failed "
           "run; docs/forcing.md",
           default=""),
    Column("forced_amplitude_m_s2", SCORE, "float64", "m/s^2", "judder the forcing caused: "
           "half peak-to-peak over the take-up of the band-passed difference between the "
           "vehicle acceleration and that of the same take-up simulated without the forcing; "
           "proportional to the runout at small runout; NaN when the vehicle has no forcing",
           default=math.nan),
    Column("temperature_beyond_data_c", SCORE, "float64", "degC", "how far the friction-"
           "interface temperature lay outside the material's measured temperature range "
           "(mu held at the end node there); 0 inside, or for a material without a "
           "temperature axis",
           default=math.nan),
    Column("pressure_beyond_data_mpa", SCORE, "float64", "MPa", "how far the contact "
           "pressure at peak_clamp_load_n lay outside the material's measured pressure range "
           "(mu held at the end node there); 0 inside, or for a material without a pressure "
           "axis",
           default=math.nan),
    Column("interface_temperature_max_c", SCORE, "float64", "degC", "peak friction-interface "
           "temperature of the engagement: the hotter of the flywheel and pressure-plate faces "
           "(model/thermal.py)",
           default=math.nan),
    Column("interface_temperature_min_c", SCORE, "float64", "degC", "coldest friction-"
           "interface temperature of the slip window",
           default=math.nan),
    Column("contact_pressure_max_mpa", SCORE, "float64", "MPa", "contact pressure at "
           "peak_clamp_load_n",
           default=math.nan),
    Column("verdict", SCORE, "string", "", "'pass', 'fail', or '' when not scored"),
    Column("fail_reason", SCORE, "string", "", "the verdict limits a run broke, with its "
           "values (e.g. 'damping_ratio -0.18 < 0'; '; ' between two), from "
           "scoring.fail_reason over every [thresholds] max_/min_ limit; '' when it passed "
           "or was not scored",
           default=""),
    Column("n_steps", SOLVER, "int64", "1", "solver steps"),
    Column("n_rhs", SOLVER, "int64", "1", "right-hand-side evaluations"),
    Column("n_events", SOLVER, "int64", "1", "stick/slip events located"),
    Column("wall_time_s", OUTCOME, "float64", "s",
           "wall-clock time of the run (not deterministic)"),
]


# Each engagement signal (engagement.COLUMNS order is the stored order); ``stuck`` is 0/1.
_SIGNALS: dict[str, tuple[str, str, Any]] = {
    "time_s": ("s", "time from the start of the run", None),
    "pedal_travel": ("1", "pedal travel, 1 = fully pressed", None),
    "throttle": ("1", "throttle position", None),
    "plate_lift_mm": ("mm", "pressure plate lift; 0 = lining touches the uncompressed "
                            "cushion, < 0 = cushion compressed", None),
    "clamp_load_n": ("N", "clamp load", None),
    "engine_speed_rpm": ("rpm", "engine speed", None),
    "disc_speed_rpm": ("rpm", "clutch disc speed", None),
    "gearbox_speed_rpm": ("rpm", "gearbox input speed", None),
    "wheel_speed_rpm": ("rpm", "wheel speed", None),
    "vehicle_speed_m_s": ("m/s", "vehicle speed", None),
    "vehicle_accel_m_s2": ("m/s^2", "vehicle acceleration", None),
    "slip_speed_m_s": ("m/s", "slip speed at the mean friction radius", None),
    "friction_torque_nm": ("N m", "clutch friction torque", None),
    "engine_torque_nm": ("N m", "engine torque", None),
    "damper_torque_nm": ("N m", "torsional damper torque", None),
    "stuck": ("1", "1 while the clutch is locked up, else 0", None),
    # issue 12: an archive written before the thermal model holds no temperatures (NaN)
    "interface_temperature_c": ("degC", "friction-interface temperature: the hotter face "
                                "(model/thermal.py)", math.nan),
    "flywheel_face_temperature_c": ("degC", "flywheel friction-face temperature "
                                    "(model/thermal.py)", math.nan),
    "plate_face_temperature_c": ("degC", "pressure-plate friction-face temperature "
                                 "(model/thermal.py)", math.nan),
}
INTEGER_SIGNALS = ("stuck",)

TIMESERIES_SIGNALS: tuple[Column, ...] = tuple(
    Column(name, SIGNAL, "int8" if name in INTEGER_SIGNALS else "float64", unit, text, default)
    for name, (unit, text, default) in ((n, _SIGNALS[n]) for n in SIGNALS))

# Unit and description of each engagement signal, by name.
TIMESERIES_UNITS: dict[str, tuple[str, str]] = {
    c.name: (c.unit, c.description) for c in TIMESERIES_SIGNALS}

_VERSION = [0]  # bumped by every change of RESULT_COLUMNS (register_column, unregister_column)


def registry_version() -> int:
    """A number that changes whenever a column is registered or removed: what a cache of
    anything derived from the registry (the archive's schemas) is keyed on."""
    return _VERSION[0]


def register_column(column: Column) -> Column:
    """Add ``column`` to ``RESULT_COLUMNS`` (at the end of the on-disk order); returns it.

    A score or solver column needs a producer that fills it
    (``scoring.record.register_score_producer``); give it a ``default`` so archives written
    before it still read. An existing name is an error (``ValueError``).
    """
    if column.kind not in KINDS or column.dtype not in DTYPES:
        raise ValueError(f"column {column.name!r}: kind {column.kind!r} / dtype "
                         f"{column.dtype!r} not one of {KINDS} / {DTYPES}")
    if any(c.name == column.name for c in RESULT_COLUMNS):
        raise ValueError(f"column {column.name!r} is already registered")
    RESULT_COLUMNS.append(column)
    _VERSION[0] += 1
    return column


def unregister_column(name: str) -> None:
    """Remove a column ``register_column`` added (a test's toy column); KeyError if none."""
    RESULT_COLUMNS.remove(result_column(name))
    _VERSION[0] += 1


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
    return (Column("run_id", RUN, "string", "", "run identifier"),) + TIMESERIES_SIGNALS
