"""Compliances along the discretised contact lines of one mesh (the H_j matrices of eq. 9-14).

Every contact line is cut into ``n_slices`` slices across the face width; a node carries the
load P_i (N) of its slice. The compliance matrix of one tooth pair is

    H_pair = C_1 + C_2 + diag(c_H,i / dz)

with, for each gear g of the pair, the tooth compliance C_g of its slices coupled across the face
width, and the local Hertzian contact compliance c_H (per unit face width, m^2/N; dz the slice
width). Tooth pairs of one mesh do not interact (different teeth), nor do the meshes, so H_j is
block diagonal over the pairs.

Methods (all per unit face width, SI):

* **Tooth bending, shear and axial compression**: potential-energy (Castigliano) method on the
  actual involute tooth section, Yang D.C.H. & Lin J.Y. (1987) "Hertzian damping, tooth friction
  and bending elasticity in gear impact dynamics", J Mech Trans Autom Des 109:189-196,
  DOI 10.1115/1.3267437, and Tian X. (2004) MSc thesis, Univ. Alberta (as extended by Chaari F.,
  Fakhfakh T., Haddar M. (2009) Eur J Mech A/Solids 28:461-468,
  DOI 10.1016/j.euromechsol.2008.07.007)::

      c_b = int [ (y - y_c) cos a1 - x_c sin a1 ]^2 / (E' I(y)) dy,   I = (2 h)^3 / 12
      c_s = int 1.2 cos^2 a1 / (G A(y)) dy,                         A = 2 h
      c_a = int sin^2 a1 / (E' A(y)) dy

  with y along the tooth centre line from the root circle to the load point (x_c, y_c), h(y)
  the half chordal thickness from the involute (below the base circle, radial flanks: the
  half angle at the base circle is kept), a1 the angle between the load line and the normal to
  the centre line (a1 = alpha(r_c) - psi(r_c) external, alpha(r_c) + psi(r_c) internal), E' the
  plane-strain modulus E / (1 - nu^2) (wide teeth) and G = E / (2 (1 + nu)). For the internal
  ring the same integrals run over the ring's own tooth, which widens towards its root (outer
  radius) and is therefore stiffer: this is the paper's remark that the ring, machined in the
  thick housing, gives the stiffer meshes.
* **Wheel body / fillet foundation**: Sainsot P., Velex P., Duverger O. (2004) "Contribution of
  gear body to tooth deflections - a new bidimensional analytical formula", J Mech Design
  126:748-752, DOI 10.1115/1.1758252::

      c_f = cos^2 a1 / E [ L* (u_f/S_f)^2 + M* (u_f/S_f) + P* (1 + Q* tan^2 a1) ]

  with L*, M*, P*, Q* their polynomial fits in h_f = r_f / r_int and theta_f (half tooth angle
  at the root circle). External gears: r_int = bore radius (solid = root / 3, assumed). Ring:
  Sainsot's formula was fitted for external gears; it is applied to the ring's tooth with
  h_f = r_rim / r_f (rim outer radius over root radius, ``ring_foundation="sainsot"``) or,
  default ``"thick-housing"``, with h_f at the stiff end of the clipped interval, modelling a
  ring machined in a thick housing. h_f is clipped to [1.4, 7.0] (an assumed validity range).
* **Hertzian contact**: Weber C. (1949) "The deformation of loaded gears and the effect of their
  load carrying capacity", Sponsored Research (Germany), Br. Dept. Sci. Ind. Res. Report 3
  (Weber-Banaschek), as used by Sainsot & Velex and Rigaud & Barday (1999)::

      delta_H = w sum_g 2 (1 - nu_g^2) / (pi E_g) [ ln(2 h_g / a_H) - nu_g / (2 (1 - nu_g)) ]

  with w the load per unit length, a_H = sqrt(4 w R / (pi E*)) the Hertzian half width,
  1/R = 1/rho_1 +/- 1/rho_2 (involute curvature radii = roll lengths; minus for the concave ring),
  1/E* = sum (1 - nu^2)/E, h_g the distance from the contact point to the tooth centre line along
  the load line. The Hertzian deflection is non-linear (log) in w; the contact model uses its
  secant compliance delta_H(w) / w at the nominal load intensity of each torque level, so the
  finite difference k = dF/dSTE across two torque levels picks up the tangent (eq. 19).
* **Coupling between neighbouring slices**: each gear's tooth is a Pasternak (two-parameter)
  elastic foundation across the face width, the discrete form of the "thin-slice" model with
  shear coupling of Ajmi M. & Velex P. (2005) "A model for simulating the quasi-static and
  dynamic behaviour of solid wide-faced spur and helical gears", Mech Mach Theory 40:173-190,
  DOI 10.1016/j.mechmachtheory.2003.06.001: slice stiffness dz / c_t,i to ground and coupling
  stiffness lambda^2 / (c_t dz) between neighbours, C_g = K_g^-1. A uniform load gives the
  uncoupled deflection; a concentrated load spreads over the coupling length lambda
  (default half the tooth depth, assumed), and the face ends are more compliant.

Ring-rim flexibility (bending of a thin rim) is not modelled: the paper's ring is machined in a
thick housing.

With ``body_coupling = "sector"`` (the default) the contact model replaces the bending + shear +
axial + foundation sum of each gear by the sector FE's loaded-tooth compliance measured at
Weber's reference point (:mod:`gearwhine.simulate.sector`, ``MeshCompliance.structural_m2_per_n``)
and keeps Weber's Hertz term above; for the seed set the FE tooth is 25-35 % stiffer than this
analytical sum, and the resulting STE agrees with an independent FE contact reference to 5 %.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray

from gearwhine.simulate.gearset import GearSet, Material
from gearwhine.simulate.geometry import GearGeometry, Geometry, half_thickness_angle

__all__ = [
    "MeshCompliance",
    "mesh_compliance",
    "tooth_compliance_pe",
    "foundation_compliance_sainsot",
    "hertz_compliance_weber",
    "pasternak_compliance",
    "SAINSOT_COEFFICIENTS",
]

#: Sainsot et al. 2004, Table 1: rows L*, M*, P*, Q*; columns A..F of
#: X* = A / theta_f^2 + B h_f^2 + C h_f / theta_f + D / theta_f + E h_f + F.
SAINSOT_COEFFICIENTS = np.array([
    [-5.574e-5, -1.9986e-3, -2.3015e-4, 4.7702e-3, 0.0271, 6.8045],
    [60.111e-5, 28.100e-3, -83.431e-4, -9.9256e-3, 0.1624, 0.9086],
    [-50.952e-5, 185.50e-3, 0.0538e-4, 53.300e-3, 0.2895, 0.9236],
    [-6.2042e-5, 9.0889e-3, -4.0964e-4, 7.8297e-3, -0.1472, 0.6904],
])
_HF_RANGE = (1.4, 7.0)
_GAUSS_X, _GAUSS_W = np.polynomial.legendre.leggauss(48)


def _tooth_point(g: GearGeometry, r: NDArray, alpha_t: float) -> tuple[NDArray, NDArray, NDArray]:
    """Half thickness h, centre-line coordinate y and dy/dr at radius r (radial flanks below
    the base circle)."""
    rb = g.base_radius_m
    r_eff = np.maximum(r, rb)
    psi = half_thickness_angle(g, r_eff, alpha_t)
    cos_a = np.clip(rb / r_eff, -1.0, 1.0)
    tan_a = np.sqrt(np.maximum(1.0 - cos_a**2, 0.0)) / cos_a
    dpsi = np.where(r > rb, (1.0 if g.internal else -1.0) * tan_a / r_eff, 0.0)
    h = r * np.sin(psi)
    y = r * np.cos(psi)
    dy = np.cos(psi) - r * np.sin(psi) * dpsi
    return h, y, dy


def tooth_compliance_pe(
    g: GearGeometry, material: Material, contact_radius_m: ArrayLike, alpha_t: float
) -> tuple[NDArray, NDArray, NDArray, dict[str, NDArray]]:
    """Bending, shear and axial-compression compliances per unit face width (m^2/N) of one
    tooth loaded at ``contact_radius_m`` along the line of action (potential-energy method,
    Yang & Lin 1987; Tian 2004; see module docstring).

    Parameters
    ----------
    g : GearGeometry
    material : Material
    contact_radius_m : array_like, shape (n,)
        Radii of the load points on this gear's flank (m).
    alpha_t : float
        Transverse reference pressure angle (rad).

    Returns
    -------
    c_bending, c_shear, c_axial : ndarray, shape (n,)
        Compliances per unit face width, m^2/N.
    point : dict
        ``x_c``, ``y_c`` (load point in the tooth frame), ``a1`` (load angle), ``psi_c``.
    """
    rc = np.atleast_1d(np.asarray(contact_radius_m, dtype=float))
    e_ps = material.plane_strain_modulus_pa
    gmod = material.shear_modulus_pa
    rf = g.root_radius_m
    rb = g.base_radius_m
    h_c, y_c, _ = _tooth_point(g, rc, alpha_t)
    psi_c = half_thickness_angle(g, np.maximum(rc, rb), alpha_t)
    x_c = h_c
    alpha_c = np.arccos(np.clip(rb / rc, -1.0, 1.0))
    a1 = alpha_c + psi_c if g.internal else alpha_c - psi_c
    ca, sa = np.cos(a1), np.sin(a1)
    # integration segments in r: [r_lo, r_mid], [r_mid, r_hi] split at the base circle
    if g.internal:
        lo, hi = rc, np.full_like(rc, rf)
    else:
        lo, hi = np.full_like(rc, rf), rc
    mid = np.clip(rb, lo, hi)
    cb = np.zeros_like(rc)
    cs = np.zeros_like(rc)
    cax = np.zeros_like(rc)
    for a, b in ((lo, mid), (mid, hi)):
        half = 0.5 * (b - a)
        r = (0.5 * (a + b))[:, None] + half[:, None] * _GAUSS_X[None, :]
        wts = half[:, None] * _GAUSS_W[None, :]
        h, y, dy = _tooth_point(g, r, alpha_t)
        h = np.maximum(h, 1e-9)
        area = 2.0 * h
        inertia = (2.0 * h) ** 3 / 12.0
        arm = np.abs(y - y_c[:, None])
        moment = arm * ca[:, None] - x_c[:, None] * sa[:, None]
        jac = np.abs(dy) * wts
        cb += np.sum(moment**2 / (e_ps * inertia) * jac, axis=1)
        cs += np.sum(1.2 * ca[:, None] ** 2 / (gmod * area) * jac, axis=1)
        cax += np.sum(sa[:, None] ** 2 / (e_ps * area) * jac, axis=1)
    return cb, cs, cax, {"x_c": x_c, "y_c": y_c, "a1": a1, "psi_c": psi_c}


def _sainsot_stars(theta_f: float, h_f: float) -> NDArray:
    basis = np.array([1 / theta_f**2, h_f**2, h_f / theta_f, 1 / theta_f, h_f, 1.0])
    return SAINSOT_COEFFICIENTS @ basis


def foundation_compliance_sainsot(
    g: GearGeometry, material: Material, point: dict[str, NDArray], alpha_t: float, h_f: float
) -> NDArray:
    """Fillet-foundation (wheel body) compliance per unit face width (m^2/N), Sainsot, Velex &
    Duverger 2004 (DOI 10.1115/1.1758252).

    Parameters
    ----------
    g : GearGeometry
    material : Material
    point : dict
        Load points as returned by :func:`tooth_compliance_pe`.
    alpha_t : float
        Transverse reference pressure angle (rad).
    h_f : float
        r_f / r_int (external) or the ring's rim ratio; clipped to [1.4, 7].

    Returns
    -------
    ndarray, shape (n,)
    """
    rf = g.root_radius_m
    theta_f = float(half_thickness_angle(g, max(rf, g.base_radius_m), alpha_t))
    s_f = 2.0 * rf * math.sin(theta_f)
    hf = float(np.clip(h_f, *_HF_RANGE))
    lstar, mstar, pstar, qstar = _sainsot_stars(theta_f, hf)
    a1, x_c, y_c = point["a1"], point["x_c"], point["y_c"]
    y_root = rf * math.cos(theta_f)
    if g.internal:
        u_f = np.maximum(y_root - (y_c + x_c * np.tan(a1)), 0.0)
    else:
        u_f = np.maximum(y_c - x_c * np.tan(a1) - y_root, 0.0)
    ratio = u_f / s_f
    return (np.cos(a1) ** 2 / material.young_modulus_pa) * (
        lstar * ratio**2 + mstar * ratio + pstar * (1.0 + qstar * np.tan(a1) ** 2)
    )


def hertz_compliance_weber(
    w_n_per_m: ArrayLike,
    curvature_radius_m: ArrayLike,
    half_thickness_m: tuple[ArrayLike, ArrayLike],
    materials: tuple[Material, Material],
) -> NDArray:
    """Secant Hertzian compliance delta_H / w per unit face width (m^2/N) after Weber (1949).

    Parameters
    ----------
    w_n_per_m : array_like
        Load per unit contact length (N/m, > 0).
    curvature_radius_m : array_like
        Relative radius of curvature R (m), broadcast with ``w_n_per_m``.
    half_thickness_m : (array_like, array_like)
        Distance from the contact point to each tooth's centre line along the load line (m).
    materials : (Material, Material)

    Returns
    -------
    ndarray
        delta_H(w) / w, broadcast shape.
    """
    w = np.maximum(np.asarray(w_n_per_m, dtype=float), 1e-3)
    rr = np.asarray(curvature_radius_m, dtype=float)
    inv_estar = sum((1 - m.poisson_ratio**2) / m.young_modulus_pa for m in materials)
    a_h = np.sqrt(4.0 * w * rr * inv_estar / math.pi)
    out = np.zeros(np.broadcast(w, rr).shape)
    for m, h in zip(materials, half_thickness_m, strict=True):
        nu = m.poisson_ratio
        out = out + 2 * (1 - nu**2) / (math.pi * m.young_modulus_pa) * (
            np.log(2.0 * np.asarray(h) / a_h) - nu / (2 * (1 - nu))
        )
    return np.maximum(out, 0.0)


def pasternak_compliance(c_t_m2_per_n: NDArray, dz_m: float, lam_m: float) -> NDArray:
    """Compliance matrices of slices on a Pasternak foundation across the face width.

    Parameters
    ----------
    c_t_m2_per_n : ndarray, shape (..., n)
        Uncoupled tooth compliance per unit width at each slice (m^2/N, > 0).
    dz_m : float
        Slice width (m).
    lam_m : float
        Coupling length (m).

    Returns
    -------
    ndarray, shape (..., n, n)
        C with deflection = C @ P (P slice loads in N), symmetric positive definite.
        Uniform c and uniform load intensity give deflection c * w at every slice.
    """
    c = np.asarray(c_t_m2_per_n, dtype=float)
    n = c.shape[-1]
    k = np.zeros(c.shape + (n,))
    idx = np.arange(n)
    k[..., idx, idx] = dz_m / c
    if n > 1:
        c_edge = 0.5 * (c[..., 1:] + c[..., :-1])
        kc = lam_m**2 / (c_edge * dz_m)
        i0, i1 = idx[:-1], idx[1:]
        k[..., i0, i0] += kc
        k[..., i1, i1] += kc
        k[..., i0, i1] -= kc
        k[..., i1, i0] -= kc
    return np.linalg.inv(k)


@dataclass(frozen=True, slots=True, kw_only=True)
class MeshCompliance:
    """Tabulated compliances per unit face width of one mesh type along its line of action.

    Gear 0 is the sun (sun-planet) or the planet (planet-ring), gear 1 the planet or the ring.

    Attributes
    ----------
    kind : {"sun_planet", "planet_ring"}
    roll_m : ndarray, shape (n_grid,)
        Planet roll lengths (m) covering the path of contact.
    bending_m2_per_n, shear_m2_per_n, axial_m2_per_n, foundation_m2_per_n : ndarray (2, n_grid)
        Per gear, per unit face width.
    curvature_radius_m : ndarray (n_grid,)
        Relative curvature radius for Hertz.
    hertz_half_thickness_m : ndarray (2, n_grid)
        Weber's h of each gear.
    materials : (Material, Material)
    coupling_length_m : float
    structural_m2_per_n : ndarray (2, n_grid) or None
        If given, each gear's structural tooth compliance used by the contact model instead of
        the analytical bending + shear + axial + foundation sum: the sector FE's loaded-tooth
        compliance at Weber's reference point (:mod:`gearwhine.simulate.sector`,
        ``body_coupling = "sector"``). The analytical terms stay available in their fields.
    """

    kind: str
    roll_m: NDArray[np.float64]
    bending_m2_per_n: NDArray[np.float64]
    shear_m2_per_n: NDArray[np.float64]
    axial_m2_per_n: NDArray[np.float64]
    foundation_m2_per_n: NDArray[np.float64]
    curvature_radius_m: NDArray[np.float64]
    hertz_half_thickness_m: NDArray[np.float64]
    materials: tuple[Material, Material]
    coupling_length_m: float
    structural_m2_per_n: NDArray[np.float64] | None = None

    def __post_init__(self) -> None:
        for name in ("roll_m", "bending_m2_per_n", "shear_m2_per_n", "axial_m2_per_n",
                     "foundation_m2_per_n", "curvature_radius_m", "hertz_half_thickness_m",
                     "structural_m2_per_n"):
            if getattr(self, name) is None:
                continue
            a = np.array(getattr(self, name), dtype=float)
            a.setflags(write=False)
            object.__setattr__(self, name, a)

    @property
    def tooth_table_m2_per_n(self) -> NDArray[np.float64]:
        """(2, n_grid): structural tooth compliance of each gear: ``structural_m2_per_n`` if
        given (sector FE), else bending + shear + axial + foundation (analytical)."""
        if self.structural_m2_per_n is not None:
            return self.structural_m2_per_n
        return (self.bending_m2_per_n + self.shear_m2_per_n + self.axial_m2_per_n
                + self.foundation_m2_per_n)

    def tooth_m2_per_n(self, roll_m: ArrayLike) -> NDArray[np.float64]:
        """Tooth compliance of both gears at planet roll lengths, shape (2,) + roll.shape."""
        r = np.asarray(roll_m, dtype=float)
        t = self.tooth_table_m2_per_n
        return np.stack([np.interp(r, self.roll_m, t[0]), np.interp(r, self.roll_m, t[1])])

    def hertz_m2_per_n(self, roll_m: ArrayLike, w_n_per_m: ArrayLike) -> NDArray[np.float64]:
        """Secant Weber compliance delta_H / w at roll lengths and load intensities (m^2/N)."""
        r = np.asarray(roll_m, dtype=float)
        rr = np.interp(r, self.roll_m, self.curvature_radius_m)
        h0 = np.interp(r, self.roll_m, self.hertz_half_thickness_m[0])
        h1 = np.interp(r, self.roll_m, self.hertz_half_thickness_m[1])
        return hertz_compliance_weber(w_n_per_m, rr, (h0, h1), self.materials)

    def single_pair_compliance_m2_per_n(
        self, roll_m: ArrayLike, w_n_per_m: ArrayLike
    ) -> NDArray[np.float64]:
        """Uncoupled compliance per unit width of one pair (both teeth + Hertz), m^2/N."""
        return self.tooth_m2_per_n(roll_m).sum(axis=0) + self.hertz_m2_per_n(roll_m, w_n_per_m)


def _gear_roll_and_radius(geo: Geometry, kind: str, rho: NDArray):
    """Contact radii (gear 0, gear 1) and curvature radii from planet roll lengths."""
    mesh = geo.mesh(kind)
    L = mesh.line_of_action_length_m
    p = geo.planet
    r_p = np.sqrt(p.base_radius_m**2 + rho**2)
    if kind == "sun_planet":
        s = geo.sun
        rho_s = L - rho
        r_s = np.sqrt(s.base_radius_m**2 + rho_s**2)
        curv = rho_s * rho / (rho_s + rho)
        return (s, p), (r_s, r_p), curv
    ring = geo.ring
    rho_r = rho + L
    r_r = np.sqrt(ring.base_radius_m**2 + rho_r**2)
    curv = rho * rho_r / (rho_r - rho)
    return (p, ring), (r_p, r_r), curv


def mesh_compliance(gs: GearSet, geo: Geometry, kind: str, *, n_grid: int = 161) -> MeshCompliance:
    """Tabulate the compliances of mesh type ``kind`` over its path of contact.

    Parameters
    ----------
    gs : GearSet
    geo : Geometry
        From :func:`gearwhine.simulate.geometry.compute_geometry`.
    kind : {"sun_planet", "planet_ring"}
    n_grid : int
        Points of the table along the path (linear interpolation in between).

    Returns
    -------
    MeshCompliance
    """
    mesh = geo.mesh(kind)
    lo = min(mesh.path_start_m, mesh.path_end_m)
    hi = max(mesh.path_start_m, mesh.path_end_m)
    rho = np.linspace(lo, hi, n_grid)
    gears, radii, curv = _gear_roll_and_radius(geo, kind, rho)
    alpha_t = geo.transverse_pressure_angle_rad
    out = {k: np.zeros((2, n_grid)) for k in ("b", "s", "a", "f", "h")}
    mats = []
    for i, (g, rc) in enumerate(zip(gears, radii, strict=True)):
        spec = getattr(gs, g.role)
        mat = spec.material
        mats.append(mat)
        cb, cs, ca, pt = tooth_compliance_pe(g, mat, rc, alpha_t)
        if g.internal:
            if gs.model.ring_foundation == "sainsot" and spec.rim_outer_diameter_m:
                h_f = spec.rim_outer_diameter_m / 2 / g.root_radius_m
            else:
                h_f = _HF_RANGE[0]
        else:
            r_int = spec.bore_diameter_m / 2 if spec.bore_diameter_m else g.root_radius_m / 3
            h_f = g.root_radius_m / r_int
        cf = foundation_compliance_sainsot(g, mat, pt, alpha_t, h_f)
        out["b"][i], out["s"][i], out["a"][i], out["f"][i] = cb, cs, ca, cf
        out["h"][i] = pt["x_c"] / np.cos(pt["a1"])
    lam = gs.model.slice_coupling_length_m
    if lam is None:
        lam = 0.5 * (gs.addendum_coefficient + gs.dedendum_coefficient) * gs.module_m
    return MeshCompliance(
        kind=kind, roll_m=rho, bending_m2_per_n=out["b"], shear_m2_per_n=out["s"],
        axial_m2_per_n=out["a"], foundation_m2_per_n=out["f"], curvature_radius_m=curv,
        hertz_half_thickness_m=out["h"], materials=(mats[0], mats[1]), coupling_length_m=lam,
    )
