"""The settings of a run, as plain frozen dataclasses: integration, scoring, verdict
limits, execution.

They sit upstream of every stage (they import nothing of the package), so the campaign
loader can build them without importing the solver or the scorer, and the stages that use
them (``engagement``, ``scoring``, ``scores``) import them from here.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass

# The integrators ``engagement.simulate`` can run (``SimulationSettings.solver``): the names
# of ``simulation.engagement.SOLVERS_BY_NAME``, which ``engagement.register_solver`` extends.
SOLVERS = ("fast", "reference")


def set_solver_names(names: tuple[str, ...]) -> None:
    """Make ``names`` the solver names the loaders accept (``engagement.register_solver``
    calls it with the registry's names; nothing else should)."""
    global SOLVERS
    SOLVERS = tuple(names)


@dataclass(frozen=True)
class SimulationSettings:
    """Integration settings of one engagement.

    Attributes:
        duration_s: simulated time [s] (the paper: 6 s).
        output_rate_hz: sample rate of the stored time histories [Hz].
        rtol, atol: relative and absolute tolerances of the reference solver [-]; atol is
            for a state of unit magnitude and is scaled per state (solve/reference.py).
        solver: the integrator, one of ``SOLVERS``: "fast" (compiled, solve/fast.py, which
            sets its own tolerances and ignores rtol and atol) or "reference" (the oracle).
    """

    duration_s: float = 6.0
    output_rate_hz: float = 1000.0
    rtol: float = 1e-7
    atol: float = 1e-8
    solver: str = "fast"

    def __post_init__(self) -> None:
        if self.solver not in SOLVERS:
            raise ValueError(f"unknown solver {self.solver!r}; expected one of {SOLVERS}")


@dataclass(frozen=True)
class ScoringSettings:
    """How a run is scored.

    Attributes:
        band_hz: judder band (low, high) [Hz]; the paper's 5-20 Hz by default.
    """

    band_hz: tuple[float, float] = (5.0, 20.0)


# Perception floor of fore-aft vibration at the 7 Hz judder mode [m/s^2, peak]: ISO 2631-1:1997
# Annex C (perception): 50 % of alert, fit persons just detect a frequency-weighted vibration
# of 0.015 m/s^2 peak; the fore-aft weighting Wd is |H_t| = 0.29 at 7 Hz (its a-v transition
# f3 = f4 = 2 Hz, Q4 = 0.63), so the unweighted peak is 0.015 / 0.29 = 0.052, taken as 0.05.
JUDDER_FLOOR_M_S2 = 0.05

# The two sides of a verdict limit: a field ``max_<column>`` / ``min_<column>`` of
# ``Thresholds`` bounds the results column ``<column>`` from above / below.
LIMIT_KINDS = ("max", "min")


@dataclass(frozen=True)
class Thresholds:
    """Pass/fail limits for a campaign's verdict, and the floor of the judder kind.

    Every field named ``max_<column>`` / ``min_<column>`` is a verdict limit on the results
    column ``<column>`` (``limits``); a limit that is None is not judged.

    Attributes:
        max_amplitude_m_s2: largest acceptable judder amplitude of the vehicle acceleration
            (``amplitude_m_s2``, the fitted envelope's mean over the slip window) [m/s^2].
        min_damping_ratio: smallest acceptable linear damping ratio of the judder mode [-].
        max_peak_amplitude_m_s2: largest acceptable band-passed peak of the vehicle
            acceleration over the take-up (``peak_amplitude_m_s2``) [m/s^2]; None (the
            default): not judged. The limit that catches forced judder, a burst while the
            slip frequency sweeps through the judder mode, which the envelope mean averages
            away (docs/forcing.md, "The verdict").
        judder_floor_m_s2: below this peak judder-band acceleration a run's ``judder_kind``
            is "none" (``JUDDER_FLOOR_M_S2``: the perception threshold); not a verdict limit.
    """

    max_amplitude_m_s2: float = 0.3
    min_damping_ratio: float = 0.0
    max_peak_amplitude_m_s2: float | None = None
    judder_floor_m_s2: float = JUDDER_FLOOR_M_S2

    def limits(self) -> tuple[tuple[str, str, str, float], ...]:
        """(field name, "max" | "min", results column, value) of every limit that is set."""
        found = []
        for field in dataclasses.fields(self):
            kind, _, column = field.name.partition("_")
            value = getattr(self, field.name)
            if kind in LIMIT_KINDS and value is not None:
                found.append((field.name, kind, column, float(value)))
        return tuple(found)


# Default wall-time limit of one run [s]. The slowest run of the shipped campaigns takes
# 2.3 s with the reference solver on the 2-core development machine under load
# (bench/bench_run_times.py, campaigns/*.toml, Dec 2026); 60 s is 26 times that, room for a
# loaded or slower machine and for longer campaigns, yet a hung run is noticed in a minute.
DEFAULT_RUN_TIMEOUT_S = 60.0


@dataclass(frozen=True)
class ExecutionSettings:
    """How a campaign's runs are executed (campaign ``[execution]``), not what they compute.

    ``run_timeout_s`` [s]: wall-time limit of one run, from when a worker takes it; a run
    over it is stopped and recorded as failed.
    """

    run_timeout_s: float = DEFAULT_RUN_TIMEOUT_S


# Which runs keep their time histories in the archive (campaign ``[archive] timeseries``).
TIMESERIES_KEEP = ("all", "worst", "failing", "none")
# Default: the worst 20 runs. A 1,000-run campaign then stores ~20 histories (a few MB)
# instead of 1,000, and the report's detail sections (bounded to about as many) can all be
# drawn; 20 covers every run of the shipped campaigns (12 and fewer runs).
DEFAULT_WORST_N = 20


@dataclass(frozen=True)
class ArchiveSettings:
    """What a campaign's archive keeps (campaign ``[archive]``); scores are always kept.

    ``timeseries``: which runs keep their time histories: "all"; "worst" (the ``worst_n``
    worst runs: verdict 'fail' first, then by judder amplitude); "failing" (every run scored
    'fail'); "none" (scores only). ``worst_n`` [runs] is used by "worst".
    """

    timeseries: str = "worst"
    worst_n: int = DEFAULT_WORST_N

    def __post_init__(self):
        if self.timeseries not in TIMESERIES_KEEP:
            raise ValueError(f"timeseries must be one of {', '.join(TIMESERIES_KEEP)}; "
                             f"got {self.timeseries!r}")
        if isinstance(self.worst_n, bool) or not isinstance(self.worst_n, int) \
                or self.worst_n < 1:
            raise ValueError(f"worst_n must be a whole number of runs >= 1, got {self.worst_n!r}")


# ------------------------------------------------------------------------ bounds before work
# Limits checked where a campaign file (``campaign.expand.load_campaign``) or a command's options
# (``simulate``) are read, so that work that can only end in a MemoryError, or a campaign far
# beyond any measured one, is refused in one error line before anything is created. Each
# limit states its reason; README "Limits" lists them.

# Longest simulated time of one engagement [s]. An engagement lasts seconds (the paper: 6 s;
# the longest shipped campaign: 11 s); a run costs 0.04-0.6 s of wall time per 6 s simulated
# (bench/bench_run_times.py), so 600 s is at most ~60 s, the default run time limit.
MAX_DURATION_S = 600.0

# Highest output sample rate of the stored time histories [Hz]: 5,000 times the judder band's
# upper edge (20 Hz), far above the model's highest mode (hundreds of Hz); a faster rate only
# interpolates the same solution at more points (the solver's steps do not depend on it).
MAX_OUTPUT_RATE_HZ = 100_000.0

# Most output samples of one run (duration_s x output_rate_hz). Each sample holds 17 signal
# columns (float64 while a run is scored: 136 B), so one run's histories are at most ~140 MB
# in a worker and ~70 MB of float32 in the archive, with two workers well inside a few GB;
# the default (6 s at 1,000 Hz) is 6,000 samples.
MAX_SAMPLES_PER_RUN = 1_000_000

# Shortest pedal release and throttle ramp [s]. A pedal release or throttle opening faster
# than 1 ms is no human foot or actuator (a hasty release takes ~0.2 s); its rate
# (1 / duration) enters the actuation chain and the solver's breakpoints, and 1e-300 s
# overflows them.
MIN_TRANSITION_S = 1e-3

# Longest run id [characters]: ``timeseries/<id>.parquet`` and ``runs/<id>.result.parquet``
# plus the atomic writer's temporary suffix must fit a 255-byte file name.
MAX_RUN_ID_CHARS = 200

# Most result rows a campaign plans without ``--allow-large`` [rows]: ten times the largest
# measured campaign (bench/big_campaign.py, 1,000 runs). A larger matrix is most likely a
# glob or a sample count that matched more than meant (10^6 runs took 23.8 s and 1.5 GB
# only to list in --dry-run), so it must be confirmed.
MAX_CAMPAIGN_ROWS = 10_000


def duration_reason(duration_s: float) -> str | None:
    """Why a simulated time [s] (or a driver's time within it) is out of bounds
    (``MAX_DURATION_S``), or None."""
    if duration_s > MAX_DURATION_S:
        return (f"{duration_s:g} s exceeds the limit of {MAX_DURATION_S:g} s of simulated "
                "time per run (an engagement lasts seconds)")
    return None


def output_rate_reason(rate_hz: float) -> str | None:
    """Why an output sample rate [Hz] is out of bounds (``MAX_OUTPUT_RATE_HZ``), or None."""
    if rate_hz > MAX_OUTPUT_RATE_HZ:
        return (f"{rate_hz:g} Hz exceeds the limit of {MAX_OUTPUT_RATE_HZ:g} Hz "
                "(5,000 x the judder band's upper edge)")
    return None


def samples_reason(duration_s: float, rate_hz: float) -> str | None:
    """Why a run's output sample count (duration [s] x rate [Hz]) is out of bounds, or None."""
    samples = duration_s * rate_hz
    if samples > MAX_SAMPLES_PER_RUN:
        return (f"{duration_s:g} s at {rate_hz:g} Hz is {samples:.3g} samples per run, more "
                f"than the limit of {MAX_SAMPLES_PER_RUN:,} (duration_s x output_rate_hz)")
    return None


def transition_reason(time_s: float) -> str | None:
    """Why a pedal release or throttle ramp time [s] is out of bounds, or None."""
    if time_s < MIN_TRANSITION_S:
        return (f"{time_s:g} s is shorter than the limit of {MIN_TRANSITION_S:g} s "
                "(no foot or actuator moves faster)")
    if time_s > MAX_DURATION_S:
        return (f"{time_s:g} s exceeds the limit of {MAX_DURATION_S:g} s, the longest "
                "simulated time of a run")
    return None
