"""The compiled solver's on-disk cache kept true to the source it was compiled from.

numba keys a cached function by its own source file only, and freezes the module-level
constants it reads into the machine code. So machine code cached for one module (which
inlines the compiled functions of the others) would survive an edit of another module it
calls or reads constants from, and run the old code. ``BAKED_MODULES`` names, once, every
module whose code or constants the compiled solver's machine code holds; each compiled
module calls ``drop_stale_cache`` when it is imported, which keeps a digest of those files
beside its cache and flushes the cache when they have changed.
"""

from __future__ import annotations

import hashlib
import importlib.util
import os
from pathlib import Path

# Every module whose code or module-level constants the compiled solver's machine code holds:
# the compiled modules themselves (each inlines the others' functions), the parameter slots,
# the state layout (model/driveline.py, its node layout and links from model/thermal.py),
# the road block's and the pedal's constants (model/tyre.py, model/driver.py),
# ``STATE_SCALE`` (solve/reference.py) and ``EVENT_XTOL_S`` (solve/hybrid.py).
# tests/unit/test_compiled_model.py checks that every package module a compiled module
# imports from is here.
BAKED_MODULES = (
    "clutch_judder.solve.compiled_model", "clutch_judder.solve.packed",
    "clutch_judder.solve.radau_blocks", "clutch_judder.solve.radau_step",
    "clutch_judder.solve.radau",
    "clutch_judder.model.driveline", "clutch_judder.model.thermal",
    "clutch_judder.model.tyre", "clutch_judder.model.driver",
    "clutch_judder.solve.reference", "clutch_judder.solve.hybrid",
)


def baked_digest() -> str:
    """sha256 (hex) of the source files of ``BAKED_MODULES``, in that order; found without
    importing them (a compiled module checks its cache while the others are not loaded)."""
    files = (Path(importlib.util.find_spec(name).origin) for name in BAKED_MODULES)
    return hashlib.sha256(b"".join(path.read_bytes() for path in files)).hexdigest()


def drop_stale_cache(module, dispatcher) -> None:
    """Flush every cached compiled function of ``module`` when the files of ``BAKED_MODULES``
    differ from those it was compiled with.

    A digest of those files is kept beside the cache (``<module>.dependencies`` next to
    ``dispatcher``'s cache); on a mismatch the module's cache is flushed, so it recompiles.
    """
    digest = baked_digest()
    dispatchers = [v for v in vars(module).values()
                   if getattr(v, "_cache", None) is not None and hasattr(v, "py_func")]
    name = module.__name__.rsplit(".", 1)[-1]
    try:
        marker = Path(dispatcher._cache._cache_path) / f"{name}.dependencies"
        if marker.exists() and marker.read_text() == digest:
            return
        for each in dispatchers:
            each._cache.flush()
        tmp = marker.with_suffix(f".{os.getpid()}.tmp")
        tmp.write_text(digest)
        os.replace(tmp, marker)
    except (AttributeError, OSError):
        return  # no cache (or numba moved its internals): compiling afresh is always right
