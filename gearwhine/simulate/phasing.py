"""Mesh phasing of a planetary set (Neufond et al. 2019, eq. 1-8; Parker & Lin 2004).

Two kinds of phase are needed to put the 2N mesh excitations on one time axis:

1. **Between planets** (eq. 1-2). Planet n sits at carrier angle psi_n (psi_0 = 0, increasing in
   the direction of rotation). In the carrier frame the sun turns forwards and the ring
   backwards, so planet n's sun mesh repeats planet 0's with a delay of
   gamma_s,n = frac(Zs psi_n / 2 pi) mesh periods and its ring mesh with
   gamma_r,n = frac(-Zr psi_n / 2 pi) (Parker R.G. & Lin J. 2004, "Mesh phasing relationships
   in planetary and epicyclic gears", J Mech Design 126:365-370, DOI 10.1115/1.1667892).
   The paper's eq. 1-2 give the same as a length on the action plane: phi_n = psi_n modulo
   2 pi / Zs, h_n = r_bs phi_n = gamma_s,n p_bt. The assembly condition (Zs + Zr) psi_n / 2 pi
   integer makes gamma_s,n = gamma_r,n; both are computed independently and checked.
2. **Sun side to ring side on one planet** (eq. 3-8). With xi_s = l_s / r_bp (eq. 3), the
   base-circle tooth-thickness angle beta = s / r + 2 inv(alpha) (eq. 4), the angle between the
   two tangent points eta = pi - alpha_w,s - alpha_w,r (eq. 5, with the sun line tangent to the
   planet base circle at pi - alpha_w,s and the ring line at alpha_w,r from the planet centre to
   the sun-centre direction's opposite) and the integer number of base pitches between them
   (eq. 6), the ring-side abscissa is xi_r = beta - eta - xi_s modulo 2 pi / Zp (eq. 7), l_r =
   r_bp xi_r (eq. 8). Measured along each path from its start (sun line: from the planet tip,
   contact running towards the planet root; ring line: from the ring tip, running towards the
   planet tip), the ring mesh of a planet is ahead of its sun mesh by

       Delta = frac( (r_bp (beta - eta) - l_s,start - l_r,start) / p_bt )  mesh periods.

Progress of mesh j at sun position phi (fraction of a mesh period, phi = 0: a pair of planet 0's
sun mesh enters contact): p_n = phi - gamma_s,n for the sun meshes, p_{N+n} = phi - gamma_r,n +
Delta for the ring meshes (``mesh_progress_offset``).

Phasing class: ``"in-phase"`` when every gamma_s,n = 0; ``"counter-phase"`` when every
gamma_s,n is 0 or 1/2 (planets in anti-phase pairs, N even); ``"sequential"`` otherwise.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Literal

import numpy as np
from numpy.typing import NDArray

from gearwhine.errors import GearwhineInputError
from gearwhine.simulate.gearset import GearSet
from gearwhine.simulate.geometry import Geometry, compute_geometry, involute

__all__ = ["MeshPhases", "mesh_phases", "planet_phases", "sun_to_ring_phase", "phasing_class"]

_TOL = 1e-9


def _frac(x: NDArray) -> NDArray:
    f = np.mod(x, 1.0)
    return np.where(np.abs(f - 1.0) < _TOL, 0.0, np.where(np.abs(f) < _TOL, 0.0, f))


@dataclass(frozen=True, slots=True, kw_only=True)
class MeshPhases:
    """Phases of the 2N meshes.

    Attributes
    ----------
    sun : ndarray (N,)
        gamma_s,n, delay of planet n's sun mesh behind planet 0's, fraction of a mesh period in
        [0, 1); reference planet first (0).
    ring : ndarray (N,)
        gamma_r,n, the same for the ring meshes.
    sun_mesh_shift_m : ndarray (N,)
        h_n = r_bs phi_n of eq. 2 (m).
    sun_to_ring : float
        Delta, advance of a planet's ring mesh over its sun mesh, fraction in [0, 1).
    ring_abscissa_m : float
        l_r (eq. 8) of the ring contact on the same tooth-pair family when the sun contact is at
        l_s = l_s,start (the planet tip), m.
    phasing : {"in-phase", "sequential", "counter-phase"}
    mesh_progress_offset : ndarray (2N,)
        Progress of mesh j at sun position 0, fraction in [0, 1).
    """

    sun: NDArray[np.float64]
    ring: NDArray[np.float64]
    sun_mesh_shift_m: NDArray[np.float64]
    sun_to_ring: float
    ring_abscissa_m: float
    phasing: Literal["in-phase", "sequential", "counter-phase"]
    mesh_progress_offset: NDArray[np.float64]

    def __post_init__(self) -> None:
        for name in ("sun", "ring", "sun_mesh_shift_m", "mesh_progress_offset"):
            a = np.array(getattr(self, name), dtype=float)
            a.setflags(write=False)
            object.__setattr__(self, name, a)


def planet_phases(gs: GearSet) -> tuple[NDArray, NDArray]:
    """(gamma_s, gamma_r): per-planet delays of the sun and ring meshes behind the reference
    planet, fractions of a mesh period in [0, 1), shape (N,) each (Parker & Lin 2004)."""
    psi = np.asarray(gs.planet_angles_rad)
    g_s = _frac(gs.sun.teeth * psi / (2 * math.pi))
    g_r = _frac(-gs.ring.teeth * psi / (2 * math.pi))
    return g_s, g_r


def sun_to_ring_phase(gs: GearSet, geo: Geometry | None = None) -> tuple[float, float]:
    """(Delta, l_r): sun-side to ring-side phase on one planet (eq. 3-8), see module docstring.

    Returns
    -------
    delta : float
        Fraction of a mesh period in [0, 1).
    l_r : float
        Ring-line abscissa l_r (m, eq. 8, in [0, p_bt) + the path start family) of the contact
        conjugate to the sun contact at the planet tip.
    """
    geo = compute_geometry(gs) if geo is None else geo
    p = geo.planet
    a_s, a_r = geo.operating_pressure_angles_rad
    rbp = p.base_radius_m
    beta = p.reference_thickness_m / p.reference_radius_m + 2 * involute(
        geo.transverse_pressure_angle_rad)                            # eq. 4
    eta = math.pi - a_s - a_r                                         # eq. 5
    pitch = 2 * math.pi / p.teeth
    xi_s = geo.sun_planet.path_start_m / rbp                          # eq. 3
    k = math.floor((beta - eta - xi_s) / pitch)                       # eq. 6: whole pitches
    xi_r = beta - eta - xi_s - k * pitch                              # eq. 7
    l_r = rbp * xi_r                                                  # eq. 8
    pb = geo.base_pitch_m
    delta = (l_r - geo.planet_ring.path_start_m) / pb
    return float(_frac(np.array(delta))), float(l_r)


def phasing_class(gamma: NDArray) -> Literal["in-phase", "sequential", "counter-phase"]:
    """Classify planet phases: all 0 -> in-phase; all in {0, 1/2} -> counter-phase; else
    sequential."""
    g = np.asarray(gamma, dtype=float)
    d0 = np.minimum(g, 1 - g)
    if np.all(d0 < 1e-6):
        return "in-phase"
    if np.all((d0 < 1e-6) | (np.abs(g - 0.5) < 1e-6)):
        return "counter-phase"
    return "sequential"


def mesh_phases(gs: GearSet, geo: Geometry | None = None) -> MeshPhases:
    """All mesh phases of ``gs`` (eq. 1-8).

    Raises
    ------
    GearwhineInputError
        When the sun and ring phases disagree (planet angles violating assembly).
    """
    geo = compute_geometry(gs) if geo is None else geo
    g_s, g_r = planet_phases(gs)
    diff = np.abs(((g_s - g_r) + 0.5) % 1.0 - 0.5)
    if np.any(diff > 1e-6):
        raise GearwhineInputError(
            f"{gs.source}: planet_angles_deg give sun phases {g_s} but ring phases {g_r}: "
            "the assembly condition (Zs + Zr) psi / 360 integer is violated"
        )
    delta, l_r = sun_to_ring_phase(gs, geo)
    psi = np.asarray(gs.planet_angles_rad)
    phi = np.mod(psi, 2 * math.pi / gs.sun.teeth)                      # eq. 1
    phi = np.where(np.abs(phi - 2 * math.pi / gs.sun.teeth) < 1e-12, 0.0, phi)
    h = geo.sun.base_radius_m * phi                                   # eq. 2
    offset = np.concatenate([_frac(-g_s), _frac(-g_r + delta)])
    return MeshPhases(
        sun=g_s, ring=g_r, sun_mesh_shift_m=h, sun_to_ring=delta, ring_abscissa_m=l_r,
        phasing=phasing_class(g_s), mesh_progress_offset=offset,
    )
