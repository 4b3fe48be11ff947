"""Schema-2 mu(v, T, p) materials: the [surface] table, its round trip, the CSV import on a
grid, and that every schema-1 material still loads as the same mu(v) law.
(Malformed surface files and CSVs are in tests/integration/bad_input_cases.py.)"""

from __future__ import annotations

import tomllib

import numpy as np
import pytest

from clutch_judder.errors import InputError
from clutch_judder.materials.database import load_database
from clutch_judder.materials.kinds import KIND_SURFACE
from clutch_judder.materials.supplier_csv import import_csv
from clutch_judder.materials.toml_file import (load_material, material_from_mapping,
                                               material_to_toml, write_material)
from clutch_judder.model.friction import FrictionCurve
from clutch_judder.model.friction_surface import INTERPOLATION, FrictionSurface
from tests.paths import MATERIALS

SHIPPED = MATERIALS / "organic-vtp.toml"


def _doc(**surface) -> dict:
    base = {"schema": 2, "id": "s", "name": "n", "supplier": "", "grade": "", "revision": "1",
            "source": "test", "test_conditions": ""}
    table = {"slip_speed_unit": "m/s", "mu_unit": "1", "interpolation": INTERPOLATION,
             "slip_speed_m_s": [0.0, 2.0, 10.0]}
    return base | {"surface": table | surface}


def test_the_shipped_surface_loads_as_a_mu_v_t_p_law():
    material = load_material(SHIPPED)
    law = material.law()
    assert material.kind == KIND_SURFACE and isinstance(law, FrictionSurface)
    assert law.shape == (7, 4, 8) and law.valid_range.temperature_c == (20.0, 350.0)
    assert material.curve().mu == law.node_mu(0, 0) == material.mu
    # the data's story: flat to 200 C, then mu falls sharply; the low-slip gradient deepens
    mu0 = [law.mu_at(0.0, t, 0.1) for t in (20.0, 200.0, 300.0, 350.0)]
    assert mu0[1] == pytest.approx(mu0[0], abs=0.02) and mu0[2] < 0.8 * mu0[0] and mu0[3] < mu0[2]
    assert law.dmu_dv_at(0.2, 300.0, 0.1) < 3 * law.dmu_dv_at(0.2, 20.0, 0.1) < 0.0
    assert "synthetic" in material.source and "synthetic" in material.notes.lower()


def test_a_surface_round_trips_through_its_toml_exactly(tmp_path):
    material = load_material(SHIPPED)
    path = write_material(material, tmp_path / "organic-vtp.toml")
    again = load_material(path)
    assert again.surface == material.surface and again.sha256 == material.sha256
    assert material_to_toml(again) == SHIPPED.read_text(encoding="utf-8")


@pytest.mark.parametrize("axis, unit_key, unit, values", [
    ("temperature_c", "temperature_unit", "degC", [20.0, 300.0]),
    ("pressure_mpa", "pressure_unit", "MPa", [0.1, 1.0]),
])
def test_one_condition_axis_may_be_left_out(axis, unit_key, unit, values):
    mu = [[0.42, 0.40, 0.39], [0.33, 0.31, 0.30]]
    material = material_from_mapping(_doc(**{axis: values, unit_key: unit, "mu": mu}), "t")
    law = material.law()
    assert getattr(law, axis) == tuple(values) and law.shape[2] == 3
    at = {"temperature_c": (160.0, 5.0), "pressure_mpa": (999.0, 0.55)}[axis]
    assert law.mu_at(2.0, *at) == pytest.approx((0.40 + 0.31) / 2)   # linear between nodes
    other = "pressure_mpa" if axis == "temperature_c" else "temperature_c"
    assert getattr(law.valid_range, other) is None


def test_schema_2_without_a_surface_or_measured_table_is_still_refused():
    doc = _doc(temperature_c=[20.0, 300.0], temperature_unit="degC",
               mu=[[0.4, 0.4, 0.4], [0.3, 0.3, 0.3]])
    doc["curve"] = doc.pop("surface")
    with pytest.raises(InputError, match="without kind"):
        material_from_mapping(doc, "t")


def test_every_schema_1_material_is_still_the_same_mu_v_curve():
    for material in load_database(MATERIALS).values():
        if material.surface is None:
            law = material.law()
            assert isinstance(law, FrictionCurve)
            assert law == FrictionCurve(material.speed_m_s, material.mu, material.mu_static)


def test_scaling_mu_scales_the_surface_too():
    material = load_material(SHIPPED)
    scaled = material.scaled_mu(0.9).law()
    assert np.allclose(np.asarray(scaled.mu), 0.9 * np.asarray(material.law().mu), rtol=1e-15)


def test_a_csv_on_a_grid_imports_as_the_table_of_its_points(tmp_path):
    rows = ["# rig 7, bedded", "slip speed [m/s];temperature [C];pressure [kPa];mu"]
    expected = {}
    for t in (20, 150, 300):
        for p_kpa in (100, 500):
            for v in (0.0, 2.5, 10.0):
                mu = round(0.45 - 0.0004 * t - 0.003 * v - 0.00002 * p_kpa, 5)
                expected[(t, p_kpa / 1000.0, v)] = mu
                rows.append(f"{v:g};{t};{p_kpa};{mu:.5f}".replace(".", ","))
    path = tmp_path / "rig.csv"
    path.write_text("\n".join(rows[:2] + rows[2:][::-1]) + "\n")   # any row order
    material = import_csv(path, "rig-7", "Rig 7", temperature_column="temperature",
                          pressure_column=2)
    law = material.law()
    assert law.temperature_c == (20.0, 150.0, 300.0) and law.pressure_mpa == (0.1, 0.5)
    for (t, p, v), mu in expected.items():
        assert law.mu_at(v, t, p) == pytest.approx(mu, abs=1e-12)
    text = material_to_toml(material)
    assert tomllib.loads(text)["surface"]["pressure_unit"] == "MPa" and "rig 7" in text


def test_scattered_points_are_refused_with_the_grid_point_they_miss(tmp_path):
    path = tmp_path / "scatter.csv"
    path.write_text("v,T (C),mu\n0,20,0.45\n3,20,0.43\n0,250,0.40\n4,250,0.38\n")
    with pytest.raises(InputError, match="no point at temperature 20 C, slip speed 4 m/s"):
        import_csv(path, "x", "x", temperature_column="T")


def test_rig_scatter_around_a_set_temperature_is_binned_to_its_nominal_level(tmp_path):
    """+-1 degC of a rig's control around 20 and 150 degC (was refused as 'repeats the grid
    point' / 'not on a grid'); the level is the mean of its points; 10 degC apart stays two."""
    from clutch_judder.inputs.rigcsv import LEVEL_TOLERANCE, nominal_levels

    rows = ["slip speed [m/s],temperature [C],mu"]
    scatter = {20: (19.2, 20.9, 20.1), 150: (149.1, 151.0, 150.2)}
    for t, measured in scatter.items():
        for v, t_meas in zip((0.0, 2.5, 10.0), measured):
            rows.append(f"{v:g},{t_meas},{0.45 - 0.0004 * t - 0.003 * v:.5f}")
    path = tmp_path / "scatter.csv"
    path.write_text("\n".join(rows) + "\n")
    law = import_csv(path, "rig-8", "Rig 8", temperature_column="temperature").law()
    assert law.temperature_c == pytest.approx((sum(scatter[20]) / 3, sum(scatter[150]) / 3))
    assert LEVEL_TOLERANCE["temperature"] == ("abs", 3.0)
    assert nominal_levels((20.0, 30.0, 20.0), "temperature") == (20.0, 30.0, 20.0)
    assert nominal_levels((1.0, 1.04, 1.2), "pressure") == pytest.approx((1.02, 1.02, 1.2))
