"""Rig CSV exports (issue 11's import matrix): every format read as measured, every fault refused.

The expected values are written by hand from the file texts in tools/make_rig_csvs.py (e.g.
30 rpm at R = 0.1 m is pi rad/s x 0.1 m = 0.1 pi m/s), not computed by the reader's code.
"""

from __future__ import annotations

import hashlib
import math
import runpy
from pathlib import Path

import pytest

from clutch_judder.errors import InputError
from clutch_judder.inputs.files import MAX_FILE_BYTES
from clutch_judder.inputs.rigcsv import RigCurve, read_rig_csv, split_unit

REPO = Path(__file__).resolve().parents[2]
RIG = REPO / "tests" / "data" / "rig"

MATRIX = [
    # file, reader options, delimiter, decimal, speed column, mu column, speeds, mu, comments
    ("comma.csv", {}, ",", ".", "slip speed [m/s]", "mu [-]", (0.0, 0.5, 1.0, 2.0),
     (0.42, 0.415, 0.418, 0.425), ("# rig: pin-on-disc PD-2, 20 C, 1.0 MPa",)),
    ("semicolon-decimal-comma.csv", {}, ";", ",", "Geschwindigkeit [m/s]", "Reibwert [-]",
     (0.0, 0.5, 1.5, 3.0), (0.401, 0.398, 0.404, 0.409),
     ("# Prüfstand RP-7; Temperatur 80 °C",)),
    ("tab.csv", {}, "\t", ".", "v (m/s)", "COF", (0.1, 0.2, 0.4), (0.38, 0.381, 0.383),
     ("# tab separated",)),
    ("rpm.csv", {"speed_unit": "rpm", "friction_radius_m": 0.1}, ",", ".", "speed (rpm)", "mu",
     (0.1 * math.pi, 0.2 * math.pi, 0.3 * math.pi, 2.0 * math.pi),
     (0.41, 0.412, 0.414, 0.42),
     ("# speeds in rpm of the disc; mean friction radius 0.1 m",)),
    ("kmh.csv", {"speed_unit": "km/h"}, ";", ".", "speed [km/h]", "mu [-]", (0.0, 1.0, 10.0),
     (0.40, 0.41, 0.43), ()),
    ("descending.csv", {}, ",", ".", "slip speed [m/s]", "mu", (10.0, 5.0, 1.0, 0.0),
     (0.44, 0.42, 0.41, 0.40), ()),
    ("updown-repeats.csv", {}, ",", ".", "slip speed [m/s]", "mu [-]",
     (0.5, 1.0, 2.0, 1.0, 0.5, 0.5, 1.0), (0.400, 0.404, 0.410, 0.402, 0.399, 0.401, 0.405),
     ("# up sweep, down sweep, then a repeat of the up sweep",)),
    ("temperature.csv", {}, ",", ".", "slip speed [m/s]", "friction coefficient [-]",
     (0.5, 1.0, 2.0), (0.39, 0.40, 0.41), ("# disc temperature measured at 1 mm depth",)),
    ("named-columns.csv", {"mu_column": "mu kin"}, ";", ",", "Slip Speed (m/s)", "Mu Kin [-]",
     (0.2, 0.4, 0.8), (0.40, 0.41, 0.42), ()),
    ("named-columns.csv", {"speed_column": "SLIP  speed", "mu_column": 2}, ";", ",",
     "Slip Speed (m/s)", "Mu Kin [-]", (0.2, 0.4, 0.8), (0.40, 0.41, 0.42), ()),
]


@pytest.mark.parametrize("name, options, delimiter, decimal, speed_col, mu_col, speeds, mu, "
                         "comments", MATRIX, ids=[f"{row[0]}-{i}" for i, row in enumerate(MATRIX)])
def test_import_matrix(name, options, delimiter, decimal, speed_col, mu_col, speeds, mu,
                       comments):
    curve = read_rig_csv(RIG / name, **options)
    assert isinstance(curve, RigCurve)
    assert (curve.delimiter, curve.decimal) == (delimiter, decimal)
    assert (curve.speed_column, curve.mu_column) == (speed_col, mu_col)
    assert curve.speed_m_s == pytest.approx(speeds, rel=1e-12, abs=1e-15)
    assert curve.mu == pytest.approx(mu, rel=1e-12)
    assert curve.comments == comments
    assert curve.sha256 == hashlib.sha256((RIG / name).read_bytes()).hexdigest()
    assert f"'{speed_col}'" in curve.columns_note() and f"'{mu_col}'" in curve.columns_note()


def test_extra_columns_are_kept_by_name_and_temperature_is_never_mu():
    curve = read_rig_csv(RIG / "temperature.csv")
    assert dict(curve.extra) == {"time [s]": ("0.0", "1.0", "2.0"),
                                 "disc temperature [°C]": ("21.5", "22.0", "23.4"),
                                 "pressure [bar]": ("10", "10", "11")}
    assert curve.lines == (3, 4, 5)


def test_rpm_note_states_the_radius_and_unit():
    curve = read_rig_csv(RIG / "rpm.csv", speed_unit="rpm", friction_radius_m=0.1)
    assert curve.speed_unit == "rpm" and curve.friction_radius_m == 0.1
    assert "R = 0.1 m" in curve.columns_note()


@pytest.mark.parametrize("cell, expected", [
    ("mu [-]", ("mu", "-")), ("Speed (rpm)", ("speed", "rpm")), ("COF", ("cof", None)),
    ("v [m s^-1]", ("v", "ms^-1")), ("µ", ("μ", None)), ("T_disc [°C]", ("t_disc", "°c"))])
def test_split_unit(cell, expected):
    assert split_unit(cell) == expected


def _write(tmp_path: Path, text: str | bytes, name: str = "rig.csv") -> Path:
    path = tmp_path / name
    if isinstance(text, bytes):
        path.write_bytes(text)
    else:
        path.write_text(text, encoding="utf-8")
    return path


BAD = [
    # text, options, expected line, expected field, words in the reason
    ("v,mu\n0,0.4\n1,abc\n", {}, 3, "column 'mu'", "'abc' is not a number"),
    ("v,mu\n0,nan\n1,0.4\n", {}, 2, "column 'mu'", "not a finite number"),
    ("v,mu\n0,0.4\ninf,0.4\n", {}, 3, "column 'v'", "not a finite number"),
    ("v,mu\n0,0.4\n1_0,0.4\n", {}, 3, "column 'v'", "not a number"),
    ("v,mu\n-1,0.4\n1,0.4\n", {}, 2, "column 'v'", "negative"),
    ("v,mu\n0,43\n1,0.4\n", {}, 2, "column 'mu'", "outside the physical range"),
    ("v,mu\n0,0.4\n1,0.01\n", {}, 3, "column 'mu'", "outside the physical range"),
    ("v,mu\n0,0.4\n500,0.4\n", {}, 3, "column 'v'", "wrong speed unit"),
    ("v,mu\n0,0.4\n", {}, 1, None, "at least 2 data rows, got 1"),
    ("v,mu\n0,0.4\n1\n", {}, 3, "column 'mu'", "missing value"),
    ("v,mu\n0,0.4,7\n1,0.4\n", {}, 2, None, "row has 3 cells but the header has 2"),
    ("0,0.4\n1,0.41\n", {}, 1, None, "header row naming the columns is required"),
    ("# only a comment\n", {}, None, None, "no header row"),
    ("speed [m/s],temperature [°C]\n0,20\n1,21\n", {}, 1, "mu_column",
     "no column of the header reads as friction coefficient mu"),
    ("Run;Slip Speed (m/s);Mu Kin [-];Mu Static [-]\n1;0,2;0,40;0,45\n1;0,4;0,41;0,46\n", {},
     1, "mu_column", "columns [2, 3] read as friction coefficient mu"),
    ("speed (rpm),mu\n30,0.4\n60,0.41\n", {}, 1, "speed_unit",
     "is in rpm but the speed unit given is m/s; pass --speed-unit rpm"),
    ("speed [m/s],mu\n0,0.4\n1,0.41\n", {"speed_unit": "km/h"}, 1, "speed_unit",
     "is in m/s but the speed unit given is km/h"),
    ("speed [mm/s],mu\n0,0.4\n1,0.41\n", {}, 1, "speed_unit", "not a speed unit"),
    ("speed,mu [%]\n0,40\n1,41\n", {}, 1, "mu_column", "mu must be dimensionless"),
    ("speed,mu\n30,0.4\n60,0.41\n", {"speed_unit": "rpm"}, None, "friction_radius_m",
     "needs the mean friction radius"),
    ("speed,mu\n30,0.4\n60,0.41\n", {"speed_unit": "rpm", "friction_radius_m": 5.0}, None,
     "friction_radius_m", "is not the mean friction radius of a clutch"),
    ("speed,mu\n0,0.4\n1,0.41\n", {"friction_radius_m": 0.1}, None, "friction_radius_m",
     "only with speed unit rpm"),
    ("speed,mu\n0,0.4\n1,0.41\n", {"speed_unit": "mph"}, None, "speed_unit",
     "unknown speed unit 'mph'"),
    ("speed;mu\n0,5;0.4\n1;0,41\n", {}, None, "decimal", "both '.' and ','"),
    ("speed,mu\n0,0.4\n1,0.41\n", {"decimal": ","}, None, "decimal", "needs ';' or tab"),
    ("speed;mu\n0;0.4\n1,5;0.41\n", {"decimal": "."}, 3, "column 'speed'",
     "uses ',' but the file's decimal separator is '.'"),
    ("speed,mu\n0,0.4\n1,0.41\n", {"delimiter": "|"}, None, "delimiter", "unknown delimiter"),
    ("speed mu\n0 0.4\n", {}, 1, "delimiter", "the header has one column"),
    ("speed,mu\n0,0.4\n1,0.41\n", {"mu_column": 5}, 1, "mu_column", "column 5 does not exist"),
    ("speed,mu\n0,0.4\n1,0.41\n", {"mu_column": "cof"}, 1, "mu_column", "no column named 'cof'"),
    ("speed,mu\n0,0.4\n1,0.41\n", {"mu_column": "speed"}, 1, "mu_column", "also the speed"),
]


@pytest.mark.parametrize("text, options, line, field, reason", BAD,
                         ids=[f"bad-{i}" for i in range(len(BAD))])
def test_bad_input_is_one_error_naming_file_line_and_column(tmp_path, text, options, line,
                                                            field, reason):
    path = _write(tmp_path, text)
    with pytest.raises(InputError) as caught:
        read_rig_csv(path, **options)
    error = caught.value
    assert (error.line, error.field) == (line, field)
    assert reason in error.reason
    where = f"{path}:{line}" if line is not None else str(path)
    assert str(error).startswith(f"{where}: ") and "\n" not in str(error)


@pytest.mark.parametrize("data, reason", [
    (b"", "file is empty"), (b"   \n\n", "file is empty"),
    (b"v,mu\n0,0.4\x00\n", "binary content"), (b"v,mu\n0,0.4\n\xff\xfe\n", "not UTF-8")])
def test_empty_binary_and_non_utf8_files_are_refused(tmp_path, data, reason):
    with pytest.raises(InputError, match=reason):
        read_rig_csv(_write(tmp_path, data))


def test_files_over_one_mebibyte_are_refused_before_reading(tmp_path):
    path = _write(tmp_path, "v,mu\n" + "1,0.4\n" * (MAX_FILE_BYTES // 6 + 1))
    with pytest.raises(InputError, match="limit"):
        read_rig_csv(path)


def test_a_missing_file_is_an_input_error(tmp_path):
    with pytest.raises(InputError, match="file not found"):
        read_rig_csv(tmp_path / "absent.csv")


def test_quoted_cells_and_a_bom_are_read(tmp_path):
    path = _write(tmp_path, '\ufeff"slip speed [m/s]";"mu [-]"\n"0,1";"0,40"\n"0,2";"0,41"\n')
    curve = read_rig_csv(path)
    assert curve.speed_m_s == (0.1, 0.2) and curve.mu == (0.40, 0.41)


def test_committed_files_are_what_the_generator_writes():
    files = runpy.run_path(str(REPO / "tools" / "make_rig_csvs.py"))["all_files"]()
    assert sorted(files) == sorted(p.name for p in RIG.glob("*.csv"))
    for name, text in files.items():
        assert (RIG / name).read_text(encoding="utf-8") == text, name


@pytest.mark.parametrize("radius_m, hint", [(0.00011, "metres typed as millimetres?"),
                                             (0.5, "millimetres typed as metres?")])
def test_an_implausible_friction_radius_is_refused_with_a_hint(tmp_path, radius_m, hint):
    """0.11 mm (a radius in m typed as mm) gave slip speeds 1,000 x too small."""
    path = _write(tmp_path, "speed,mu\n30,0.4\n60,0.41\n")
    with pytest.raises(InputError, match="5-300 mm") as caught:
        read_rig_csv(path, speed_unit="rpm", friction_radius_m=radius_m)
    assert caught.value.reason.endswith(hint)
    rig = read_rig_csv(path, speed_unit="rpm", friction_radius_m=0.005)  # a pin-on-disc rig
    assert rig.speed_m_s[0] == pytest.approx(30 * math.pi / 30 * 0.005)


def test_a_test_temperature_column_is_reported_as_not_used(tmp_path):
    path = _write(tmp_path, "speed [m/s],mu,temperature [°C]\n0,0.40,149\n1,0.41,151\n")
    note = read_rig_csv(path).columns_note()
    assert "not used: 'temperature [°C]' 149-151" in note
    assert "--temperature-column" in note
    plain = read_rig_csv(_write(tmp_path, "speed,mu\n0,0.4\n1,0.41\n", "plain.csv"))
    assert "not used" not in plain.columns_note()
