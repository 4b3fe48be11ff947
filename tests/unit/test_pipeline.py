"""The pipeline joins the stages: provenance written with an archive, nothing rendered."""

from __future__ import annotations

import pandas as pd
from clutch_judder.archive.provenance import scoring_band_hz
from clutch_judder.archive.reader import read_archive
from clutch_judder.archive.schema import BAND_KEY, failed_record
from clutch_judder.archive.writer import TimeseriesGate
from clutch_judder.campaign.expand import load_campaign
from clutch_judder.run.pipeline import campaign_provenance, run_campaign
from tests.paths import MATERIALS, QUICK


def test_provenance_stores_the_band_the_runs_are_scored_in(tmp_path):
    text = QUICK.read_text(encoding="utf-8").replace("band_hz = [5.0, 20.0]",
                                                     "band_hz = [4.0, 16.0]")
    (tmp_path / "quick.toml").write_text(text.replace("../../materials",
                                                      str(MATERIALS)))
    campaign = load_campaign(tmp_path / "quick.toml")
    provenance = campaign_provenance(campaign)
    assert provenance[BAND_KEY] == [4.0, 16.0]
    stored_only = {**provenance, "campaign_toml": ""}
    assert scoring_band_hz(stored_only) == (4.0, 16.0)


def test_run_campaign_does_not_render(tmp_path, monkeypatch):
    # The domain draws nothing: a whole campaign runs with every report entry point
    # booby-trapped, and leaves no HTML or PNG behind (rendering is the CLI's).
    from clutch_judder.report import figures, render

    def trap(*args, **kwargs):
        raise AssertionError("run_campaign rendered")

    for name in ("render_campaign_report", "render_run_report", "build_context"):
        monkeypatch.setattr(render, name, trap)
    monkeypatch.setattr(figures, "to_png_base64", trap)
    campaign = load_campaign(_quick_copy(tmp_path))
    result = run_campaign(campaign, out_root=tmp_path / "out", backend="serial",
                          execute=_record_execute)
    assert result.n_failed == len(campaign.runs)          # every stand-in run was archived
    written = {p.suffix for p in (tmp_path / "out").rglob("*") if p.is_file()}
    assert ".parquet" in written and not written & {".html", ".png"}


def _record_execute(spec):
    """A stand-in run that notes when it ran (serial backend: same process)."""
    _EVENTS.append(("run", spec.run_id))
    return failed_record(spec.run_id, {"run_id": spec.run_id}, "stand-in"), None


_EVENTS: list = []


def test_the_solver_is_prepared_once_in_the_parent_before_any_run(tmp_path, monkeypatch):
    # The fast solver's compile (25-45 s on an empty cache) must not count against the
    # first run's wall-time limit: the campaign prepares each solver it uses, once, first.
    from clutch_judder.run import pipeline

    _EVENTS.clear()
    monkeypatch.setattr(pipeline, "prepare_solver",
                        lambda solver: _EVENTS.append(("prepare", solver)))
    text = QUICK.read_text(encoding="utf-8").replace("../../materials", str(MATERIALS))
    (tmp_path / "quick.toml").write_text(text)
    campaign = load_campaign(tmp_path / "quick.toml")
    run_campaign(campaign, out_root=tmp_path / "out", backend="serial",
                 execute=_record_execute)
    solvers = sorted({spec.simulation.solver for spec in campaign.runs})
    assert _EVENTS[:len(solvers)] == [("prepare", s) for s in solvers]
    assert [kind for kind, _ in _EVENTS[len(solvers):]] == ["run"] * len(campaign.runs)


def test_prepare_solver_readies_the_fast_solver_and_is_free_for_the_reference(vehicle):
    # "Ready" means a real run compiles nothing more: after prepare_solver every compiled
    # function a take-up calls already has the signature that run needs (numba adds one to
    # ``signatures`` per compile), and the time it reports is the time it took.
    import time

    from clutch_judder.simulation.engagement import prepare_solver
    from clutch_judder.model.friction import FrictionCurve
    from clutch_judder.model.driver import DriverProfile
    from clutch_judder.simulation.engagement import SimulationSettings, simulate
    from clutch_judder.solve import compiled_model, radau, radau_blocks, radau_step

    assert prepare_solver("reference") == 0.0
    assert "clutch_judder.solve.fast" not in _imported_by("prepare_solver('reference')")
    start = time.perf_counter()
    reported_s = prepare_solver("fast")
    assert 0.0 < reported_s <= time.perf_counter() - start
    jitted = [f for module in (radau, radau_step, radau_blocks, compiled_model)
              for f in vars(module).values()
              if hasattr(f, "signatures") and hasattr(f, "py_func")]
    ready = {f.__name__: list(f.signatures) for f in jitted}
    assert ready["integrate_segment"] and ready["sample"]
    driver = DriverProfile(pedal_release_s=0.3, throttle=0.3, throttle_ramp_s=0.1)
    eng = simulate(vehicle, FrictionCurve.linear(0.43, -0.005), driver,
                   SimulationSettings(duration_s=0.4, solver="fast"))
    assert eng.solver_stats.n_steps > 0
    assert {f.__name__: list(f.signatures) for f in jitted} == ready


def _imported_by(statement: str) -> set[str]:
    """The package modules a fresh interpreter has loaded after running ``statement``."""
    import subprocess
    import sys

    code = ("import sys; from clutch_judder.simulation.engagement import prepare_solver; "
            f"{statement}; print(' '.join(m for m in sys.modules if m.startswith('clutch')))")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                         check=True)
    return set(out.stdout.split())


def _series_execute(spec):
    """A stand-in task in the launch-series shape: a list of (record, timeseries) pairs."""
    return [(failed_record(spec.run_id, {"run_id": spec.run_id}, "stand-in"), None)]


def test_a_task_may_return_a_list_of_pairs(tmp_path):
    text = QUICK.read_text(encoding="utf-8").replace("../../materials", str(MATERIALS))
    (tmp_path / "quick.toml").write_text(text)
    campaign = load_campaign(tmp_path / "quick.toml")
    result = run_campaign(campaign, out_root=tmp_path / "out", backend="serial",
                          execute=_series_execute)
    rows = read_archive(result.archive_dir).results
    assert list(rows["run_id"]) == [spec.run_id for spec in campaign.runs]
    assert (rows["error"] == "stand-in").all() and result.n_failed == len(campaign.runs)


def test_the_worker_drops_the_histories_its_gate_refuses():
    from clutch_judder.run.pipeline import run_gated

    record = failed_record("a__normal__base", {}, "x") | {"status": "ok"}
    keep_none = TimeseriesGate("none", "a__normal__base", 0)
    keep_all = TimeseriesGate("all", "a__normal__base", 0)
    assert run_gated(_pair, ("frame", keep_none)) == (record, None)
    assert run_gated(_pair, ("frame", keep_all)) == (record, "frame")
    assert run_gated(_pairs, ("frame", keep_none)) == [(record, None)]


def _pair(ts):
    return failed_record("a__normal__base", {}, "x") | {"status": "ok"}, ts


def _pairs(ts):
    return [_pair(ts)]


def test_a_run_whose_histories_are_not_kept_never_builds_their_frame(tmp_path, monkeypatch):
    # The gate is asked in the worker before the DataFrame exists: a run it refuses returns
    # its scores only, the same scores (and a kept run the same frame) as without a gate.
    from clutch_judder.simulation import engagement
    from clutch_judder.run import pipeline

    spec = load_campaign(_quick_copy(tmp_path)).runs[0]
    kept_record, frame = pipeline.execute_run(spec)
    assert kept_record["status"] == "ok"
    built = []
    original = engagement.Engagement.timeseries
    monkeypatch.setattr(engagement.Engagement, "timeseries",
                        property(lambda eng: built.append(1) or original.fget(eng)))
    none = TimeseriesGate("none", spec.run_id, 0)
    record, ts = pipeline.run_gated(pipeline.execute_task, (spec, none))[0]
    assert ts is None and not built
    drop = {"wall_time_s"}
    assert {k: v for k, v in record.items() if k not in drop} \
        == {k: v for k, v in kept_record.items() if k not in drop}
    every = TimeseriesGate("all", spec.run_id, 0)
    _, again = pipeline.run_gated(pipeline.execute_task, (spec, every))[0]
    assert built == [1]
    pd.testing.assert_frame_equal(again, frame)
    assert list(frame.columns) == list(engagement.COLUMNS) and frame["stuck"].dtype == "int8"


def _quick_copy(folder):
    text = QUICK.read_text(encoding="utf-8").replace("../../materials", str(MATERIALS))
    (folder / "quick.toml").write_text(text)
    return folder / "quick.toml"
