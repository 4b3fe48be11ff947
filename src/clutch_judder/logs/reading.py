"""Reading a measured launch: MDF4/MDF3 or CSV, channels by name, model units, one time base.

A log holds, per channel, samples with their own time stamps (loggers sample channels at
different rates). :func:`read_log` picks the channel named for each signal, converts its
unit (g or m/s^2; rpm or rad/s; % or mm or a fraction) and linearly interpolates every
channel onto one uniform time base: the acceleration channel's own median step from its
first sample inside the span every channel covers (a regularly logged acceleration, the
scored signal, keeps its samples), to the end of that span. Times count from the record's
start (the earliest time stamp of the channels read), so that a replay from t = 0 begins
where the logger did.

MDF files are read with ``asammdf`` (the optional extra ``log``; imported here only when an
MDF file is read). CSV logs follow the rig-CSV conventions (``rigcsv``: ``#`` comments, a
header naming the columns with the unit in brackets, ``,``/``;``/tab between cells, decimal
comma detected), one time column, and empty cells where a channel was not sampled.
"""

from __future__ import annotations

import hashlib
import math
import re
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from clutch_judder.errors import InputError
from clutch_judder.inputs.files import decode_text, read_limited
from clutch_judder.inputs.rigcsv import detect_decimal, header_and_rows, parse_number, split_unit

STANDARD_GRAVITY_M_S2 = 9.80665      # ISO 80000-3: 1 g
RAD_S_TO_RPM = 30.0 / math.pi
MDF_SUFFIXES = (".mf4", ".mdf", ".dat", ".mf3")
CSV_LOG_MAX_BYTES = 64 << 20         # 64 MiB: a 10-minute record of 6 channels at 1 kHz
MDF_LOG_MAX_BYTES = 1 << 30          # 1 GiB: a long logger session (read whole for its hash)
MIN_RATE_HZ = 50.0                   # the scoring needs > 2.5 x the band's 20 Hz top

# Accepted spellings of each unit (folded: lower case, no spaces, superscripts as ^n) and
# the factor to the model's unit: m/s^2, rpm, fraction of full travel (1 = pressed / open).
ACCEL_UNITS = {"m/s^2": 1.0, "m/s2": 1.0, "m/s/s": 1.0, "ms^-2": 1.0, "m*s^-2": 1.0,
               "m.s-2": 1.0, "ms-2": 1.0, "g": STANDARD_GRAVITY_M_S2}
SPEED_UNITS = {"rpm": 1.0, "1/min": 1.0, "min^-1": 1.0, "min-1": 1.0, "u/min": 1.0,
               "r/min": 1.0, "rev/min": 1.0, "rad/s": RAD_S_TO_RPM, "rad.s-1": RAD_S_TO_RPM}
TRAVEL_UNITS = {"%": 0.01, "1": 1.0, "-": 1.0}    # "mm": divided by the pedal stroke
TIME_UNITS = {"s": 1.0, "sec": 1.0, "ms": 1e-3}
_UNIT_SUFFIX = re.compile(r"\s*[\[(][^\])]*[\])]\s*$")   # "AccX [g]" -> "AccX"
KINDS = {"accel": ("an acceleration", ACCEL_UNITS), "speed": ("a speed", SPEED_UNITS),
         "travel": ("a travel", TRAVEL_UNITS)}


@dataclass(frozen=True)
class ChannelNames:
    """The log's channel name for each signal (matched case- and unit-suffix-insensitively).

    ``pedal`` and ``throttle`` are read only by the commands that drive the model.
    """

    accel: str = "vehicle_accel"
    engine_speed: str = "engine_speed"
    gearbox_speed: str = "gearbox_speed"
    pedal: str = "pedal_travel"
    throttle: str = "throttle"


# signal -> (ChannelNames field, option, kind, the model's unit)
SIGNALS = {"vehicle_accel_m_s2": ("accel", "--accel", "accel", "m/s^2"),
           "engine_speed_rpm": ("engine_speed", "--engine-speed", "speed", "rpm"),
           "gearbox_speed_rpm": ("gearbox_speed", "--gearbox-speed", "speed", "rpm"),
           "pedal_travel": ("pedal", "--pedal", "travel", "1"),
           "throttle": ("throttle", "--throttle", "travel", "1")}
SCORED = ("vehicle_accel_m_s2", "engine_speed_rpm", "gearbox_speed_rpm")
DRIVEN = SCORED + ("pedal_travel", "throttle")


@dataclass(frozen=True)
class RawChannel:
    """One channel as logged: name, unit as written, time stamps [s], samples."""

    name: str
    unit: str
    time_s: np.ndarray
    samples: np.ndarray


@dataclass(frozen=True)
class ChannelUse:
    """Which channel gave a signal: its name, unit in the log, sample rate [Hz], count."""

    signal: str
    channel: str
    unit: str
    rate_hz: float
    samples: int

    def line(self) -> str:
        """One line for the CLI: ``vehicle_accel_m_s2 <- 'AccX' [g], 200 Hz, 640 samples``."""
        return (f"{self.signal} <- '{self.channel}' [{self.unit}], {self.rate_hz:.4g} Hz, "
                f"{self.samples} samples")


@dataclass(frozen=True)
class MeasuredLog:
    """A measured launch on one uniform time base, in the model's units.

    ``signals``: ``time_s`` [s] and each signal read (``SIGNALS`` names: m/s^2, rpm, pedal
    travel and throttle as fractions); ``used``: the channel of each signal; ``path``,
    ``sha256`` (hex digest of the file's bytes), ``format`` ('MDF4', 'MDF3' or 'CSV').
    """

    signals: dict
    used: tuple[ChannelUse, ...]
    path: Path
    sha256: str
    format: str


def fold_unit(unit: str) -> str:
    """A unit as compared: lower case, no spaces, superscripts and '**' as '^'."""
    folded = unit.strip().lower().replace(" ", "").replace("**", "^")
    return folded.replace("\u00b2", "^2").replace("\u207b\u00b9", "^-1").replace("\u00b9", "")


def unit_factor(unit: str, kind: str, source: Path, channel: str,
                pedal_stroke_mm: float | None) -> float:
    """Factor from the logged unit of a channel of ``kind`` to the model's unit."""
    what, units = KINDS[kind]
    folded = fold_unit(unit)
    if kind == "travel" and folded == "mm" and pedal_stroke_mm:
        return 1.0 / pedal_stroke_mm
    if folded in units:
        return units[folded]
    accepted = ", ".join(sorted(units)) + (", mm" if kind == "travel" else "")
    raise InputError(source, f"channel '{channel}'", f"unit '{unit}' is not {what} unit this "
                     f"tool reads ({accepted})")


def _match(available: list[str], wanted: str) -> int | None:
    """Index of the channel named ``wanted`` (exactly, else case-/unit-suffix-insensitively)."""
    if wanted in available:
        return available.index(wanted)
    folded = " ".join(wanted.lower().split())
    hits = [i for i, name in enumerate(available)
            if " ".join(name.lower().split()) == folded or split_unit(name)[0] == folded]
    return hits[0] if len(hits) == 1 else None


def pick_channel(channels: list[RawChannel], wanted: str, option: str,
                 source: Path) -> RawChannel:
    """The channel named ``wanted``; InputError listing what the log has otherwise."""
    index = _match([c.name for c in channels], wanted)
    if index is None:
        names = ", ".join(f"'{c.name}'" for c in channels[:40])
        raise InputError(source, option, f"no channel named '{wanted}' in the log (it has "
                         f"{names})")
    return channels[index]


def _checked_time(channel: RawChannel, source: Path) -> None:
    t = channel.time_s
    if t.size < 2:
        raise InputError(source, f"channel '{channel.name}'", f"has {t.size} samples; a "
                         "launch needs a record")
    bad = np.flatnonzero(~(np.diff(t) > 0.0))
    if bad.size or not np.all(np.isfinite(t)):
        at = float(t[bad[0] + 1]) if bad.size else math.nan
        raise InputError(source, f"channel '{channel.name}'", "time is not strictly "
                         f"increasing (at sample {int(bad[0]) + 1 if bad.size else '?'}, "
                         f"t = {at:g} s)")
    if not np.all(np.isfinite(channel.samples)):
        raise InputError(source, f"channel '{channel.name}'", "has non-finite samples")


def resample(channels: dict[str, tuple[RawChannel, float]], source: Path) -> dict:
    """Every channel (with its unit factor) on the acceleration channel's uniform step."""
    accel = channels["vehicle_accel_m_s2"][0]
    dt_s = float(np.median(np.diff(accel.time_s)))
    if not 1.0 / dt_s > MIN_RATE_HZ:
        raise InputError(source, f"channel '{accel.name}'", f"is sampled at {1 / dt_s:.3g} Hz;"
                         f" the scoring needs more than {MIN_RATE_HZ:g} Hz")
    start_s = max(float(c.time_s[0]) for c, _ in channels.values())
    end_s = min(float(c.time_s[-1]) for c, _ in channels.values())
    if not end_s - start_s > 10.0 * dt_s:
        raise InputError(source, None, f"the channels overlap over {max(end_s - start_s, 0):g} "
                         "s only; they must cover the same launch")
    origin_s = min(float(c.time_s[0]) for c, _ in channels.values())
    start_s = float(accel.time_s[np.searchsorted(accel.time_s, start_s)])  # on its grid
    t = start_s + dt_s * np.arange(int(math.floor((end_s - start_s) / dt_s + 1e-9)) + 1)
    out = {"time_s": t - origin_s}
    for signal, (channel, factor) in channels.items():
        out[signal] = np.interp(t, channel.time_s, channel.samples.astype(float)) * factor
    return out


def read_log(path: str | Path, names: ChannelNames = ChannelNames(),
             signals: tuple[str, ...] = SCORED,
             pedal_stroke_mm: float | None = None) -> MeasuredLog:
    """Read the ``signals`` of a measured launch (``MeasuredLog``), time from the record's
    start (the earliest time stamp of the channels read), sampled over the span they all
    cover.

    ``pedal_stroke_mm``: full pedal travel [mm], to read a pedal channel logged in mm.
    Raises InputError (one line: file, channel or option, reason) for a missing file or
    channel, an unknown unit, a non-increasing time, a record sampled too slowly.
    """
    path = Path(path)
    is_mdf = path.suffix.lower() in MDF_SUFFIXES
    data = read_limited(path, MDF_LOG_MAX_BYTES if is_mdf else CSV_LOG_MAX_BYTES)
    if is_mdf:
        fmt, raw = read_mdf_channels(path)
    else:
        fmt, raw = "CSV", csv_channels(decode_text(data, path), path)
    picked, used = {}, []
    for signal in signals:
        field, option, kind, _ = SIGNALS[signal]
        channel = pick_channel(raw, getattr(names, field), option, path)
        _checked_time(channel, path)
        picked[signal] = (channel, unit_factor(channel.unit, kind, path, channel.name,
                                               pedal_stroke_mm))
        rate = (channel.time_s.size - 1) / float(channel.time_s[-1] - channel.time_s[0])
        used.append(ChannelUse(signal, channel.name, channel.unit, rate, channel.time_s.size))
    return MeasuredLog(resample(picked, path), tuple(used), path,
                       hashlib.sha256(data).hexdigest(), fmt)


# --------------------------------------------------------------------------- MDF

def read_mdf_channels(path: Path) -> tuple[str, list[RawChannel]]:
    """('MDF4' or 'MDF3', every channel of an MDF file with its own time stamps)."""
    try:
        from asammdf import MDF
    except ImportError:
        raise InputError(path, None, "reading MDF needs asammdf: pip install "
                         "'clutch-judder[log]'") from None
    try:
        mdf = MDF(str(path))
    except Exception as exc:  # asammdf raises many kinds for a file that is not MDF
        raise InputError(path, None, f"not a readable MDF file ({type(exc).__name__}: "
                         f"{str(exc)[:120]})") from None
    try:
        version = str(mdf.version)
        channels = [_mdf_channel(mdf, name, entries[0])
                    for name, entries in mdf.channels_db.items()
                    if not _is_master(mdf, entries[0])]
    finally:
        mdf.close()
    return ("MDF4" if version.startswith("4") else "MDF3"), channels


def _is_master(mdf, entry) -> bool:
    group, index = entry
    return mdf.masters_db.get(group) == index


def _mdf_channel(mdf, name: str, entry) -> RawChannel:
    signal = mdf.get(name, group=entry[0], index=entry[1])
    return RawChannel(name, str(signal.unit or ""), np.asarray(signal.timestamps, float),
                      np.asarray(signal.samples, float))


# --------------------------------------------------------------------------- CSV

def csv_channels(text: str, path: Path, time_column: str = "time") -> list[RawChannel]:
    """The channels of a CSV log: each column against the time column, empty cells skipped
    (a channel logged at a lower rate leaves them); the time column's unit is s or ms."""
    delimiter, header_line, header, table, _ = header_and_rows(text, None, path)  # quoted cells
    if len(table) < 2:
        raise InputError(path, None, "a CSV log needs a header row and data rows")
    header = [cell.strip() for cell in header]
    decimal = detect_decimal([c for _, cells in table[:200] for c in cells], delimiter, None,
                             path)
    time_index = _match(header, time_column)
    if time_index is None:
        raise InputError(path, "time", f"no time column '{time_column}' in the header",
                         line=header_line)
    time_unit = split_unit(header[time_index])[1] or "s"
    if fold_unit(time_unit) not in TIME_UNITS:
        raise InputError(path, f"column '{header[time_index]}'", f"unit '{time_unit}' is not "
                         "a time unit this tool reads (s, ms)", line=header_line)
    scale = TIME_UNITS[fold_unit(time_unit)]
    columns = {i: ([], []) for i in range(len(header)) if i != time_index}
    for n, cells in table:
        t = parse_number(cells[time_index], decimal, path, header[time_index], n) * scale
        for i, (times, values) in columns.items():
            if i < len(cells) and cells[i].strip():
                times.append(t)
                values.append(parse_number(cells[i], decimal, path, header[i], n))
    return [RawChannel(_UNIT_SUFFIX.sub("", header[i]).strip(), split_unit(header[i])[1] or "",
                       np.asarray(times), np.asarray(values))
            for i, (times, values) in columns.items()]
