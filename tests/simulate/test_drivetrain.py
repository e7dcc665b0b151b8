"""Flexible drivetrain: limits, bearings, pins, TOML contract, the seed set's sun side."""

from __future__ import annotations

import copy
import math
import tomllib
from dataclasses import replace

import numpy as np
import pytest
import scipy.linalg as la
from numpy.testing import assert_allclose

from gearwhine.errors import GearwhineInputError
from gearwhine.simulate.beams import ShaftSegment, section_properties
from gearwhine.simulate.bearings import (
    BearingStiffness,
    load_zone_matrix,
    rolling_bearing_stiffness,
)
from gearwhine.simulate.drivetrain import (
    BearingParams,
    DrivetrainParams,
    PlanetPinParams,
    ShaftParams,
    build_drivetrain_model,
    drivetrain_params_from_gearset,
    planet_support_stiffness,
    without_drivetrain,
)
from gearwhine.simulate.gearset import bundled_gearset_path, gearset_from_dict, load_gearset
from gearwhine.simulate.lumped import build_lumped_model, lumped_params_from_gearset
from gearwhine.simulate.modal import build_modal_basis

DRIVETRAIN = ("input_shaft", "output_shaft", "bearings", "planet_pin")


@pytest.fixture(scope="module")
def seed_dict():
    with open(bundled_gearset_path("neufond2019"), "rb") as fh:
        return tomllib.load(fh)


@pytest.fixture(scope="module")
def seed():
    return load_gearset("neufond2019")


@pytest.fixture(scope="module")
def rigid_params(seed):
    # the ISO estimate: no excitation solve (the limit does not depend on k_mesh)
    return lumped_params_from_gearset(seed, mean_stiffness_n_per_m="iso6336")


def _freqs(k, m):
    w2 = la.eigh(k, m, eigvals_only=True)
    return np.sqrt(np.clip(w2, 0, None)) / (2 * np.pi)


def test_absent_tables_keep_todays_model_exactly(seed_dict) -> None:
    d = {k: v for k, v in seed_dict.items() if k not in DRIVETRAIN}
    gs = gearset_from_dict(d, source="no-drivetrain")
    assert drivetrain_params_from_gearset(gs) is None
    basis = build_modal_basis(gs, model="lumped", mean_stiffness_n_per_m="iso6336")
    model = build_lumped_model(lumped_params_from_gearset(gs, mean_stiffness_n_per_m="iso6336"))
    assert basis.metadata["n_dof"] == model.n_dof == 20
    assert basis.metadata["drivetrain"] is False
    f = _freqs(model.stiffness, model.mass)
    # the same code path as before the drivetrain: round-off only
    assert_allclose(basis.freq_hz[1:], f[1:basis.n_modes], rtol=1e-12)
    assert "shaft" not in basis.mode_type


def _limit(params, e_factor: float) -> tuple[np.ndarray, np.ndarray]:
    """Drivetrain with stiff shafts / pins / bearings at the gears vs the lumped model with the
    shafts' mass and polar inertia added to the sun and carrier."""
    kb = params.bearing_stiffness_n_per_m
    length, dia = 0.05, 0.03
    seg = (ShaftSegment(length_m=length, outer_diameter_m=dia),)
    stiff = dict(axial_n_per_m=1e10, tilt_nm_per_rad=1e8)
    dt = DrivetrainParams(
        input_shaft=ShaftParams(segments=seg, gear_at_m=length / 2),
        output_shaft=ShaftParams(segments=seg, gear_at_m=length / 2),
        bearings=(
            BearingParams(shaft="input", position_m=length / 2, stiffness=BearingStiffness(
                radial_n_per_m=kb["sun"], **stiff)),
            BearingParams(shaft="output", position_m=length / 2, stiffness=BearingStiffness(
                radial_n_per_m=kb["carrier"], **stiff)),
            BearingParams(shaft="planet", position_m=0.01, stiffness=BearingStiffness(
                radial_n_per_m=kb["planet"]))),
        planet_pin=PlanetPinParams(diameter_m=0.018, length_m=0.02),
        young_modulus_pa=210e9 * e_factor)
    model = build_drivetrain_model(params, dt)
    rho = dt.density_kg_m3
    m_sh = rho * math.pi / 4 * dia**2 * length
    j_sh = rho * math.pi / 32 * dia**4 * length
    r = params.radii_m
    mass, inert = dict(params.mass_kg), dict(params.inertia_over_r2_kg)
    mass["sun"] += m_sh
    mass["carrier"] += m_sh
    inert["sun"] += j_sh / r["sun_base"] ** 2
    inert["carrier"] += j_sh / r["carrier"] ** 2
    ref = build_lumped_model(replace(params, mass_kg=mass, inertia_over_r2_kg=inert))
    return _freqs(ref.stiffness, ref.mass), _freqs(model.stiffness, model.mass)


def test_infinitely_stiff_drivetrain_reduces_to_the_lumped_model(rigid_params) -> None:
    # rigid shafts (E x 1e3), stiff pin, bearings at the gear planes with today's support
    # stiffnesses: every lumped frequency has a drivetrain frequency within 0.05 % (the issue's
    # tolerance; measured 2.4e-5), and the gap closes as 1/E (shaft compliance, not a modelling
    # error). The shafts' own mass is lumped into the sun and carrier of the reference; the
    # extra drivetrain modes are the discs' axial/tilt modes on the stiff bearings (> 10 kHz).
    errs = []
    for e_factor in (1e2, 1e3):
        f0, f = _limit(rigid_params, e_factor)
        # the drive line turns freely: 0 up to the eigen-solver's round-off, eps x the
        # stiffest shaft eigenvalue (~0.1 Hz here)
        assert f[0] < 1.0 and f0[0] < 1e-3
        errs.append(max(np.min(np.abs(f / x - 1)) for x in f0[1:]))
    assert errs[1] < 5e-4
    assert_allclose(errs[0] / errs[1], 10.0, rtol=0.3)


def test_gear_body_tilt_inertia_is_the_thick_body(seed, rigid_params) -> None:
    # eq. D2: the sun is a hollow cylinder of the face width b (reference radius r_o, its bore
    # r_i), I_d = m (3 (r_o^2 + r_i^2) + b^2) / 12, not the thin disc I_p / 2 (16 % low for the
    # seed sun, which moved the sun-side critical pair 2.4 %). Only the four tilt entries of
    # the sun and carrier nodes may change; round-off tolerances.
    from gearwhine.simulate.geometry import compute_geometry

    dt = drivetrain_params_from_gearset(seed)
    b = seed.face_width_m
    assert dt.gear_face_width_m == b > 0
    thick = build_drivetrain_model(rigid_params, dt)
    thin = build_drivetrain_model(rigid_params, replace(dt, gear_face_width_m=0.0))
    dm = thick.mass - thin.mass
    changed = np.flatnonzero(np.abs(dm).sum(axis=0) > 0)
    assert [thick.dof_names[i].rsplit(".", 1)[1] for i in changed] == ["rx", "ry"] * 2
    m_s = rigid_params.mass_kg["sun"]
    m_c = rigid_params.mass_kg["carrier"]
    assert_allclose(np.sort(dm[changed, changed]),
                    np.sort([m_s * b**2 / 12] * 2 + [m_c * b**2 * (0.64 + 0.03)] * 2),
                    rtol=1e-12)
    r_o = compute_geometry(seed).sun.reference_radius_m
    r_i = 0.5 * seed.sun.bore_diameter_m
    r_b = rigid_params.radii_m["sun_base"]
    i_d = 0.5 * rigid_params.inertia_over_r2_kg["sun"] * r_b**2 + m_s * b**2 / 12
    assert_allclose(i_d, m_s * (3 * (r_o**2 + r_i**2) + b**2) / 12, rtol=1e-12)
    with pytest.raises(GearwhineInputError, match="face width"):
        replace(dt, gear_face_width_m=-1.0)


def test_planet_pin_condensation_is_the_clamped_timoshenko_beam() -> None:
    # pin clamped at both ends, one bearing at mid-span: 1/k = 1/k_b + L^3/(192 EI) + L/(4 kGA)
    # (a centre load on a clamped-clamped Timoshenko beam); static elements are exact: round-off
    e, nu = 210e9, 0.3
    d, length, kb = 0.018, 0.03, 7e8
    dt = DrivetrainParams(planet_pin=PlanetPinParams(diameter_m=d, length_m=length),
                          bearings=(BearingParams(shaft="planet", position_m=length / 2,
                                                  stiffness=BearingStiffness(radial_n_per_m=kb)),))
    s = section_properties(d, 0.0, nu)
    g = e / (2 * (1 + nu))
    c_pin = length**3 / (192 * e * float(s["inertia_m4"])) + length / (
        4 * float(s["kappa"]) * g * float(s["area_m2"]))
    assert_allclose(planet_support_stiffness(dt, 3e8), 1 / (1 / kb + c_pin), rtol=1e-9)
    # no pin: the bearings in parallel; nothing at all: the lumped spring
    two = replace(dt, planet_pin=None, bearings=dt.bearings * 2)
    assert planet_support_stiffness(two, 3e8) == 2 * kb
    assert planet_support_stiffness(DrivetrainParams(), 3e8) == 3e8


def test_bearing_load_zone_against_catalogue_formulas() -> None:
    # pure axial preload: every ball equally loaded, Q = F_a / (Z sin a); with k_n = 1.5 Q /
    # delta(Q) the load-zone sum is exactly k_a = Z k_n sin^2 a, k_r = Z/2 k_n cos^2 a,
    # k_tilt = Z/2 k_n sin^2 a R^2 (Lim & Singh 1990): round-off
    z, dw, dm, fa, a = 9, 9.525e-3, 46e-3, 200.0, math.radians(10.0)
    k = rolling_bearing_stiffness(kind="ball", n_elements=z, element_diameter_m=dw,
                                  pitch_diameter_m=dm, axial_load_n=fa, contact_angle_deg=10.0)
    q = fa / (z * math.sin(a))
    delta = 4.36e-4 * q ** (2 / 3) / (dw * 1e3) ** (1 / 3) * 1e-3  # Palmgren, m
    kn = 1.5 * q / delta
    assert_allclose(k.axial_n_per_m, z * kn * math.sin(a) ** 2, rtol=1e-8)
    assert_allclose(k.radial_n_per_m, z / 2 * kn * math.cos(a) ** 2, rtol=1e-8)
    assert_allclose(k.tilt_nm_per_rad, z / 2 * kn * math.sin(a) ** 2 * (dm / 2) ** 2, rtol=1e-8)
    # radial load, zero clearance: Stribeck's Q_max = 4.37 F_r / Z (continuous load zone) gives
    # k_xx = 1.5 F_r / delta_max; the discrete sum of 40 balls within 1 %, of 9 balls within 5 %
    for n_balls, tol in ((40, 0.01), (9, 0.05)):
        fr = 500.0
        kw = dict(kind="ball", n_elements=n_balls, element_diameter_m=dw, pitch_diameter_m=dm)
        d_max = 4.36e-4 * (4.37 * fr / n_balls) ** (2 / 3) / (dw * 1e3) ** (1 / 3) * 1e-3
        x = d_max  # delta_r = delta_max at alpha = 0
        force, kmat = load_zone_matrix(np.array([x, 0, 0, 0, 0]), **kw)
        assert_allclose(force[0], fr, rtol=tol)
        assert_allclose(kmat[0, 0], 1.5 * fr / d_max, rtol=tol)


def test_seed_set_sun_side_critical_modes_below_10_khz(seed) -> None:
    dt = drivetrain_params_from_gearset(seed)
    assert dt is not None and dt.planet_pin is not None
    assert {b.shaft for b in dt.bearings} == {"input", "output", "planet"}
    # the paper's chain: mean mesh stiffnesses of the loaded contact at 100 N m, here of the
    # analytical tooth model (theoretical path, independent teeth: 237 / 310 N/um). With the
    # default model (FE tooth at Weber's point, validated to 5 % against an FE contact
    # reference: 272 / 370 N/um) the lumped model keeps a shaft pair at 9.83 kHz with summed
    # sun-mesh ratio 0.23, the full model's is at 10.01 kHz with 0.17 (docs/modal.md): the
    # claim below is about the drivetrain at the analytical stiffness
    from gearwhine.simulate.excitation import compute_excitation

    k_an = compute_excitation(seed, torque_nm=100.0, contact="theoretical",
                              body_coupling="none").mean_stiffness_n_per_m
    flex = build_modal_basis(seed, model="lumped", mean_stiffness_n_per_m=k_an)
    rigid = build_modal_basis(without_drivetrain(seed), model="lumped",
                              mean_stiffness_n_per_m=flex.mesh_stiffness_n_per_m)
    assert flex.metadata["drivetrain"] is True and rigid.metadata["drivetrain"] is False
    assert "shaft" in flex.mode_type and "shaft" not in rigid.mode_type
    assert flex.freq_hz[0] == 0.0  # the drive line still turns freely
    assert np.all((flex.energy_ratio >= 0) & (flex.energy_ratio <= 1 + 1e-9))
    n = flex.n_planets
    sun = flex.energy_ratio[:n].sum(axis=0)
    print(f"sun-side critical modes < 10 kHz: {flex.freq_hz[sun >= 0.2].round(0)} Hz, summed "
          f"sun-mesh ratio {sun[sun >= 0.2].round(3)}; rigid bodies: "
          f"{rigid.energy_ratio[:n].sum(axis=0).max():.3f} at most")
    # the criterion: modes below 10 kHz with most of their energy in the sun meshes
    # (summed sun-mesh energy ratio >= 0.2); the rigid-body model has none (0.03 at most)
    assert np.any(sun >= 0.2)
    assert rigid.energy_ratio[:n].sum(axis=0).max() < 0.2
    # the modes kept now hold a large share of each sun mesh's static compliance (measured
    # 0.44 against 0.04 for rigid bodies): the sun side is inside the 10 kHz basis
    assert np.all(flex.energy_ratio[:n].sum(axis=1) > 0.3)
    assert np.all(rigid.energy_ratio[:n].sum(axis=1) < 0.1)


def test_bundled_bearing_values_are_the_catalogue_formula(seed) -> None:
    # the ASSUMED bearing stiffnesses of neufond2019.toml are rolling_bearing_stiffness of the
    # bearings named in its comments, rounded to 2-3 digits (hence 3 %)
    ball = dict(kind="ball", n_elements=9, contact_angle_deg=10.0)
    expect = {
        "input": rolling_bearing_stiffness(**ball, element_diameter_m=9.525e-3,
                                           pitch_diameter_m=46e-3, axial_load_n=200.0),
        "output": rolling_bearing_stiffness(**ball, element_diameter_m=12.7e-3,
                                            pitch_diameter_m=60e-3, axial_load_n=300.0),
        "planet": rolling_bearing_stiffness(kind="roller", n_elements=20,
                                            element_diameter_m=3e-3, pitch_diameter_m=21e-3,
                                            radial_load_n=656.0, roller_length_m=12e-3,
                                            diametral_clearance_m=15e-6),
    }
    for b in drivetrain_params_from_gearset(seed).bearings:
        assert_allclose(b.stiffness.diagonal, expect[b.shaft].diagonal, rtol=0.03)


def test_radial_clearance_softens_a_roller_bearing() -> None:
    # the planet needle row of the bundled set: clearance concentrates the load on fewer
    # needles (Harris & Kotzalas 2007, ch. 7); at zero clearance the catalogue case
    kw = dict(kind="roller", n_elements=20, element_diameter_m=3e-3, pitch_diameter_m=21e-3,
              radial_load_n=656.0, roller_length_m=12e-3)
    k = [rolling_bearing_stiffness(**kw, diametral_clearance_m=c).radial_n_per_m
         for c in (0.0, 7e-6, 15e-6)]
    assert k[0] > k[1] > k[2]
    assert_allclose(k[2], 2.7e8, rtol=0.01)  # the value written in neufond2019.toml
    with pytest.raises(GearwhineInputError, match="diametral_clearance_m"):
        rolling_bearing_stiffness(**kw, diametral_clearance_m=-1e-6)


@pytest.mark.parametrize("edit,message", [
    (lambda d: d["input_shaft"].update(diameter_mm=3), "unknown key 'diameter_mm'"),
    (lambda d: d["bearings"][0].update(shaft="sun"), "shaft='sun'"),
    (lambda d: d["bearings"][0].update(position_mm=900.0), "beyond the input shaft"),
    (lambda d: d["bearings"][1].pop("radial_stiffness_n_per_m"), "radial_stiffness_n_per_m"),
    (lambda d: d["output_shaft"]["segments"][0].update(inner_diameter_mm=40.0),
     "inner_diameter_m"),
    (lambda d: d.update(bearings=[b for b in d["bearings"] if b["shaft"] != "output"]),
     "needs at least one"),
    (lambda d: d.pop("input_shaft"), "needs an \\[input_shaft\\] table"),
    (lambda d: d["planet_pin"].update(length_mm=-1.0), "length_mm"),
])
def test_bad_drivetrain_tables_name_the_value(seed_dict, edit, message) -> None:
    d = copy.deepcopy(seed_dict)
    edit(d)
    gs = gearset_from_dict(d, source="bad.toml")
    with pytest.raises(GearwhineInputError, match=message):
        drivetrain_params_from_gearset(gs)


# ------------------------------------------------------------------ full model (FE housing)


@pytest.fixture(scope="module")
def coarse_housing(seed):
    from gearwhine.simulate.modal import housing_params_from_gearset

    hp = housing_params_from_gearset(seed, grid_angles_deg=(0.0, 120.0, 240.0))
    return replace(hp, element_size_m=0.03, corner_grading=False)


def test_bore_rigid_operator_reproduces_rigid_motions(coarse_housing) -> None:
    # a rigid motion u = t + theta x (x - c) of the whole housing is returned exactly by the
    # least-squares fit of the bore surface (eq. D1's ingredient): round-off
    from gearwhine.simulate.housing import build_housing_model

    hm = build_housing_model(replace(coarse_housing, mounting="free"))
    t = np.array([1e-6, -2e-6, 3e-6])
    theta = np.array([4e-5, -5e-5, 6e-5])
    for side in ("in", "out"):
        op, c = hm.bore_rigid_operator(side)
        xyz = hm.node_xyz
        u = t[None, :] + np.cross(theta[None, :], xyz - c[None, :])
        got = op @ u.ravel()[hm.free_dofs]
        assert_allclose(got, np.r_[t, theta[:2]], rtol=1e-9, atol=1e-18)
        zc = 0.5 * coarse_housing.end_plate_thickness_m if side == "in" else (
            coarse_housing.length_m - 0.5 * coarse_housing.end_plate_thickness_m)
        # the centroid from the quadrature of the curved facets: 3e-8 m off the axis
        assert_allclose(c, [0.0, 0.0, zc], atol=1e-6)


# the 1e14 N/m ring support of the reference makes its dense static solve ill-conditioned
# (rcond 4e-18, as intended: a rigid ring); its compliance is not compared here
@pytest.mark.filterwarnings("ignore:An ill-conditioned matrix")
def test_full_model_with_stiff_housing_equals_the_grounded_drivetrain(seed, coarse_housing
                                                                      ) -> None:
    # A housing 1000x stiffer than steel holds the bearings' outer rings and the ring still:
    # the coupled FE model with the bearings in the bores (eq. D1) must give the lumped
    # drivetrain with its bearings on ground and a stiff ring support. Checks the bearing
    # coupling DOFs, the bore operators and the DOF bookkeeping of the shafts in the full
    # model; 1e-3: the near-rigid housing's residual compliance (as the rigid-body test).
    hp = replace(coarse_housing, youngs_modulus_pa=2.1e14)
    k_mesh = np.r_[np.full(3, 2.369e8), np.full(3, 3.097e8)]
    full = build_modal_basis(seed, housing=hp, mean_stiffness_n_per_m=k_mesh, fmax_hz=8000.0)
    p = lumped_params_from_gearset(seed, mean_stiffness_n_per_m=k_mesh)
    p = replace(p, bearing_stiffness_n_per_m={**p.bearing_stiffness_n_per_m, "ring": 1e14},
                torsional_stiffness_n_per_m={**p.torsional_stiffness_n_per_m, "ring": 1e14})
    lump = build_modal_basis(p, model="lumped", housing=hp, fmax_hz=8000.0,
                             drivetrain=drivetrain_params_from_gearset(seed))
    assert full.metadata["drivetrain"] and lump.metadata["drivetrain"]
    assert full.n_modes == lump.n_modes
    assert_allclose(full.freq_hz[1:], lump.freq_hz[1:], rtol=1e-3)
    assert full.mode_type.count("shaft") == lump.mode_type.count("shaft") > 0
    assert_allclose(full.energy_ratio.sum(axis=1), lump.energy_ratio.sum(axis=1), atol=2e-3)
    # the bearing-to-housing coupling DOFs are exposed (issue 11's sun-side transfer path)
    rows = full.metadata["bearing_couplings"]
    assert [r["bore"] for r in rows] == ["in", "in", "out", "out"]
    assert all(len(r["gear_dofs"]) == 5 and r["gear_dofs"][0].endswith(".ux") for r in rows)


# the static residual's solve with stiff supports was ill-conditioned (rcond 4e-18) before the
# rigid-body shift was scaled to K (housing._static_dense): a warning here is a regression
@pytest.mark.filterwarnings("error::scipy.linalg.LinAlgWarning")
def test_flexible_housing_only_lowers_the_grounded_drivetrain(seed, coarse_housing) -> None:
    # Why the full model's sun-side pair may lie ABOVE the lumped model's: not the housing.
    # Holding the housing still (every FE DOF = 0) turns the full model into the lumped
    # drivetrain with grounded bearings and a rigid ring; by Rayleigh's constraint theorem
    # every frequency of the full model is at most the constrained one (f_i <= f_i^c, i over
    # the constrained modes), so the bores can only lower the sun side. A bearing or mesh
    # spring assembled twice, or a bore coupling that stiffens, breaks this. The lumped
    # model's own ring sits on 5e9 N/m supports with its mass: softer than the FE ring, hence
    # its lower sun side. Tolerance: the 1e14 N/m ring support of the reference (1e-6) and the
    # eigen-solution's accuracy.
    k_mesh = np.r_[np.full(3, 2.16e8), np.full(3, 2.84e8)]
    fmax = 10_000.0
    full = build_modal_basis(seed, housing=coarse_housing, mean_stiffness_n_per_m=k_mesh,
                             fmax_hz=fmax)
    dt = drivetrain_params_from_gearset(seed)
    p = lumped_params_from_gearset(seed, mean_stiffness_n_per_m=k_mesh)
    rigid_ring = replace(
        p, bearing_stiffness_n_per_m={**p.bearing_stiffness_n_per_m, "ring": 1e14},
        torsional_stiffness_n_per_m={**p.torsional_stiffness_n_per_m, "ring": 1e14})
    bound = build_modal_basis(rigid_ring, model="lumped", fmax_hz=fmax, drivetrain=dt)
    lumped = build_modal_basis(p, model="lumped", fmax_hz=fmax, drivetrain=dt)
    nb = bound.n_modes
    assert full.n_modes >= nb
    assert np.all(full.freq_hz[:nb] <= bound.freq_hz[:nb] * (1 + 1e-5) + 1e-3)

    def sun_side(b):
        s = b.energy_ratio[:b.n_planets].sum(axis=0)
        return b.freq_hz[s >= 0.2].min()

    # the ring support is what puts the lumped sun side lower (measured 9443 against 9589 Hz).
    # (The "sun-side" frequency by a 0.2 energy threshold is not bounded itself: the housing
    # shares out the sun-mesh energy, on this coarse housing 9643 Hz is the first mode >= 0.2.)
    assert sun_side(lumped) < sun_side(bound)
