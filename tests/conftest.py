"""Fixtures shared by every test layer (paths: ``tests/paths.py``)."""

from __future__ import annotations

import pytest

from clutch_judder.model.vehicle import load_vehicle


@pytest.fixture(scope="session", autouse=True)
def compiled_code():
    """The fast solver and the oscillation fit's kernels compiled (or loaded from numba's
    disk cache) once, in this process, before the first test: on a fresh clone the CLI
    tests' subprocesses and their process-pool workers then load them from the cache
    instead of each compiling its own copy (~70 s of CPU each). About 1 s when cached."""
    from clutch_judder.campaign.expand import load_campaign
    from clutch_judder.run.pipeline import execute_run
    from tests.paths import QUICK

    record, _ = execute_run(load_campaign(QUICK).runs[0])
    assert record["status"] == "ok", record["error"]


@pytest.fixture(scope="session")
def vehicle():
    """The packaged reference vehicle (frozen: safe to share across the session)."""
    return load_vehicle()
