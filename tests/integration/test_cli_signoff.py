"""``clutch-judder signoff`` end to end on a reduced sign-off campaign (tests/data)."""

from __future__ import annotations

import json

import pandas as pd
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
    assert (out / "results.parquet").exists() and (out / "timeseries").is_dir()
    n_ok = int((pd.read_parquet(out / "results.parquet")["status"] == "ok").sum())
    assert len(list((out / "timeseries").iterdir())) == n_ok  # every history: the report's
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


# --------------------------------------------------------------------------- supplier rig CSVs
# issue 11: a rising lining (+0.0025 s/m) with realistic scatter (sigma 0.002, a noisy pair
# below 0.1 m/s) must pass; a falling one (-0.004 s/m) under the same scatter must fail, and
# say why in physical terms. On the reduced campaign (one driver, one clamp load).

RIG = QUICK.parent / "rig"


@pytest.fixture(scope="module")
def rig_signoffs(tmp_path_factory):
    root = tmp_path_factory.mktemp("rig-signoff")
    return {name: (signoff(RIG / f"{name}-lining.csv", "--supplier", "Rig GmbH",
                           "--out", root / name), root / name)
            for name in ("good", "negative")}


@pytest.mark.slow
def test_good_lining_with_realistic_scatter_passes(rig_signoffs):
    result, out = rig_signoffs["good"]
    assert result.exit_code == 0, result.output
    assert result.stdout.startswith("sign-off good-lining: PASS")
    assert set(_verdicts(result.stdout).values()) == {"PASS"}
    doc = json.loads((out / "signoff.json").read_text(encoding="utf-8"))
    local = next(c for c in doc["criteria"] if c["id"] == "gradient-local")
    assert local["classification"] in ("holds", "within noise")
    assert local["gradient"]["sigma_source"] == "residuals"
    html = (out / "signoff.html").read_text(encoding="utf-8")
    assert 'class="banner PASS"' in html and "Every criterion holds." in html
    assert 'id="gradient-gradient-local"' in html and "what would pass" in html


@pytest.mark.slow
def test_negative_slope_under_the_same_scatter_fails_and_says_why(rig_signoffs):
    result, out = rig_signoffs["negative"]
    assert result.exit_code == 1, result.output
    verdicts = _verdicts(result.stdout)
    for failed in ("gradient-mean", "gradient-local", "damping-ratio", "critical-margin"):
        assert verdicts[failed] == "FAIL"
    why = {line.split(":", 1)[0][5:]: line for line in result.stdout.splitlines()
           if line.startswith("FAIL ")}
    assert "self-excited below" in why["gradient-local"] and " N (eq. 20)" in why["gradient-local"]
    assert "between " in why["gradient-local"] and "negative-lining__normal__clamp-100" in \
        why["gradient-local"]
    doc = json.loads((out / "signoff.json").read_text(encoding="utf-8"))
    local = next(c for c in doc["criteria"] if c["id"] == "gradient-local")
    assert local["classification"] == "negative beyond noise"
    assert local["gradient"]["slope_bound_s_m"] < local["gradient"]["limit_s_m"]
    html = (out / "signoff.html").read_text(encoding="utf-8")
    assert 'class="banner FAIL"' in html and 'id="why-failing"' in html


@pytest.mark.slow
def test_an_interrupted_signoff_resumes_to_the_same_results(rig_signoffs, tmp_path):
    import shutil

    import pandas as pd

    from clutch_judder.archive.files import run_file, timeseries_file

    _, done = rig_signoffs["good"]
    archive = tmp_path / "archive"
    shutil.copytree(done, archive)
    missing = "good-lining__normal__clamp-100"
    # the run never finished: neither its commit marker nor its histories are there
    run_file(archive, missing, "result").unlink()
    timeseries_file(archive, missing).unlink()
    for name in ("results.parquet", "signoff.json", "signoff.html"):
        (archive / name).unlink()
    result = signoff(RIG / "good-lining.csv", "--supplier", "Rig GmbH", "--resume", archive)
    assert result.exit_code == 0, result.output
    columns = [c for c in pd.read_parquet(done / "results.parquet").columns if c != "wall_time_s"]
    pd.testing.assert_frame_equal(pd.read_parquet(archive / "results.parquet")[columns],
                                  pd.read_parquet(done / "results.parquet")[columns])
    other = signoff(RIG / "negative-lining.csv", "--resume", archive)
    assert other.exit_code == 2 and "signoff_material" in other.stderr


@pytest.mark.slow
def test_resuming_a_finished_signoff_says_there_is_nothing_to_run(rig_signoffs, tmp_path):
    """A finished archive resumed: judged again, saying so."""
    import shutil

    _, done = rig_signoffs["good"]
    archive = tmp_path / "archive"
    shutil.copytree(done, archive)
    result = signoff(RIG / "good-lining.csv", "--supplier", "Rig GmbH", "--resume", archive)
    assert result.exit_code == 0, result.output
    assert f"runs of {archive} are done; judging the archive again" in result.stderr
    assert "nothing to run: all " in result.stderr


def test_name_is_the_display_name_of_an_imported_csv():
    from clutch_judder.signoff.orchestrate import resolve_material

    named = resolve_material(str(RIG / "good-lining.csv"), RIG, name="Good lining, batch 7")
    assert named.name == "Good lining, batch 7" and named.id == "good-lining"
    default = resolve_material(str(RIG / "good-lining.csv"), RIG)
    assert default.name == "good-lining (imported from good-lining.csv)"


def test_resume_command_repeats_the_options_and_names_the_archive(tmp_path):
    from clutch_judder.cli.signoff import resume_command

    text = resume_command("my lining.csv", {"--id": "x", "--exact": True, "--jobs": None},
                          tmp_path / "a b")
    assert text == (f"clutch-judder signoff 'my lining.csv' --id x --exact --resume "
                    f"'{tmp_path / 'a b'}'")
