"""Gear-set records and TOML parsing: bundled set, unknown keys, validated values."""

from __future__ import annotations

import copy
import dataclasses
import math
import tomllib
from pathlib import Path

import pytest
from numpy.testing import assert_allclose

from gearwhine.errors import GearwhineInputError
from gearwhine.simulate.gearset import (
    GearSet,
    bundled_gearset_names,
    bundled_gearset_path,
    gearset_from_dict,
    load_gearset,
)

DATA = Path(__file__).resolve().parents[2] / "gearwhine" / "simulate" / "data"


def _seed_dict() -> dict:
    with open(DATA / "neufond2019.toml", "rb") as fh:
        return tomllib.load(fh)


def test_bundled_set_has_table1_values():
    gs = load_gearset(bundled_gearset_path("neufond2019"))
    assert isinstance(gs, GearSet)
    assert (gs.sun.teeth, gs.planet.teeth, gs.ring.teeth) == (27, 40, 108)
    # Table 1 values, exact up to the mm -> m / deg -> rad conversion
    assert_allclose(gs.module_m, 1.5e-3, rtol=1e-15)
    assert_allclose(gs.center_distance_m, 50.8e-3, rtol=1e-15)
    assert_allclose(math.degrees(gs.pressure_angle_rad), 20.0, rtol=1e-14)
    assert gs.helix_angle_rad == 0.0
    assert (gs.addendum_coefficient, gs.dedendum_coefficient) == (1.0, 1.25)
    assert gs.n_planets == 3 and gs.n_meshes == 6 and gs.equally_spaced
    assert gs.output_torque_nm == 100.0
    assert gs.errors.is_perfect
    assert "neufond2019" in bundled_gearset_names()


def test_bundled_toml_marks_every_assumption():
    text = (DATA / "neufond2019.toml").read_text()
    for key in ("face_width_mm", "young_modulus_gpa", "poisson_ratio", "density_kg_m3",
                "bore_diameter_mm", "rim_outer_diameter_mm", "planet_angles_deg"):
        lines = [ln for ln in text.splitlines() if ln.strip().startswith(key)]
        assert lines, key
        assert all("ASSUMED" in ln for ln in lines), key


def test_load_by_bundled_name():
    assert load_gearset("neufond2019").name == "neufond2019"


def test_frozen():
    gs = load_gearset("neufond2019")
    with pytest.raises(dataclasses.FrozenInstanceError):
        gs.face_width_m = 1.0  # type: ignore[misc]


@pytest.mark.parametrize(
    ("table", "key"),
    [("gearset", "modul_mm"), ("sun", "teeth_count"), ("model", "n_slice"), ("errors", "foo_um")],
)
def test_unknown_key_is_named(table, key):
    d = _seed_dict()
    d[table][key] = 1
    with pytest.raises(GearwhineInputError, match=f"\\[{table}\\] unknown key '{key}'"):
        gearset_from_dict(d, source="x.toml")


def test_unknown_table_is_named():
    d = _seed_dict()
    d["gaerset"] = {}
    with pytest.raises(GearwhineInputError, match="unknown table 'gaerset'"):
        gearset_from_dict(d)


@pytest.mark.parametrize(
    ("path", "value", "needle"),
    [
        (("gearset", "module_mm"), -1.5, "module_mm"),
        (("gearset", "face_width_mm"), 0.0, "face_width_mm"),
        (("gearset", "n_planets"), 1, "n_planets"),
        (("gearset", "pressure_angle_deg"), 50.0, "pressure_angle_deg"),
        (("gearset", "module_mm"), "1.5", "module_mm"),
        (("sun", "teeth"), 27.5, "teeth"),
        (("materials", "steel", "poisson_ratio"), 0.7, "poisson_ratio"),
        (("operating", "output_torque_nm"), -5.0, "output_torque_nm"),
        (("model", "n_positions"), 4, "n_positions"),
        (("errors", "planet_position_error_um"), [0.0, 1.0], "planet_position_error_um"),
        (("gearset", "planet_angles_deg"), [0.0, 120.0], "planet_angles_deg"),
        (("sun", "material"), "brass", "material"),
    ],
)
def test_bad_values_are_named(path, value, needle):
    d = copy.deepcopy(_seed_dict())
    node = d
    for p in path[:-1]:
        node = node[p]
    node[path[-1]] = value
    with pytest.raises(GearwhineInputError, match=needle):
        gearset_from_dict(d, source="bad.toml")


def test_missing_required_key():
    d = _seed_dict()
    del d["gearset"]["center_distance_mm"]
    with pytest.raises(GearwhineInputError, match="center_distance_mm"):
        gearset_from_dict(d)


def test_invalid_toml_names_file(tmp_path):
    p = tmp_path / "broken.toml"
    p.write_text("[gearset\nname = 1\n")
    with pytest.raises(GearwhineInputError, match="broken.toml"):
        load_gearset(p)


def test_passthrough_tables_are_read_only():
    d = _seed_dict()
    d["housing"] = {"thickness_mm": 8.0}
    gs = gearset_from_dict(d)
    assert gs.extra["housing"]["thickness_mm"] == 8.0
    with pytest.raises(TypeError):
        gs.extra["housing"]["thickness_mm"] = 1.0  # type: ignore[index]


def test_errors_units_converted():
    d = _seed_dict()
    d["errors"]["planet_position_error_um"] = [0.0, 10.0, 0.0]
    gs = gearset_from_dict(d)
    assert_allclose(gs.errors.planet_position_error_m, [0.0, 10e-6, 0.0], rtol=1e-15)
    assert not gs.errors.is_perfect
