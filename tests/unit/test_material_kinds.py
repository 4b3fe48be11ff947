"""Friction laws registered by material kind (materials/kinds.py): the loader, the writer and
``Material.law()`` know a kind only through its registration, so a toy kind registered here
loads, writes and runs without any other change; an unknown kind names the registered ones;
a law of a shape the solvers cannot integrate is refused, not read as a curve."""

from __future__ import annotations

import pytest

from clutch_judder.errors import InputError
from clutch_judder.inputs.fields import Spec
from clutch_judder.materials.kinds import (KINDS, register_material_kind,
                                           unregister_material_kind)
from clutch_judder.materials.toml_file import load_material, material_to_toml
from clutch_judder.model.driveline import build_model
from clutch_judder.model.friction import FrictionCurve
from clutch_judder.model.friction_surface import SurfaceTable
from clutch_judder.model.vehicle import load_vehicle

LINEAR_SPECS = (Spec("mu0", "number"), Spec("slope_s_m", "number"),
                Spec("v_max_m_s", "number"))
HEAD = """schema = 2
kind = "{kind}"
id = "toy"
name = "toy law"
supplier = "tests"
grade = ""
revision = "1"
source = "test_material_kinds.py"
test_conditions = ""
"""
LINEAR = HEAD + "\n[linear]\nmu0 = 0.40\nslope_s_m = -0.004\nv_max_m_s = 20.0\n"


def parse_linear(doc, table, mu_static):
    """[linear] mu = mu0 + slope v over [0, v_max] -> the mu(v) table of two points."""
    linear = doc.keys(table["linear"], ("linear",), LINEAR_SPECS)
    values = {spec.name: doc.value(linear, ("linear",), spec) for spec in LINEAR_SPECS}
    curve = FrictionCurve.linear(values["mu0"], values["slope_s_m"], values["v_max_m_s"])
    return {"speed_m_s": tuple(map(float, curve.speed_m_s)),
            "mu": tuple(map(float, curve.mu))}


def write_linear(material) -> dict:
    (v0, v1), (mu0, mu1) = material.speed_m_s, material.mu
    return {"mu0": mu0, "slope_s_m": (mu1 - mu0) / (v1 - v0), "v_max_m_s": v1}


@pytest.fixture
def linear_kind():
    kind = register_material_kind("linear", "linear", parse_linear, lambda m: m.curve(),
                                  write=write_linear)
    try:
        yield kind
    finally:
        unregister_material_kind("linear")


def _write(tmp_path, text):
    path = tmp_path / "toy.toml"
    path.write_text(text, encoding="utf-8")
    return path


def test_the_shipped_kinds_are_registered_with_their_tables_and_schemas():
    assert {name: (k.table, k.schema) for name, k in KINDS.items()} == {
        "exact": ("curve", 1), "measured": ("measured", 2), "surface": ("surface", 2)}


def test_a_registered_kind_loads_writes_and_builds_its_law(tmp_path, linear_kind):
    material = load_material(_write(tmp_path, LINEAR.format(kind="linear")))
    assert material.kind == "linear" and material.speed_m_s == (0.0, 20.0)
    law = material.law()
    assert isinstance(law, FrictionCurve)
    assert law.mu_at(10.0) == pytest.approx(0.40 - 0.004 * 10.0, abs=1e-12)
    again = load_material(_write(tmp_path, material_to_toml(material)))
    assert (again.kind, again.speed_m_s, again.mu) == ("linear", material.speed_m_s,
                                                      material.mu)
    assert build_model(load_vehicle("reference"), law).mu.value(10.0, 20.0, 0.5) == \
        pytest.approx(0.36, abs=1e-12)


def test_an_unknown_kind_lists_the_registered_ones(tmp_path, linear_kind):
    with pytest.raises(InputError) as error:
        load_material(_write(tmp_path, LINEAR.format(kind="sticky")))
    assert error.value.field == "kind"
    assert '"exact", "measured", "surface" or "linear", got \'sticky\'' in error.value.reason


def test_an_unregistered_kind_is_refused_and_its_table_unknown(tmp_path):
    with pytest.raises(InputError) as error:
        load_material(_write(tmp_path, LINEAR.format(kind="linear")))
    assert error.value.field in ("linear", "kind")
    with pytest.raises(InputError, match='must be "exact", "measured" or "surface"'):
        load_material(_write(tmp_path, HEAD.format(kind="linear") + "\n[curve]\n"))


def test_a_kind_or_table_registered_twice_is_refused(linear_kind):
    with pytest.raises(ValueError, match="already registered"):
        register_material_kind("linear", "other", parse_linear, lambda m: m.curve(),
                               write=write_linear)
    with pytest.raises(ValueError, match=r"\[curve\] is already read"):
        register_material_kind("other", "curve", parse_linear, lambda m: m.curve(),
                               write=write_linear)


def test_a_law_the_solvers_cannot_integrate_is_refused_not_read_as_a_curve():
    class Analytic:            # the friction-law interface, but no table
        speed_m_s, mu = (0.0, 1.0), (0.4, 0.4)

        def mu_at(self, v_m_s, temperature_c=None, pressure_mpa=None):
            return 0.4

    with pytest.raises(TypeError, match="FrictionCurve or a FrictionSurface"):
        SurfaceTable.of(Analytic())
    with pytest.raises(TypeError, match="got 'Analytic'"):
        build_model(load_vehicle("reference"), Analytic())
