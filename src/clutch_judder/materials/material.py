"""A friction material: one lining's friction law and where its numbers come from.

:class:`Material` is what a material file (``materials/<id>.toml``, read by
``materials/toml_file.py``) or a rig CSV import (``materials/supplier_csv.py``) becomes: a
kinetic mu-v table at slip speeds ``v`` [m/s] at the mean friction radius, with the data of
its kind (measured points and their smoothing, or a mu(v, T, p) surface) and its metadata.
Its ``law()`` is the friction law the model runs, built by its kind (``materials/kinds.py``).
"""

from __future__ import annotations

from dataclasses import dataclass, replace
from pathlib import Path

from clutch_judder.materials.kinds import KIND_EXACT, material_kind
from clutch_judder.materials.smoothing import (METHOD_EXACT, METHOD_LOCAL, SmoothedCurve,
                                               smooth_curve)
from clutch_judder.model.friction import FrictionCurve
from clutch_judder.model.friction_surface import FrictionSurface
from clutch_judder.model.memo import Memo, exact_key

# The mu(v) curves built in this process, by their exact (speeds, mu, mu_static): a curve is
# immutable, so equal tables may share one (model/memo.py).
CURVES = Memo(64)


@dataclass(frozen=True)
class Material:
    """One friction lining: its mu-v curve and where it comes from.

    Attributes:
        id: identifier, ``[a-z0-9][a-z0-9._-]{0,63}``, equal to the file stem.
        name, supplier, grade, revision, source, test_conditions, notes: metadata (text).
        mu_static: static friction coefficient at v = 0 [-], or None (use mu at v = 0).
        speed_m_s: slip speeds, strictly increasing, >= 0 [m/s].
        mu: kinetic friction coefficient at each speed [-].
        path: the file it was loaded from, or None when built in memory.
        sha256: hex digest of the file bytes, or of the canonical TOML text in memory.
        kind: a registered kind (``materials/kinds.py``): ``"exact"`` (the table is the
            curve, used as it is), ``"measured"`` (the raw points below are the data;
            speed_m_s / mu are their stated smoothing) or ``"surface"`` (``surface``).
        raw_speed_m_s, raw_mu: measured points as measured, file order, repeats kept
            [m/s], [-]; empty for an exact table.
        smoothing_span: span [-] of the local-quadratic smoothing (measured only).
        sigma_mu: measurement scatter of mu [-] (0 for an exact table);
        sigma_source: ``"repeats"``, ``"residuals"`` or ``"exact"``.
        surface: the mu(v, T, p) table of a ``"surface"`` material, else None; speed_m_s
            / mu then hold its node at the lowest temperature and pressure.
    """

    id: str
    name: str
    supplier: str
    grade: str
    revision: str
    source: str
    test_conditions: str
    notes: str
    mu_static: float | None
    speed_m_s: tuple[float, ...]
    mu: tuple[float, ...]
    path: Path | None = None
    sha256: str = ""
    kind: str = KIND_EXACT
    raw_speed_m_s: tuple[float, ...] = ()
    raw_mu: tuple[float, ...] = ()
    smoothing_span: float | None = None
    sigma_mu: float = 0.0
    sigma_source: str = "exact"
    surface: FrictionSurface | None = None

    def curve(self) -> FrictionCurve:
        """The PCHIP mu(v) curve of this material (speeds in m/s): the model's curve for a
        mu(v) material; for a surface its mu(v) view, the node at the lowest temperature and
        pressure (what list, show and materials.parquet read; the curve-gradient criteria read
        the table at the conditions each run visited, signoff/gradients.py).
        Built once per process for each exact table (``CURVES``): a campaign's worker runs
        each material many times, and the PCHIP costs ~0.3 ms."""
        table = (self.speed_m_s, self.mu, self.mu_static)
        return CURVES.get(exact_key(table), lambda: FrictionCurve(*table))

    def law(self) -> FrictionCurve | FrictionSurface:
        """The friction law the model runs, as its kind builds it (``materials/kinds.py``:
        the mu(v, T, p) surface of a surface material, else the curve)."""
        return material_kind(self.kind, self.path).law(self)

    def scaled_mu(self, factor: float) -> "Material":
        """The material with every friction coefficient times ``factor`` (material scatter)."""
        return replace(self, mu=tuple(m * factor for m in self.mu),
                       mu_static=None if self.mu_static is None else self.mu_static * factor,
                       surface=None if self.surface is None else self.surface.scaled(factor))

    def smoothed(self) -> SmoothedCurve:
        """The curve with its scatter and standard errors (zero for an exact table)."""
        if self.raw_speed_m_s:   # measured points: their stated smoothing
            return smooth_curve(self.raw_speed_m_s, self.raw_mu, method=METHOD_LOCAL,
                                bandwidth=self.smoothing_span)
        return smooth_curve(self.speed_m_s, self.mu, method=METHOD_EXACT)
