"""Micro-geometry in the default (extended contact, body coupling) model: tip relief sized by
the usual rule, its load dependence, and the helical overlap-ratio minimum."""

from __future__ import annotations

import copy
import tomllib

import numpy as np
import pytest

from gearwhine.simulate.excitation import compute_excitation
from gearwhine.simulate.gearset import bundled_gearset_path, gearset_from_dict
from gearwhine.simulate.geometry import compute_geometry

FAST = {"n_positions": 48, "n_slices": 2}


def _seed_dict():
    with open(bundled_gearset_path("neufond2019"), "rb") as fh:
        return copy.deepcopy(tomllib.load(fh))


def _relieved(total_um: float, length_mm: float):
    """Linear tip relief on sun and planet (the sun-planet mesh), half the total on each."""
    d = _seed_dict()
    if total_um:
        for g in ("sun", "planet"):
            d[g]["modification"] = {"tip_relief_um": total_um / 2,
                                    "tip_relief_length_mm": length_mm}
    return gearset_from_dict(d)


@pytest.fixture(scope="module")
def rule():
    """Harris' rule: relief over the double-contact zone (tip to the highest point of single
    contact, L = (eps_alpha - 1) p_b), depth of the order of the single-pair deflection at the
    design load (100 N m)."""
    gs = _relieved(0.0, 0.0)
    geo = compute_geometry(gs)
    length = (geo.sun_planet.contact_ratio - 1.0) * geo.base_pitch_m
    e0 = compute_excitation(gs, torque_nm=100.0, **FAST)
    delta = float(e0.load_n[0].mean() / e0.k_mesh_n_per_m[0].min())   # single-pair deflection
    return length * 1e3, delta * 1e6, e0


def test_tip_relief_by_the_usual_rule_removes_the_corners(rule):
    length_mm, delta_um, e0 = rule
    e = compute_excitation(_relieved(1.5 * delta_um, length_mm), torque_nm=100.0, **FAST)
    h0 = e0.harmonics(10).amplitude[0]
    h1 = e.harmonics(10).amplitude[0]
    # the STE of the perfect teeth is a rounded rectangle (H2..H10 carry its corners); relief
    # of the order of the deflection over the double-contact zone smooths the load transfer:
    # peak-to-peak, H1 and the H2..H10 content all fall several-fold at the design load
    assert np.ptp(e.ste_m[0]) < 0.3 * np.ptp(e0.ste_m[0])
    assert h1[0] < 0.3 * h0[0]
    assert np.sqrt(np.sum(h1[1:] ** 2)) < 0.3 * np.sqrt(np.sum(h0[1:] ** 2))
    # and the trend over the depth: ptp falls monotonically up to the rule's depth
    ptp = [np.ptp(compute_excitation(_relieved(f * delta_um, length_mm), torque_nm=100.0,
                                     **FAST).ste_m[0]) for f in (0.5, 1.0)]
    assert np.ptp(e0.ste_m[0]) > ptp[0] > ptp[1] > np.ptp(e.ste_m[0])


def test_optimum_relief_depth_grows_with_load(rule):
    length_mm, delta_um, _ = rule
    # total C_a, um: steps of 0.5 um, finer than the spacing of the optima (~1 / 2.3 / 4 um
    # at 50 / 100 / 200 N m; the single-pair deflection at 100 N m is ~1.7 um)
    depths = np.arange(0.0, 6.01, 0.5)
    best = []
    for torque in (50.0, 100.0, 200.0):
        ptp = [np.ptp(compute_excitation(_relieved(c, length_mm), torque_nm=torque,
                                         **FAST).ste_m[0]) for c in depths]
        best.append(depths[int(np.argmin(ptp))])
    # a relief is right for one load: the deflection it compensates grows with the load
    # (about linearly), so the best depth on the grid rises from 50 to 100 to 200 N m
    assert best[0] < best[1] < best[2], best


def test_helical_ste_fluctuation_minimum_at_integer_overlap_ratio():
    # the classic result (e.g. Umezawa; Velex & Maatar 1996): with eps_beta an integer the
    # total length of the contact lines is constant and the STE fluctuation minimal. Same
    # transverse geometry (m_n = 1.5 cos 15 deg), face width set for eps_beta. Independent
    # teeth (body_coupling="none"): the result is about the contact lines, and one FE set per
    # helical geometry would add seconds without changing it.
    c = np.cos(np.radians(15.0))
    rel = {}
    for eb in (0.6, 0.8, 1.0, 1.2, 1.4):
        d = _seed_dict()
        d["gearset"]["helix_angle_deg"] = 15.0
        d["gearset"]["module_mm"] = 1.5 * c
        d["gearset"]["face_width_mm"] = float(eb * np.pi * 1.5 * c / np.sin(np.radians(15.0)))
        gs = gearset_from_dict(d)
        assert compute_geometry(gs).sun_planet.overlap_ratio == pytest.approx(eb, rel=1e-9)
        e = compute_excitation(gs, n_positions=48, n_slices=24, body_coupling="none")
        rel[eb] = np.ptp(e.ste_m, axis=1) / e.ste_m.mean(axis=1)
    others = (0.6, 0.8, 1.2, 1.4)
    # sun-planet: the minimum at eps_beta = 1 is deep (measured 0.025 against 0.10-0.29)
    assert rel[1.0][0] < 0.4 * min(rel[0.6][0], rel[1.4][0]), rel
    assert all(rel[1.0][0] < 0.4 * rel[e][0] for e in others), rel
    # planet-ring: the minimum is there (0.022 against 0.043-0.053) but shallower, because the
    # internal mesh's extended contact (~0.4 mm at the planet tip, the conformal curvature lets
    # the deflected tip edge slide far) already smooths the load transfer at every overlap
    # ratio (with contact on the theoretical path alone its ptp/mean is 0.07-0.18 there)
    assert all(rel[1.0][3] < 0.6 * rel[e][3] for e in others), rel
