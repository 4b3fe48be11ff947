"""The campaign report's sections are registered (report/sections.py): the page draws them
in registration order when their predicate holds, a new one needs no change to render.py or
campaign.html.j2, and unregistering it gives back the page as it was."""

from __future__ import annotations

import pytest

from clutch_judder.archive.store import read_archive
from clutch_judder.report import render
from clutch_judder.report.sections import (SECTIONS, has, register_section,
                                           unregister_section)
from tests.fixtures_archive import write_synthetic_archive

TOY = """<section id="toy">
<h2>Toy: {{ toy.n }} runs of {{ toy.materials|join(", ") }}</h2>
</section>
"""


def toy_context(inputs):
    results = inputs.results
    return {"n": len(results), "materials": sorted(set(results["material"]))}


@pytest.fixture(scope="module")
def archive(tmp_path_factory):
    return read_archive(write_synthetic_archive(tmp_path_factory.mktemp("a") / "arch",
                                                n_runs=4, with_failure=False))


@pytest.fixture
def toy_section():
    section = register_section("toy", "toy.html.j2", toy_context, has("toy"),
                               after="verdicts", source=TOY)
    try:
        yield section
    finally:
        unregister_section("toy")


def test_the_shipped_sections_are_in_page_order():
    assert [(s.slot, s.name) for s in SECTIONS] == [
        ("lead", "robustness_answer"), ("body", "materials_summary"), ("body", "verdicts"),
        ("body", "failing"), ("body", "errors"), ("body", "overview"), ("body", "series"),
        ("body", "summary"), ("body", "robustness"), ("body", "runs"),
        ("body", "materials"), ("body", "inputs")]


def test_a_registered_section_is_drawn_in_its_place_and_undone(archive):
    before = render.render_html(render.build_context(archive, jobs=1, worst_n=0))
    register_section("toy", "toy.html.j2", toy_context, has("toy"), after="verdicts",
                     source=TOY)
    try:
        html = render.render_html(render.build_context(archive, jobs=1, worst_n=0))
    finally:
        unregister_section("toy")
    materials = ", ".join(sorted(set(archive.results["material"])))
    assert f"<h2>Toy: 4 runs of {materials}</h2>" in html
    assert html.index('id="verdicts"') < html.index('id="toy"') < html.index('id="overview"')
    assert html.replace(TOY.replace("{{ toy.n }}", "4").replace(
        '{{ toy.materials|join(", ") }}', materials) + "\n", "", 1) == before
    assert render.render_html(render.build_context(archive, jobs=1, worst_n=0)) == before


def _page_with(archive, name, context, shows=None):
    register_section(name, "toy.html.j2", context, shows, source=TOY)
    try:
        return render.render_html(render.build_context(archive, jobs=1, worst_n=0))
    finally:
        unregister_section(name)


def test_a_section_whose_predicate_fails_is_not_drawn(archive):
    assert 'id="toy"' not in _page_with(archive, "toy", lambda inputs: {}, has("toy"))


def test_a_section_is_escaped(archive):
    html = _page_with(archive, "toy", lambda inputs: {"n": 1, "materials": ["<b>m</b>"]})
    assert "<b>m</b>" not in html and "&lt;b&gt;m&lt;/b&gt;" in html


def test_a_section_may_not_replace_a_page_entry(archive):
    with pytest.raises(ValueError, match="would replace the page's 'counts'"):
        _page_with(archive, "counts", lambda inputs: {})


def test_registering_twice_or_after_an_unknown_section_is_refused(toy_section):
    with pytest.raises(ValueError, match="already registered"):
        register_section("toy", "toy.html.j2")
    with pytest.raises(ValueError, match="no report section 'nowhere'"):
        register_section("toy2", "toy.html.j2", after="nowhere")
    with pytest.raises(ValueError, match="slot must be one of"):
        register_section("toy3", "toy.html.j2", slot="footer")
