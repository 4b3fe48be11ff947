"""The mu(v) tables of a material file: ``[curve]`` (kind "exact") and ``[measured]``.

An exact ``[curve]`` is the table the model uses as it is: slip speeds [m/s], strictly
increasing, and mu [-] at each. A ``[measured]`` table holds a tribometer's points as
measured (any order, repeats kept) and the local-quadratic smoothing that makes the model's
curve from them (``materials/smoothing.py``); its stated scatter is recomputed on load and
must agree. Each table has a ``check_*`` (table -> ``Material`` fields), a ``*_table``
(``Material`` -> the TOML table) and a ``*_from_rig`` (a rig export's points -> the table);
``materials/kinds.py`` registers them as the kinds "exact" and "measured".
"""

from __future__ import annotations

from collections.abc import Mapping

from clutch_judder.errors import InputError
from clutch_judder.inputs.fields import Document, Spec
from clutch_judder.inputs.rigcsv import RigCurve
from clutch_judder.materials.checks import (MIN_POINTS, MU_UNIT, SIGMA_REL_TOL, SPEED_UNIT,
                                            check_speeds, check_units, mu_value, speed_reason)
from clutch_judder.materials.smoothing import METHOD_LOCAL, smooth_curve

CURVE_SPECS = (
    Spec("slip_speed_unit", "text", description=f'the unit of the speeds, "{SPEED_UNIT}"'),
    Spec("mu_unit", "text", description=f'the unit of mu, "{MU_UNIT}"'),
    Spec("slip_speed_m_s", "array", unit=SPEED_UNIT,
         description="slip speeds at the mean friction radius, increasing"),
    Spec("mu", "array", unit=MU_UNIT, description="kinetic friction coefficient per speed"),
)
MEASURED_SPECS = CURVE_SPECS[:2] + (
    Spec("slip_speed_m_s", "array", unit=SPEED_UNIT,
         description="slip speed of each measured point, file order, repeats allowed"),
    Spec("mu", "array", unit=MU_UNIT, description="measured friction coefficient per point"),
    Spec("smoothing", "text", description=f'the smoothing method, "{METHOD_LOCAL}"'),
    Spec("span", "number", unit="1", low=0.0, description="span of the smoothing (> 0)"),
    Spec("sigma_mu", "number", unit=MU_UNIT, low=0.0,
         description="scatter of mu the points give (recomputed and checked)"),
    Spec("sigma_source", "text", description='"repeats" or "residuals"'),
)
CURVE_REQUIRED = tuple(s.name for s in CURVE_SPECS)


# --------------------------------------------------------------------------- [curve]

def check_curve(doc: Document, table: Mapping, mu_static: float | None = None) -> dict:
    """The exact ``[curve]`` table -> Material fields ``speed_m_s`` [m/s], ``mu`` [-]
    (``mu_static`` is not needed: the curve takes it from the Material)."""
    curve = doc.keys(table["curve"], ("curve",), CURVE_SPECS)
    check_units(doc, curve, "curve")
    raw_speeds = doc.array(curve["slip_speed_m_s"], ("curve", "slip_speed_m_s"),
                           "an array of numbers")
    raw_mu = doc.array(curve["mu"], ("curve", "mu"), "an array of numbers")
    speeds = check_speeds(doc, raw_speeds)
    mu = tuple(mu_value(doc, value, ("curve", "mu", index))
               for index, value in enumerate(raw_mu))
    if len(speeds) < MIN_POINTS:
        doc.fail(("curve", "slip_speed_m_s"), f"needs at least {MIN_POINTS} points, got "
                                              f"{len(speeds)}")
    if len(mu) != len(speeds):
        doc.fail(("curve", "mu"), f"has {len(mu)} values but curve.slip_speed_m_s has "
                                  f"{len(speeds)}")
    return {"speed_m_s": speeds, "mu": mu}


def curve_table(material) -> dict:
    """The ``[curve]`` table of an exact material (its table, units stated)."""
    return {"slip_speed_unit": SPEED_UNIT, "mu_unit": MU_UNIT,
            "slip_speed_m_s": [float(v) for v in material.speed_m_s],
            "mu": [float(m) for m in material.mu]}


def curve_from_rig(rig: RigCurve, span: float, columns: Mapping | None) -> dict:
    """The ``[curve]`` table of a rig export's points taken as they are (a supplier's fitted
    curve: speeds strictly increasing; ``span`` and ``columns`` are not used)."""
    return {"slip_speed_unit": SPEED_UNIT, "mu_unit": MU_UNIT,
            "slip_speed_m_s": list(rig.speed_m_s), "mu": list(rig.mu)}


# --------------------------------------------------------------------------- [measured]

def _check_measured_points(doc: Document, table: Mapping) -> tuple[tuple, tuple]:
    """Measured points [m/s], [-]: any order, repeats allowed, each in the physical range."""
    speeds = []
    raw_speeds = doc.array(table["slip_speed_m_s"], ("measured", "slip_speed_m_s"),
                           "an array of numbers")
    raw_mu = doc.array(table["mu"], ("measured", "mu"), "an array of numbers")
    for index, value in enumerate(raw_speeds):
        where = ("measured", "slip_speed_m_s", index)
        speeds.append(doc.number(value, where))
        reason = speed_reason(speeds[-1], None)
        if reason:
            doc.fail(where, reason)
    mus = [mu_value(doc, value, ("measured", "mu", i)) for i, value in enumerate(raw_mu)]
    if len(mus) != len(speeds):
        doc.fail(("measured", "mu"), f"has {len(mus)} values but measured.slip_speed_m_s "
                                     f"has {len(speeds)}")
    return tuple(speeds), tuple(mus)


def check_measured(doc: Document, table: Mapping, mu_static: float | None = None) -> dict:
    """The [measured] table: points, smoothing and stated scatter -> Material fields."""
    measured = doc.keys(table.get("measured"), ("measured",), MEASURED_SPECS)
    check_units(doc, measured, "measured")
    if measured["smoothing"] != METHOD_LOCAL:
        doc.fail(("measured", "smoothing"), f"must be \"{METHOD_LOCAL}\", got "
                                            f"{measured['smoothing']!r}"[:160])
    values = {spec.name: doc.value(measured, ("measured",), spec) for spec in MEASURED_SPECS}
    speeds, mus = _check_measured_points(doc, measured)
    try:
        smoothed = smooth_curve(speeds, mus, method=METHOD_LOCAL, bandwidth=values["span"])
    except ValueError as exc:
        doc.fail(("measured",), f"cannot smooth the points: {exc}")
    for key, got in (("sigma_mu", smoothed.sigma_mu), ("sigma_source", smoothed.sigma_source)):
        stated = values[key]
        same = (abs(stated - got) <= SIGMA_REL_TOL * max(abs(got), 1e-12)
                if isinstance(got, float) else stated == got)
        if not same:
            doc.fail(("measured", key), f"states {stated!r} but the points give {got!r}")
    return {"raw_speed_m_s": speeds, "raw_mu": mus,
            "smoothing_span": float(values["span"]), "sigma_mu": smoothed.sigma_mu,
            "sigma_source": smoothed.sigma_source,
            "speed_m_s": smoothed.speed_m_s, "mu": smoothed.mu}


def measured_table(material) -> dict:
    """The ``[measured]`` table of a measured material (its points and their smoothing)."""
    return {"slip_speed_unit": SPEED_UNIT, "mu_unit": MU_UNIT,
            "slip_speed_m_s": [float(v) for v in material.raw_speed_m_s],
            "mu": [float(m) for m in material.raw_mu],
            "smoothing": METHOD_LOCAL, "span": float(material.smoothing_span),
            "sigma_mu": float(material.sigma_mu),
            "sigma_source": material.sigma_source}


def measured_from_rig(rig: RigCurve, span: float, columns: Mapping | None) -> dict:
    """The ``[measured]`` table of a rig export's points, smoothed with ``span`` [-]."""
    try:
        smoothed = smooth_curve(rig.speed_m_s, rig.mu, method=METHOD_LOCAL, bandwidth=span)
    except ValueError as exc:
        raise InputError(rig.path, "curve", f"cannot smooth the measured points: {exc}; a "
                                            "fitted table is imported as it is with --exact"
                         ) from None
    return {"slip_speed_unit": SPEED_UNIT, "mu_unit": MU_UNIT,
            "slip_speed_m_s": list(rig.speed_m_s), "mu": list(rig.mu),
            "smoothing": METHOD_LOCAL, "span": float(span), "sigma_mu": smoothed.sigma_mu,
            "sigma_source": smoothed.sigma_source}
