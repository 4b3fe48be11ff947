"""Archive schema 2: each history stored once, which runs keep one, plain readers, schema 1."""

from __future__ import annotations

import itertools
import json
import random

import numpy as np
import pandas as pd
import pyarrow.dataset as ds
import pytest

from clutch_judder.archive.files import atomic_write_parquet, timeseries_file
from clutch_judder.archive.reader import read_archive
from clutch_judder.archive.schema import column_default, timeseries_table
from clutch_judder.archive.writer import ArchiveWriter, kept_run_ids
from clutch_judder.errors import ArchiveError
from clutch_judder.scoring.columns import RESULT_COLUMNS, CopyOf, timeseries_columns
from clutch_judder.settings import ArchiveSettings
from tests.fixtures_archive import write_synthetic_archive
from tests.unit.test_archive import PROVENANCE, _record, _timeseries

RUN_IDS = [f"mat-{i:02d}__normal__base" for i in range(6)]
# amplitude [m/s^2] and verdict per run: two fail, one of them the smallest amplitude
AMPLITUDES = [0.10, 0.50, 0.05, 0.40, 0.20, 0.30]
VERDICTS = ["pass", "fail", "fail", "pass", "pass", "pass"]


def _scored(run_id: str) -> dict:
    i = RUN_IDS.index(run_id)
    return {**_record(run_id), "amplitude_m_s2": AMPLITUDES[i], "verdict": VERDICTS[i]}


def _frame(run_id: str) -> pd.DataFrame:
    return _timeseries(f"mat-{RUN_IDS.index(run_id):02d}__normal__base")


def _write(directory, keep: ArchiveSettings, order=RUN_IDS, finalize=True) -> ArchiveWriter:
    writer = ArchiveWriter(directory, RUN_IDS, PROVENANCE, keep)
    for run_id in order:
        writer.add(_scored(run_id), _frame(run_id))
    if finalize:
        writer.finalize()
    return writer


def _stored(directory) -> set[str]:
    return {p.name.removesuffix(".parquet") for p in (directory / "timeseries").iterdir()}


@pytest.mark.parametrize("keep, expected", [
    (ArchiveSettings("all"), set(RUN_IDS)),
    (ArchiveSettings("none"), set()),
    (ArchiveSettings("failing"), {RUN_IDS[1], RUN_IDS[2]}),
    # worst: verdict 'fail' first (by amplitude), then the largest amplitudes
    (ArchiveSettings("worst", worst_n=3), {RUN_IDS[1], RUN_IDS[2], RUN_IDS[3]}),
    (ArchiveSettings("worst", worst_n=1), {RUN_IDS[1]}),
])
def test_keep_setting_chooses_which_runs_keep_time_histories(tmp_path, keep, expected):
    _write(tmp_path / "a", keep)
    assert _stored(tmp_path / "a") == expected
    got = read_archive(tmp_path / "a")
    assert set(got.timeseries_run_ids()) == expected
    assert set(got.timeseries()["run_id"]) == expected
    assert len(got.results) == len(RUN_IDS)  # scores are kept for every run
    for run_id in set(RUN_IDS) - expected:
        assert got.timeseries(run_id).empty


def test_worst_n_is_the_same_set_whatever_order_the_runs_complete_in(tmp_path):
    keep = ArchiveSettings("worst", worst_n=2)
    orders = random.Random(4).sample(list(itertools.permutations(RUN_IDS)), 6)
    for k, order in enumerate(orders):
        _write(tmp_path / str(k), keep, order)
        assert _stored(tmp_path / str(k)) == {RUN_IDS[1], RUN_IDS[2]}, order


def test_worst_n_never_holds_more_than_n_plus_one_files_while_running(tmp_path):
    writer = ArchiveWriter(tmp_path / "a", RUN_IDS, PROVENANCE, ArchiveSettings("worst", 2))
    for run_id in RUN_IDS:
        writer.add(_scored(run_id), _frame(run_id))
        assert len(_stored(tmp_path / "a")) <= 2


def test_an_interrupted_worst_archive_resumes_to_the_same_files(tmp_path):
    keep = ArchiveSettings("worst", worst_n=2)
    _write(tmp_path / "ref", keep)
    first = _write(tmp_path / "cut", keep, order=RUN_IDS[3:], finalize=False)
    # killed between writing a history and pruning the one it displaced: an extra file
    atomic_write_parquet(timeseries_table(RUN_IDS[4], _frame(RUN_IDS[4])),
                             timeseries_file(tmp_path / "cut", RUN_IDS[4]), {})
    del first
    resumed = ArchiveWriter.resume(tmp_path / "cut")
    assert resumed.keep == keep  # from the plan, not from the caller
    for run_id in RUN_IDS[:3]:
        resumed.add(_scored(run_id), _frame(run_id))
    resumed.finalize()
    assert _stored(tmp_path / "cut") == _stored(tmp_path / "ref") == {RUN_IDS[1], RUN_IDS[2]}
    for name in _stored(tmp_path / "ref"):
        path = f"timeseries/{name}.parquet"
        assert (tmp_path / "cut" / path).read_bytes() == (tmp_path / "ref" / path).read_bytes()


def test_kept_run_ids_ranks_nan_amplitude_last_and_skips_errors():
    order = {r: i for i, r in enumerate(RUN_IDS)}
    rows = [{**_scored(r), "status": "ok"} for r in RUN_IDS[:3]]
    rows[0]["amplitude_m_s2"] = float("nan")
    rows.append({**_scored(RUN_IDS[3]), "status": "failed", "amplitude_m_s2": 9.0})
    assert kept_run_ids(rows, ArchiveSettings("worst", 2), order) == {RUN_IDS[1], RUN_IDS[2]}
    assert RUN_IDS[3] not in kept_run_ids(rows, ArchiveSettings("all"), order)


@pytest.mark.parametrize("kwargs", [{"timeseries": "some"}, {"worst_n": 0}, {"worst_n": True}])
def test_bad_archive_settings_are_refused(kwargs):
    with pytest.raises(ValueError):
        ArchiveSettings(**kwargs)


def test_the_time_series_dataset_reads_with_plain_pandas_and_pyarrow(tmp_path):
    _write(tmp_path / "a", ArchiveSettings("all"))
    frame = pd.read_parquet(tmp_path / "a" / "timeseries")
    assert set(frame["run_id"]) == set(RUN_IDS) and len(frame) == 50 * len(RUN_IDS)
    table = ds.dataset(tmp_path / "a" / "timeseries", format="parquet").to_table(
        filter=ds.field("run_id") == RUN_IDS[2])
    assert table.num_rows == 50
    assert table.schema.field("clamp_load_n").metadata[b"unit"] == b"N"
    assert str(table.schema.field("clamp_load_n").type) == "float"  # float32 on disk


def test_the_archive_reads_with_polars_and_duckdb_if_installed(tmp_path):
    _write(tmp_path / "a", ArchiveSettings("all"))
    polars = pytest.importorskip("polars")
    assert polars.read_parquet(tmp_path / "a" / "results.parquet").height == len(RUN_IDS)
    assert polars.scan_parquet(str(tmp_path / "a" / "timeseries" / "*.parquet")) \
        .collect().height == 50 * len(RUN_IDS)
    duckdb = pytest.importorskip("duckdb")
    glob = str(tmp_path / "a" / "timeseries" / "*.parquet")
    assert duckdb.sql(f"select count(distinct run_id) from '{glob}'").fetchone()[0] == 6


def test_a_schema_1_archive_is_still_read(tmp_path):
    old = write_synthetic_archive(tmp_path / "old", n_runs=3, layout=1)
    new = write_synthetic_archive(tmp_path / "new", n_runs=3, layout=2)
    assert (old / "timeseries.parquet").exists() and not (old / "timeseries").exists()
    a, b = read_archive(old), read_archive(new)
    assert a.schema_version == 1 and b.schema_version == 2
    assert a.timeseries_run_ids() == b.timeseries_run_ids() == list(a.results["run_id"])[:2]
    one = a.results["run_id"].iloc[1]
    np.testing.assert_allclose(a.timeseries(one)["clamp_load_n"],
                               b.timeseries(one)["clamp_load_n"], rtol=2.0 ** -24)
    assert list(a.timeseries().columns) == list(b.timeseries().columns)


def test_a_schema_1_plan_is_not_resumed(tmp_path):
    _write(tmp_path / "a", ArchiveSettings("all"), finalize=False)
    plan = json.loads((tmp_path / "a" / "plan.json").read_text())
    plan["schema_version"] = 1
    (tmp_path / "a" / "plan.json").write_text(json.dumps(plan))
    with pytest.raises(ArchiveError, match="schema 1.*not resumed"):
        ArchiveWriter.resume(tmp_path / "a")


def _without(path, names) -> None:
    """Rewrite the Parquet file at ``path`` without the columns ``names`` (metadata kept)."""
    import pyarrow.parquet as pq

    table = pq.read_table(path)
    keep = [n for n in table.column_names if n not in names]
    pq.write_table(table.select(keep).replace_schema_metadata(table.schema.metadata), path)


# The columns an archive may lack, as archive.LATER_COLUMNS listed them before the registry
# declared each column's default (issues 12 and 18): the move must keep exactly these.
HISTORICAL_LATER_COLUMNS = {
    "launch", "series_id", "judder_kind", "fail_reason", "interface_temperature_max_c",
    "forced_amplitude_m_s2", "slip_window_s", "temperature_beyond_data_c",
    "pressure_beyond_data_mpa", "interface_temperature_c", "flywheel_face_temperature_c",
    "plate_face_temperature_c", "linear_growth_rate_1_s", "least_stable_critical_dmu_dv_s_m",
    "least_stable_slip_speed_m_s", "least_stable_dmu_dv_s_m", "least_stable_temperature_c",
    "least_stable_pressure_mpa", "self_excited_s", "self_excited_slip_min_m_s",
    "self_excited_slip_max_m_s", "linear_buildup_np", "interface_temperature_min_c",
    "contact_pressure_max_mpa", "mean_slope_damping_ratio", "stability_agreement",
    "stability_explanation"}
REGISTRY = (*RESULT_COLUMNS, *timeseries_columns())
DEFAULTED = {c.name for c in REGISTRY if c.default is not None}


def test_the_registry_declares_a_default_for_exactly_the_columns_added_later():
    """Every column an older archive may lack has its default in the registry, and no other
    (a default on an original column would let a damaged file read as if it were old)."""
    assert DEFAULTED == HISTORICAL_LATER_COLUMNS
    assert all(column_default(name) is not None for name in DEFAULTED)


def _expected_default(column, frame: pd.DataFrame) -> pd.Series:
    """What a reader must give for ``column`` missing from ``frame``'s file."""
    if isinstance(column.default, CopyOf):
        return frame[column.default.source].rename(column.name)
    return pd.Series([column.default] * len(frame), name=column.name, index=frame.index)


@pytest.mark.parametrize("column", [c for c in REGISTRY if c.default is not None],
                         ids=lambda c: c.name)
def test_each_defaulted_column_dropped_from_a_written_archive_reads_its_declared_default(
        tmp_path, column):
    """One column at a time is removed from every file of a written archive; it reads back
    as the registry declares (a value in every row, or a copy of its source column)."""
    directory = write_synthetic_archive(tmp_path / "a", n_runs=4)

    def read():
        archive = read_archive(directory)
        if column.kind == "signal":
            return archive.timeseries(archive.timeseries_run_ids()[0])
        return archive.results

    full = read()
    for path in [directory / "results.parquet", *directory.glob("runs/*.parquet"),
                 *directory.glob("timeseries/*.parquet")]:
        _without(path, {column.name})
    got = read()
    assert got[column.name].dtype == full[column.name].dtype  # the declared type
    pd.testing.assert_series_equal(got[column.name], _expected_default(column, got),
                                   check_dtype=False)
    pd.testing.assert_frame_equal(got.drop(columns=column.name),
                                  full.drop(columns=column.name))  # nothing else moved


@pytest.mark.parametrize("name, where", [("amplitude_m_s2", "results"), ("run_id", "results"),
                                         ("damping_ratio", "results"), ("clamp_load_n", "ts")])
def test_a_missing_column_without_a_default_is_still_an_error(tmp_path, name, where):
    directory = write_synthetic_archive(tmp_path / "a", n_runs=4)
    assert column_default(name) is None
    paths = [directory / "results.parquet"] if where == "results" else \
        list(directory.glob("timeseries/*.parquet"))
    for path in paths:
        _without(path, {name})
    with pytest.raises(ArchiveError, match=name):
        archive = read_archive(directory)
        archive.timeseries(archive.timeseries_run_ids()[0])


def test_an_archive_written_before_the_issue_12_columns_reads_and_renders(tmp_path):
    """Results, run markers and time series without the columns added later read back with
    their stated defaults (one launch per series, no temperature); the report renders."""
    from clutch_judder.report import render

    directory = write_synthetic_archive(tmp_path / "old", n_runs=4)
    later = DEFAULTED
    for path in [directory / "results.parquet", *directory.glob("runs/*.parquet"),
                 *directory.glob("timeseries/*.parquet")]:
        _without(path, later)
    old = read_archive(directory)
    results = old.results
    assert (results["launch"] == 1).all() and (results["series_id"] == results["run_id"]).all()
    assert results["interface_temperature_max_c"].isna().all()
    assert (results["judder_kind"] == "").all()
    run_id = results.loc[results["status"] == "ok", "run_id"].iloc[0]
    assert old.timeseries(run_id)["interface_temperature_c"].isna().all()
    html = render.render_html(render.build_context(old, jobs=1))
    assert "<html" in html and 'id="series"' not in html
    # a column that was always there is still required
    _without(directory / "results.parquet", {"amplitude_m_s2"})
    with pytest.raises(ArchiveError, match="amplitude_m_s2"):
        read_archive(directory)
