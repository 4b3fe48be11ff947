"""``clutch-judder signoff`` end to end on a reduced sign-off campaign (tests/data)."""

from __future__ import annotations

import json

import pytest
from typer.testing import CliRunner

from clutch_judder.cli.main import app
from tests.paths import SIGNOFF_QUICK as QUICK


def signoff(*args) -> object:
    return CliRunner().invoke(app, ["signoff", "--campaign", str(QUICK), "--jobs", "2",
                                    *[str(a) for a in args]])


def _verdicts(stdout: str) -> dict[str, str]:
    rows = {}
    for line in stdout.splitlines():
        parts = line.split()
        if parts and parts[-1] in ("PASS", "FAIL") and not line.startswith("sign-off"):
            rows[parts[0]] = parts[-1]
    return rows


@pytest.mark.slow
def test_positive_gradient_lining_passes_with_exit_0(tmp_path):
    out = tmp_path / "p008"
    result = signoff("paper-mu043-p008", "--out", out)
    assert result.exit_code == 0, result.output
    assert result.stdout.startswith("sign-off paper-mu043-p008: PASS")
    verdicts = _verdicts(result.stdout)
    assert set(verdicts.values()) == {"PASS"} and "damping-ratio" in verdicts
    html = (out / "signoff.html").read_text(encoding="utf-8")
    assert 'class="banner PASS"' in html and "paper-mu043-p008" in html
    assert (out / "results.parquet").exists() and (out / "timeseries.parquet").exists()
    doc = json.loads((out / "signoff.json").read_text(encoding="utf-8"))
    assert doc["verdict"] == "PASS" and doc["material"]["sha256"]


@pytest.mark.slow
def test_maucher_lining_fails_with_exit_1_and_reasons(tmp_path):
    result = signoff("maucher-n0075", "--out", tmp_path / "m")
    assert result.exit_code == 1, result.output
    assert result.stdout.startswith("sign-off maucher-n0075: FAIL")
    verdicts = _verdicts(result.stdout)
    for failed in ("gradient-mean", "damping-ratio", "critical-margin"):
        assert verdicts[failed] == "FAIL"
    assert verdicts["runs-completed"] == "PASS"


@pytest.mark.slow
def test_supplier_csv_short_noisy_range_is_imported_extrapolation_listed_and_escaped(tmp_path):
    csv = tmp_path / "ACME Lining 7.csv"
    csv.write_text("# bench 3\nv_m_s,mu\n0,0.401\n1.5,0.412\n3,0.409\n6,0.421\n9,0.428\n",
                   encoding="utf-8")
    out = tmp_path / "acme"
    result = signoff(csv, "--exact", "--supplier", "<script>alert(1)</script>", "--out", out)
    assert result.exit_code == 1, result.output
    assert result.stdout.startswith("sign-off acme-lining-7: FAIL")
    assert _verdicts(result.stdout)["extrapolation"] == "FAIL"
    assert "extrapolated: acme-lining-7__normal__clamp-100: 9-" in result.stdout
    html = (out / "signoff.html").read_text(encoding="utf-8")
    assert "<script>alert" not in html and "&lt;script&gt;alert(1)&lt;/script&gt;" in html
    assert "mu held at mu(9)" in html


@pytest.mark.parametrize("args,fragment", [
    (["no-such-lining"], "not a material id"),
    (["paper-mu043-p008", "--policy", "/nonexistent/policy.toml"], "file not found"),
    (["paper-mu043-p008", "--jobs", "0"], "--jobs"),
])
def test_bad_input_exits_2_with_one_line_and_writes_nothing(tmp_path, args, fragment):
    out = tmp_path / "never"
    result = CliRunner().invoke(app, ["signoff", "--campaign", str(QUICK), *args,
                                      "--out", str(out)])
    assert result.exit_code == 2, result.output
    lines = result.stderr.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("error: ") and fragment in lines[0]
    assert not out.exists()


def test_csv_id_clashing_with_a_reference_material_is_bad_input(tmp_path):
    csv = tmp_path / "x.csv"
    csv.write_text("v,mu\n0,0.40\n20,0.41\n", encoding="utf-8")
    result = CliRunner().invoke(app, ["signoff", "--campaign", str(QUICK), str(csv),
                                      "--id", "paper-mu043-flat", "--exact",
                                      "--out", str(tmp_path / "o")])
    assert result.exit_code == 2 and "choose another --id" in result.stderr
