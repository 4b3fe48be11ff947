"""``clutch-judder materials ...`` end to end through the real CLI app."""

from __future__ import annotations

import shutil
from pathlib import Path

import pytest
from typer.testing import CliRunner

from clutch_judder.cli.main import app
from clutch_judder.materials.toml_file import load_material

SHIPPED = Path(__file__).resolve().parents[2] / "materials"
CSV = """\
# bench run 17
v_m_s,mu,temp_c
0.0,0.4512,21
0.5,0.4387,22
2.0,0.4215,23
10.0,0.4233,28
"""


@pytest.fixture
def database(tmp_path):
    target = tmp_path / "materials"
    shutil.copytree(SHIPPED, target)
    return target


def run(*args: str):
    return CliRunner().invoke(app, ["materials", *args])


def assert_one_line_error(result, *fragments: str) -> None:
    assert result.exit_code == 2, result.output
    lines = result.stderr.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("error: "), result.stderr
    assert "Traceback" not in result.output
    for fragment in fragments:
        assert fragment in lines[0]


def snapshot(directory: Path) -> dict:
    return {p.name: p.read_bytes() for p in sorted(directory.iterdir())}


def test_list_shows_every_material_with_gradient_and_range(database):
    result = run("list", "--database", str(database))
    assert result.exit_code == 0, result.output
    lines = result.stdout.splitlines()
    assert lines[0].split()[:3] == ["id", "name", "supplier"]
    rows = {line.split()[0]: line for line in lines[1:]}
    assert sorted(rows) == sorted(p.stem for p in SHIPPED.glob("*.toml"))
    for material_id, gradient in (("maucher-n0075", "-0.0075"), ("paper-mu043-n016", "-0.0160")):
        m = load_material(SHIPPED / f"{material_id}.toml")
        assert gradient in rows[material_id]
        assert rows[material_id].endswith(f"{m.speed_m_s[0]:g}-{m.speed_m_s[-1]:g}")


def test_list_defaults_to_materials_in_the_working_directory(database, monkeypatch):
    monkeypatch.chdir(database.parent)
    result = run("list")
    assert result.exit_code == 0 and "stribeck-organic" in result.stdout


def test_list_missing_database(tmp_path):
    assert_one_line_error(run("list", "--database", str(tmp_path / "none")), "not found")


def test_list_stops_on_a_bad_file(database):
    (database / "broken.toml").write_text("schema = 1\n", encoding="utf-8")
    assert_one_line_error(run("list", "--database", str(database)), "broken.toml")


def test_show_prints_metadata_and_table_and_plots(database, tmp_path):
    plot = tmp_path / "curve.png"
    result = run("show", "maucher-n0075", "--database", str(database), "--plot", str(plot))
    assert result.exit_code == 0, result.output
    assert "eq. 24" in result.stdout and "sha256:" in result.stdout
    assert "40   " in result.stdout and "0.1300" in result.stdout
    assert plot.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


def test_show_unknown_id_suggests(database):
    result = run("show", "maucher-n075", "--database", str(database))
    assert_one_line_error(result, "ID: unknown material id 'maucher-n075'",
                          "did you mean 'maucher-n0075'?")


def test_show_plot_into_missing_directory_writes_nothing(database, tmp_path):
    result = run("show", "maucher-n0075", "--database", str(database),
                 "--plot", str(tmp_path / "no" / "x.png"))
    assert_one_line_error(result, "directory does not exist")
    assert not (tmp_path / "no").exists()


def test_validate_whole_database(database, monkeypatch):
    monkeypatch.chdir(database.parent)
    result = run("validate")
    assert result.exit_code == 0, result.output
    assert sorted(result.stdout.splitlines()) == sorted(
        f"ok materials/{p.name}" for p in SHIPPED.glob("*.toml"))


def test_validate_reports_each_bad_file_on_one_line(database, tmp_path):
    good = database / "maucher-n0075.toml"
    bad_syntax = tmp_path / "a.toml"
    bad_syntax.write_text('schema = 1\nid = "a\n', encoding="utf-8")
    bad_mu = tmp_path / "b.toml"
    bad_mu.write_text(good.read_text(encoding="utf-8").replace('"maucher-n0075"', '"b"')
                      .replace("0.43,", "4.3,"), encoding="utf-8")
    result = run("validate", str(good), str(bad_syntax), str(bad_mu))
    assert result.exit_code == 2
    assert result.stdout.splitlines() == [f"ok {good}"]
    errors = result.stderr.splitlines()
    assert len(errors) == 2 and "Traceback" not in result.output
    assert errors[0].startswith(f"error: {bad_syntax}:2: TOML syntax error")
    assert errors[1].startswith(f"error: {bad_mu}:") and "curve.mu[0]" in errors[1]


def test_validate_a_directory_and_a_missing_file(database, tmp_path):
    result = run("validate", str(database), str(tmp_path / "gone.toml"))
    assert result.exit_code == 2
    assert len(result.stdout.splitlines()) == len(list(SHIPPED.glob("*.toml")))
    assert_one_line_error(result, "gone.toml", "file not found")


def test_import_writes_a_valid_file_and_prints_its_path(database, tmp_path):
    csv_path = tmp_path / "bench.csv"
    csv_path.write_text(CSV, encoding="utf-8")
    result = run("import", str(csv_path), "--id", "bench-17", "--name", "Bench 17", "--exact",
                 "--supplier", "ACME", "--mu-column", "mu", "--database", str(database))
    assert result.exit_code == 0, result.output
    target = database / "bench-17.toml"
    assert result.stdout.strip() == str(target)
    material = load_material(target)
    assert material.mu == (0.4512, 0.4387, 0.4215, 0.4233) and material.supplier == "ACME"


def test_import_refuses_to_overwrite_without_force(database, tmp_path):
    csv_path = tmp_path / "bench.csv"
    csv_path.write_text(CSV, encoding="utf-8")
    target = database / "maucher-n0075.toml"
    before = target.read_bytes()
    result = run("import", str(csv_path), "--id", "maucher-n0075", "--name", "X",
                 "--exact", "--database", str(database))
    assert_one_line_error(result, "file exists; use --force")
    assert target.read_bytes() == before
    forced = run("import", str(csv_path), "--id", "maucher-n0075", "--name", "X",
                 "--exact", "--database", str(database), "--force")
    assert forced.exit_code == 0 and load_material(target).name == "X"


def test_import_to_out_path(database, tmp_path):
    csv_path = tmp_path / "bench.csv"
    csv_path.write_text(CSV, encoding="utf-8")
    out = tmp_path / "bench-18.toml"
    result = run("import", str(csv_path), "--id", "bench-18", "--name", "B", "--out", str(out),
                 "--exact")
    assert result.exit_code == 0 and load_material(out).id == "bench-18"


@pytest.mark.parametrize("csv_text, extra, fragment", [
    (CSV.replace("0.4215", "0.4x"), [], "bench.csv:5: column 'mu': '0.4x' is not a number"),
    (CSV.replace("2.0,", "0.2,"), [], "bench.csv:5: curve.slip_speed_m_s[2]"),
    (CSV, ["--mu-column", "friction"], "mu_column: no column named 'friction'"),
    (CSV, ["--id", "Bad Id"], "id: 'Bad Id' is not a valid id"),
    ("v,mu\n0,43\n10,41\n", [], "outside the physical range"),
])
def test_import_bad_input_writes_nothing(database, tmp_path, csv_text, extra, fragment):
    csv_path = tmp_path / "bench.csv"
    csv_path.write_text(csv_text, encoding="utf-8")
    before = snapshot(database)
    args = ["import", str(csv_path), "--name", "N", "--exact", "--database", str(database)]
    if "--id" not in extra:
        args += ["--id", "bench-17"]
    result = run(*args, *extra)
    assert_one_line_error(result, fragment)
    assert snapshot(database) == before           # no file, no temp file


def test_import_missing_csv(database, tmp_path):
    result = run("import", str(tmp_path / "none.csv"), "--id", "x", "--name", "X",
                 "--exact", "--database", str(database))
    assert_one_line_error(result, "none.csv", "file not found")


SURFACE_CSV = "# rig 3\nv_m_s,temp (C),mu\n" + "".join(
    f"{v},{t},{0.45 - 0.0004 * t - 0.002 * v:.4f}\n" for t in (20, 200, 320) for v in (0, 4, 9))


def test_a_surface_material_shows_its_axes_and_plots_each_temperature(tmp_path):
    result = run("show", "organic-vtp", "--database", str(SHIPPED), "--plot",
                 str(tmp_path / "vtp.png"))
    assert result.exit_code == 0, result.output
    assert "mu(v, T, p):" in result.stdout and "T 20-350 C (7)" in result.stdout
    assert (tmp_path / "vtp.png").read_bytes()[:4] == b"\x89PNG"


def test_import_with_a_temperature_column_writes_a_schema_2_surface(tmp_path):
    csv = tmp_path / "rig3.csv"
    csv.write_text(SURFACE_CSV, encoding="utf-8")
    result = run("import", str(csv), "--id", "rig-3", "--name", "Rig 3",
                 "--temperature-column", "temp", "--database", str(tmp_path))
    assert result.exit_code == 0, result.output
    assert "mu(v, T, p) grid" in result.stderr and "T 20-320 C (3)" in result.stderr
    material = load_material(tmp_path / "rig-3.toml")
    law = material.law()
    assert material.kind == "surface" and law.temperature_c == (20.0, 200.0, 320.0)
    assert law.mu_at(4.0, 200.0, 0.0) == pytest.approx(0.45 - 0.08 - 0.008)
    assert "rig 3" in material.test_conditions
    # without the option the temperature column is ignored, as before: the nine points are
    # then one mu(v) sweep with three repeats at each of 3 speeds (too few to smooth)
    plain = run("import", str(csv), "--id", "rig-3b", "--name", "Rig 3", "--database",
                str(tmp_path))
    assert_one_line_error(plain, "at least 5 distinct speeds, got 3")
