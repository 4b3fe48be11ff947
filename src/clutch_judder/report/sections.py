"""The sections of the campaign report, registered in page order.

``templates/campaign.html.j2`` draws the header and then every registered section in order,
each from its own template (``templates/sections/<name>.html.j2``), when its predicate
holds. A :class:`Section` is:

- ``name``: the section's name; with a ``context`` function, also the key of its data in
  the page context (the template reads ``{{ <name>.x }}``);
- ``template``: its template, relative to ``report/templates/``;
- ``context``: ``SectionInputs -> data`` (a dict, or None when there is nothing to show),
  computed from the archive; None for the core sections, whose data ``render.build_context``
  builds with the figures it draws in one pool;
- ``shows``: ``page context -> bool``, whether it is drawn (default: always);
- ``slot``: ``"body"`` (the page's sections) or ``"lead"`` (the header, below the counts).

A template is a file under ``report/templates/``, or text given to ``register_section`` as
``source`` (kept in ``TEMPLATE_SOURCES``, which the report's jinja2 environment also loads
from: a plug-in or a test needs no file in the package).

A new section is one :func:`register_section` call and its template; render.py's assembly
and the page template do not change. :func:`unregister_section` undoes it (a test's
clean-up). The archive already holds everything a section can show; numbers go through
``formatting.format_number``, units through ``render.unit_html``.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import pandas as pd

from clutch_judder.report.robustness import robustness_context, robustness_metric
from clutch_judder.report.series import series_context
from clutch_judder.report.verdicts import limit_value

SLOTS = ("lead", "body")


@dataclass(frozen=True)
class SectionInputs:
    """What a section's context function reads: the archive (``archive.read_archive``),
    its results table (index reset) and the verdict limits (``verdicts.limits``)."""

    archive: object
    results: pd.DataFrame
    limits: list


def always(context: dict) -> bool:
    """The default predicate: the section is always drawn."""
    return True


def has(key: str) -> Callable[[dict], bool]:
    """A predicate: the section is drawn when the page's ``key`` is non-empty."""
    return lambda context: bool(context[key])


@dataclass(frozen=True)
class Section:
    """One section of the campaign report (the module docstring says what each field is)."""

    name: str
    template: str
    context: Callable[[SectionInputs], object] | None = None
    shows: Callable[[dict], bool] = always
    slot: str = "body"


# The registered sections, in page order within each slot.
SECTIONS: list[Section] = []
# Templates registered as text, by name (``render.environment`` loads them after the files).
TEMPLATE_SOURCES: dict[str, str] = {}


def register_section(name: str, template: str,
                     context: Callable[[SectionInputs], object] | None = None,
                     shows: Callable[[dict], bool] | None = None, *, slot: str = "body",
                     after: str | None = None, source: str | None = None) -> Section:
    """Register a section after the section ``after`` (default: last); returns it.
    ``source``: the template's text, registered under the name ``template``.

    A name already registered, an unknown slot or ``after`` raise ValueError.
    """
    if any(s.name == name for s in SECTIONS):
        raise ValueError(f"report section {name!r} is already registered")
    if slot not in SLOTS:
        raise ValueError(f"slot must be one of {', '.join(SLOTS)}, got {slot!r}")
    section = Section(name, template, context, shows or always, slot)
    names = [s.name for s in SECTIONS]
    if after is not None and after not in names:
        raise ValueError(f"no report section {after!r} to place {name!r} after")
    SECTIONS.insert(names.index(after) + 1 if after is not None else len(SECTIONS), section)
    if source is not None:
        TEMPLATE_SOURCES[template] = source
    return section


def unregister_section(name: str) -> None:
    """Remove a registered section and its template text (the undo of ``register_section``)."""
    for section in [s for s in SECTIONS if s.name == name]:
        TEMPLATE_SOURCES.pop(section.template, None)
    SECTIONS[:] = [s for s in SECTIONS if s.name != name]


def section_data(inputs: SectionInputs) -> dict:
    """The data of every section with a context function, by its name."""
    return {s.name: s.context(inputs) for s in SECTIONS if s.context is not None}


def page_sections(context: dict) -> dict:
    """The template's ``sections`` (each slot's sections, in order) and ``shown`` (the
    names of those whose predicate holds on the page ``context``)."""
    return {"sections": {slot: [s for s in SECTIONS if s.slot == slot] for slot in SLOTS},
            "shown": [s.name for s in SECTIONS if s.shows(context)]}


def _series(inputs: SectionInputs):
    """The launch-series, temperature and judder-kind section (``series.series_context``)."""
    return series_context(inputs.results, limit_value(inputs.limits, "amplitude_m_s2"),
                          robustness_metric(inputs.archive.path))


def _robustness(inputs: SectionInputs):
    """The robustness section (``robustness.robustness_context``)."""
    return robustness_context(inputs.archive.path, inputs.results)


def _register_shipped() -> None:
    """The campaign report's sections, in page order."""
    register_section("robustness_answer", "sections/robustness-answer.html.j2",
                     shows=has("robustness"), slot="lead")
    register_section("materials_summary", "sections/materials-summary.html.j2")
    register_section("verdicts", "sections/verdicts.html.j2")
    register_section("failing", "sections/failing.html.j2", shows=has("failing"))
    register_section("errors", "sections/errors.html.j2", shows=has("errors"))
    register_section("overview", "sections/overview.html.j2")
    register_section("series", "sections/series.html.j2", _series, has("series"))
    register_section("summary", "sections/summary.html.j2")
    register_section("robustness", "sections/robustness.html.j2", _robustness,
                     has("robustness"))
    register_section("runs", "sections/runs.html.j2")
    register_section("materials", "sections/materials.html.j2")
    register_section("inputs", "sections/inputs.html.j2")


_register_shipped()
