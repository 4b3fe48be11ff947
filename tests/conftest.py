"""Fixtures shared by every test layer (paths: ``tests/paths.py``)."""

from __future__ import annotations

import pytest

from clutch_judder.model.vehicle import load_vehicle


@pytest.fixture(scope="session")
def vehicle():
    """The packaged reference vehicle (frozen: safe to share across the session)."""
    return load_vehicle()
