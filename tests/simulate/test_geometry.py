"""Involute geometry against hand calculations with ISO 21771 formulas; kinematics."""

from __future__ import annotations

import copy
import math
import tomllib
from pathlib import Path

import numpy as np
import pytest
from numpy.testing import assert_allclose

from gearwhine.errors import GearwhineInputError
from gearwhine.simulate.gearset import gearset_from_dict, load_gearset
from gearwhine.simulate.geometry import (
    compute_geometry,
    inverse_involute,
    involute,
    kinematics,
    mesh_frequency_hz,
    profile_shifts,
)

DATA = Path(__file__).resolve().parents[2] / "gearwhine" / "simulate" / "data"


def _std_set(ring_tip_mm=196.2, **gearset):
    """Zs=20, Zp=40, Zr=100, m=2: both meshes standard at a = 60 mm (x = 0 everywhere).

    The ring's tip diameter is opened to 196.2 mm (standard 196): with the full addendum its
    tip would reach 0.04 mm below the planet's generated form circle (interference).
    """
    g = {"name": "std", "module_mm": 2.0, "pressure_angle_deg": 20.0,
         "center_distance_mm": 60.0, "face_width_mm": 20.0, "n_planets": 3}
    g.update(gearset)
    return gearset_from_dict({"gearset": g, "sun": {"teeth": 20}, "planet": {"teeth": 40},
                              "ring": {"teeth": 100, "tip_diameter_mm": ring_tip_mm}})


def test_involute_inverse_roundtrip():
    a = np.linspace(0.05, 1.2, 50)
    back = np.array([inverse_involute(float(involute(x))) for x in a])
    assert_allclose(back, a, rtol=1e-13)  # Newton to machine precision


def test_textbook_standard_contact_ratios():
    geo = compute_geometry(_std_set())
    # hand calculation, m = 2, alpha = 20 deg, x = 0, h_a* = 1:
    ca = math.cos(math.radians(20))
    sa = math.sin(math.radians(20))
    rb1, rb2, rb3 = 20 * ca, 40 * ca, 100 * ca
    pb = math.pi * 2 * ca
    eps_ext = (math.sqrt(22**2 - rb1**2) + math.sqrt(42**2 - rb2**2) - 60 * sa) / pb
    eps_int = (math.sqrt(42**2 - rb2**2) - math.sqrt(98.1**2 - rb3**2) + 60 * sa) / pb
    assert_allclose(eps_ext, 1.635, atol=5e-4)  # the textbook value for 20/40 teeth, m = 2
    assert_allclose(geo.sun_planet.contact_ratio, eps_ext, rtol=1e-12)
    assert_allclose(geo.planet_ring.contact_ratio, eps_int, rtol=1e-12)
    assert geo.planet_ring.contact_ratio > geo.sun_planet.contact_ratio  # internal mesh longer
    assert_allclose(profile_shifts(_std_set()), (0.0, 0.0, 0.0), atol=1e-12)
    assert_allclose(geo.base_pitch_m, pb * 1e-3, rtol=1e-14)


def test_seed_set_operating_pressure_angles_and_shifts_by_hand():
    gs = load_gearset("neufond2019")
    geo = compute_geometry(gs)
    a = 50.8
    alpha = math.radians(20.0)
    # ISO 21771: cos a_w = a0 cos a / a, a0 = m (z1 + z2) / 2 (internal: z2 = -Zr)
    aw_sp = math.acos(1.5 * 67 / 2 * math.cos(alpha) / a)
    aw_pr = math.acos(1.5 * 68 / 2 * math.cos(alpha) / a)
    assert_allclose(geo.operating_pressure_angles_rad, (aw_sp, aw_pr), rtol=1e-14)
    assert_allclose(math.degrees(aw_sp), 21.6401, atol=1e-4)
    assert_allclose(math.degrees(aw_pr), 19.3707, atol=1e-4)
    xs, xp, xr = profile_shifts(gs)
    # "equal" split: x_s = x_p
    assert_allclose(xs, xp, rtol=1e-15)

    # round trip: from the shifts back to the centre distance through inv a_w (bisection)
    def center(z1, z2, xsum):
        target = involute(alpha) + 2 * math.tan(alpha) * xsum / (z1 + z2)
        lo, hi = 0.01, 1.2
        for _ in range(200):
            mid = 0.5 * (lo + hi)
            lo, hi = (mid, hi) if involute(mid) < target else (lo, mid)
        return abs((z1 + z2) * 1.5 / 2 * math.cos(alpha) / math.cos(0.5 * (lo + hi)))

    assert_allclose(center(27, 40, xs + xp), a, rtol=1e-12)   # bisection to machine precision
    assert_allclose(center(40, -108, xp + xr), a, rtol=1e-12)
    # tip and root diameters d +/- 2 m (h* +/- x)
    assert_allclose(2 * geo.sun.tip_radius_m * 1e3, 27 * 1.5 + 2 * 1.5 * (1 + xs), rtol=1e-14)
    assert_allclose(2 * geo.planet.root_radius_m * 1e3, 40 * 1.5 - 2 * 1.5 * (1.25 - xp),
                    rtol=1e-14)
    assert_allclose(2 * geo.ring.tip_radius_m * 1e3, 108 * 1.5 - 2 * 1.5 * (1 + xr), rtol=1e-14)
    assert_allclose(2 * geo.ring.root_radius_m * 1e3, 108 * 1.5 + 2 * 1.5 * (1.25 - xr),
                    rtol=1e-14)
    assert_allclose(geo.base_radii_m, np.array([27, 40, 108]) * 0.75e-3 * math.cos(alpha),
                    rtol=1e-14)
    # both meshes clear: positive tip clearance everywhere
    assert min(geo.sun_planet.tip_clearance_m + geo.planet_ring.tip_clearance_m) > 0


def test_planet_zero_split_and_explicit_shift():
    d = {"gearset": {"name": "t", "module_mm": 1.5, "pressure_angle_deg": 20.0,
                     "center_distance_mm": 50.8, "face_width_mm": 15.0, "n_planets": 3,
                     "profile_shift_split": "planet-zero"},
         "sun": {"teeth": 27}, "planet": {"teeth": 40}, "ring": {"teeth": 108}}
    xs0, xp0, xr0 = profile_shifts(gearset_from_dict(d))
    assert xp0 == 0.0
    d2 = copy.deepcopy(d)
    d2["planet"]["profile_shift"] = 0.1
    xs, xp, xr = profile_shifts(gearset_from_dict(d2))
    # the sums are fixed by the centre distance whatever the split
    assert_allclose((xs + xp, xp + xr), (xs0 + xp0, xp0 + xr0), rtol=1e-12)
    d3 = copy.deepcopy(d2)
    d3["sun"]["profile_shift"] = 0.5  # contradicts a = 50.8 with x_p = 0.1
    with pytest.raises(GearwhineInputError, match=r"\[sun\] profile_shift"):
        profile_shifts(gearset_from_dict(d3))


def test_tip_clearance_violation_is_named():
    with open(DATA / "neufond2019.toml", "rb") as fh:
        d = tomllib.load(fh)
    d["sun"]["tip_diameter_mm"] = 45.5
    with pytest.raises(GearwhineInputError, match="tip clearance|interference"):
        compute_geometry(gearset_from_dict(d))


def test_helical_transverse_quantities():
    c15 = math.cos(math.radians(15.0))
    geo = compute_geometry(_std_set(ring_tip_mm=200 / c15 - 3.8, helix_angle_deg=15.0,
                                    center_distance_mm=60.0 / c15))
    at = math.atan(math.tan(math.radians(20)) / math.cos(math.radians(15)))
    assert_allclose(geo.transverse_pressure_angle_rad, at, rtol=1e-14)
    # eps_beta = b sin(beta) / (pi m_n)
    assert_allclose(geo.sun_planet.overlap_ratio, 20 * math.sin(math.radians(15)) / (2 * math.pi),
                    rtol=1e-14)


def test_kinematics_seed_set():
    gs = load_gearset("neufond2019")
    k = kinematics(gs, 3000.0)
    # DESIGN.md cheat sheet: 50 Hz sun, 10 Hz carrier, 1080 Hz mesh, 30 Hz planet pass
    assert_allclose([k.sun_frequency_hz, k.carrier_frequency_hz, k.mesh_frequency_hz,
                     k.planet_pass_frequency_hz], [50.0, 10.0, 1080.0, 30.0], rtol=1e-14)
    assert_allclose(k.ratio, 0.2, rtol=1e-15)
    # mesh frequency seen from the sun and the ring in the carrier frame
    assert_allclose(k.mesh_frequency_hz, 27 * (50 - 10), rtol=1e-14)
    assert_allclose(-k.planet_spin_relative_hz * 40, k.mesh_frequency_hz, rtol=1e-14)
    assert_allclose(k.mesh_order_sun, 21.6, rtol=1e-14)
    f = mesh_frequency_hz(gs, np.array([0.0, 1500.0, 3000.0]))
    assert_allclose(f, [0.0, 540.0, 1080.0], rtol=1e-14)
    with pytest.raises(GearwhineInputError):
        kinematics(gs, -1.0)
