"""Multi-mesh loaded contact of the planetary set per sun position (eq. 9-18).

All 2N meshes are solved at once with the paper's assumptions (Neufond et al. 2019,
DOI 10.1177/0954406219853313): rigid carrier turning about its theoretical axis, perfect planet
pivots, ring fixed. For each sun position the node loads P_j (slices of the contact lines of
mesh j) and the mesh approaches (STE) delta_j minimise the energy of eq. 14/18,

    min  sum_j ( 1/2 P_j^T H_j P_j + e_j^T P_j )
    s.t. P_j >= 0,                          (eq. 13)
         sum_{n<N} 1^T P_n = F_T,          (eq. 15; eq. 16 follows with eq. 17)
         1^T P_n = 1^T P_{n+N},  n < N,    (eq. 17: each planet passes its load to the ring)

whose KKT conditions are the contact equations (eq. 9, 10, 13) with the multipliers delta_j:
H_j P_j + e_j - delta_j >= 0 complementary to P_j >= 0, and delta_n + delta_{n+N} = delta, the
same for every planet (eq. 11). H_j is block diagonal over tooth pairs
(:mod:`gearwhine.simulate.compliance`), so for a given set of loaded nodes (the active set) the
solution is exact and cheap: per block u = H^-1 1, v = H^-1 e give mesh j the affine law
F_j = a_j delta_j - c_j (a_j = 1^T u, c_j = 1^T v); per planet the two meshes in series give
F_n = k_n delta - d_n; sum_n F_n = F_T gives delta.

The active set is found by block principal pivoting (Judice & Pires 1994, Comput Oper Res
21:587, DOI 10.1016/0305-0548(94)90106-6; Kim & Park 2011, SIAM J Sci Comput 33:3261,
DOI 10.1137/110821172): all infeasible nodes (loaded with P < 0, or unloaded with a negative gap)
are exchanged at once while their number decreases, with Murty's single-exchange rule as the
finite-termination backup. Complementarity is exact (no penalty): at the solution each node has
either P = 0 and gap >= 0, or gap = 0 to rounding. All sun positions are solved together:
the batched block solves are numpy ``linalg.solve`` calls over (positions, meshes, pairs).

Mesh j's contact lines: tooth pair i of mesh j at progress fraction p_j (of a mesh period) sits
s = (frac(p_j) + i_0 + i) p_bt - z tan(beta_b) along its path of contact (z across the face
width), i_0 the first pair whose line meets the candidate zone at that position (0 for the
theoretical path of a spur or right-hand helical set). p_j follows from the sun position phi
(fraction of a mesh period) and the phases of :mod:`gearwhine.simulate.phasing`. With
``contact="theoretical"`` a node can carry load only within the theoretical path
(0 <= s <= g_alpha: the pre-issue-12 model). With
``contact="extended"`` the candidate nodes reach beyond both ends of the path, as far as the
tip edge of a tooth can touch its mate's flank (:mod:`gearwhine.simulate.flank`); their initial
gap is the exact tip-edge separation, so a loaded, deflected pair enters contact early and
leaves late, decided by the same complementarity solve as the rest of the loaded zone.
Compliances of extended nodes are those of the nearest end of the path (tip load).
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass, field

import numpy as np
from numpy.typing import NDArray

from gearwhine.errors import GearwhineInputError
from gearwhine.simulate.compliance import MeshCompliance, mesh_compliance, pasternak_compliance
from gearwhine.simulate.flank import (
    FlankGapTable,
    flank_gap_tables,
    lead_gap_m,
    mesh_gears,
    profile_relief_m,
)
from gearwhine.simulate.gearset import GearSet
from gearwhine.simulate.geometry import Geometry, compute_geometry
from gearwhine.simulate.phasing import mesh_phases

__all__ = [
    "ContactModel",
    "ContactSolution",
    "build_contact_model",
    "mesh_nodes",
    "assemble_compliance",
    "assemble_coupled_compliance",
    "solve_contact",
    "solve_mesh_contact",
    "solve_contact_levels",
    "contact_qp_dense",
    "solve_contact_scipy",
    "sun_mesh_total_force_n",
]

_KINDS = ("sun_planet", "planet_ring")


def sun_mesh_total_force_n(gs: GearSet, geo: Geometry, output_torque_nm: float) -> float:
    """F_T (eq. 15): total load along the sun-planet lines of action for an output (carrier)
    torque, lossless: T_sun = T_out Zs / (Zs + Zr), F_T = T_sun / r_bs (N)."""
    zs, zr = gs.sun.teeth, gs.ring.teeth
    return output_torque_nm * zs / (zs + zr) / geo.sun.base_radius_m


@dataclass(frozen=True, slots=True, kw_only=True)
class ContactModel:
    """Everything the contact solver needs that does not depend on the sun position.

    Attributes
    ----------
    gearset : GearSet
    geometry : Geometry
    compliance : tuple of MeshCompliance
        (sun-planet, planet-ring) tables.
    n_planets, n_slices, n_pairs : int
    slice_z_m : ndarray (n_slices,)
        Slice centres across the face width, from -b/2 to b/2.
    slice_width_m : float
    mesh_phase_offset : ndarray (2N,)
        Progress of mesh j at sun position 0, fraction of a mesh period.
    error_gap_m : ndarray (2N, n_slices)
        Gap of each mesh from the per-planet errors (position, run-out, tooth, lead), m.
    contact : {"theoretical", "extended"}
        Where nodes may carry load (see module docstring).
    flank_gaps : (FlankGapTable, FlankGapTable) or None
        Profile gap tables of both mesh types (``contact="extended"``).
    extension_m : ndarray (2, 2)
        Per mesh type, the candidate zone beyond the (start, end) of the theoretical path, m.
    pair_offset : int
        Kept for compatibility (0): the pair axis of :func:`mesh_nodes` starts, per position
        and mesh, at the first pair whose contact line meets the candidate zone.
    body : tuple or None
        Body-coupling data per mesh type (:mod:`gearwhine.simulate.sector`), or None.
    """

    gearset: GearSet
    geometry: Geometry
    compliance: tuple[MeshCompliance, MeshCompliance]
    n_planets: int
    n_slices: int
    n_pairs: int
    slice_z_m: NDArray[np.float64]
    slice_width_m: float
    mesh_phase_offset: NDArray[np.float64]
    error_gap_m: NDArray[np.float64]
    contact: str = "theoretical"
    flank_gaps: tuple[FlankGapTable, FlankGapTable] | None = None
    extension_m: NDArray[np.float64] = field(default_factory=lambda: np.zeros((2, 2)))
    pair_offset: int = 0
    body: tuple | None = None

    def __post_init__(self) -> None:
        for name in ("slice_z_m", "mesh_phase_offset", "error_gap_m", "extension_m"):
            a = np.array(getattr(self, name), dtype=float)
            a.setflags(write=False)
            object.__setattr__(self, name, a)

    @property
    def n_meshes(self) -> int:
        return 2 * self.n_planets


def _error_gaps(gs: GearSet, geo: Geometry, z: NDArray) -> NDArray:
    """Gap (m) per mesh and slice from the per-planet errors; see PlanetErrors for signs."""
    n = gs.n_planets
    er = gs.errors
    a_s, a_r = geo.operating_pressure_angles_rad
    b = gs.face_width_m
    out = np.zeros((2 * n, z.size))
    for k in range(n):
        # planet displacement u in (radial outward, tangential forward) of the carrier frame
        u_rad = er.planet_radial_error_m[k]
        u_tan = -er.planet_position_error_m[k]          # lagging pin = backwards
        ecc = er.planet_runout_m[k]
        ph = er.planet_runout_phase_rad[k]
        u_rad += ecc * math.cos(ph)
        u_tan += ecc * math.sin(ph)
        # force on the planet from the sun: (sin a_s, cos a_s); from the ring: (-sin a_r, cos a_r)
        gap_s = u_rad * math.sin(a_s) + u_tan * math.cos(a_s)
        gap_r = -u_rad * math.sin(a_r) + u_tan * math.cos(a_r)
        out[k] = gap_s + er.sun_mesh_tooth_error_m[k] + er.sun_mesh_lead_error_m[k] * z / b
        out[n + k] = gap_r + er.ring_mesh_tooth_error_m[k] + er.ring_mesh_lead_error_m[k] * z / b
    return out


def build_contact_model(
    gs: GearSet,
    *,
    n_slices: int | None = None,
    contact: str | None = None,
    body_coupling: str | None = None,
    body_influence=None,
) -> ContactModel:
    """Prepare geometry, compliance tables, phases and error gaps of ``gs``.

    Parameters
    ----------
    gs : GearSet
    n_slices : int, optional
        Slices per contact line (default ``gs.model.n_slices``).
    contact : {"extended", "theoretical"}, optional
        Default ``gs.model.contact``.
    body_coupling : {"sector", "none"}, optional
        Default ``gs.model.body_coupling``.
    body_influence : callable, optional
        ``f(spec: SectorSpec) -> SectorInfluence`` used for the sector influence coefficients
        (a cache at the edge, e.g. :func:`gearwhine.io.sector_cache.sector_influence_cached`);
        default :func:`gearwhine.simulate.sector.sector_influence` (memoised in-process).
    """
    ns = gs.model.n_slices if n_slices is None else int(n_slices)
    if ns < 1:
        raise GearwhineInputError(f"{n_slices=} must be >= 1")
    mode = gs.model.contact if contact is None else contact
    if mode not in ("extended", "theoretical"):
        raise GearwhineInputError(f"{contact=} must be 'extended' or 'theoretical'")
    body_mode = gs.model.body_coupling if body_coupling is None else body_coupling
    if body_mode not in ("sector", "none"):
        raise GearwhineInputError(f"{body_coupling=} must be 'sector' or 'none'")
    geo = compute_geometry(gs)
    comp = (mesh_compliance(gs, geo, "sun_planet"), mesh_compliance(gs, geo, "planet_ring"))
    b = gs.face_width_m
    dz = b / ns
    z = -b / 2 + dz * (np.arange(ns) + 0.5)
    zc = z + b / 2
    tan_bb = math.tan(geo.base_helix_angle_rad)
    sh = zc * tan_bb
    sh_min, sh_max = float(min(sh.min(), 0.0)), float(max(sh.max(), 0.0))
    tables = None
    ext = np.zeros((2, 2))
    if mode == "extended":
        tables = flank_gap_tables(gs, geo)
        ext = np.array([t.extension_m for t in tables])
    pb = geo.base_pitch_m
    # pairs whose contact lines can meet the candidate zone (length Z, line spread W across the
    # face): at most floor((Z + W) / p_b) + 1 at any position; mesh_nodes starts each mesh's
    # pair axis at its first such pair
    n_pairs = max(
        int(math.floor((geo.mesh(k).path_length_m + ext[m_idx].sum() + sh_max - sh_min) / pb))
        + 1 for m_idx, k in enumerate(_KINDS)
    )
    ph = mesh_phases(gs, geo)
    body = None
    if body_mode == "sector":
        from gearwhine.simulate.sector import mesh_body_coupling

        body = mesh_body_coupling(gs, geo, body_influence)
        # the loaded tooth's own structural compliance from the same FE, at Weber's reference
        # point (sector.py); Weber's Hertz term stays the local part
        comp = tuple(dataclasses.replace(c, structural_m2_per_n=bc.self_compliance(c.roll_m))
                     for c, bc in zip(comp, body, strict=True))
    return ContactModel(
        gearset=gs, geometry=geo, compliance=comp, n_planets=gs.n_planets, n_slices=ns,
        n_pairs=n_pairs, slice_z_m=z, slice_width_m=dz,
        mesh_phase_offset=ph.mesh_progress_offset, error_gap_m=_error_gaps(gs, geo, z),
        contact=mode, flank_gaps=tables, extension_m=ext, body=body,
    )


def _modification_gap(model: ContactModel, kind: str, rho: NDArray, z: NDArray) -> NDArray:
    """Gap from both gears' profile modifications at the conjugate point (planet roll ``rho``,
    theoretical contact) and their lead modifications at face position z."""
    gap = np.zeros_like(rho)
    for g, _, mod, _, roll_of, start in mesh_gears(model.gearset, model.geometry, kind):
        gap += profile_relief_m(mod, g, roll_of(rho), start)
    return gap + _lead_gap(model, kind, z)


def _lead_gap(model: ContactModel, kind: str, z: NDArray) -> NDArray:
    out = np.zeros_like(z)
    for _, _, mod, _, _, _ in mesh_gears(model.gearset, model.geometry, kind):
        out = out + lead_gap_m(mod, z, model.gearset.face_width_m)
    return out


def mesh_nodes(model: ContactModel, phase: NDArray) -> tuple[NDArray, NDArray, NDArray]:
    """Contact-line nodes of all meshes at sun positions ``phase``.

    Parameters
    ----------
    model : ContactModel
    phase : ndarray (n_pos,)
        Sun positions as fractions of one mesh period.

    Returns
    -------
    roll_m : ndarray (n_pos, 2N, n_pairs, n_slices)
        Planet roll length of every node's conjugate point (m), NaN where the node cannot
        carry load (outside the theoretical path, or outside the extended zone).
    in_path : ndarray of bool, same shape
        Nodes that can carry load: the theoretical path, plus the extension beyond it with
        ``contact="extended"``.
    gap_m : ndarray, same shape
        Initial gaps e (tip-edge geometry, micro-geometry, errors), m (0 elsewhere).
    """
    phase = np.asarray(phase, dtype=float)
    geo = model.geometry
    n = model.n_planets
    pb = geo.base_pitch_m
    tan_bb = math.tan(geo.base_helix_angle_rad)
    zc = model.slice_z_m + model.gearset.face_width_m / 2  # 0..b
    prog = phase[:, None] + model.mesh_phase_offset[None, :]          # (n_pos, 2N)
    frac = prog - np.floor(prog)
    i = np.arange(model.n_pairs)
    sh = zc * tan_bb
    sh_min = float(min(sh.min(), 0.0))
    u0 = np.repeat(model.extension_m[:, 0], n)                        # (2N,)
    i0 = np.ceil((-u0[None, :] + sh_min) / pb - frac - 1e-12)          # (n_pos, 2N)
    s = ((frac + i0)[:, :, None] + i[None, None, :])[..., None] * pb - sh[None, None, None, :]
    roll = np.empty_like(s)
    in_path = np.empty(s.shape, dtype=bool)
    gap = np.zeros_like(s)
    for m_idx, kind in enumerate(_KINDS):
        mesh = geo.mesh(kind)
        sl = slice(m_idx * n, (m_idx + 1) * n)
        ss = s[:, sl]
        u0, u1 = model.extension_m[m_idx]
        ok = (ss >= -u0) & (ss <= mesh.path_length_m + u1)
        rho = mesh.path_start_m + mesh.direction * ss
        zz = np.broadcast_to(model.slice_z_m, rho.shape)
        if model.flank_gaps is None:
            e = _modification_gap(model, kind, rho, zz)
        else:
            e = model.flank_gaps[m_idx](rho) + _lead_gap(model, kind, zz)
        gap[:, sl] = np.where(ok, e, 0.0)
        roll[:, sl] = np.where(ok, rho, np.nan)
        in_path[:, sl] = ok
    gap += np.where(in_path, model.error_gap_m[None, :, None, :], 0.0)
    return roll, in_path, gap


def assemble_compliance(
    model: ContactModel, roll_m: NDArray, in_path: NDArray, load_intensity_n_per_m: NDArray
) -> NDArray:
    """Compliance blocks H of every tooth pair (eq. 9), m/N.

    Parameters
    ----------
    model : ContactModel
    roll_m, in_path : ndarray (n_pos, 2N, n_pairs, n_slices)
        From :func:`mesh_nodes`.
    load_intensity_n_per_m : array_like (2,)
        Load per unit contact length at which the Hertzian compliance is linearised, per mesh
        type (sun-planet, planet-ring), N/m.

    Returns
    -------
    ndarray (n_pos, 2N, n_pairs, n_slices, n_slices)
        Symmetric positive definite per pair; identity-padded for nodes outside the path.
    """
    h = _structural_pairs(model, roll_m, in_path)
    return _finish_pairs(h, _hertz_diagonal(model, roll_m, in_path, load_intensity_n_per_m),
                         in_path)


def _structural_pairs(model: ContactModel, roll_m: NDArray, in_path: NDArray) -> NDArray:
    """Tooth (bending, shear, compression, foundation) compliance blocks per pair, m/N."""
    n = model.n_planets
    dz = model.slice_width_m
    ns = model.n_slices
    out = np.empty(roll_m.shape + (ns,))
    for m_idx, comp in enumerate(model.compliance):
        sl = slice(m_idx * n, (m_idx + 1) * n)
        rho = np.where(in_path[:, sl], roll_m[:, sl], comp.roll_m[0])
        ct = comp.tooth_m2_per_n(rho)                                 # (2, ...)
        lam = comp.coupling_length_m
        out[:, sl] = pasternak_compliance(ct[0], dz, lam) + pasternak_compliance(ct[1], dz, lam)
    return out


def _hertz_diagonal(model: ContactModel, roll_m: NDArray, in_path: NDArray, w_n_per_m
                    ) -> NDArray:
    """Secant Hertz compliance c_H / dz of every node (m/N), shape of ``roll_m``."""
    n = model.n_planets
    w = np.asarray(w_n_per_m, dtype=float)
    out = np.empty(roll_m.shape)
    for m_idx, comp in enumerate(model.compliance):
        sl = slice(m_idx * n, (m_idx + 1) * n)
        rho = np.where(in_path[:, sl], roll_m[:, sl], comp.roll_m[0])
        out[:, sl] = comp.hertz_m2_per_n(rho, w[m_idx]) / model.slice_width_m
    return out


def _finish_pairs(h: NDArray, hertz: NDArray, in_path: NDArray) -> NDArray:
    """Add the Hertz diagonal; decouple nodes outside the path (identity scaled like the
    diagonal)."""
    ns = h.shape[-1]
    idx = np.arange(ns)
    out = h.copy()
    out[..., idx, idx] += hertz
    scale = np.nanmean(np.where(in_path, np.diagonal(out, axis1=-2, axis2=-1), np.nan))
    m = in_path[..., :, None] & in_path[..., None, :]
    out = np.where(m, out, 0.0)
    diag = out[..., idx, idx]
    out[..., idx, idx] = np.where(in_path, diag, scale)
    return out


def assemble_coupled_compliance(
    model: ContactModel, roll_m: NDArray, in_path: NDArray, load_intensity_n_per_m: NDArray
) -> NDArray:
    """Compliance of all pairs of each mesh coupled through the gear bodies, m/N.

    The per-pair blocks of :func:`assemble_compliance` on the diagonal, the sector-FE
    inter-tooth terms (:mod:`gearwhine.simulate.sector`) off it; without body coupling the
    off-diagonal blocks are zero (the same solution as the block-diagonal form).

    Returns
    -------
    ndarray (n_pos, 2N, 1, n_pairs * n_slices, n_pairs * n_slices)
        One block per mesh (the solver's "pair" axis has length 1).
    """
    struct = _coupled_structure(model, roll_m, in_path)
    return _finish_pairs(struct, _hertz_diagonal(model, roll_m, in_path, load_intensity_n_per_m)
                         .reshape(struct.shape[:-1]), _flat(in_path))


def _flat(a: NDArray) -> NDArray:
    return a.reshape(a.shape[:2] + (1, a.shape[2] * a.shape[3]))


def _coupled_structure(model: ContactModel, roll_m: NDArray, in_path: NDArray) -> NDArray:
    h = _structural_pairs(model, roll_m, in_path)
    k, m2, n_p, n_s, _ = h.shape
    full = np.zeros((k, m2, n_p, n_s, n_p, n_s))
    for i in range(n_p):
        full[:, :, i, :, i, :] = h[:, :, i]
    if model.body is not None:
        n = model.n_planets
        for m_idx, bc in enumerate(model.body):
            sl = slice(m_idx * n, (m_idx + 1) * n)
            full[:, sl] += bc.blocks(roll_m[:, sl], in_path[:, sl], model.slice_width_m,
                                     model.gearset.face_width_m)
    return full.reshape(k, m2, 1, n_p * n_s, n_p * n_s)


def solve_mesh_contact(
    model: ContactModel, roll_m: NDArray, in_path: NDArray, gap_m: NDArray,
    total_force_n: float, load_intensity_n_per_m: NDArray, *, active0: NDArray | None = None,
    chunk: int = 128,
) -> ContactSolution:
    """Assemble and solve the contact of all meshes at the positions of ``roll_m``.

    Without body coupling this is :func:`assemble_compliance` + :func:`solve_contact`; with it
    the coupled blocks of :func:`assemble_coupled_compliance` are solved in chunks of
    ``chunk`` positions (memory), and the results are returned in the per-pair shapes.
    """
    return solve_contact_levels(model, roll_m, in_path, gap_m, [total_force_n],
                                [load_intensity_n_per_m], active0=active0, chunk=chunk)[0]


def solve_contact_levels(
    model: ContactModel, roll_m: NDArray, in_path: NDArray, gap_m: NDArray,
    total_forces_n, load_intensities_n_per_m, *, active0: NDArray | None = None,
    chunk: int = 128, warm_start: bool = True,
) -> list[ContactSolution]:
    """Solve the contact at several load levels over the same positions.

    The structural compliance (teeth, body coupling) is assembled once per chunk of positions
    and shared by the levels; only the Hertz diagonal (load dependent, secant) changes. Levels
    after the first start from the first level's loaded set (``warm_start``).

    Returns
    -------
    list of ContactSolution, one per level, in the per-pair shapes of ``roll_m``.
    """
    k = roll_m.shape[0]
    shp = roll_m.shape
    n = model.n_planets
    coupled = model.body is not None
    step = chunk if coupled else k
    out: list[list[ContactSolution]] = [[] for _ in total_forces_n]
    for a in range(0, k, max(step, 1)):
        sl = slice(a, min(a + step, k))
        r, ip, e = roll_m[sl], in_path[sl], gap_m[sl]
        if coupled:
            struct = _coupled_structure(model, r, ip)
            ipf, ef = _flat(ip), _flat(e)
        else:
            struct = _structural_pairs(model, r, ip)
            ipf, ef = ip, e
        first = None
        for lvl, (ft, w) in enumerate(zip(total_forces_n, load_intensities_n_per_m,
                                          strict=True)):
            hz = _hertz_diagonal(model, r, ip, w).reshape(ipf.shape)
            h = _finish_pairs(struct, hz, ipf)
            a0 = None
            if lvl == 0 and active0 is not None:
                a0 = active0[sl].reshape(ipf.shape)
            elif lvl > 0 and warm_start:
                a0 = first.load_n > 0
            sol = solve_contact(h, ef, ipf, ft, n, active0=a0)
            if lvl == 0:
                first = sol
            out[lvl].append(sol)
    res = []
    for parts in out:
        res.append(ContactSolution(
            load_n=np.concatenate([q.load_n for q in parts]).reshape(shp),
            approach_m=np.concatenate([q.approach_m for q in parts]),
            mesh_force_n=np.concatenate([q.mesh_force_n for q in parts]),
            tangent_stiffness_n_per_m=np.concatenate(
                [q.tangent_stiffness_n_per_m for q in parts]),
            total_approach_m=np.concatenate([q.total_approach_m for q in parts]),
            n_iter=max(q.n_iter for q in parts), converged=all(q.converged for q in parts),
            max_complementarity_violation=max(q.max_complementarity_violation
                                              for q in parts),
        ))
    return res


@dataclass(frozen=True, slots=True, kw_only=True)
class ContactSolution:
    """Static equilibrium of all meshes at a batch of sun positions.

    Attributes
    ----------
    load_n : ndarray (n_pos, 2N, n_pairs, n_slices)
        Node loads P (N), 0 where unloaded or outside the path.
    approach_m : ndarray (n_pos, 2N)
        Mesh approaches delta_j = STE of each mesh along its line of action (m).
    mesh_force_n : ndarray (n_pos, 2N)
        F_j = 1^T P_j (N).
    tangent_stiffness_n_per_m : ndarray (n_pos, 2N)
        a_j = 1^T H_S^-1 1 = dF_j / d delta_j at the fixed active set (N/m).
    total_approach_m : ndarray (n_pos,)
        delta = delta_n + delta_{n+N} (eq. 11).
    n_iter : int
    converged : bool
    max_complementarity_violation : float
        Largest max(-P, -gap) residual scaled to N and m.
    """

    load_n: NDArray[np.float64]
    approach_m: NDArray[np.float64]
    mesh_force_n: NDArray[np.float64]
    tangent_stiffness_n_per_m: NDArray[np.float64]
    total_approach_m: NDArray[np.float64]
    n_iter: int
    converged: bool
    max_complementarity_violation: float


def _active_solve(h, e, act, total_force, n):
    """Exact solution of the equality-constrained problem for a given active set."""
    ns = h.shape[-1]
    a = act.astype(float)
    idx = np.arange(ns)
    hm = h * (a[..., :, None] * a[..., None, :])
    hm[..., idx, idx] += 1.0 - a
    rhs = np.stack([a, a * e], axis=-1)
    x = np.linalg.solve(hm, rhs)
    u, v = x[..., 0], x[..., 1]
    aj = u.sum(axis=(-1, -2))                                         # (K, 2N)
    cj = v.sum(axis=(-1, -2))
    a_s, a_r = aj[:, :n], aj[:, n:]
    c_s, c_r = cj[:, :n], cj[:, n:]
    den = a_s + a_r
    safe = np.where(den > 0, den, 1.0)
    k_n = np.where(den > 0, a_s * a_r / safe, 0.0)
    d_n = np.where(den > 0, (a_s * c_r + a_r * c_s) / safe, 0.0)
    ksum = k_n.sum(axis=1)
    delta = (total_force + d_n.sum(axis=1)) / np.where(ksum > 0, ksum, np.nan)
    f_n = k_n * delta[:, None] - d_n
    # split of delta between the two meshes of each planet
    big = np.where(act, np.inf, e)
    emin = np.where(np.isfinite(np.min(np.where(act, np.inf, e), axis=(-1, -2))),
                    np.min(big, axis=(-1, -2)), 0.0)
    d_s = np.where(
        a_s > 0, (f_n + c_s) / np.where(a_s > 0, a_s, 1.0),
        np.where(a_r > 0, delta[:, None] - (f_n + c_r) / np.where(a_r > 0, a_r, 1.0),
                 emin[:, :n] - 0.5 * (emin[:, :n] + emin[:, n:] - delta[:, None])),
    )
    d_j = np.concatenate([d_s, delta[:, None] - d_s], axis=1)         # (K, 2N)
    p = d_j[:, :, None, None] * u - v
    return p, d_j, delta, aj


def solve_contact(
    h: NDArray,
    e: NDArray,
    in_path: NDArray,
    total_force_n: float | NDArray,
    n_planets: int,
    *,
    active0: NDArray | None = None,
    max_iter: int = 200,
    rtol: float = 1e-12,
) -> ContactSolution:
    """Solve the multi-mesh contact QP (eq. 14-18) at a batch of positions.

    Parameters
    ----------
    h : ndarray (K, 2N, P, S, S)
        Compliance blocks (m/N) from :func:`assemble_compliance`.
    e : ndarray (K, 2N, P, S)
        Initial gaps (m).
    in_path : ndarray of bool (K, 2N, P, S)
        Nodes that can carry load.
    total_force_n : float or ndarray (K,)
        F_T, total sun-mesh load (N, > 0).
    n_planets : int
    active0 : ndarray of bool, optional
        Initial active set (warm start); default every node in the path.
    max_iter : int
    rtol : float
        Feasibility tolerance relative to the node-load and approach scales.

    Returns
    -------
    ContactSolution
    """
    n = int(n_planets)
    k_pos = h.shape[0]
    ft = np.broadcast_to(np.asarray(total_force_n, dtype=float), (k_pos,)).copy()
    if not np.all(ft > 0):
        raise GearwhineInputError(f"total_force_n={total_force_n!r} must be > 0")
    act = in_path.copy() if active0 is None else (active0 & in_path)
    shape = in_path.shape
    flat_len = int(np.prod(shape[1:]))
    best = np.full(k_pos, np.iinfo(np.int64).max)
    backup = np.full(k_pos, 3)
    p = np.zeros(shape)
    d_j = np.zeros((k_pos, 2 * n))
    delta = np.zeros(k_pos)
    aj = np.zeros((k_pos, 2 * n))
    todo = np.arange(k_pos)
    n_iter = 0
    viol = 0.0
    while todo.size and n_iter < max_iter:
        n_iter += 1
        hk, ek, ak, mk = h[todo], e[todo], act[todo], in_path[todo]
        pk, dk, deltak, ajk = _active_solve(hk, ek, ak, ft[todo], n)
        gap = np.einsum("kmpij,kmpj->kmpi", hk, np.where(ak, pk, 0.0)) + ek - dk[:, :, None, None]
        tol_p = rtol * ft[todo][:, None, None, None]
        tol_g = rtol * (np.abs(deltak) + np.max(np.abs(ek), axis=(1, 2, 3)))[:, None, None, None]
        bad = (ak & (pk < -tol_p)) | (mk & ~ak & (gap < -tol_g))
        nbad = bad.reshape(todo.size, -1).sum(axis=1)
        p[todo] = np.where(ak, pk, 0.0)
        d_j[todo], delta[todo], aj[todo] = dk, deltak, ajk
        done = nbad == 0
        if np.any(done):
            # residual of the accepted solutions: negative loads / gaps within tolerance
            neg_p = np.where(ak & mk, np.maximum(-pk, 0.0), 0.0) / tol_p * rtol
            neg_g = np.where(mk & ~ak, np.maximum(-gap, 0.0), 0.0) / tol_g * rtol
            viol = max(viol, float(np.max(np.maximum(neg_p, neg_g)[done])))
        # block principal pivoting with Murty backup
        flip = bad.copy()
        better = nbad < best[todo]
        use_backup = ~better & (backup[todo] <= 0) & ~done
        best[todo] = np.where(better, nbad, best[todo])
        backup[todo] = np.where(better, 3, np.where(done, backup[todo], backup[todo] - 1))
        if np.any(use_backup):
            rows = np.nonzero(use_backup)[0]
            flat = bad[rows].reshape(rows.size, flat_len)
            last = flat_len - 1 - np.argmax(flat[:, ::-1], axis=1)
            single = np.zeros_like(flat)
            single[np.arange(rows.size), last] = True
            flip[rows] = single.reshape((rows.size,) + shape[1:])
        act[todo] = np.where(flip, ~ak, ak) & mk
        todo = todo[~done]
    p = np.maximum(p, 0.0)
    return ContactSolution(
        load_n=p, approach_m=d_j, mesh_force_n=p.sum(axis=(-1, -2)),
        tangent_stiffness_n_per_m=aj, total_approach_m=delta, n_iter=n_iter,
        converged=todo.size == 0, max_complementarity_violation=viol,
    )


def contact_qp_dense(h_k: NDArray, e_k: NDArray, in_path_k: NDArray, total_force_n: float,
                     n_planets: int):
    """The QP of one position in dense form: min 1/2 x^T Q x + c^T x, x >= 0, A x = b.

    Parameters
    ----------
    h_k, e_k, in_path_k
        One position's slices of the arrays given to :func:`solve_contact`.

    Returns
    -------
    q : ndarray (n_var, n_var), c : ndarray (n_var,), a : ndarray (N + 1, n_var), b : (N + 1,),
    index : ndarray of int (n_var,) -- flat node index of each variable in (2N, P, S).
    """
    n = n_planets
    m2, npair, ns = in_path_k.shape
    index = np.flatnonzero(in_path_k.ravel())
    mesh_of = np.repeat(np.arange(m2), npair * ns)[index]
    nv = index.size
    q = np.zeros((nv, nv))
    pos = {int(f): i for i, f in enumerate(index)}
    for m in range(m2):
        for pr in range(npair):
            nodes = [pos.get((m * npair + pr) * ns + s) for s in range(ns)]
            sel = [s for s in range(ns) if nodes[s] is not None]
            if not sel:
                continue
            iv = np.array([nodes[s] for s in sel])
            q[np.ix_(iv, iv)] = h_k[m, pr][np.ix_(sel, sel)]
    c = e_k.ravel()[index].copy()
    a = np.zeros((n + 1, nv))
    b = np.zeros(n + 1)
    a[0, mesh_of < n] = 1.0
    b[0] = total_force_n
    for k in range(n):
        a[1 + k, mesh_of == k] = 1.0
        a[1 + k, mesh_of == n + k] = -1.0
    return q, c, a, b, index


def solve_contact_scipy(h_k, e_k, in_path_k, total_force_n, n_planets, *, method="SLSQP",
                        tol=1e-12, maxiter=2000):
    """Reference: the same QP for one position with :func:`scipy.optimize.minimize`.

    The QP of :func:`contact_qp_dense` is handed to the generic minimiser in scaled,
    preconditioned variables: x = P / s (s = F_T / n_var per planet), Q / mean(diag Q) = L L^T
    (Cholesky) and y = L^T x, so the objective is 1/2 |y|^2 + (L^-1 c)^T y with the linear
    constraints L^-T y >= 0 and A L^-T y = b / s. The problem is the same; the change of
    variables only makes the minimiser's identity initial Hessian exact, which lets SLSQP reach
    the solution to rounding (without it SLSQP stops near sqrt(machine eps) relative, as its
    test on the objective decrease saturates). ``tol`` is SLSQP's ``ftol``: 1e-12 ends after
    the exact step; below ~1e-14 rounding noise in the objective keeps it iterating.
    ``method="trust-constr"`` uses the original bounds-plus-equalities form with the exact
    Hessian (it stops near 1e-9 relative: its barrier).

    Returns
    -------
    load : ndarray shaped like ``in_path_k``
        Node loads (N).
    result : scipy.optimize.OptimizeResult
    """
    from scipy.linalg import solve_triangular
    from scipy.optimize import Bounds, LinearConstraint, minimize

    q, c, a, b, index = contact_qp_dense(h_k, e_k, in_path_k, total_force_n, n_planets)
    ft = float(total_force_n)
    nv = index.size
    s = ft * n_planets / nv
    hs = float(np.mean(np.diag(q)))
    qs = q / hs
    cs = c / (hs * s)
    bs = b / s
    if method == "SLSQP":
        low = np.linalg.cholesky(qs)
        m = solve_triangular(low, np.eye(nv), lower=True).T            # x = m @ y
        cy = m.T @ cs
        y0 = low.T @ np.ones(nv)
        res = minimize(lambda y: 0.5 * y @ y + cy @ y, y0, jac=lambda y: y + cy,
                       method="SLSQP",
                       constraints=[{"type": "ineq", "fun": lambda y: m @ y, "jac": lambda y: m},
                                    {"type": "eq", "fun": lambda y: a @ (m @ y) - bs,
                                     "jac": lambda y: a @ m}],
                       options={"ftol": tol, "maxiter": maxiter})
        x = m @ res.x
    elif method == "trust-constr":
        res = minimize(lambda x: 0.5 * x @ qs @ x + cs @ x, np.ones(nv),
                       jac=lambda x: qs @ x + cs, hess=lambda x: qs, method="trust-constr",
                       bounds=Bounds(0.0, np.inf), constraints=[LinearConstraint(a, bs, bs)],
                       options={"gtol": tol, "xtol": tol, "barrier_tol": tol,
                                "maxiter": maxiter})
        x = res.x
    else:
        raise GearwhineInputError(f"{method=} must be 'SLSQP' or 'trust-constr'")
    out = np.zeros(in_path_k.size)
    out[index] = np.maximum(x, 0.0) * s
    return out.reshape(in_path_k.shape), res
