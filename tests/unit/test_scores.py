"""The scores registry: one declaration of every results and time-series column.

The archive schema, the README (test_readme.py), the report and regress read the registry;
these tests make sure what the stages actually produce is exactly what it declares.
"""

from __future__ import annotations

import math
import pytest

from clutch_judder.archive.schema import result_schema, timeseries_schema
from clutch_judder.campaign.expand import load_campaign
from clutch_judder.model.vehicle import load_vehicle
from clutch_judder.run.pipeline import base_fields, execute_run
from clutch_judder.scoring.columns import (DTYPES, KINDS, RESULT_COLUMNS, RUN, SCORE, SOLVER,
                                           TIMESERIES_UNITS, columns_of, result_column)
from clutch_judder.scoring.record import score_take_up
from clutch_judder.simulation.engagement import COLUMNS, simulate
from tests.paths import QUICK


@pytest.fixture(scope="module")
def quick_spec():
    return load_campaign(QUICK).runs[0]


@pytest.fixture(scope="module")
def engagement(quick_spec):
    vehicle = load_vehicle(quick_spec.vehicle_source, dict(quick_spec.vehicle_overrides))
    curve = quick_spec.material.curve()
    return simulate(vehicle, curve, quick_spec.driver, quick_spec.simulation), vehicle, curve


def test_registry_names_are_unique_and_kinds_and_dtypes_known():
    names = [c.name for c in RESULT_COLUMNS]
    assert len(names) == len(set(names))
    assert {c.kind for c in RESULT_COLUMNS} == set(KINDS)
    assert {c.dtype for c in RESULT_COLUMNS} <= set(DTYPES)
    assert all(c.description for c in RESULT_COLUMNS)


def test_archive_schema_is_the_registry_in_order():
    assert list(result_schema().names) == [c.name for c in RESULT_COLUMNS]
    for column in RESULT_COLUMNS:
        field = result_schema().field(column.name)
        assert str(field.type) == {"string": "string", "float64": "double",
                                   "int64": "int64"}[column.dtype]
        assert field.metadata[b"unit"].decode() == column.unit


def test_timeseries_columns_are_the_engagement_signals_with_a_unit_each():
    assert set(TIMESERIES_UNITS) == set(COLUMNS)
    assert list(timeseries_schema().names) == ["run_id", *COLUMNS]
    assert str(timeseries_schema().field("stuck").type) == "int8"
    assert all(unit for unit, _ in TIMESERIES_UNITS.values())


def test_base_fields_fill_exactly_the_run_columns(quick_spec):
    assert tuple(base_fields(quick_spec)) == columns_of(RUN)


def test_score_take_up_fills_exactly_the_score_and_solver_columns(engagement):
    eng, vehicle, curve = engagement
    produced = score_take_up(eng)
    assert set(produced) == set(columns_of(SCORE, SOLVER))
    assert math.isfinite(produced["lockup_time_s"]) and produced["verdict"] in ("pass", "fail")


def test_an_executed_run_is_a_complete_record_of_the_registry(quick_spec):
    record, timeseries = execute_run(quick_spec)
    assert record["status"] == "ok", record["error"]
    assert set(record) == {c.name for c in RESULT_COLUMNS}
    assert list(timeseries.columns) == list(COLUMNS)


def test_result_column_looks_up_one_entry():
    assert result_column("amplitude_m_s2").unit == "m/s^2"
    with pytest.raises(KeyError):
        result_column("no_such_column")
