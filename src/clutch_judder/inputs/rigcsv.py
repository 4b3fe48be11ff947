"""Reading friction-rig CSV exports: mu against slip speed, as measured.

A rig export is a text table: optional ``#`` comment lines (the test conditions), one header
row naming the columns, then one row per measured point. Rigs write it with a comma, a
semicolon (usually with a decimal comma) or a tab between cells, the speed in m/s, rpm or
km/h, sweeps up and down with repeated speeds, and extra columns (temperature, pressure).
:func:`read_rig_csv` keeps all of that as measured - points in file order, repeats kept,
extra columns kept by name as text, comments verbatim - and converts only the speed, to m/s
at the mean friction radius (``v = omega R`` for rpm). Smoothing is not done here
(materials/smoothing.py does it, stating its method).

The file is untrusted: size-limited, UTF-8, no binary (inputs/files.py); every fault is one
:class:`~clutch_judder.errors.InputError` naming the file, the line and the column.
"""

from __future__ import annotations

import csv
import hashlib
import math
import re
from dataclasses import dataclass
from pathlib import Path

from clutch_judder.errors import InputError
from clutch_judder.inputs.files import decode_text, read_limited

# Physical range of a dry lining's mu [-] and the largest plausible slip speed [m/s]: the
# same limits, for the same reasons, as a material file's (materials.MU_MIN, MU_MAX and
# MAX_SLIP_SPEED_M_S: percent, sign and column mix-ups; a 0.15 m radius at 6000 rpm is 94 m/s).
MU_MIN = 0.05
MU_MAX = 1.0
MAX_SLIP_SPEED_M_S = 100.0
MIN_POINTS = 2                 # a material table needs two; smoothing asks for more itself

DELIMITERS = {",": ",", ";": ";", "\t": "\t", "tab": "\t", "comma": ",", "semicolon": ";"}
DECIMALS = (".", ",")
RPM_TO_RAD_S = 2.0 * math.pi / 60.0
KMH_TO_M_S = 1.0 / 3.6

# Units a header may carry, spelt as rigs spell them, mapped to the canonical name.
SPEED_UNITS = {"m/s": "m/s", "ms-1": "m/s", "ms^-1": "m/s", "m.s-1": "m/s", "m*s^-1": "m/s",
               "mps": "m/s", "rpm": "rpm", "1/min": "rpm", "min-1": "rpm", "min^-1": "rpm",
               "u/min": "rpm", "r/min": "rpm", "km/h": "km/h", "kmh": "km/h", "kph": "km/h",
               "km/hr": "km/h"}
DIMENSIONLESS = {"", "-", "1", "--", "()", "none"}

# Header words (lower case, micro sign folded to Greek mu) that mark a column's quantity.
SPEED_WORDS = {"speed", "slip", "sliding", "v", "vel", "velocity", "rpm", "n",
               "geschwindigkeit", "drehzahl", "vslip", "slipspeed"}
MU_WORDS = {"mu", "μ", "cof", "coefficient", "friction", "reibwert", "reibungszahl", "mue",
            "mu_kin", "muk"}
OTHER_WORDS = {"temp", "temperature", "temperatur", "t", "pressure", "druck", "p", "load",
               "force", "kraft", "torque", "moment", "time", "zeit", "cycle", "bar", "n_m",
               "nm", "power", "energy", "wear"}
_NUMBER = re.compile(r"[+-]?(?:\d+(?:\.\d*)?|\.\d+)(?:[eE][+-]?\d+)?")
_NOT_FINITE = re.compile(r"[+-]?(?:nan|inf|infinity)", re.IGNORECASE)
_UNIT_SUFFIX = re.compile(r"^(.*?)[\s_]*[\[(]([^\])]*)[\])]\s*$")
_DECIMAL_COMMA_CELL = re.compile(r"[+-]?\d*,\d+(?:[eE][+-]?\d+)?")
_DECIMAL_POINT_CELL = re.compile(r"[+-]?\d*\.\d+(?:[eE][+-]?\d+)?")


@dataclass(frozen=True)
class RigCurve:
    """The points of one rig export, as measured, speed converted to m/s.

    Attributes:
        speed_m_s: slip speed at the mean friction radius of each point, file order [m/s].
        mu: friction coefficient of each point [-].
        lines: 1-based file line of each point.
        extra: the other columns, ``(header name, cells as text)``, cells in point order.
        speed_column, mu_column: header names of the columns used.
        speed_unit: unit of the speed column in the file (m/s, rpm or km/h).
        friction_radius_m: radius used to convert rpm [m], or None.
        delimiter, decimal: cell separator and decimal separator of the file.
        comments: the ``#`` comment lines, verbatim, in file order (the test conditions).
        path: the file read; sha256: hex digest of its bytes.
        header, header_line: the header cells and their file line (for condition columns).
    """

    speed_m_s: tuple[float, ...]
    mu: tuple[float, ...]
    lines: tuple[int, ...]
    extra: tuple[tuple[str, tuple[str, ...]], ...]
    speed_column: str
    mu_column: str
    speed_unit: str
    friction_radius_m: float | None
    delimiter: str
    decimal: str
    comments: tuple[str, ...]
    path: Path
    sha256: str
    header: tuple[str, ...] = ()
    header_line: int | None = None

    def columns_note(self) -> str:
        """One line naming the columns used and the conversion (for the CLI to print)."""
        unit = self.speed_unit
        if unit == "rpm":
            unit = f"rpm, v = omega R with R = {self.friction_radius_m:g} m"
        return (f"speed from column '{self.speed_column}' [{unit}], mu from column "
                f"'{self.mu_column}'; {len(self.mu)} points" + self.unused_note())

    def unused_note(self) -> str:
        """The columns not used, with their range (a rig's test temperature or pressure is
        reported, not silently dropped: a mu(v) curve is read at every temperature)."""
        parts = []
        for name, cells in self.extra:
            values = []
            for cell in cells:
                try:
                    values.append(float(cell.replace(self.decimal, ".")))
                except ValueError:
                    pass
            span = (f" {min(values):g}-{max(values):g}" if values and min(values) != max(values)
                    else f" {values[0]:g}" if values else "")
            parts.append(f"'{name}'{span}")
        if not parts:
            return ""
        return ("; not used: " + ", ".join(parts) + " (the curve is taken as valid at every "
                "temperature and pressure; materials import --temperature-column / "
                "--pressure-column builds a mu(v, T, p) table)")


# --------------------------------------------------------------------------- header names

def _fold(text: str) -> str:
    """Lower case, micro sign as Greek mu, runs of white space as one space."""
    return " ".join(text.replace("\u00b5", "\u03bc").lower().split())


def split_unit(header_cell: str) -> tuple[str, str | None]:
    """``'Speed (rpm)'`` -> ``('speed', 'rpm')``; ``'mu'`` -> ``('mu', None)`` (folded)."""
    folded = _fold(header_cell)
    match = _UNIT_SUFFIX.match(folded)
    if not match:
        return folded, None
    return match.group(1).strip(), match.group(2).replace(" ", "")


def _words(name: str) -> set[str]:
    """The words of a folded column name (``'slip_speed'`` -> {'slip', 'speed'})."""
    return {word for word in re.split(r"[^\w\u03bc]+|_", name) if word} | {name}


def _quantity(header_cell: str) -> str | None:
    """'speed', 'mu', 'other' or None: what a header cell's name and unit say it holds."""
    name, unit = split_unit(header_cell)
    words = _words(name)
    if words & OTHER_WORDS:
        return "other"
    if unit in SPEED_UNITS:
        return "speed"
    is_speed, is_mu = bool(words & SPEED_WORDS), bool(words & MU_WORDS)
    if is_speed != is_mu:
        return "speed" if is_speed else "mu"     # a wrong unit is refused by _check_units
    if unit is not None and unit not in DIMENSIONLESS:
        return "other"
    return None


def _header_list(header: list[str]) -> str:
    return ", ".join(f"{i}: '{cell.strip()}'" for i, cell in enumerate(header))


def _pick_by_choice(header: list[str], choice: str | int, source: Path, field: str,
                    line: int) -> int:
    """0-based column given by index (int or digits) or by name (case/space/unit-insensitive)."""
    if isinstance(choice, str) and choice.strip().isdigit():
        choice = int(choice.strip())
    if isinstance(choice, int):
        if not 0 <= choice < len(header):
            raise InputError(source, field, f"column {choice} does not exist; the header has "
                             f"{len(header)} columns ({_header_list(header)})", line=line)
        return choice
    wanted = _fold(choice)
    for key in (lambda cell: _fold(cell), lambda cell: split_unit(cell)[0]):
        hits = [i for i, cell in enumerate(header) if key(cell) == wanted]
        if len(hits) == 1:
            return hits[0]
        if len(hits) > 1:
            raise InputError(source, field, f"'{choice}' names columns {hits}; give an index "
                             f"({_header_list(header)})", line=line)
    raise InputError(source, field, f"no column named '{choice}'; the header has "
                     f"{_header_list(header)}", line=line)


def _pick_default(header: list[str], quantity: str, source: Path, field: str,
                  line: int) -> int:
    """The one column whose header says it holds ``quantity``; otherwise refuse."""
    hits = [i for i, cell in enumerate(header) if _quantity(cell) == quantity]
    if len(hits) == 1:
        return hits[0]
    found = "no column of the header reads" if not hits else f"columns {hits} read"
    what = "slip speed" if quantity == "speed" else "friction coefficient mu"
    raise InputError(source, field, f"{found} as {what}; choose one with "
                     f"--{field.replace('_', '-')} NAME|INDEX ({_header_list(header)})",
                     line=line)


def pick_columns(header: list[str], speed_column: str | int | None,
                 mu_column: str | int | None, source: Path, line: int) -> tuple[int, int]:
    """0-based (speed, mu) column indices, given or recognised from the header names."""
    speed = (_pick_default(header, "speed", source, "speed_column", line)
             if speed_column is None else
             _pick_by_choice(header, speed_column, source, "speed_column", line))
    mu = (_pick_default(header, "mu", source, "mu_column", line) if mu_column is None else
          _pick_by_choice(header, mu_column, source, "mu_column", line))
    if speed == mu:
        raise InputError(source, "mu_column", f"column {mu} '{header[mu].strip()}' is also "
                         "the speed column", line=line)
    return speed, mu


# --------------------------------------------------------------------------- units

def canonical_speed_unit(unit: str, source: Path | str, field: str = "speed_unit") -> str:
    """'m/s', 'rpm' or 'km/h' for any accepted spelling; InputError otherwise."""
    folded = _fold(unit).replace(" ", "")
    if folded not in SPEED_UNITS:
        raise InputError(source, field, f"unknown speed unit '{unit}'; use m/s, rpm or km/h")
    return SPEED_UNITS[folded]


def _check_units(header: list[str], speed: int, mu: int, speed_unit: str, source: Path,
                 line: int) -> None:
    """A unit in the header must agree with ``speed_unit``; mu must be dimensionless."""
    speed_name = header[speed].strip()
    header_unit = split_unit(header[speed])[1]
    if header_unit is not None and header_unit not in DIMENSIONLESS:
        if header_unit not in SPEED_UNITS:
            raise InputError(source, "speed_unit", f"column '{speed_name}' is in "
                             f"'{header_unit}', not a speed unit this tool reads (m/s, rpm, "
                             "km/h)", line=line)
        if SPEED_UNITS[header_unit] != speed_unit:
            raise InputError(source, "speed_unit", f"column '{speed_name}' is in "
                             f"{SPEED_UNITS[header_unit]} but the speed unit given is "
                             f"{speed_unit}; pass --speed-unit {SPEED_UNITS[header_unit]}",
                             line=line)
    mu_unit = split_unit(header[mu])[1]
    if mu_unit is not None and mu_unit not in DIMENSIONLESS:
        raise InputError(source, "mu_column", f"column '{header[mu].strip()}' is in "
                         f"'{mu_unit}'; mu must be dimensionless", line=line)


# Plausible mean friction radii [m]: 5 mm, below the smallest wear-track radius of a
# pin-on-disc friction rig, to 300 mm, above the mean radius of the largest heavy-truck dry
# clutch (430 mm facing: ~0.18 m). A rig's rpm at 0.11 mm (a radius in m typed as mm) gives
# slip speeds 1,000 times too small and gradients of -3 s/m: refused, not silently used.
FRICTION_RADIUS_RANGE_M = (0.005, 0.3)


def speed_to_m_s(value: float, unit: str, friction_radius_m: float | None) -> float:
    """Slip speed in m/s at the mean friction radius from m/s, km/h or rpm (v = omega R)."""
    if unit == "rpm":
        return value * RPM_TO_RAD_S * friction_radius_m
    if unit == "km/h":
        return value * KMH_TO_M_S
    return value


def _check_radius(speed_unit: str, friction_radius_m: float | None, source: Path) -> None:
    if speed_unit != "rpm":
        if friction_radius_m is not None:
            raise InputError(source, "friction_radius_m", "is used only with speed unit rpm "
                             f"(the speed unit is {speed_unit})")
        return
    if friction_radius_m is None:
        raise InputError(source, "friction_radius_m", "a speed in rpm needs the mean friction "
                         "radius R [m] to give the slip speed v = omega R")
    if isinstance(friction_radius_m, bool) or not (
            FRICTION_RADIUS_RANGE_M[0] <= float(friction_radius_m) <= FRICTION_RADIUS_RANGE_M[1]):
        low, high = (1e3 * r for r in FRICTION_RADIUS_RANGE_M)
        value = float(friction_radius_m) if not isinstance(friction_radius_m, bool) else 0.0
        hint = ("; metres typed as millimetres?" if 0.0 < value < FRICTION_RADIUS_RANGE_M[0]
                else "; millimetres typed as metres?" if value > FRICTION_RADIUS_RANGE_M[1]
                else "")
        raise InputError(source, "friction_radius_m", f"{friction_radius_m!r} m "
                         f"({1e3 * value:g} mm) is not the mean friction radius of a clutch "
                         f"or a friction rig ({low:g}-{high:g} mm){hint}")


# --------------------------------------------------------------------------- lines and cells

def _split_lines(text: str) -> tuple[list[tuple[int, str]], list[str]]:
    """(line number, text) of each table line, and the ``#`` comment lines verbatim."""
    rows, comments = [], []
    for number, line in enumerate(text.splitlines(), start=1):
        if line.lstrip().startswith("#"):
            comments.append(line)
        elif line.strip():
            rows.append((number, line))
    return rows, comments


def detect_delimiter(header_line: str, given: str | None, source: Path, line: int) -> str:
    """The cell separator: given, else tab, semicolon or comma, first found in the header."""
    if given is not None:
        if given not in DELIMITERS:
            raise InputError(source, "delimiter", f"unknown delimiter {given!r}; use ',', ';' "
                             "or tab")
        return DELIMITERS[given]
    for candidate in ("\t", ";", ","):
        if candidate in header_line:
            return candidate
    raise InputError(source, "delimiter", "the header has one column and no ',', ';' or tab; "
                     "give the delimiter", line=line)


def detect_decimal(cells: list[str], delimiter: str, given: str | None, source: Path) -> str:
    """The decimal separator: given, else ',' if numeric cells use it and none use '.'."""
    if given is not None:
        if given not in DECIMALS:
            raise InputError(source, "decimal", f"unknown decimal separator {given!r}; use "
                             "'.' or ','")
        decimal = given
    else:
        commas = any(_DECIMAL_COMMA_CELL.fullmatch(c.strip()) for c in cells)
        points = any(_DECIMAL_POINT_CELL.fullmatch(c.strip()) for c in cells)
        if commas and points:
            raise InputError(source, "decimal", "cells use both '.' and ',' as decimal "
                             "separator; give the decimal separator")
        decimal = "," if commas else "."
    if decimal == "," and delimiter == ",":
        raise InputError(source, "decimal", "a decimal comma needs ';' or tab between cells")
    return decimal


def parse_number(cell: str, decimal: str, source: Path, field: str, line: int) -> float:
    """A finite number from one cell written with ``decimal``; InputError otherwise."""
    text = cell.strip()
    if not text:
        raise InputError(source, field, "missing value", line=line)
    if _NOT_FINITE.fullmatch(text):
        raise InputError(source, field, f"'{text}' is not a finite number", line=line)
    other = "," if decimal == "." else "."
    if other in text:
        raise InputError(source, field, f"'{text[:40]}' uses '{other}' but the file's decimal "
                         f"separator is '{decimal}'", line=line)
    normal = text.replace(",", ".")
    if not _NUMBER.fullmatch(normal):
        raise InputError(source, field, f"'{text[:40]}' is not a number", line=line)
    value = float(normal)
    if not math.isfinite(value):
        raise InputError(source, field, f"'{text[:40]}' is not a finite number", line=line)
    return value


def _cells(line: str, delimiter: str) -> list[str]:
    return next(csv.reader([line], delimiter=delimiter))


# --------------------------------------------------------------------------- points

def _check_point(speed_m_s: float, mu: float, source: Path, fields: tuple[str, str],
                 line: int) -> None:
    if speed_m_s < 0:
        raise InputError(source, fields[0], f"slip speed {speed_m_s:g} m/s is negative",
                         line=line)
    if speed_m_s > MAX_SLIP_SPEED_M_S:
        raise InputError(source, fields[0], f"slip speed {speed_m_s:g} m/s is above "
                         f"{MAX_SLIP_SPEED_M_S:g} m/s (wrong speed unit?)", line=line)
    if not MU_MIN <= mu <= MU_MAX:
        raise InputError(source, fields[1], f"friction coefficient {mu:g} is outside the "
                         f"physical range [{MU_MIN:g}, {MU_MAX:g}] of a dry clutch lining",
                         line=line)


def _read_points(rows: list[tuple[int, list[str]]], columns: tuple[int, int], header: list[str],
                 units: tuple[str, str, float | None], source: Path):
    """Speeds [m/s], mu [-], lines and the extra columns' cells of the data rows."""
    speed_col, mu_col = columns
    decimal, speed_unit, radius = units
    fields = (f"column '{header[speed_col].strip()}'", f"column '{header[mu_col].strip()}'")
    speeds, mus, lines = [], [], []
    extra_cols = [i for i in range(len(header)) if i not in columns]
    extra = {i: [] for i in extra_cols}
    for line, cells in rows:
        if len(cells) > len(header) and any(c.strip() for c in cells[len(header):]):
            raise InputError(source, None, f"row has {len(cells)} cells but the header has "
                             f"{len(header)}", line=line)
        values = [parse_number(cells[c] if c < len(cells) else "", decimal, source, f, line)
                  for c, f in zip(columns, fields)]
        speed = speed_to_m_s(values[0], speed_unit, radius)
        _check_point(speed, values[1], source, fields, line)
        speeds.append(speed)
        mus.append(values[1])
        lines.append(line)
        for i in extra_cols:
            extra[i].append(cells[i].strip() if i < len(cells) else "")
    named = tuple((header[i].strip(), tuple(extra[i])) for i in extra_cols)
    return speeds, mus, lines, named


def header_and_rows(text: str, delimiter: str | None, source: Path):
    """Delimiter, header line number, header cells, data rows (line, cells), comments."""
    lines, comments = _split_lines(text)
    if not lines:
        raise InputError(source, None, "no header row and no data (only comments)")
    header_line, header_text = lines[0]
    delimiter = detect_delimiter(header_text, delimiter, source, header_line)
    header = _cells(header_text, delimiter)
    if all(_NUMBER.fullmatch(c.strip().replace(",", ".")) for c in header if c.strip()):
        raise InputError(source, None, "the first row holds numbers; a header row naming the "
                         "columns is required", line=header_line)
    rows = [(number, _cells(line, delimiter)) for number, line in lines[1:]]
    return delimiter, header_line, header, rows, comments


def read_rig_csv(path: str | Path, *, delimiter: str | None = None,
                 decimal: str | None = None, speed_unit: str = "m/s",
                 friction_radius_m: float | None = None,
                 speed_column: str | int | None = None,
                 mu_column: str | int | None = None) -> RigCurve:
    """Read a rig CSV export into a :class:`RigCurve` (points as measured, speed in m/s).

    Args:
        path: the CSV file (at most 1 MiB of UTF-8 text).
        delimiter: ',', ';' or tab ('\\t' or 'tab'); default: detected from the header row.
        decimal: '.' or ','; default: detected from the data cells.
        speed_unit: unit of the speed column, 'm/s', 'rpm' or 'km/h'. A unit written in the
            header must agree with it (a contradiction is an error, never silently resolved).
        friction_radius_m: mean friction radius R [m]; required for rpm (v = omega R), refused
            otherwise.
        speed_column, mu_column: header name (case, space and unit-suffix insensitive) or
            0-based index; default: the one column whose header reads as a slip speed
            (speed, slip, v, rpm, ...) and the one that reads as mu (mu, cof, friction, ...),
            never a temperature, pressure, load or time column; ambiguity is an error listing
            the columns.

    Raises:
        InputError: naming the file, line and column of the first fault.
    """
    path = Path(path)
    data = read_limited(path)
    text = decode_text(data, path)
    unit = canonical_speed_unit(speed_unit, path)
    _check_radius(unit, friction_radius_m, path)
    delimiter, header_line, header, rows, comments = header_and_rows(text, delimiter, path)
    columns = pick_columns(header, speed_column, mu_column, path, header_line)
    _check_units(header, columns[0], columns[1], unit, path, header_line)
    cells = [row[c] for _, row in rows for c in columns if c < len(row)]
    decimal = detect_decimal(cells, delimiter, decimal, path)
    radius = float(friction_radius_m) if friction_radius_m is not None else None
    speeds, mus, lines, extra = _read_points(rows, columns, header, (decimal, unit, radius),
                                             path)
    if len(speeds) < MIN_POINTS:
        raise InputError(path, None, f"needs at least {MIN_POINTS} data rows, got "
                         f"{len(speeds)}", line=header_line)
    return RigCurve(speed_m_s=tuple(speeds), mu=tuple(mus), lines=tuple(lines), extra=extra,
                    speed_column=header[columns[0]].strip(),
                    mu_column=header[columns[1]].strip(), speed_unit=unit,
                    friction_radius_m=radius, delimiter=delimiter, decimal=decimal,
                    comments=tuple(comments), path=path,
                    sha256=hashlib.sha256(data).hexdigest(), header=tuple(header),
                    header_line=header_line)


# --------------------------------------------------------------------------- conditions

# Units of a temperature or pressure column, as rigs write them, and the factor to the
# material file's unit (degC; MPa). A header without a unit is read in that unit.
TEMPERATURE_UNITS = {"c": 1.0, "°c": 1.0, "degc": 1.0, "deg c": 1.0, "degreec": 1.0,
                     "celsius": 1.0}
PRESSURE_UNITS = {"mpa": 1.0, "n/mm2": 1.0, "n/mm^2": 1.0, "bar": 0.1, "kpa": 1e-3}
CONDITIONS = {"temperature": ("degC", TEMPERATURE_UNITS), "pressure": ("MPa", PRESSURE_UNITS)}


def _condition_factor(header_cell: str, quantity: str, source: Path, field: str,
                      line: int | None) -> float:
    """Factor from a condition column's header unit to degC or MPa (1 without a unit)."""
    unit = split_unit(header_cell)[1]
    target, units = CONDITIONS[quantity]
    if unit is None or unit in DIMENSIONLESS:
        return 1.0
    if unit not in units:
        raise InputError(source, field, f"column '{header_cell.strip()}' is in '{unit}', "
                         f"not a {quantity} unit this tool reads ({', '.join(units)}; "
                         f"stored as {target})", line=line)
    return units[unit]


def condition_values(rig: RigCurve, choice: str | int, quantity: str) -> tuple[float, ...]:
    """The temperature [degC] or pressure [MPa] of each point, from the column ``choice``
    (header name or 0-based index) of the export; its header unit is converted."""
    field = f"{quantity}_column"
    index = _pick_by_choice(list(rig.header), choice, rig.path, field, rig.header_line)
    name = rig.header[index].strip()
    cells = dict(rig.extra).get(name)
    if cells is None:
        raise InputError(rig.path, field, f"column {index} '{name}' is the speed or mu "
                         "column", line=rig.header_line)
    factor = _condition_factor(rig.header[index], quantity, rig.path, field, rig.header_line)
    return tuple(parse_number(cell, rig.decimal, rig.path, f"column '{name}'", line) * factor
                 for cell, line in zip(cells, rig.lines))


# Measurement scatter of a rig's condition columns, bound to one nominal level: a rig holds a
# set temperature to about +-1-2 degC and a set load to +-2-3 %, while the levels of a
# temperature or pressure sweep lie 10 degC / 25 % or more apart (the shipped organic-vtp
# table: 20, 60, 100, 150 ... degC). So values within LEVEL_TOLERANCE of a level's lowest
# value are one level: 3 degC (absolute) for temperature, 5 % (relative) for pressure.
LEVEL_TOLERANCE = {"temperature": ("abs", 3.0), "pressure": ("rel", 0.05)}


def nominal_levels(values, quantity: str) -> tuple[float, ...]:
    """Each value replaced by its nominal level: the sorted values are grouped, a group
    holding every value within ``LEVEL_TOLERANCE`` of its lowest, and a level is its
    group's mean (degC or MPa, as ``values``). Exact levels come back unchanged."""
    kind, size = LEVEL_TOLERANCE[quantity]
    ordered = sorted(set(values))
    level_of: dict[float, float] = {}
    group: list[float] = []
    for value in ordered + [math.inf]:
        start = group[0] if group else None
        width = size if kind == "abs" else size * abs(start) if start is not None else 0.0
        if group and not value - start <= width:
            members = [v for v in values if group[0] <= v <= group[-1]]
            level = group[0] if len(group) == 1 else math.fsum(members) / len(members)
            level_of.update({v: level for v in group})
            group = []
        group.append(value)
    return tuple(level_of[v] for v in values)
