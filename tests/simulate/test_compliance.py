"""Tooth, foundation, Hertz and slice-coupling compliances (compliance.py)."""

from __future__ import annotations

import copy
import math
import tomllib

import numpy as np
from numpy.testing import assert_allclose

from gearwhine.simulate.compliance import (
    hertz_compliance_weber,
    mesh_compliance,
    pasternak_compliance,
)
from gearwhine.simulate.gearset import Material, bundled_gearset_path, gearset_from_dict
from gearwhine.simulate.geometry import compute_geometry

STEEL = Material(name="steel", young_modulus_pa=210e9, poisson_ratio=0.3, density_kg_m3=7850.0)


def _seed_dict():
    with open(bundled_gearset_path("neufond2019"), "rb") as fh:
        return tomllib.load(fh)


def _tables(d):
    gs = gearset_from_dict(d)
    geo = compute_geometry(gs)
    return gs, geo, [mesh_compliance(gs, geo, k) for k in ("sun_planet", "planet_ring")]


def test_pasternak_uniform_load_is_uncoupled_and_point_load_spreads():
    n, dz, lam, c = 40, 0.5e-3, 1.5e-3, 3e-11
    cm = pasternak_compliance(np.full(n, c), dz, lam)
    assert_allclose(cm, cm.T, rtol=1e-12, atol=0)          # symmetric (rounding)
    assert np.all(np.linalg.eigvalsh(cm) > 0)              # positive definite
    w = 1e4                                                # N/m, uniform
    assert_allclose(cm @ np.full(n, w * dz), c * w, rtol=1e-10)  # no coupling effect
    # a point load in the middle decays like exp(-|z| / lambda) (infinite-foundation limit)
    col = cm[:, n // 2]
    z = (np.arange(n) - n // 2) * dz
    ratio = col[n // 2 + 6] / col[n // 2]
    # discrete decay per slice: 1 + q/2 - sqrt(q + q^2/4) with q = (dz / lambda)^2
    q = (dz / lam) ** 2
    r1 = 1 + q / 2 - math.sqrt(q + q * q / 4)
    assert_allclose(ratio, r1**6, rtol=1e-3)  # boundary reflection at 14 slices ~ 1e-4
    assert abs(z[n // 2 + 6]) == 6 * dz
    # the face ends are more compliant than mid-face for a point load
    assert cm[0, 0] > cm[n // 2, n // 2]


def test_weber_hertz_is_log_nonlinear():
    w = np.array([1e4, 1e5])
    ch = hertz_compliance_weber(w, 5e-3, (1.2e-3, 1.2e-3), (STEEL, STEEL))
    assert ch[1] < ch[0]  # secant compliance falls with load (contact widens)
    # d(delta)/dw = c_H(w) - sum 2(1 - nu^2)/(pi E) / 2 (derivative of w ln(1/sqrt(w)))
    dw = 1.0
    d = (hertz_compliance_weber(w + dw, 5e-3, (1.2e-3,) * 2, (STEEL,) * 2) * (w + dw)
         - hertz_compliance_weber(w - dw, 5e-3, (1.2e-3,) * 2, (STEEL,) * 2) * (w - dw)) / 2
    expect = ch - 2 * (1 - 0.3**2) / (math.pi * 210e9)
    assert_allclose(d, expect, rtol=1e-6)  # central difference, step 1 N/m


def test_compliances_scale_invariant_with_module():
    # Per unit face width, bending/shear/axial/foundation compliances are dimensionless / E:
    # doubling every length leaves them unchanged (a units and integration check).
    d1 = _seed_dict()
    d2 = copy.deepcopy(d1)
    for key in ("module_mm", "center_distance_mm", "face_width_mm"):
        d2["gearset"][key] *= 2
    d2["sun"]["bore_diameter_mm"] *= 2
    d2["planet"]["bore_diameter_mm"] *= 2
    d2["ring"]["rim_outer_diameter_mm"] *= 2
    _, _, t1 = _tables(d1)
    _, _, t2 = _tables(d2)
    for a, b in zip(t1, t2, strict=True):
        for name in ("bending_m2_per_n", "shear_m2_per_n", "axial_m2_per_n",
                     "foundation_m2_per_n"):
            assert_allclose(getattr(b, name), getattr(a, name), rtol=1e-10)  # rounding
        assert_allclose(b.roll_m, 2 * a.roll_m, rtol=1e-12)


def test_compliance_inverse_in_young_modulus():
    d1 = _seed_dict()
    d2 = copy.deepcopy(d1)
    d2["materials"]["steel"]["young_modulus_gpa"] = 420.0
    _, _, t1 = _tables(d1)
    _, _, t2 = _tables(d2)
    for a, b in zip(t1, t2, strict=True):
        assert_allclose(b.tooth_table_m2_per_n, a.tooth_table_m2_per_n / 2, rtol=1e-12)


def test_bending_grows_towards_the_tip_and_ring_teeth_are_stiffer():
    _, geo, (sp, pr) = _tables(_seed_dict())
    # sun-planet: gear 0 = sun, whose tip is at small planet roll (rho decreasing to the sun tip)
    assert np.all(np.diff(sp.bending_m2_per_n[0]) < 0)
    assert np.all(np.diff(sp.bending_m2_per_n[1]) > 0)   # planet tip at large rho
    # planet-ring: the ring tip is at small rho. Close to the ring's root the moment of the
    # radial load component cancels the bending moment, so the decrease stops there.
    n80 = int(0.8 * pr.roll_m.size)
    assert np.all(np.diff(pr.bending_m2_per_n[1][:n80]) < 0)
    # the ring tooth (widening towards its root) is stiffer than the planet tooth at the
    # same height above the root: compare each at its own mid-path load point
    mid = sp.roll_m.size // 2
    assert pr.tooth_table_m2_per_n[1, mid] < sp.tooth_table_m2_per_n[1, mid]


def test_single_pair_stiffness_in_iso_6336_range():
    gs, geo, (sp, _) = _tables(_seed_dict())
    xs, xp = geo.sun.profile_shift, geo.planet.profile_shift
    # ISO 6336-1 method B, solid spur gears: q' (mm um / N)
    z1, z2 = 27, 40
    qp = (0.04723 + 0.15551 / z1 + 0.25791 / z2 - 0.00635 * xs - 0.11654 * xs / z1
          - 0.00193 * xp - 0.24188 * xp / z2 + 0.00529 * xs**2 + 0.00182 * xp**2)
    c_th = 1 / qp
    c_b = (1 + 0.5 * (1.2 - 1.25)) * (1 - 0.02 * (20 - 20))
    c_iso = c_th * 0.8 * 1.0 * c_b   # C_M = 0.8, C_R = 1 (solid), C_B
    assert_allclose(c_iso, 13.9, atol=0.15)  # "c' ~ 14 N/(mm um)" of ISO for these teeth
    for load_mm in (100.0, 23.0):  # N/mm: ISO's reference load and the seed set at 100 N m
        w = load_mm * 1e3
        c_model = 1 / sp.single_pair_compliance_m2_per_n(sp.roll_m, w).min() * 1e-9  # N/mm/um
        # ISO's low-load correction (F_t/b < 100 N/mm): c' (F_t / b / 100)^0.25
        c_ref = c_iso * min(1.0, load_mm / 100) ** 0.25
        # the potential-energy + Sainsot + Weber model is a theoretical stiffness; ISO's
        # method B fits measurements with a stated scatter of some +/-20 %: accept 0.75..1.25
        assert 0.75 * c_ref < c_model < 1.25 * c_ref, (load_mm, c_model, c_ref)
