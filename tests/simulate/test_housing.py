"""3-D FE housing: closed-form ring frequencies, convergence, modal mass, couplings, surface."""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest
from numpy.testing import assert_allclose, assert_array_equal

from gearwhine.errors import GearwhineInputError
from gearwhine.simulate.housing import (
    HousingParams,
    build_housing_model,
    housing_modes,
    solve_modes,
)


def ring_params(radius: float, thickness: float, element: float) -> HousingParams:
    return HousingParams(
        inner_radius_m=radius - thickness / 2, wall_thickness_m=thickness, length_m=thickness,
        end_plate_thickness_m=0.0, foot_angles_deg=(), mounting="free", element_size_m=element,
        face_width_m=thickness, ring_axial_position_m=thickness / 2,
    )


def in_plane_frequencies(model, sol) -> np.ndarray:
    """Elastic modes with < 5 % axial kinetic energy, one per degenerate pair."""
    comp = model.free_dofs % 3
    phi_z = sol.shapes * (comp == 2)[:, None]
    tz = np.einsum("ik,ik->k", phi_z, model.mass @ phi_z)
    f = sol.freq_hz[(tz < 0.05) & (sol.freq_hz > 1.0)]
    assert_allclose(f[0::2], f[1::2], rtol=1e-6)  # cos/sin pairs of a free ring
    return f[0::2]


@pytest.mark.parametrize(("thickness", "element", "fmax"), [(0.004, 0.006, 2500.0),
                                                           (0.016, 0.008, 3200.0)])
def test_free_ring_in_plane_bending(thickness: float, element: float, fmax: float) -> None:
    # Free square-section ring, mean radius R: thin-ring in-plane bending frequencies
    # w_n = sqrt(EI/(rho A R^4)) n (n^2-1)/sqrt(n^2+1), lowered by shear and rotary inertia.
    # Documented thickness correction (Rayleigh quotient of the inextensional mode with
    # Timoshenko shear, kappa = 5/6, and rotary inertia):
    #   w_n^2 = w_thin^2 / (1 + (r_g/R)^2 [n^2 E/(kappa G) + (n^2-1)^2/(n^2+1)]).
    # The correction itself is approximate (the 3-D solid is not a Timoshenko ring): tolerance
    # 30 % of the correction + 0.2 % for the discretisation (quadratic elements, converged to
    # < 0.05 % at this size, see test_housing_convergence).
    radius = 0.1
    p = ring_params(radius, thickness, element)
    model = build_housing_model(p)
    sol = housing_modes(model, fmax)
    assert sol.n_below_fmax == sol.omega2.size
    assert np.count_nonzero(sol.omega2 == 0.0) == 6  # free solid: six rigid-body modes
    f = in_plane_frequencies(model, sol)
    n = np.arange(2, 2 + f.size)
    e, nu, rho = p.youngs_modulus_pa, p.poisson_ratio, p.density_kg_m3
    area, inertia = thickness**2, thickness**4 / 12
    thin = np.sqrt(e * inertia / (rho * area * radius**4)) * n * (n**2 - 1) / np.sqrt(n**2 + 1)
    thin /= 2 * np.pi
    rg2 = inertia / area / radius**2
    corr = 1 / np.sqrt(1 + rg2 * (n**2 * 2 * (1 + nu) / (5 / 6) + (n**2 - 1) ** 2 / (n**2 + 1)))
    ref = thin * corr
    assert f.size >= 2
    tol = 0.3 * (1 - corr) + 2e-3
    assert np.all(np.abs(f / ref - 1) <= tol), (f, ref)
    # and thickness always lowers them below the thin-ring values
    assert np.all(f < thin)


@pytest.mark.validation
def test_housing_convergence() -> None:
    # Nested refinement (every division count x1, x2 of a 45 mm base mesh) of the default
    # housing: conforming elements on nested meshes give frequencies that decrease
    # monotonically (Rayleigh-Ritz; the isoparametric arcs move by < 1e-6 relative); the
    # first frequencies move by < 8 % from 45 mm to 22.5 mm uniform elements (2x / 1.1x the
    # default size, no corner grading: a guard against gross errors). The rate is ~h^1.2, not
    # h^4: the clamped foot edges and the re-entrant foot-wall corners are stress
    # singularities (bench/modal.py --convergence and docs/modal.md give the default mesh's
    # error against a finer one).
    freqs = []
    for refinement in (1, 2):
        model = build_housing_model(HousingParams(element_size_m=0.045, refinement=refinement,
                                                  corner_grading=False))
        sol = housing_modes(model, 4800.0)
        assert sol.n_below_fmax == sol.omega2.size
        freqs.append(sol.freq_hz[:5])
    f1, f2 = freqs
    assert np.all(f2 < f1)
    assert np.all(f1 / f2 - 1 < 0.08)


def test_modal_mass_and_orthogonality() -> None:
    model = build_housing_model(HousingParams(element_size_m=0.03, corner_grading=False))
    sol = housing_modes(model, 8000.0)
    phi = sol.shapes
    k, m = model.stiffness, model.mass
    # mass-normalised and M-orthogonal to round-off of the Lanczos solution
    assert_allclose(phi.T @ (m @ phi), np.eye(phi.shape[1]), atol=1e-8)
    kk = phi.T @ (k @ phi)
    assert_allclose(np.diag(kk), sol.omega2, rtol=1e-8)
    assert_allclose(kk - np.diag(np.diag(kk)), 0.0, atol=1e-8 * sol.omega2.max())
    # the clamped housing has no rigid-body mode
    assert sol.omega2.min() > 0


def test_total_mass_matches_geometry() -> None:
    # Free housing: the FE mass equals rho x the analytic volume (the quadratic isoparametric
    # mesh puts the nodes on the exact cylinders; 1e-4: chordal error of the quadratic arcs).
    p = HousingParams(element_size_m=0.03, mounting="free", corner_grading=False)
    model = build_housing_model(p)
    ri, ro, te, length = p.inner_radius_m, p.outer_radius_m, p.end_plate_thickness_m, p.length_m
    vol = math.pi * (ro**2 - ri**2) * length
    vol += math.pi * te * ((ri**2 - p.bore_radius_in_m**2) + (ri**2 - p.bore_radius_out_m**2))
    vol += (len(p.foot_angles_deg) * p.foot_width_deg / 360 * math.pi
            * ((ro + p.foot_height_m) ** 2 - ro**2) * length)
    assert_allclose(model.mass_kg(), p.density_kg_m3 * vol, rtol=1e-4)
    # free body: 6 rigid-body modes at 0
    sol = housing_modes(model, 2000.0)
    assert np.count_nonzero(sol.omega2 == 0.0) == 6


def test_coupling_operators_reproduce_rigid_motions() -> None:
    p = HousingParams(element_size_m=0.03, mounting="free", corner_grading=False)
    model = build_housing_model(p)
    x = model.node_xyz
    n_nodes = x.shape[0]

    def field(fun) -> np.ndarray:
        u = np.zeros(3 * n_nodes)
        v = fun(x)
        for c in range(3):
            u[c::3] = v[:, c]
        return u[model.free_dofs]

    op, c = model.ring_patch_operator(0.7)
    tx = field(lambda y: np.tile([1.0, 0.0, 0.0], (len(y), 1)))
    theta = 1e-3
    rot = field(lambda y: theta * np.column_stack([-y[:, 1], y[:, 0], 0 * y[:, 0]]))
    # exact for rigid motions (the patch average is a least-squares rigid fit)
    assert_allclose(op @ tx, [1.0, 0.0, 0.0], atol=1e-12)
    assert_allclose(op @ rot, [-theta * c[1], theta * c[0], theta], rtol=1e-10, atol=1e-15)
    # the weighted centroid of the curved patch lies just inside the ring surface
    assert 0.97 * p.inner_radius_m < math.hypot(c[0], c[1]) < p.inner_radius_m
    # 3e-4 rad: Gauss quadrature of the window, whose edges are not facet edges (coarse mesh)
    assert_allclose(math.atan2(c[1], c[0]), 0.7, atol=3e-4)
    for side in ("in", "out"):
        b = model.bore_operator(side)
        assert_allclose(b @ tx, [1.0, 0.0], atol=1e-12)
    # observation: radial unit at the node nearest 30 deg on the outer surface
    row, xyz = model.observation_operator(math.radians(30.0), p.ring_z_m, "radial")
    radial = field(lambda y: np.column_stack([y[:, 0], y[:, 1], 0 * y[:, 0]])
                   / np.hypot(y[:, 0], y[:, 1])[:, None])
    assert_allclose(row @ radial, [1.0], rtol=1e-12)
    assert_allclose(np.hypot(xyz[0], xyz[1]), p.outer_radius_m, rtol=1e-9)


def test_surface_patches_area_and_normals() -> None:
    p = HousingParams(element_size_m=0.03)  # with the corner grading layers
    model = build_housing_model(p)
    ro, length = p.outer_radius_m, p.length_m
    lab = np.array(model.surface_label)
    # outer cylinder minus the feet's footprint, plus the feet's sides
    foot_frac = len(p.foot_angles_deg) * p.foot_width_deg / 360
    assert_allclose(model.surface_area_m2[lab == "outer"].sum(),
                    2 * math.pi * ro * length * (1 - foot_frac), rtol=1e-4)
    assert_allclose(model.surface_area_m2[lab == "input_face"].sum(),
                    math.pi * (ro**2 - p.bore_radius_in_m**2)
                    + foot_frac * math.pi * ((ro + p.foot_height_m) ** 2 - ro**2), rtol=1e-4)
    # a uniform radial expansion u = eps (x, y, 0): normal displacement eps R on the outer wall
    eps = 1e-4
    x = model.node_xyz
    u = np.zeros(3 * x.shape[0])
    u[0::3], u[1::3] = eps * x[:, 0], eps * x[:, 1]
    un = model.surface_matrix @ u[model.free_dofs]
    # 1e-5: the quadratic geometry approximates the cylinder (normals off by ~1e-6 rad^2 terms)
    assert_allclose(un[lab == "outer"], eps * ro, rtol=1e-5)
    assert_allclose(un[lab == "input_face"], 0.0, atol=1e-12)


def test_solve_modes_low_rank_equals_assembled() -> None:
    # K0 + U C U^T through Woodbury + Schur-complement inertia == the assembled matrix
    import scipy.sparse as sp

    model = build_housing_model(HousingParams(element_size_m=0.03, corner_grading=False))
    rng = np.random.default_rng(1)
    op, _ = model.ring_patch_operator(1.0)
    u = sp.csc_matrix(op[:2].T)
    c = rng.uniform(1e8, 1e9, 2)
    a = solve_modes(model.stiffness, model.mass, 8000.0, low_rank=(u, c))
    b = solve_modes((model.stiffness + u @ sp.diags(c) @ u.T).tocsr(), model.mass, 8000.0)
    assert a.n_below_fmax == b.n_below_fmax == a.omega2.size
    assert_allclose(a.omega2, b.omega2, rtol=1e-9)


def test_static_solution_reuses_shift_invert_and_excludes_rigid_modes() -> None:
    # A free-free chain of 700 unequal masses (sparse path, one rigid-body mode) with a
    # long-range spring kept as a low-rank term: static_solution must be K^+ b over the
    # flexible subspace, i.e. sum over ALL flexible modes phi phi^T b / omega^2 (dense eigh
    # reference), also for a load with a net force (its rigid-body part is removed).
    import scipy.linalg as la
    import scipy.sparse as sp

    n = 700
    rng = np.random.default_rng(7)
    mass = rng.uniform(0.5, 2.0, n)
    kspr = rng.uniform(0.5e10, 2e10, n - 1)
    main = np.r_[kspr, 0.0] + np.r_[0.0, kspr]
    k0 = sp.diags([main, -kspr, -kspr], [0, 1, -1]).tocsr()
    m = sp.diags(mass).tocsr()
    u = np.zeros((n, 1))
    u[10, 0], u[500, 0] = 1.0, -1.0
    c = np.array([3e9])
    b = np.zeros((n, 3))
    b[100, 0], b[400, 0] = 1.0, -1.0  # a force pair (self-equilibrated)
    b[0, 1], b[n - 1, 1] = 1.0, -1.0
    b[250, 2] = 1.0  # a net force: only its flexible part has a static response
    sol = solve_modes(k0, m, 400.0, low_rank=(sp.csc_matrix(u), c), static_rhs=b)
    assert sol.omega2[0] == 0.0 and np.all(sol.omega2[1:] > 0)
    kd = k0.toarray() + c[0] * u @ u.T
    w2, phi = la.eigh(kd, np.diag(mass))
    flex = w2 > 1e-9 * w2.max()
    ref = (phi[:, flex] / w2[flex]) @ (phi[:, flex].T @ b)
    # 1e-9: the 700-DOF dense generalised eigh (condition ~1e6) is the less accurate side
    assert_allclose(sol.static_solution, ref, rtol=0, atol=1e-9 * np.abs(ref).max())
    # M-orthogonal to the rigid-body mode
    assert_allclose(mass @ sol.static_solution, 0.0, atol=1e-12 * np.abs(b).sum())
    assert sol.static_solution.shape == (n, 3)


def test_bad_housing_parameters() -> None:
    with pytest.raises(GearwhineInputError, match="wall_thickness_m"):
        HousingParams(wall_thickness_m=-0.01)
    with pytest.raises(GearwhineInputError, match="mounting"):
        HousingParams(mounting="glued")  # type: ignore[arg-type]
    with pytest.raises(GearwhineInputError, match="end_plate_thickness_m"):
        HousingParams(end_plate_thickness_m=0.05, length_m=0.09)
    with pytest.raises(GearwhineInputError, match="needs feet"):
        HousingParams(foot_angles_deg=())


def test_flange_support_is_axisymmetric() -> None:
    p = HousingParams(support="flange", element_size_m=0.03, corner_grading=False,
                      grid_angles_deg=(0.0, 120.0, 240.0))
    model = build_housing_model(p)
    assert not p.has_feet and p.mounting == "rigid"
    n_theta = model._mesh_n_theta()
    assert n_theta % 3 == 0  # planet angles on mesh lines, equal spans
    x = model.node_xyz
    # the node set is invariant under the 120 deg planet-to-planet rotation (1e-12 m: round-off
    # of the node coordinates)
    c, s = math.cos(2 * math.pi / 3), math.sin(2 * math.pi / 3)
    rot = x @ np.array([[c, s, 0.0], [-s, c, 0.0], [0.0, 0.0, 1.0]])
    key = np.lexsort(np.round(x / 1e-9).T)
    key_r = np.lexsort(np.round(rot / 1e-9).T)
    assert_allclose(rot[key_r], x[key], atol=1e-12)
    # clamped DOFs: exactly the nodes of the flange annulus r >= inner radius on z = 0
    clamped = np.setdiff1d(np.arange(3 * x.shape[0]), model.free_dofs) // 3
    r = np.hypot(x[:, 0], x[:, 1])
    on_flange = (np.abs(x[:, 2]) < 1e-12) & (r > p.inner_radius_m - 1e-9)
    assert_array_equal(np.unique(clamped), np.flatnonzero(on_flange))
    # radiating surface: the flange annulus is on the bench, not radiating; no feet
    lab = np.array(model.surface_label)
    ro, length = p.outer_radius_m, p.length_m
    assert "foot" not in set(lab)
    assert_allclose(model.surface_area_m2[lab == "outer"].sum(), 2 * math.pi * ro * length,
                    rtol=1e-4)
    assert_allclose(model.surface_area_m2[lab == "input_face"].sum(),
                    math.pi * (p.inner_radius_m**2 - p.bore_radius_in_m**2), rtol=1e-4)
    assert_allclose(model.surface_area_m2[lab == "output_face"].sum(),
                    math.pi * (ro**2 - p.bore_radius_out_m**2), rtol=1e-4)
    # a stiff elastic flange tends to the clamped one (modes within 0.5 % (measured <= 0.1 %):
    # the foundation, 1e16 N/m^3 ~ 1e13 N/m over the annulus, is ~1e3 x the housing's
    # stiffness); the pairs of the axisymmetric housing are degenerate to round-off
    pe = dataclasses.replace(p, mounting="elastic", foundation_stiffness_n_per_m3=1e16)
    fr = housing_modes(model, 6200.0).freq_hz
    fe = housing_modes(build_housing_model(pe), 6200.0).freq_hz
    assert fr.size >= 4 and fe.size == fr.size
    gap = np.diff(fr) / fr[1:]
    assert np.count_nonzero(gap < 1e-8) >= 1 and np.all((gap < 1e-8) | (gap > 1e-4))
    assert_allclose(fe, fr, rtol=5e-3)
    assert np.all(fe <= fr * (1 + 1e-9))  # a softer support only lowers the frequencies


def test_bad_flange_parameters() -> None:
    with pytest.raises(GearwhineInputError, match="support"):
        HousingParams(support="glued")  # type: ignore[arg-type]
    with pytest.raises(GearwhineInputError, match="flange_face"):
        HousingParams(support="flange", flange_face="top")  # type: ignore[arg-type]
    with pytest.raises(GearwhineInputError, match="flange_inner_radius_m"):
        HousingParams(support="flange", flange_inner_radius_m=0.2)
    # feet parameters are not needed for a flange
    assert HousingParams(support="flange", foot_angles_deg=()).support == "flange"
