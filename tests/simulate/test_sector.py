"""Sector FE influence coefficients and the body coupling of adjacent teeth (sector.py)."""

from __future__ import annotations

import dataclasses
import math
import time

import numpy as np
import pytest
from numpy.testing import assert_allclose

from gearwhine.simulate.compliance import mesh_compliance
from gearwhine.simulate.contact import (
    assemble_coupled_compliance,
    build_contact_model,
    mesh_nodes,
)
from gearwhine.simulate.excitation import compute_excitation
from gearwhine.simulate.gearset import load_gearset
from gearwhine.simulate.geometry import compute_geometry
from gearwhine.simulate.sector import SectorInfluence, sector_influence, sector_spec


@pytest.fixture(scope="module")
def seed():
    return load_gearset("neufond2019")


def _with(gs, **model):
    return dataclasses.replace(gs, model=dataclasses.replace(gs.model, **model))


def test_sector_coupling_converges_with_the_mesh_and_decays_with_distance(seed):
    geo = compute_geometry(seed)
    coarse = sector_influence(sector_spec(seed, geo, "sun", n_columns=6, n_tooth_rows=12,
                                          n_body_rows=6))
    fine = sector_influence(sector_spec(seed, geo, "sun"))
    r = np.linspace(fine.roll_m[0], fine.roll_m[-1], 7)
    for d in (-2, -1, 1, 2):
        # plane-strain P2 triangles, inter-tooth terms (no load singularity): 11.5k vs 6.6k
        # dofs agree to 3 %
        assert_allclose(coarse.coupling(d, r, r[::-1]), fine.coupling(d, r, r[::-1]), rtol=0.03)
    w = [float(fine.coupling(d, r[3], r[3])) for d in (1, 2, 3)]
    # the rim carries a tooth load to its neighbours, less to the next ones
    assert w[0] > w[1] > w[2] > 0
    # the neighbour moves by a fraction of the loaded tooth's own (structural) compliance
    self_tooth = 1 / 10.8e9 / 2          # ~half the pair compliance of 10.8 N/(mm um)
    assert 0.03 < w[0] / self_tooth < 0.3


def test_sector_reciprocity_and_round_trip(seed):
    from gearwhine.simulate.sector import sector_fe_raw

    geo = compute_geometry(seed)
    spec = sector_spec(seed, geo, "ring")
    _, raw, *_ = sector_fe_raw(spec)
    c = raw.shape[0] // 2
    # Maxwell-Betti + cyclic symmetry: w[d, i, j] = w[-d, j, i]. Exact for an infinite rim;
    # the clamped cut faces of the 7-tooth sector break it by a few per cent for |d| <= 1
    for d in (1,):
        a, b = raw[c + d], raw[c - d].T
        assert np.max(np.abs(a - b)) < 0.05 * np.max(np.abs(a))
    s = sector_influence(spec)
    w = s.compliance_m2_per_n
    back = SectorInfluence.from_arrays(s.to_arrays())
    assert_allclose(back.compliance_m2_per_n, w, rtol=0, atol=0)
    assert_allclose(back.self_compliance_m2_per_n, s.self_compliance_m2_per_n, rtol=0, atol=0)
    assert_allclose(back.weber_depth_m, s.weber_depth_m, rtol=0, atol=0)
    assert np.all(np.diff(back.roll_m) > 0)


def test_coupled_compliance_is_spd_and_single_contact_unchanged(seed):
    m = build_contact_model(seed, n_slices=4, contact="theoretical", body_coupling="sector")
    roll, ip, gap = mesh_nodes(m, np.linspace(0, 1, 24, endpoint=False))
    w = np.array([1e4, 1e4])
    h = assemble_coupled_compliance(m, roll, ip, w)
    assert_allclose(h, np.swapaxes(h, -1, -2), rtol=1e-12, atol=0)
    assert np.min(np.linalg.eigvalsh(h)) > 0
    # the same teeth (FE self terms at Weber's point + Hertz) without the body coupling
    h0 = assemble_coupled_compliance(dataclasses.replace(m, body=None), roll, ip, w)
    n_s = m.n_slices
    n_loaded = ip[..., 0].sum(axis=-1)                            # pairs in the path
    for k, j in zip(*np.nonzero(n_loaded == 1), strict=True):
        # one pair in contact: no neighbour to couple to, the independent-teeth block
        assert_allclose(h[k, j, 0], h0[k, j, 0], rtol=1e-12, atol=0)
    k, j = np.argwhere(n_loaded == 2)[0]
    i0, i1 = np.nonzero(ip[k, j, :, 0])[0]
    blk = h[k, j, 0].reshape(m.n_pairs, n_s, m.n_pairs, n_s)
    blk0 = h0[k, j, 0].reshape(m.n_pairs, n_s, m.n_pairs, n_s)
    # two pairs: the pair blocks are those of the independent teeth, and each pair's load
    # deflects the other through the bodies (positive cross compliance)
    assert_allclose(blk[i0, :, i0], blk0[i0, :, i0], rtol=1e-12)
    assert np.all(blk[i0, :, i1] > 0) and np.all(blk0[i0, :, i1] == 0)


def test_mesh_stiffness_with_body_coupling_in_iso_6336_band(seed):
    exc = compute_excitation(seed, torque_nm=100.0, n_positions=128, n_slices=10,
                             contact="extended", body_coupling="sector")
    geo = compute_geometry(seed)
    b_mm = seed.face_width_m * 1e3
    xs, xp = geo.sun.profile_shift, geo.planet.profile_shift
    qp = (0.04723 + 0.15551 / 27 + 0.25791 / 40 - 0.00635 * xs - 0.11654 * xs / 27
          - 0.00193 * xp - 0.24188 * xp / 40 + 0.00529 * xs**2 + 0.00182 * xp**2)
    c_single = (1 / qp) * 0.8 * 0.975          # ISO 6336-1 method B: C_M = 0.8, C_B = 0.975
    load = exc.load_n[0].mean() * np.cos(geo.sun_planet.operating_pressure_angle_rad) / b_mm
    c_single_low = c_single * min(1.0, load / 100) ** 0.25   # ISO low-load correction
    eps = geo.sun_planet.contact_ratio
    c_gamma, c_gamma_low = (c * (0.75 * eps + 0.25) for c in (c_single, c_single_low))
    model_mesh = exc.mean_stiffness_n_per_m[0] / 1e6 / b_mm
    model_single = exc.k_mesh_n_per_m[0].min() / 1e6 / b_mm
    # ISO method B scatter (~ +/-20 %) around the load-corrected and the nominal values
    assert 0.8 * c_gamma_low < model_mesh < 1.2 * c_gamma, (model_mesh, c_gamma_low, c_gamma)
    assert 0.8 * c_single_low < model_single < 1.2 * c_single


def test_edge_cache_round_trip_across_runs(seed, tmp_path):
    from gearwhine.io.sector_cache import sector_cache

    geo = compute_geometry(seed)
    spec = sector_spec(seed, geo, "planet", n_columns=4, n_tooth_rows=8, n_body_rows=4)
    get = sector_cache(tmp_path)
    a = get(spec)
    files = list(tmp_path.glob("*.npz"))
    assert [f.stem for f in files] == [spec.key()]
    sector_influence.cache_clear()                     # a new process: nothing in memory
    t0 = time.perf_counter()
    b = sector_cache(tmp_path)(spec)
    assert time.perf_counter() - t0 < 0.5              # read, not recomputed
    assert_allclose(b.compliance_m2_per_n, a.compliance_m2_per_n, rtol=0, atol=0)
    files[0].write_bytes(b"not an npz")                # damaged: recomputed, replaced
    c = sector_cache(tmp_path)(spec)
    assert_allclose(c.compliance_m2_per_n, a.compliance_m2_per_n, rtol=1e-12)
    other = dataclasses.replace(spec, young_modulus_pa=2 * spec.young_modulus_pa)
    assert other.key() != spec.key()


def test_self_compliance_at_webers_point_converges_with_the_mesh(seed):
    from gearwhine.simulate.compliance import tooth_compliance_pe

    geo = compute_geometry(seed)
    for role in ("sun", "ring"):          # whole external gear, and the 13-tooth ring sector
        infl = [sector_influence(sector_spec(seed, geo, role, **d)) for d in (
            dict(n_columns=6, n_tooth_rows=12, n_body_rows=6), {},
            dict(n_columns=12, n_tooth_rows=24, n_body_rows=12))]
        r = np.linspace(infl[1].roll_m[0], infl[1].roll_m[-1], 9)
        coarse, default, fine = (s.self_compliance(r) for s in infl)
        # at Weber's reference point the displacement is regular: the default mesh is within
        # 1 % of the 2x finer one (measured <= 0.5 %), the 2x coarser within 2 % (<= 1.4 %)
        assert_allclose(default, fine, rtol=0.01)
        assert_allclose(coarse, fine, rtol=0.02)
        assert np.mean(np.abs(coarse - fine)) > np.mean(np.abs(default - fine))
        # at the load node itself the FE value is log-singular (Flamant): halving the elements
        # adds 2 (1 - nu^2) / (pi E) ln 2 (~1.9e-12 m^2/N, measured 2.0-3.3e-12) whatever the
        # mesh: not a structural quantity (the reason it is not used; Weber's Hertz term is
        # that local part)
        c = infl[0].offsets.size // 2
        at_node = [np.interp(r, s.roll_m, np.diagonal(s.compliance_m2_per_n[c])) for s in infl]
        mat = getattr(seed, role).material
        log_step = 2 * (1 - mat.poisson_ratio**2) / (math.pi * mat.young_modulus_pa) * math.log(2)
        assert np.all(at_node[2] - at_node[0] > 0.7 * log_step)
        # the reference point is Weber's: h = x_c / cos(a1) of the analytical model, exactly
        g = getattr(geo, role)
        s = infl[1]
        rad = np.sqrt(g.base_radius_m**2 + s.roll_m**2)
        *_, pt = tooth_compliance_pe(g, getattr(seed, role).material, rad,
                                     geo.transverse_pressure_angle_rad)
        assert_allclose(s.weber_depth_m, pt["x_c"] / np.cos(pt["a1"]), rtol=1e-9)
        if role == "sun":
            infl_sun = s
    # the FE tooth of the sun is 25-35 % stiffer than the potential-energy + Sainsot sum
    # (ratio 0.65-0.75 measured): the cause of the 21-28 % STE excess against the FE contact
    # reference before the FE self term. Sainsot's fit is for external gears only, so the
    # ring is not compared.
    s = infl_sun
    mc = mesh_compliance(seed, geo, "sun_planet")
    ratio = s.self_compliance(geo.sun_planet.line_of_action_length_m - mc.roll_m) \
        / mc.tooth_table_m2_per_n[0]
    assert np.all((0.6 < ratio) & (ratio < 0.8)), ratio


def test_body_coupling_none_keeps_the_analytical_tooth_exactly(seed):
    geo = compute_geometry(seed)
    none = build_contact_model(seed, n_slices=2, body_coupling="none")
    sector = build_contact_model(seed, n_slices=2, body_coupling="sector")
    for m_idx, kind in enumerate(("sun_planet", "planet_ring")):
        ref = mesh_compliance(seed, geo, kind)
        assert none.compliance[m_idx].structural_m2_per_n is None
        assert_allclose(none.compliance[m_idx].tooth_table_m2_per_n, ref.tooth_table_m2_per_n,
                        rtol=0, atol=0)
        # sector: the FE self term replaces the structural sum, Weber's Hertz inputs unchanged
        fe = sector.compliance[m_idx]
        assert fe.structural_m2_per_n is not None
        assert np.all(fe.tooth_table_m2_per_n < 0.9 * ref.tooth_table_m2_per_n)   # FE stiffer
        assert_allclose(fe.hertz_half_thickness_m, ref.hertz_half_thickness_m, rtol=0, atol=0)
        assert_allclose(fe.curvature_radius_m, ref.curvature_radius_m, rtol=0, atol=0)
