"""Tooth-to-tooth coupling through the rim and body: FE influence coefficients of a gear sector.

The potential-energy tooth model (:mod:`gearwhine.simulate.compliance`) treats every tooth as
a beam on its own fillet foundation (Sainsot et al. 2004), so a load on one tooth does not move
its neighbours. In a real gear the rim and body deform under each tooth load and carry part of
it to the adjacent teeth; in a mesh with two or three pairs in contact this couples the pairs
(Andersson & Vedmar 2003, J Mech Des 125:385, DOI 10.1115/1.1564064; Vedmar & Henriksson
1998, J Mech Des 120:173, DOI 10.1115/1.2826956: influence functions from FE of the gear body,
combined with local contact). This module computes those influence coefficients.

**Model.** A plane-strain finite-element model (scikit-fem, quadratic triangles) of a sector of
2 n_side + 1 teeth of the actual tooth form: involute flanks from the form circle to the tip,
a rounded root between the root circle and the form circle, the rim / body down to the bore
(external gears) or up to the rim outer diameter (the ring), clamped there and on the two cut
faces of the sector (the rest of the gear, assumed rigid at that distance). A unit normal load
per unit face width (N/m) is applied at each flank node of the centre tooth, along the involute
normal (= the line of action); the displacement of every flank node of every tooth along its
own normal is recorded:

    w[d, i, j] = u_n(tooth d, roll rho_i) / F_n(tooth 0, roll rho_j)      (m^2/N per unit width)

Tooth d is the one whose flank crosses a fixed line of action one base pitch further out (in
this gear's roll length) per unit d. Maxwell-Betti reciprocity gives w[d, i, j] = w[-d, j, i]
(the stored table is symmetrised to rounding). The contact model uses them for d != 0.

**The loaded tooth's own compliance (d = 0)** is taken from the same FE, the way Vedmar &
Andersson combine FE with local contact, and exactly as Weber (1949) splits a tooth's
deflection: the FE displacement at the flank node under the point load is log-singular and mesh
dependent, so it is measured instead at **Weber's reference point**, where the load line of the
flank point crosses the tooth centre line, at the distance h from the surface that Weber's
Hertz formula uses (:func:`gearwhine.simulate.compliance.hertz_compliance_weber`):

    c_self(rho_j) = n_j . u(P_j + h_j n_j) / F_n(P_j)                     (m^2/N per unit width)

There the displacement is regular and mesh independent (bending, shear, fillet and body of the
actual tooth and gear, under the actual boundary conditions); Weber's term adds the local
approach of the surface to that point, so nothing is counted twice. This replaces the
analytical potential-energy + Sainsot sum of :mod:`gearwhine.simulate.compliance` when
``body_coupling = "sector"``; ``"none"`` keeps the analytical model unchanged.

**Across the face width** a body deformation is smooth: the inter-tooth term of slices s, t is
w_d(rho_s, rho_t) G[s, t] with G the Pasternak spreading matrix of unit compliance and the
body decay length (``lambda_body`` = the rim thickness under the root, capped at the face
width), so a uniform load gives the plane-strain result.

The function :func:`sector_influence` is pure (arrays in, arrays out) and memoised in-process;
caching across runs is done at the edge (:mod:`gearwhine.io.sector_cache`) by the key
:meth:`SectorSpec.key` and the arrays of :meth:`SectorInfluence.to_arrays`.
"""

from __future__ import annotations

import functools
import hashlib
import math
from collections.abc import Callable
from dataclasses import astuple, dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray

from gearwhine.simulate.compliance import pasternak_compliance
from gearwhine.simulate.gearset import GearSet
from gearwhine.simulate.geometry import GearGeometry, Geometry, half_thickness_angle

__all__ = [
    "SectorSpec",
    "SectorInfluence",
    "sector_spec",
    "sector_influence",
    "sector_fe_raw",
    "sector_mesh",
    "mesh_body_coupling",
    "BodyCoupling",
]

_VERSION = 2        # 2: d = 0 self term at Weber's point; flank rows from the form circle


@dataclass(frozen=True, slots=True, kw_only=True)
class SectorSpec:
    """Everything the sector FE depends on (SI); hashable, with a stable cache key.

    Attributes
    ----------
    teeth : int
    internal : bool
    base_radius_m, tip_radius_m, root_radius_m, form_radius_m : float
    reference_radius_m, reference_thickness_m : float
    transverse_pressure_angle_rad : float
    body_radius_m : float
        Clamped boundary: bore radius (external) or rim outer radius (ring).
    young_modulus_pa, poisson_ratio : float
    n_side : int or None
        Teeth modelled on each side of the loaded one; ``None`` (default) = the whole gear for
        external gears (no cut faces: a gear clamped at its bore deforms as a whole, and a
        sector clamped at its cut faces is markedly too stiff), 6 for the ring (clamped at its
        rim outer diameter, the coupling dies out within a few pitches).
    max_offset : int
        Tooth offsets kept in the table, -max_offset..max_offset (default 3).
    n_columns, n_tooth_rows, n_body_rows : int
        Mesh density per tooth cell.
    """

    teeth: int
    internal: bool
    base_radius_m: float
    tip_radius_m: float
    root_radius_m: float
    form_radius_m: float
    reference_radius_m: float
    reference_thickness_m: float
    transverse_pressure_angle_rad: float
    body_radius_m: float
    young_modulus_pa: float
    poisson_ratio: float
    n_side: int | None = None
    max_offset: int = 3
    n_columns: int = 8
    n_tooth_rows: int = 16
    n_body_rows: int = 8

    def key(self) -> str:
        """SHA-256 of the inputs and the model version (for on-disk caches)."""
        text = repr((_VERSION,) + tuple(
            (round(v, 15) if isinstance(v, float) else v) for v in astuple(self)))
        return hashlib.sha256(text.encode()).hexdigest()

    def geometry(self) -> GearGeometry:
        """A :class:`GearGeometry` view of the tooth form (for the half-thickness angle)."""
        return GearGeometry(
            role="ring" if self.internal else "gear", teeth=self.teeth, internal=self.internal,
            profile_shift=0.0, reference_radius_m=self.reference_radius_m,
            base_radius_m=self.base_radius_m, tip_radius_m=self.tip_radius_m,
            root_radius_m=self.root_radius_m, form_radius_m=self.form_radius_m,
            reference_thickness_m=self.reference_thickness_m, base_thickness_angle_rad=0.0,
            undercut=False)


@dataclass(frozen=True, slots=True, kw_only=True)
class SectorInfluence:
    """Normal-displacement influence coefficients of a gear sector (plane strain).

    Attributes
    ----------
    roll_m : ndarray (n_r,)
        Roll lengths of the flank nodes (increasing), m.
    offsets : ndarray of int (n_o,)
        Tooth offsets d = -n_side..n_side.
    compliance_m2_per_n : ndarray (n_o, n_r, n_r)
        w[d, i, j]: normal displacement at (tooth d, roll_i) per unit normal load per unit
        width at (tooth 0, roll_j), m^2/N.
    body_length_m : float
        Decay length of the body coupling across the face width, m.
    self_compliance_m2_per_n : ndarray (n_r,)
        The loaded tooth's structural compliance at roll_i, measured at Weber's reference
        point (module docstring), m^2/N.
    weber_depth_m : ndarray (n_r,)
        Weber's h of each flank node: distance from the surface to the tooth centre line along
        the load line, m.
    n_dof : int
        Size of the FE model (diagnostic).
    """

    roll_m: NDArray[np.float64]
    offsets: NDArray[np.int64]
    compliance_m2_per_n: NDArray[np.float64]
    body_length_m: float
    self_compliance_m2_per_n: NDArray[np.float64]
    weber_depth_m: NDArray[np.float64]
    n_dof: int = 0

    def __post_init__(self) -> None:
        for name in ("roll_m", "offsets", "compliance_m2_per_n", "self_compliance_m2_per_n",
                     "weber_depth_m"):
            a = np.array(getattr(self, name))
            a.setflags(write=False)
            object.__setattr__(self, name, a)

    def to_arrays(self) -> dict[str, NDArray]:
        """Plain arrays (for an on-disk cache)."""
        return {"roll_m": np.asarray(self.roll_m), "offsets": np.asarray(self.offsets),
                "compliance_m2_per_n": np.asarray(self.compliance_m2_per_n),
                "body_length_m": np.asarray(self.body_length_m),
                "self_compliance_m2_per_n": np.asarray(self.self_compliance_m2_per_n),
                "weber_depth_m": np.asarray(self.weber_depth_m),
                "n_dof": np.asarray(self.n_dof)}

    @classmethod
    def from_arrays(cls, a) -> SectorInfluence:
        """Inverse of :meth:`to_arrays`."""
        return cls(roll_m=np.asarray(a["roll_m"], dtype=float),
                   offsets=np.asarray(a["offsets"], dtype=np.int64),
                   compliance_m2_per_n=np.asarray(a["compliance_m2_per_n"], dtype=float),
                   body_length_m=float(a["body_length_m"]),
                   self_compliance_m2_per_n=np.asarray(a["self_compliance_m2_per_n"],
                                                       dtype=float),
                   weber_depth_m=np.asarray(a["weber_depth_m"], dtype=float),
                   n_dof=int(a["n_dof"]))

    def self_compliance(self, roll_m: ArrayLike) -> NDArray:
        """c_self at roll lengths (linear in the table, clamped at its ends), m^2/N."""
        return np.interp(np.asarray(roll_m, dtype=float), self.roll_m,
                         self.self_compliance_m2_per_n)

    def coupling(self, d: int, roll_meas_m: NDArray, roll_load_m: NDArray) -> NDArray:
        """w_d at (measure, load) roll lengths, bilinear in the table (clamped at its ends)."""
        k = int(np.searchsorted(self.offsets, d))
        if not (0 <= k < self.offsets.size and self.offsets[k] == d):
            return np.zeros(np.broadcast(roll_meas_m, roll_load_m).shape)
        w = self.compliance_m2_per_n[k]
        r = self.roll_m
        a = np.clip(np.interp(roll_meas_m, r, np.arange(r.size)), 0, r.size - 1)
        b = np.clip(np.interp(roll_load_m, r, np.arange(r.size)), 0, r.size - 1)
        i0 = np.minimum(np.floor(a).astype(int), r.size - 2)
        j0 = np.minimum(np.floor(b).astype(int), r.size - 2)
        fa, fb = a - i0, b - j0
        return ((1 - fa) * (1 - fb) * w[i0, j0] + fa * (1 - fb) * w[i0 + 1, j0]
                + (1 - fa) * fb * w[i0, j0 + 1] + fa * fb * w[i0 + 1, j0 + 1])


def sector_spec(gs: GearSet, geo: Geometry, role: str, **density) -> SectorSpec:
    """The :class:`SectorSpec` of gear ``role`` ("sun", "planet", "ring") of a set."""
    g = getattr(geo, role)
    spec = getattr(gs, role)
    if g.internal:
        body = (spec.rim_outer_diameter_m / 2 if spec.rim_outer_diameter_m
                else g.root_radius_m + 6 * gs.module_m)
    else:
        body = (spec.bore_diameter_m / 2 if spec.bore_diameter_m else g.root_radius_m / 3)
    return SectorSpec(
        teeth=g.teeth, internal=g.internal, base_radius_m=g.base_radius_m,
        tip_radius_m=g.tip_radius_m, root_radius_m=g.root_radius_m,
        form_radius_m=g.form_radius_m, reference_radius_m=g.reference_radius_m,
        reference_thickness_m=g.reference_thickness_m,
        transverse_pressure_angle_rad=geo.transverse_pressure_angle_rad, body_radius_m=body,
        young_modulus_pa=spec.material.young_modulus_pa,
        poisson_ratio=spec.material.poisson_ratio, **density)


def sector_mesh(spec: SectorSpec):
    """Structured triangle mesh of the sector.

    Returns
    -------
    p : ndarray (2, n_nodes)
        Node coordinates (m), gear centre at the origin, loaded tooth on the +x axis.
    t : ndarray (3, n_tri)
    flank : ndarray of int (2 max_offset + 1, n_r)
        Node index of the loaded flank of each tooth (offset -max_offset..max_offset) at each
        roll.
    flank_roll : ndarray (n_r,)
    clamped : ndarray of int
        Nodes on the clamped boundary (body radius and the sector's cut faces).
    """
    g = spec.geometry()
    z = spec.teeth
    at = spec.transverse_pressure_angle_rad
    rb = spec.base_radius_m
    ra, rf, rff, rbody = spec.tip_radius_m, spec.root_radius_m, spec.form_radius_m, \
        spec.body_radius_m
    half_pitch = math.pi / z
    # radial stations: body (graded towards the root), fillet, flank uniform in roll length
    rho_ff = math.sqrt(max(rff**2 - rb**2, 0.0))
    rho_a = math.sqrt(ra**2 - rb**2)
    nb, nt = spec.n_body_rows, spec.n_tooth_rows
    q = np.linspace(0.0, 1.0, nb + 1)
    r_body = rbody + (rf - rbody) * (1 - (1 - q) ** 1.6)
    n_fil = max(2, nt // 5)
    r_fil = np.linspace(rf, rff, n_fil + 1)[1:]
    rho = np.linspace(rho_ff, rho_a, nt - n_fil + 1)[1:]
    r_fl = np.sqrt(rb**2 + rho**2)
    radii = np.concatenate([r_body, r_fil, r_fl])
    psi = np.asarray(half_thickness_angle(g, np.maximum(radii, rb * (1 + 1e-12)), at))
    if g.internal:
        psi = np.asarray(half_thickness_angle(g, radii, at))
    # blend from the full pitch (root circle) to the tooth (form circle): rounded root
    t = np.clip((np.abs(radii - rf)) / abs(rff - rf), 0.0, 1.0) ** 0.5
    on_tooth = np.zeros(radii.size, dtype=bool)
    on_tooth[nb + 1:] = True
    hw = np.where(on_tooth, half_pitch + (psi - half_pitch) * t, half_pitch)
    hw[nb] = half_pitch
    nc = spec.n_columns
    xi = np.linspace(-1.0, 1.0, nc + 1)
    pts, tris = [], []
    offs, full = _cells(spec)
    n_row = radii.size
    flank_local = []
    base = 0
    for d in offs:
        # tooth d crosses a fixed line of action one pitch further out per unit d: its flank
        # phase is smaller by 2 pi / z (external and ring flanks both wind with +inv(alpha))
        th_c = -d * 2 * half_pitch
        th = th_c + xi[None, :] * hw[:, None]
        x = radii[:, None] * np.cos(th)
        y = radii[:, None] * np.sin(th)
        pts.append(np.stack([x.ravel(), y.ravel()]))
        idx = base + np.arange(n_row * (nc + 1)).reshape(n_row, nc + 1)
        a, b_, c, e = idx[:-1, :-1], idx[:-1, 1:], idx[1:, 1:], idx[1:, :-1]
        tris.append(np.stack([a.ravel(), b_.ravel(), c.ravel()]))
        tris.append(np.stack([a.ravel(), c.ravel(), e.ravel()]))
        # loaded flank: theta_c - psi for external teeth, theta_c + psi for the ring
        col = nc if g.internal else 0
        # (from the form circle, the last fillet row, where the blend has reached the flank)
        flank_local.append(idx[nb + n_fil:, col])
        base += n_row * (nc + 1)
    p = np.concatenate(pts, axis=1)
    tt = np.concatenate(tris, axis=1)
    # merge coincident nodes (shared cell edges in the body and at the root circle)
    key = np.round(p / 1e-10).astype(np.int64)
    _, first, inv = np.unique(key.T, axis=0, return_index=True, return_inverse=True)
    inv = inv.ravel()
    p = p[:, first]
    tt = inv[tt]
    flank = inv[np.array(flank_local)]
    flank_roll = np.concatenate([[rho_ff], rho])
    if flank_roll[0] > flank_roll[-1]:             # the ring's rows run from root to tip
        flank, flank_roll = flank[:, ::-1], flank_roll[::-1]
    # orientation: counter-clockwise triangles
    v1 = p[:, tt[1]] - p[:, tt[0]]
    v2 = p[:, tt[2]] - p[:, tt[0]]
    neg = (v1[0] * v2[1] - v1[1] * v2[0]) < 0
    tt[1:, neg] = tt[2:0:-1, neg]
    # clamped: body radius ring of nodes, and the two cut faces of the sector in the body
    rr = np.hypot(p[0], p[1])
    clamped_body = np.isclose(rr, rbody, rtol=0, atol=1e-9)
    th_all = np.arctan2(p[1], p[0])
    clamped = clamped_body
    if not full:
        body_zone = (rr <= rf + 1e-9) if not g.internal else (rr >= rf - 1e-9)
        for edge in (-offs[-1] * 2 * half_pitch - half_pitch, -offs[0] * 2 * half_pitch
                     + half_pitch):
            clamped = clamped | (body_zone & (np.abs(_wrap(th_all - edge)) < 1e-9))
    keep = np.nonzero(np.abs(offs) <= spec.max_offset)[0]
    return p, tt, flank[keep], flank_roll, np.nonzero(clamped)[0]


def _wrap(a):
    return (a + np.pi) % (2 * np.pi) - np.pi


def _cells(spec: SectorSpec) -> tuple[NDArray, bool]:
    """Tooth offsets modelled and whether they make the whole gear."""
    z = spec.teeth
    n_side = spec.n_side
    if n_side is None:
        n_side = None if not spec.internal else 6
    if n_side is None or 2 * n_side + 1 >= z:
        lo = -((z - 1) // 2)
        return np.arange(lo, lo + z), True
    return np.arange(-n_side, n_side + 1), False


def _normal_into_tooth(p: NDArray, rb: float, internal: bool) -> NDArray:
    """Unit normals (2, n) of the loaded flank at flank nodes, pointing into the tooth."""
    r = np.hypot(p[0], p[1])
    theta = np.arctan2(p[1], p[0])
    a = np.arccos(np.clip(rb / r, -1, 1))
    # tangent point of the involute normal: at polar angle theta + alpha (the +inv family)
    tau = theta + a
    tpt = rb * np.stack([np.cos(tau), np.sin(tau)])
    n = p - tpt
    n = n / np.hypot(n[0], n[1])
    e_th = np.stack([-np.sin(theta), np.cos(theta)])
    s = np.sign(np.sum(n * e_th, axis=0))
    want = -1.0 if internal else 1.0            # interior: +theta external, -theta ring
    return n * (s * want)[None, :]


@functools.lru_cache(maxsize=16)
def sector_influence(spec: SectorSpec) -> SectorInfluence:
    """Influence coefficients of the sector (plane strain, unit face width); memoised.

    Parameters
    ----------
    spec : SectorSpec

    Returns
    -------
    SectorInfluence
    """
    roll, w, n_dof, c_self, depth = sector_fe_raw(spec)
    n_o = w.shape[0]
    # Maxwell-Betti with the sector's cyclic symmetry: w[d, i, j] = w[-d, j, i]; the clamped
    # cut faces break it slightly for the outer teeth (a test bounds it); symmetrise
    w = 0.5 * (w + np.transpose(w[::-1], (0, 2, 1)))
    rim = abs(spec.root_radius_m - spec.body_radius_m)
    return SectorInfluence(roll_m=roll, offsets=np.arange(-(n_o // 2), n_o // 2 + 1),
                           compliance_m2_per_n=w, body_length_m=float(rim),
                           self_compliance_m2_per_n=c_self, weber_depth_m=depth, n_dof=n_dof)


def sector_fe_raw(spec: SectorSpec) -> tuple[NDArray, NDArray, int, NDArray, NDArray]:
    """The sector FE solve itself.

    Returns
    -------
    roll : ndarray (n_r,)
        Flank roll lengths, m.
    w : ndarray (n_o, n_r, n_r)
        Raw (unsymmetrised) w[d, i, j], m^2/N.
    n_dof : int
    self_ref : ndarray (n_r,)
        Loaded tooth's compliance at Weber's reference point of each flank node, m^2/N.
    depth : ndarray (n_r,)
        Weber's h of each flank node, m.
    """
    from scipy.sparse.linalg import splu
    from skfem import Basis, ElementTriP2, ElementVector, MeshTri, asm
    from skfem.models.elasticity import lame_parameters, linear_elasticity

    p, t, flank, roll, clamped = sector_mesh(spec)
    mesh = MeshTri(np.ascontiguousarray(p), np.ascontiguousarray(t))
    basis = Basis(mesh, ElementVector(ElementTriP2()))
    k = asm(linear_elasticity(*lame_parameters(spec.young_modulus_pa, spec.poisson_ratio)),
            basis)
    nd = basis.nodal_dofs                                     # (2, n_vertices)
    fixed = set(nd[:, clamped].ravel().tolist())
    # edge (mid-side) dofs of facets whose both ends are clamped
    fac = mesh.facets
    both = np.isin(fac[0], clamped) & np.isin(fac[1], clamped)
    fixed.update(basis.facet_dofs[:, both].ravel().tolist())
    free = np.setdiff1d(np.arange(basis.N), np.fromiter(fixed, dtype=np.int64))
    lu = splu(k[free][:, free].tocsc())
    n_o, n_r = flank.shape
    centre = n_o // 2
    nrm = _normal_into_tooth(p[:, flank.ravel()], spec.base_radius_m, spec.internal)
    nrm = nrm.reshape(2, n_o, n_r)
    f = np.zeros((basis.N, n_r))
    for j in range(n_r):
        v = flank[centre, j]
        f[nd[0, v], j] = nrm[0, centre, j]
        f[nd[1, v], j] = nrm[1, centre, j]
    u = np.zeros((basis.N, n_r))
    u[free] = lu.solve(f[free])
    w = np.empty((n_o, n_r, n_r))
    for d in range(n_o):
        ux = u[nd[0, flank[d]]]
        uy = u[nd[1, flank[d]]]
        w[d] = nrm[0, d][:, None] * ux + nrm[1, d][:, None] * uy
    # the loaded tooth's own structural compliance at Weber's reference point: where the load
    # line of the flank point j crosses the tooth centre line (the x axis, theta = 0), at the
    # distance h_j from the surface (Weber's h); the displacement there is regular
    q = p[:, flank[centre]]                                   # (2, n_r) load points
    n0 = nrm[:, centre]                                       # (2, n_r) into the tooth
    depth = -q[1] / n0[1]
    ref = q + depth[None, :] * n0
    probe = basis.probes(ref).tocsr()                         # rows: ux(all), uy(all)
    ur = probe @ u                                            # (2 n_r, n_r)
    self_ref = n0[0] * ur[np.arange(n_r), np.arange(n_r)] \
        + n0[1] * ur[n_r + np.arange(n_r), np.arange(n_r)]
    return roll, w, int(basis.N), self_ref, depth


@dataclass(frozen=True, slots=True, kw_only=True)
class BodyCoupling:
    """Body-coupling data of one mesh type: per gear, its influence table and how its roll
    length and tooth offset follow the planet roll x and the pair index."""

    kind: str
    influences: tuple[SectorInfluence, SectorInfluence]
    roll_of: tuple[Callable, Callable]
    offset_sign: tuple[int, int]

    def self_compliance(self, roll_m: ArrayLike) -> NDArray:
        """FE structural compliance (d = 0, at Weber's point) of both gears at planet roll
        lengths, shape (2,) + roll.shape, m^2/N."""
        x = np.asarray(roll_m, dtype=float)
        return np.stack([infl.self_compliance(roll_of(x))
                         for infl, roll_of in zip(self.influences, self.roll_of, strict=True)])

    def blocks(self, roll_m: NDArray, in_path: NDArray, dz_m: float, face_width_m: float
               ) -> NDArray:
        """Inter-pair compliance blocks (..., P, S, P, S) of this mesh type, m/N.

        ``roll_m`` (..., P, S): planet roll of each node; nodes not in ``in_path`` get 0.
        """
        shape = roll_m.shape
        n_p, n_s = shape[-2], shape[-1]
        x = np.where(in_path, roll_m, np.nan)
        out = np.zeros(shape[:-2] + (n_p, n_s, n_p, n_s))
        # spur: every slice of a contact line at the same roll -> one value per pair of pairs
        xf = np.nan_to_num(x, nan=-1.0)
        uniform = bool(np.all(xf == xf[..., :1]))
        if uniform:
            x = x[..., :1]
        for infl, roll_of, sgn in zip(self.influences, self.roll_of, self.offset_sign,
                                      strict=True):
            lam = min(infl.body_length_m, face_width_m)
            g = pasternak_compliance(np.ones(n_s), dz_m, lam)      # (S, S), 1/m
            rg = roll_of(x)
            for i in range(n_p):
                for j in range(n_p):
                    if i == j:
                        continue
                    d = sgn * (i - j)
                    if abs(d) > infl.offsets.max():
                        continue
                    ri = rg[..., i, :, None]
                    rj = rg[..., j, None, :]       # (..., S, S), or (..., 1, 1) for spur
                    wv = infl.coupling(d, np.nan_to_num(ri), np.nan_to_num(rj))
                    ok = np.isfinite(ri) & np.isfinite(rj)
                    out[..., i, :, j, :] += np.where(ok, wv * g, 0.0)
        return out


def mesh_body_coupling(gs: GearSet, geo: Geometry,
                       influence: Callable[[SectorSpec], SectorInfluence] | None = None
                       ) -> tuple[BodyCoupling, BodyCoupling]:
    """Body coupling of the sun-planet and planet-ring meshes (one sector FE per gear).

    Parameters
    ----------
    gs, geo
    influence : callable, optional
        ``SectorSpec -> SectorInfluence`` (default :func:`sector_influence`); an edge cache
        passes its own.
    """
    fn = sector_influence if influence is None else influence
    infl = {role: fn(sector_spec(gs, geo, role)) for role in ("sun", "planet", "ring")}
    out = []
    for kind in ("sun_planet", "planet_ring"):
        mesh = geo.mesh(kind)
        L = mesh.line_of_action_length_m
        dr = mesh.direction
        if kind == "sun_planet":
            roles = ("sun", "planet")
            rolls = (lambda x, L=L: L - x, lambda x: x)
            dxs = (-1, 1)
        else:
            roles = ("planet", "ring")
            rolls = (lambda x: x, lambda x, L=L: x + L)
            dxs = (1, 1)
        # pair i+1 sits one pitch further along s: this gear's roll changes by dx * dr * pb
        out.append(BodyCoupling(kind=kind, influences=(infl[roles[0]], infl[roles[1]]),
                                roll_of=rolls, offset_sign=(dxs[0] * dr, dxs[1] * dr)))
    return out[0], out[1]
