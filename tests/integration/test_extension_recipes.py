"""The four extension recipes of docs/architecture.md, executed (issue 17).

A toy friction law (a material kind), a toy solver, a toy score column with its producer and
a toy report section are each added through their public registration only; one campaign is
then run end to end (campaign file -> materials -> simulate -> score -> archive -> report)
with nothing else edited. Each toy leaves a trace that only its own registration can leave,
and once unregistered every one of them is refused again.
"""

from __future__ import annotations

import math

import pytest

from clutch_judder.archive.reader import read_archive
from clutch_judder.campaign.expand import load_campaign
from clutch_judder.errors import InputError
from clutch_judder.inputs.fields import Spec
from clutch_judder.materials.kinds import register_material_kind, unregister_material_kind
from clutch_judder.model.friction import FrictionCurve
from clutch_judder.report.render import render_campaign_report
from clutch_judder.report.sections import SECTIONS, has, register_section, unregister_section
from clutch_judder.run.pipeline import run_campaign
from clutch_judder.scoring.columns import (RESULT_COLUMNS, SCORE, Column, register_column,
                                           unregister_column)
from clutch_judder.scoring.record import register_score_producer, unregister_score_producer
from clutch_judder.simulation.engagement import (SOLVERS_BY_NAME, Solver, register_solver,
                                                 unregister_solver)

# --- the toy friction law: mu falling linearly from mu_0 to mu_end over [0, v_end] ---------
LINE_SPECS = (Spec("mu_0", "number"), Spec("mu_end", "number"), Spec("v_end_m_s", "number"))


def parse_line(doc, table, mu_static):
    """The [line] table of a toy material -> its mu(v) view (two points)."""
    line = doc.keys(table["line"], ("line",), LINE_SPECS)
    mu_0, mu_end, v_end = (doc.value(line, ("line",), spec) for spec in LINE_SPECS)
    return {"speed_m_s": (0.0, float(v_end)), "mu": (float(mu_0), float(mu_end))}


def write_line(material) -> dict:
    return {"mu_0": material.mu[0], "mu_end": material.mu[1],
            "v_end_m_s": material.speed_m_s[1]}


HEAD = ('schema = 2\nid = "{id}"\nname = "{id}"\nsupplier = "tests"\ngrade = ""\n'
        'revision = "1"\nsource = "test_extension_recipes.py"\ntest_conditions = ""\n')
TOY_MATERIAL = HEAD.format(id="toy-line") + (
    'kind = "line"\n\n[line]\nmu_0 = 0.43\nmu_end = 0.35\nv_end_m_s = 20.0\n')
# The same law as a shipped kind: what the toy law must reproduce bit for bit.
EXACT_TWIN = HEAD.format(id="exact-line").replace("schema = 2", "schema = 1") + (
    '\n[curve]\nslip_speed_unit = "m/s"\nmu_unit = "1"\nslip_speed_m_s = [0.0, 20.0]\n'
    'mu = [0.43, 0.35]\n')

CAMPAIGN = """
[campaign]
name = "toys"
description = "every extension point at once"

[vehicle]
file = "reference"
[vehicle.overrides]
"road.friction_coefficient" = 10.0

[materials]
database = "materials"

[drivers.quick]
shape = "linear"
pedal_release_s = 1.0
throttle = 0.18
throttle_ramp_s = 0.3

[[matrix]]
materials = {materials}
drivers = ["quick"]

[simulation]
duration_s = 1.2
output_rate_hz = 500.0
solver = "{solver}"
"""

# --- the toy solver: the fast solver, counted -------------------------------------------------
CALLS: list[str] = []


def counted_fast(settings, model, driver, y0, t_out):
    CALLS.append(settings.solver)
    return SOLVERS_BY_NAME["fast"].integrate(settings, model, driver, y0, t_out)


# --- the toy score column and its producer ----------------------------------------------------
TOY_COLUMN = Column("toy_slip_energy_kj", SCORE, "float64", "kJ",
                    "the clutch's slip energy in kJ (a test's toy score)", default=math.nan)


def fill_toy(take_up, record) -> dict:
    return {TOY_COLUMN.name: record["slip_energy_j"] / 1000.0}


# --- the toy report section -------------------------------------------------------------------
def toy_context(inputs) -> dict:
    return {"total_kj": float(inputs.results[TOY_COLUMN.name].sum())}


TOY_SECTION = '<section id="toy-section">toy total {{ "%.6f"|format(toy.total_kj) }} kJ</section>\n'


@pytest.fixture
def toys():
    """Every toy registered through its public call, and every one undone afterwards."""
    CALLS.clear()
    register_material_kind("line", "line", parse_line, lambda m: m.curve(), write=write_line)
    register_solver("counted-fast", Solver(counted_fast, SOLVERS_BY_NAME["fast"].prepare))
    register_column(TOY_COLUMN)
    register_score_producer("toy", (TOY_COLUMN.name,), fill_toy)
    register_section("toy", "toy.html.j2", toy_context, has("toy"), source=TOY_SECTION)
    try:
        yield
    finally:
        unregister_section("toy")
        unregister_score_producer("toy")
        unregister_column(TOY_COLUMN.name)
        unregister_solver("counted-fast")
        unregister_material_kind("line")


def _campaign_dir(tmp_path, solver: str, materials=("toy-line", "exact-line")):
    (tmp_path / "materials").mkdir(exist_ok=True)
    (tmp_path / "materials" / "toy-line.toml").write_text(TOY_MATERIAL, encoding="utf-8")
    (tmp_path / "materials" / "exact-line.toml").write_text(EXACT_TWIN, encoding="utf-8")
    path = tmp_path / "toys.toml"
    path.write_text(CAMPAIGN.format(solver=solver, materials=list(materials)).replace("'", '"'),
                    encoding="utf-8")
    return path


def test_a_toy_law_solver_column_and_section_run_end_to_end(toys, tmp_path):
    campaign = load_campaign(_campaign_dir(tmp_path, "counted-fast"))
    result = run_campaign(campaign, out_root=tmp_path / "out", backend="serial")
    archive = read_archive(result.archive_dir)
    rows = archive.results.set_index("material")
    assert list(rows["status"]) == ["ok", "ok"], list(rows["error"])
    # the toy solver integrated both runs (no counterfactual: the reference has no forcing)
    assert CALLS == ["counted-fast", "counted-fast"]
    # the toy law is the law the model ran: the same numbers as the shipped kind's table
    for column in ("amplitude_m_s2", "dominant_frequency_hz", "lockup_time_s",
                   "slip_energy_j", "dmu_dv_s_m"):
        assert rows.loc["toy-line", column] == rows.loc["exact-line", column], column
    assert rows.loc["toy-line", "dmu_dv_s_m"] == pytest.approx(-0.004, rel=1e-9)
    # the toy column, filled by its producer, archived and read back
    assert (rows[TOY_COLUMN.name] == rows["slip_energy_j"] / 1000.0).all()
    assert rows[TOY_COLUMN.name].gt(0.1).all()
    # the toy section, drawn in the report from the archived column
    html = render_campaign_report(result.archive_dir, jobs=1).read_text(encoding="utf-8")
    total = rows[TOY_COLUMN.name].sum()
    assert f'<section id="toy-section">toy total {total:.6f} kJ</section>' in html


def test_each_toy_is_refused_once_unregistered(tmp_path):
    # the [line] table is no table any registered kind reads
    with pytest.raises(InputError, match=r"toy-line\.toml:\d+: line: unknown key 'line'"):
        load_campaign(_campaign_dir(tmp_path, "fast"))
    with pytest.raises(InputError, match="solver.*counted-fast"):
        load_campaign(_campaign_dir(tmp_path, "counted-fast", materials=("exact-line",)))
    assert TOY_COLUMN.name not in {c.name for c in RESULT_COLUMNS}
    assert "toy" not in {section.name for section in SECTIONS} and "counted-fast" not in SOLVERS_BY_NAME
