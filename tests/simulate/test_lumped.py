"""Lin & Parker 1999 lumped planetary model: published frequencies, mode structure, R_j."""

from __future__ import annotations

import math

import numpy as np
import pytest
import scipy.linalg as la
from numpy.testing import assert_allclose

from gearwhine.errors import GearwhineInputError
from gearwhine.simulate.lumped import (
    build_lumped_model,
    lumped_params_from_dict,
    lumped_params_from_gearset,
)

# Lin & Parker 1999 (J Vib Acoust 121:316, DOI 10.1115/1.2893982), Table 1 example system
# (also Lin's thesis, Table C.1): rotations as u = r theta.
LP_TABLE = {
    "pressure_angle_deg": {"sun": 24.6, "ring": 24.6},
    "mass_kg": {"sun": 0.4, "ring": 2.35, "carrier": 5.43, "planet": 0.66},
    "inertia_over_r2_kg": {"sun": 0.39, "ring": 3.0, "carrier": 6.29, "planet": 0.61},
    "mesh_stiffness_n_per_m": {"sun_planet": 5e8, "ring_planet": 5e8},
    "bearing_stiffness_n_per_m": {"sun": 1e8, "ring": 1e8, "carrier": 1e8, "planet": 1e8},
    "torsional_stiffness_n_per_m": {"sun": 0.0, "ring": 1e9, "carrier": 0.0},
}
# Published natural frequencies, Hz (Lin & Parker 1999 Table 2): rotational (single),
# translational (double), planet modes (multiplicity N - 3).
LP_ROTATIONAL = {
    3: [0.0, 1475.7, 1930.3, 2658.3, 7462.8, 11775.3],
    4: [0.0, 1536.6, 1970.6, 2625.7, 7773.6, 13071.1],
    5: [0.0, 1567.4, 2006.1, 2614.8, 8065.4, 14253.1],
}
LP_TRANSLATIONAL = {
    3: [743.2, 1102.4, 1896.0, 2276.4, 6986.3, 9647.9],
    4: [727.0, 1091.0, 1892.8, 2342.5, 7189.9, 10437.6],
    5: [710.0, 1072.0, 1888.1, 2425.3, 7382.4, 11172.3],
}
LP_PLANET = [1808.2, 5963.8, 6981.7]


def lp_params(n: int):
    return lumped_params_from_dict({"n_planets": n, **LP_TABLE})


def frequencies(model) -> np.ndarray:
    w2 = la.eigh(model.stiffness, model.mass, eigvals_only=True)
    return np.sqrt(np.clip(w2, 0.0, None)) / (2 * np.pi)


def published(n: int) -> np.ndarray:
    f = LP_ROTATIONAL[n] + 2 * LP_TRANSLATIONAL[n] + (n - 3) * LP_PLANET
    return np.sort(np.array(f))


@pytest.mark.parametrize("n", [3, 4, 5])
def test_lin_parker_1999_frequencies(n: int) -> None:
    f = frequencies(build_lumped_model(lp_params(n)))
    ref = published(n)
    assert f.shape == ref.shape == (3 * (n + 3),)
    # the published values have 5 significant digits; the target is 0.5 %
    assert_allclose(f[1:], ref[1:], rtol=5e-3)
    # the rigid-body rotation (sun and carrier torsionally free): 0 Hz to round-off
    assert abs(f[0]) < 1e-3 * f[1]


@pytest.mark.parametrize("n", [3, 4, 5])
def test_lin_parker_mode_structure(n: int) -> None:
    from gearwhine.simulate.modal import build_modal_basis

    basis = build_modal_basis(lp_params(n), model="lumped", fmax_hz=20_000.0)
    f, types = basis.freq_hz, np.array(basis.mode_type)
    assert basis.n_modes == 3 * (n + 3)
    # multiplicities: group equal frequencies (1e-6 relative: round-off of eigh)
    groups: list[list[int]] = []
    for k in range(f.size):
        if groups and abs(f[k] - f[groups[-1][0]]) <= 1e-6 * max(f[k], 1.0):
            groups[-1].append(k)
        else:
            groups.append([k])
    mult = {"rotational": 1, "translational": 2, "planet": n - 3}
    for g in groups:
        kinds = set(types[g])
        assert len(kinds) == 1, f"mixed family at {f[g[0]]:.1f} Hz: {kinds}"
        kind = kinds.pop()
        assert len(g) == mult[kind], f"{kind} mode at {f[g[0]]:.1f} Hz has multiplicity {len(g)}"
    assert (types == "rotational").sum() == 6
    assert (types == "translational").sum() == 12
    assert (types == "planet").sum() == 3 * (n - 3)
    # the families carry the published frequencies
    assert_allclose(np.unique(np.round(f[types == "translational"], 3))[:6],
                    LP_TRANSLATIONAL[n], rtol=5e-3)


@pytest.mark.parametrize("n", [3, 4, 5])
@pytest.mark.parametrize("z_sun", [27, 28, 30, 31])
def test_parker_2000_mode_excitation_rule(n: int, z_sun: int) -> None:
    # Parker 2000 (J Sound Vib 236:561, DOI 10.1006/jsvi.1999.2859): with equally spaced planets
    # the l-th mesh harmonic has planet-to-planet phase 2 pi l Zs n / N; it excites only the
    # rotational modes when l Zs = 0 (mod N), only the translational modes when
    # l Zs = +-1 (mod N), otherwise only the planet modes. Projected phased mesh vectors must
    # vanish (to round-off) on every other family.
    model = build_lumped_model(lp_params(n))
    w2, phi = la.eigh(model.stiffness, model.mass)
    from gearwhine.simulate.modal import build_modal_basis

    types = np.array(build_modal_basis(lp_params(n), model="lumped",
                                       fmax_hz=20_000.0).mode_type)
    r = model.structural_vectors
    for harmonic in range(1, 2 * n + 1):
        phase = np.exp(-2j * np.pi * harmonic * z_sun * np.arange(n) / n)
        # sun-side and ring-side excitation (ring phase with Zr = -Zs mod N: assembly rule),
        # with an arbitrary relative weight/phase between the two sides
        force = phase @ r[:n] + 0.7 * np.exp(0.3j) * np.conj(phase) @ r[n:]
        proj = np.abs(phi.T @ force)
        k = (harmonic * z_sun) % n
        family = "rotational" if k == 0 else ("translational" if k in (1, n - 1) else "planet")
        scale = np.abs(phi.T @ np.abs(r).sum(axis=0)).max()
        excited = proj > 1e-9 * scale
        assert np.all(types[excited] == family), (harmonic, k, set(types[excited]))
        assert excited.any()


def test_rigid_rotation_deflects_no_mesh() -> None:
    # Rotating the whole set rigidly by theta (sun, ring, carrier, planets: orbit and spin) is a
    # motion without mesh deflection: r_bs + r_bp = a cos(alpha_s), r_br - r_bp = a cos(alpha_r)
    # with the geometry's operating pressure angles. Round-off level.
    from gearwhine.simulate.gearset import load_gearset

    p = lumped_params_from_gearset(load_gearset("neufond2019"))
    m = build_lumped_model(p)
    x = np.zeros(m.n_dof)
    rd = p.radii_m
    x[m.dof_index("sun.u")] = rd["sun_base"]
    x[m.dof_index("ring.u")] = rd["ring_base"]
    x[m.dof_index("carrier.u")] = rd["carrier"]
    for i in range(p.n_planets):
        x[m.dof_index(f"planet{i}.eta")] = rd["carrier"]
        x[m.dof_index(f"planet{i}.u")] = rd["planet_base"]
    assert_allclose(m.structural_vectors @ x, 0.0, atol=1e-12)


def test_lin_parker_1999_static_load_sharing() -> None:
    # Under a sun torque with the carrier held, both meshes of every planet carry the same
    # compressive load (planet torque balance) and the planets share it equally.
    p = lp_params(4)
    m = build_lumped_model(p)
    k = m.stiffness.copy()
    ic = m.dof_index("carrier.u")
    k[ic, ic] += 1e12  # hold the carrier
    f = np.zeros(m.n_dof)
    f[m.dof_index("sun.u")] = 100.0  # N along the sun's base circle
    x = np.linalg.solve(k, f)
    load = p.mesh_stiffness_n_per_m * (m.structural_vectors @ x)
    assert np.all(load > 0)
    # 1e-6: the carrier hold spring is finite (1e12 vs 5e8 N/m)
    assert_allclose(load, load[0], rtol=1e-6)
    assert_allclose(load[:4].sum() * math.cos(0.0), 100.0 / 1.0, rtol=1e-6)


def test_matrices_symmetric_positive() -> None:
    m = build_lumped_model(lp_params(3))
    assert_allclose(m.stiffness, m.stiffness.T, atol=0)
    assert np.linalg.eigvalsh(m.stiffness).min() > -1e-6 * np.abs(m.stiffness).max()
    assert_allclose(m.stiffness_mesh.sum(axis=0),
                    (m.structural_vectors.T * m.params.mesh_stiffness_n_per_m)
                    @ m.structural_vectors, rtol=1e-12, atol=1e-3)


def test_lumped_table_errors() -> None:
    with pytest.raises(GearwhineInputError, match="unknown key"):
        lumped_params_from_dict({"n_planets": 3, **LP_TABLE, "damping": 0.1})
    with pytest.raises(GearwhineInputError, match="lacks the key 'mass_kg'"):
        lumped_params_from_dict({k: v for k, v in {"n_planets": 3, **LP_TABLE}.items()
                                 if k != "mass_kg"})
    bad = {**LP_TABLE, "mass_kg": {**LP_TABLE["mass_kg"], "sun": "heavy"}}
    with pytest.raises(GearwhineInputError, match=r"mass_kg.sun='heavy'"):
        lumped_params_from_dict({"n_planets": 3, **bad})
    with pytest.raises(GearwhineInputError, match="n_planets"):
        lumped_params_from_dict({"n_planets": 0, **LP_TABLE})
    with pytest.raises(GearwhineInputError, match=r"mesh_stiffness_n_per_m lacks \['ring_planet'"):
        lumped_params_from_dict({"n_planets": 3, **LP_TABLE,
                                 "mesh_stiffness_n_per_m": {"sun_planet": 1e8}})


def test_partial_lumped_table_overrides_geometry() -> None:
    import dataclasses
    from types import MappingProxyType

    from gearwhine.simulate.gearset import load_gearset

    gs = load_gearset("neufond2019")
    base = lumped_params_from_gearset(gs)
    extra = dict(gs.extra)
    extra["lumped"] = MappingProxyType({"mass_kg": {"sun": 1.5},
                                        "mesh_stiffness_n_per_m": {"ring_planet": 7e8}})
    p = lumped_params_from_gearset(dataclasses.replace(gs, extra=extra))
    assert p.mass_kg["sun"] == 1.5 and p.mass_kg["planet"] == base.mass_kg["planet"]
    assert_allclose(p.mesh_stiffness_n_per_m[3:], 7e8, rtol=0)
    assert_allclose(p.mesh_stiffness_n_per_m[:3], base.mesh_stiffness_n_per_m[:3], rtol=0)
    assert p.has_motor and p.has_brake  # partial table: bench inertias stay
    extra["lumped"] = MappingProxyType({"n_planets": 4})
    with pytest.raises(GearwhineInputError, match="differs from the gear set"):
        lumped_params_from_gearset(dataclasses.replace(gs, extra=extra))
