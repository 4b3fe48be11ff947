"""The report's overview figures travel by name (issue 17): each entry shows the PNG its own
figure function drew, whatever order the plots are drawn in."""

from __future__ import annotations

from clutch_judder.archive.reader import read_archive
from clutch_judder.report import details, figures, render
from tests.fixtures_archive import write_synthetic_archive

DRAWN_BY = {"gradient": figures.amplitude_vs_gradient,
            "by_driver": figures.amplitude_distribution, "mu_v": figures.mu_v_curves}


def test_each_overview_entry_shows_its_own_figure_in_any_drawing_order(tmp_path, monkeypatch):
    planned = render._overview_calls

    def reversed_calls(*args):  # draw the plots in the opposite order
        return dict(reversed(list(planned(*args).items())))

    def stand_in_pool(archive, rows, band_hz, jobs=None, calls=()):
        return [[] for _ in rows], [f"png of {fn.__name__}" for fn, _ in calls]

    monkeypatch.setattr(render, "_overview_calls", reversed_calls)
    monkeypatch.setattr(details, "draw_figures", stand_in_pool)
    archive = read_archive(write_synthetic_archive(tmp_path / "archive", n_runs=3))
    overview = render.build_context(archive, worst_n=0)["overview"]
    assert {name: entry["png"] for name, entry in overview.items()} == \
        {name: f"png of {fn.__name__}" for name, fn in DRAWN_BY.items()}
