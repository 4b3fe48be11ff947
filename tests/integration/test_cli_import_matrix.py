"""The import matrix through the CLI: each rig export format -> the material it must give.

``clutch-judder materials import`` on the rig files of tests/data/rig (and on larger
measured sweeps written here), each checked against numbers worked out by hand from the
file (speed conversions v = rpm 2 pi R / 60, km/h / 3.6), the columns it must name, and
the comment lines it must keep as test conditions; refusals are one line naming the fix.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from typer.testing import CliRunner

from clutch_judder.cli.main import app
from clutch_judder.materials.toml_file import load_material
from tests.paths import REPO

RIG = REPO / "tests" / "data" / "rig"


def import_csv(csv, out_dir, *flags):
    out = out_dir / "x.toml"
    result = CliRunner().invoke(app, ["materials", "import", str(csv), "--id", "x",
                                      "--name", "X", "--out", str(out), *flags])
    return result, out


EXACT_MATRIX = [
    # file, flags, speeds [m/s], mu, columns named, comment kept
    ("comma.csv", [], (0.0, 0.5, 1.0, 2.0), (0.420, 0.415, 0.418, 0.425),
     ("slip speed [m/s]", "mu [-]"), "pin-on-disc PD-2"),
    ("semicolon-decimal-comma.csv", [], (0.0, 0.5, 1.5, 3.0), (0.401, 0.398, 0.404, 0.409),
     ("Geschwindigkeit [m/s]", "Reibwert [-]"), "Prüfstand RP-7"),
    ("tab.csv", [], (0.1, 0.2, 0.4), (0.38, 0.381, 0.383), ("v (m/s)", "COF"), "tab separated"),
    ("rpm.csv", ["--speed-unit", "rpm", "--friction-radius-mm", "100"],
     tuple(n * 2 * math.pi / 60 * 0.1 for n in (30, 60, 90, 600)), (0.41, 0.412, 0.414, 0.42),
     ("speed (rpm)", "mu"), "mean friction radius"),
    ("kmh.csv", ["--speed-unit", "km/h"], (0.0, 1.0, 10.0), (0.40, 0.41, 0.43),
     ("speed [km/h]", "mu [-]"), ""),
    ("temperature.csv", [], (0.5, 1.0, 2.0), (0.39, 0.40, 0.41),
     ("slip speed [m/s]", "friction coefficient [-]"), "disc temperature"),
    ("named-columns.csv", ["--mu-column", "mu kin"], (0.2, 0.4, 0.8), (0.40, 0.41, 0.42),
     ("Slip Speed (m/s)", "Mu Kin [-]"), ""),
    ("named-columns.csv", ["--speed-column", "SLIP  speed", "--mu-column", "2"],
     (0.2, 0.4, 0.8), (0.40, 0.41, 0.42), ("Slip Speed (m/s)", "Mu Kin [-]"), ""),
]


@pytest.mark.parametrize("name, flags, speeds, mu, columns, comment", EXACT_MATRIX,
                         ids=[f"{row[0]}{'+' if row[1] else ''}" for row in EXACT_MATRIX])
def test_exact_tables_import_as_given(tmp_path, name, flags, speeds, mu, columns, comment):
    result, out = import_csv(RIG / name, tmp_path, "--exact", *flags)
    assert result.exit_code == 0, result.output
    material = load_material(out)
    assert material.kind == "exact"
    np.testing.assert_allclose(material.speed_m_s, speeds, rtol=1e-12, atol=1e-15)
    assert material.mu == pytest.approx(mu, abs=1e-12)
    for column in columns:
        assert f"'{column}'" in result.stderr
    assert comment in material.test_conditions


REFUSED = [
    ("rpm.csv", ["--exact"], ":2: speed_unit:", "--speed-unit rpm"),
    ("rpm.csv", ["--exact", "--speed-unit", "rpm"], "friction", "radius"),
    ("kmh.csv", ["--exact"], "speed_unit", "--speed-unit km/h"),
    ("named-columns.csv", ["--exact"], "mu_column", "'Mu Static [-]'"),
    ("descending.csv", ["--exact"], ":3: curve.slip_speed_m_s[1]", "increasing"),
    ("descending.csv", [], "cannot smooth", "--exact"),          # 4 speeds: too few to smooth
    ("updown-repeats.csv", [], "cannot smooth", "distinct speeds"),
]


@pytest.mark.parametrize("name, flags, first, second", REFUSED,
                         ids=[f"{r[0]}{''.join(r[1])}" for r in REFUSED])
def test_refused_imports_are_one_line_naming_the_fix(tmp_path, name, flags, first, second):
    result, out = import_csv(RIG / name, tmp_path, *flags)
    assert result.exit_code == 2, result.output
    lines = result.stderr.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith(f"error: {RIG / name}"), lines
    for fragment in (first, second):
        assert fragment in lines[0], lines[0]
    assert not out.exists()


def test_a_measured_rig_export_keeps_its_points_and_states_its_smoothing(tmp_path):
    result, out = import_csv(RIG / "good-lining.csv", tmp_path)
    assert result.exit_code == 0, result.output
    assert result.stdout.strip() == str(out)
    assert "measured: 21 points kept" in result.stderr and "span 0.5" in result.stderr
    material = load_material(out)
    assert material.kind == "measured" and len(material.raw_mu) == 21
    assert material.raw_mu[1:3] == (0.4068, 0.3987)          # the noisy pair, as measured
    assert material.sigma_source == "residuals" and 0.001 < material.sigma_mu < 0.004
    assert "100 C, 1.0 MPa" in material.test_conditions
    assert material.smoothed().friction_curve().mu_at(10.0) == pytest.approx(
        material.curve().mu_at(10.0), abs=1e-12)            # the model runs the smoothing


def _sweep_text(speeds_m_s, mu, header, delimiter=",", decimal="."):
    rows = [delimiter.join(f"{x:.6g}".replace(".", decimal) for x in pair)
            for pair in zip(speeds_m_s, mu)]
    return "# rig R-9, up and down sweeps, 80 C\n" + header + "\n" + "\n".join(rows) + "\n"


def test_up_down_sweeps_with_repeats_keep_every_point_and_take_sigma_from_repeats(tmp_path):
    up = np.array([0.1, 0.3, 0.6, 1.0, 2.0, 4.0, 7.0, 10.0, 14.0, 18.0])
    speeds = np.concatenate([up, up[::-1], up])                  # up, down, up again
    rng = np.random.default_rng(3)
    mu = 0.40 + 0.002 * speeds + rng.normal(0.0, 0.002, speeds.size)
    csv = tmp_path / "sweeps.csv"
    csv.write_text(_sweep_text(speeds, np.round(mu, 5), "slip speed [m/s];mu [-]", ";", ","),
                   encoding="utf-8")
    result, out = import_csv(csv, tmp_path)
    assert result.exit_code == 0, result.output
    material = load_material(out)
    assert material.raw_speed_m_s == pytest.approx(tuple(speeds))   # file order, repeats
    assert material.sigma_source == "repeats"
    groups = [np.round(mu, 5)[speeds == v] for v in up]
    pooled = math.sqrt(sum(((g - g.mean()) ** 2).sum() for g in groups)
                       / (speeds.size - up.size))
    assert material.sigma_mu == pytest.approx(pooled, rel=1e-9)


def test_a_descending_sweep_in_rpm_is_converted_and_kept_in_file_order(tmp_path):
    rpm = np.array([1800, 1500, 1200, 900, 600, 400, 200, 100, 50, 20, 0], float)
    csv = tmp_path / "down.csv"
    csv.write_text(_sweep_text(rpm, 0.42 - 1e-5 * rpm + 0.001 * np.sin(rpm),
                               "n [rpm],friction coefficient"), encoding="utf-8")
    result, out = import_csv(csv, tmp_path, "--speed-unit", "rpm", "--friction-radius-mm",
                             "120")
    assert result.exit_code == 0, result.output
    material = load_material(out)
    assert material.raw_speed_m_s == pytest.approx(tuple(rpm * 2 * math.pi / 60 * 0.12))
    assert "R = 0.12 m" in result.stderr and "rig R-9" in material.test_conditions
