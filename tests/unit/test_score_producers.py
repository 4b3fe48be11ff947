"""The score producers: a registry that fills every score and solver column exactly once,
extended through the public registrations (a toy column and its producer, end to end)."""

from __future__ import annotations

import math

import pandas as pd
import pytest

from clutch_judder.archive.reader import read_archive
from clutch_judder.archive.schema import result_fields, result_schema
from clutch_judder.archive.writer import ArchiveWriter
from clutch_judder.campaign.expand import load_campaign
from clutch_judder.run.pipeline import execute_run
from clutch_judder.scoring.columns import (RESULT_COLUMNS, SCORE, SOLVER, Column, columns_of,
                                           register_column, unregister_column)
from clutch_judder.scoring.record import (SCORE_PRODUCERS, register_score_producer,
                                          unregister_score_producer)
from tests.paths import QUICK

TOY = Column("toy_peak_clamp_kn", SCORE, "float64", "kN", "the peak clamp load in kN (a test's "
             "toy score)", default=math.nan)


def _toy_fill(take_up, record) -> dict:
    """The toy score: read from the take-up and from the record of the producers before."""
    assert record["peak_clamp_load_n"] == take_up.peak_clamp_n  # an earlier producer's column
    return {TOY.name: record["peak_clamp_load_n"] / 1000.0}


@pytest.fixture
def toy_column():
    """The toy column and its producer registered for one test, removed whatever happens."""
    register_column(TOY)
    try:
        register_score_producer("toy", (TOY.name,), _toy_fill)
        try:
            yield TOY
        finally:
            unregister_score_producer("toy")
    finally:
        unregister_column(TOY.name)


@pytest.fixture(scope="module")
def quick_spec():
    return load_campaign(QUICK).runs[0]


def test_every_score_and_solver_column_is_produced_by_exactly_one_producer():
    produced = [column for producer in SCORE_PRODUCERS for column in producer.columns]
    assert sorted(produced) == sorted(columns_of(SCORE, SOLVER))
    assert len(produced) == len(set(produced))


@pytest.mark.parametrize("columns, why", [
    (("no_such_column",), "not a results column"),
    (("material",), "run column"),
    (("damping_ratio",), "already registered"),
])
def test_a_producer_declaring_a_column_it_cannot_fill_is_refused(columns, why):
    with pytest.raises(ValueError, match=why):
        register_score_producer("bad", columns, _toy_fill)
    assert "bad" not in [p.name for p in SCORE_PRODUCERS]


def test_a_producer_returning_other_columns_than_declared_fails_loudly(toy_column, quick_spec):
    unregister_score_producer("toy")
    register_score_producer("toy", (TOY.name,), lambda take_up, record: {})
    record, _ = execute_run(quick_spec)
    assert record["status"] == "failed" and "toy" in record["error"]


def test_a_toy_column_is_scored_archived_and_read_back(toy_column, quick_spec, tmp_path):
    """Declared and registered, the toy column is in the archive's schema, filled by
    ``score_take_up`` for each run, archived and read back; nothing else was edited."""
    assert result_schema().names[-1] == TOY.name and TOY.name in result_fields()
    record, _ = execute_run(quick_spec)
    assert record["status"] == "ok", record["error"]
    assert record[TOY.name] == record["peak_clamp_load_n"] / 1000.0
    writer = ArchiveWriter(tmp_path / "a", [quick_spec.run_id], {"campaign": "toy"})
    writer.add(record)
    results = read_archive(writer.finalize()).results
    assert results[TOY.name].tolist() == [record[TOY.name]]


def test_an_archive_written_before_the_toy_column_reads_it_with_its_default(
        quick_spec, tmp_path):
    record, _ = execute_run(quick_spec)
    writer = ArchiveWriter(tmp_path / "a", [quick_spec.run_id], {"campaign": "old"})
    writer.add(record)
    directory = writer.finalize()
    register_column(TOY)
    try:
        results = read_archive(directory).results
        assert results[TOY.name].isna().all() and len(results) == 1
        pd.testing.assert_series_equal(results["amplitude_m_s2"],
                                       pd.Series([record["amplitude_m_s2"]],
                                                 name="amplitude_m_s2"))
    finally:
        unregister_column(TOY.name)
    assert TOY not in RESULT_COLUMNS and TOY.name not in result_fields()


def test_a_producer_registered_before_another_runs_before_it(toy_column):
    """``before=``: a score the verdict should see runs ahead of the verdict's producer."""
    unregister_score_producer("toy")
    register_score_producer("toy", (TOY.name,), _toy_fill, before="verdict")
    names = [p.name for p in SCORE_PRODUCERS]
    assert names.index("toy") == names.index("verdict") - 1
    assert names[-1] == "fail reason"
