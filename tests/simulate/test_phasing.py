"""Mesh phasing (eq. 1-8, Parker & Lin 2004): planet phases, sun-to-ring phase, classes."""

from __future__ import annotations

import math

import numpy as np
import pytest
from numpy.testing import assert_allclose
from scipy.optimize import brentq

from gearwhine.errors import GearwhineInputError
from gearwhine.simulate.gearset import bundled_gearset_path, gearset_from_dict, load_gearset
from gearwhine.simulate.geometry import compute_geometry, half_thickness_angle
from gearwhine.simulate.phasing import mesh_phases, phasing_class


def _set(zs, zp, zr, n, a_mm, angles=None):
    d = {
        "gearset": {"name": "t", "module_mm": 1.5, "pressure_angle_deg": 20.0,
                    "center_distance_mm": a_mm, "face_width_mm": 15.0, "n_planets": n},
        "sun": {"teeth": zs}, "planet": {"teeth": zp}, "ring": {"teeth": zr},
    }
    if angles is not None:
        d["gearset"]["planet_angles_deg"] = angles
    return gearset_from_dict(d)


def test_seed_set_is_in_phase():
    ph = mesh_phases(load_gearset(bundled_gearset_path("neufond2019")))
    # Zs/N = 9 and Zr/N = 36 are integers: all planets mesh in phase (Parker & Lin 2004)
    assert ph.phasing == "in-phase"
    assert_allclose(ph.sun, 0.0, atol=1e-12)  # exact fractions of integers
    assert_allclose(ph.ring, 0.0, atol=1e-12)


def test_sequential_phasing_equally_spaced():
    gs = _set(28, 40, 107, 3, 50.8)
    ph = mesh_phases(gs)
    # frac(Zs k / N) = frac(28 k / 3) = 0, 1/3, 2/3
    assert_allclose(ph.sun, [0.0, 1 / 3, 2 / 3], atol=1e-12)  # rounding only
    assert_allclose(ph.ring, ph.sun, atol=1e-12)  # assembly: gamma_r = gamma_s
    assert ph.phasing == "sequential"
    # eq. 2: h_n = r_bs * (psi_n mod 2 pi / Zs) = gamma_n * base pitch
    geo = compute_geometry(gs)
    assert_allclose(ph.sun_mesh_shift_m, ph.sun * geo.base_pitch_m, rtol=1e-12, atol=1e-15)


def test_counter_phase_four_planets():
    gs = _set(26, 39, 106, 4, 49.6)
    ph = mesh_phases(gs)
    assert_allclose(ph.sun, [0.0, 0.5, 0.0, 0.5], atol=1e-12)  # frac(26 k / 4)
    assert ph.phasing == "counter-phase"


def test_unequally_spaced_planets():
    # (Zs + Zr) psi / 360 integer: psi = 360 k / 135 with k = 44, 91
    angles = [0.0, 360 * 44 / 135, 360 * 91 / 135]
    ph = mesh_phases(_set(27, 40, 108, 3, 50.8, angles))
    assert_allclose(ph.sun, [0.0, 0.8, 0.2], atol=1e-9)  # frac(27*44/135), frac(27*91/135)
    assert_allclose(ph.ring, ph.sun, atol=1e-9)
    assert ph.phasing == "sequential"


def test_non_assemblable_angles_rejected():
    with pytest.raises(GearwhineInputError, match="planet_angles_deg"):
        _set(27, 40, 108, 3, 50.8, [0.0, 121.0, 240.0])


def test_phasing_class_rules():
    assert phasing_class(np.array([0.0, 0.0])) == "in-phase"
    assert phasing_class(np.array([0.0, 0.5])) == "counter-phase"
    assert phasing_class(np.array([0.0, 0.25, 0.5, 0.75])) == "sequential"


def _contact_abscissae(geo, which: str, theta: float) -> np.ndarray:
    """Brute force: abscissae l >= 0 (from the planet base tangent point) where a planet flank
    crosses the line of action with its normal along the line, planet turned by theta."""
    p = geo.planet
    at = geo.transverse_pressure_angle_rad
    rb = p.base_radius_m
    a_s, a_r = geo.operating_pressure_angles_rad
    if which == "sun":
        t = rb * np.array([-math.cos(a_s), math.sin(a_s)])
        u = -np.array([math.sin(a_s), math.cos(a_s)])          # from T_s towards the contact
    else:
        t = rb * np.array([math.cos(a_r), math.sin(a_r)])
        u = np.array([math.sin(a_r), -math.cos(a_r)])
    pitch = 2 * math.pi / p.teeth
    out = []
    for k in range(p.teeth):
        c = theta + k * pitch  # tooth centre line angle
        t_ang = math.atan2(t[1], t[0])
        if abs((c - t_ang + math.pi) % (2 * math.pi) - math.pi) > 0.7:
            continue  # only teeth near the line can touch it (contact within ~0.5 rad)
        for side in (+1, -1):
            def f(lv, c=c, side=side):
                x = t + lv * u
                r = math.hypot(*x)
                ang = math.atan2(x[1], x[0])
                target = c + side * float(half_thickness_angle(p, r, at))
                return (ang - target + math.pi) % (2 * math.pi) - math.pi
            ls = np.linspace(1e-6, p.tip_roll_length_m, 400)
            fv = np.array([f(v) for v in ls])
            for i in np.nonzero((np.sign(fv[:-1]) != np.sign(fv[1:]))
                                & (np.abs(fv[:-1]) < 0.5))[0]:
                root = brentq(f, ls[i], ls[i + 1], xtol=1e-15)
                # flank tangent by finite difference along the flank: must be normal to u
                r0 = math.hypot(*(t + root * u))
                def pt(r, c=c, side=side):
                    a = c + side * float(half_thickness_angle(p, r, at))
                    return r * np.array([math.cos(a), math.sin(a)])
                tan = pt(r0 + 1e-7) - pt(r0 - 1e-7)
                if abs(np.dot(tan / np.linalg.norm(tan), u)) < 1e-4:
                    out.append(root)
    return np.array(sorted(out))


def test_sun_to_ring_phase_matches_brute_force_flank_geometry():
    # eq. 3-8 against an independent construction: rotate the planet, intersect its flanks
    # with both lines of action, keep crossings where the flank normal lies along the line.
    gs = load_gearset(bundled_gearset_path("neufond2019"))
    geo = compute_geometry(gs)
    ph = mesh_phases(gs, geo)
    pb = geo.base_pitch_m
    for theta in (0.0, 0.013, 0.05):
        ls = _contact_abscissae(geo, "sun", theta)
        lr = _contact_abscissae(geo, "ring", theta)
        assert ls.size and lr.size
        # successive contacts on one line are one base pitch apart (involute property)
        assert_allclose(np.diff(ls), pb, rtol=1e-6)  # brentq + FD tangent resolution
        s_s = (geo.sun_planet.path_start_m - ls[0]) % pb
        s_r = (lr[0] - geo.planet_ring.path_start_m) % pb
        d = ((s_r - s_s) / pb) % 1.0
        err = min(abs(d - ph.sun_to_ring), 1 - abs(d - ph.sun_to_ring))
        assert err < 1e-6  # root-finding tolerance, far below one sample of 1/256
