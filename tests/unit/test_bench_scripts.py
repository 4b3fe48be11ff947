"""The benchmark scripts under bench/ still import against the package.

No test times anything (speed is the benchmarks' job, not the suite's), but a script that no
longer imports is a benchmark nobody can run: a refactor that renames what a script uses
(``engagement._timeseries`` once) must fail here, not at the next measurement.
"""

from __future__ import annotations

import importlib
import sys

import pytest

from tests.paths import REPO

BENCH = REPO / "bench"
SCRIPTS = sorted(p.stem for p in BENCH.glob("*.py"))


def test_there_are_benchmark_scripts():
    assert {"bench_engagement", "big_campaign", "agreement"} <= set(SCRIPTS)


@pytest.mark.parametrize("name", SCRIPTS)
def test_a_benchmark_script_imports_and_has_a_main(name, monkeypatch):
    monkeypatch.syspath_prepend(str(BENCH))
    for cached in [m for m in sys.modules if m in SCRIPTS]:
        monkeypatch.delitem(sys.modules, cached)
    module = importlib.import_module(name)
    assert callable(getattr(module, "main", None)) or name == "agreement"
