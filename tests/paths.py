"""Where the tests' data live: the repository, its materials, and the test campaigns.

Imported by name (``from tests.paths import QUICK``) instead of each test file working the
paths out again.
"""

from __future__ import annotations

from pathlib import Path

REPO = Path(__file__).resolve().parents[1]
MATERIALS = REPO / "materials"
CAMPAIGNS = REPO / "campaigns"
DATA = REPO / "tests" / "data"
QUICK = DATA / "quick.toml"              # three materials, ~0.5 s per run
FAILING = DATA / "failing.toml"          # one run that fails in its worker
SIGNOFF_QUICK = DATA / "signoff-quick.toml"
BASELINE = REPO / "tests" / "baseline" / "regression.parquet"
