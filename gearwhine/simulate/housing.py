"""Finite-element model of the ring gear and its housing (3-D solid, scikit-fem).

The ring of the seed gear set is machined in a thick housing (Neufond et al. 2019,
DOI 10.1177/0954406219853313, "STEs and DTEs"); the paper's modal basis comes from a 3-D FE model
of the whole set. This module generates such a housing from a few parameters and solves its
modes:

* geometry: a cylindrical wall (inner radius at the ring, wall thickness, length), two end
  plates (covers, thickness, shaft bores carrying the sun and carrier bearings) and mounting
  feet (angular pads under the wall, their bottom face on the bench);
* mesh: structured, 20-node serendipity hexahedra (``ElementHexS2``) on an isoparametric
  quadratic geometry (``MeshHex2``, nodes on the exact cylinders), generated in (r, theta, z);
* material: linear isotropic elasticity (steel by default); the ring teeth are not meshed
  (their compliance is in the mesh stiffness, their mass, ~0.15 kg here, is neglected);
* support: two mounting feet (``support="feet"``, default, not axisymmetric) or an
  axisymmetric bolted flange (``support="flange"``: the outer rim annulus of one end face on
  the bench, no feet; the paper's axisymmetric housing and boundary conditions);
* mounting: the support faces (feet bottoms or flange annulus) clamped (``"rigid"``, the
  paper's "infinitely stiff" bench), on a distributed elastic foundation (``"elastic"``, N/m^3
  normal and tangential), or none (``"free"``, six rigid-body modes);
* couplings to the gear set: distributed (RBE3-like) averages over patches of the inner ring
  surface at each ring-planet mesh (translation and rotation of the patch) and over the bores;
* outputs: observation DOFs on the outer surface (angle, axial position, direction), the
  radiating surface patches (outer faces, one per element face, with their areas and the
  area-averaged normal displacement) and sparse shift-invert modes with a Sylvester inertia
  check that every mode below f_max was found.

Everything is SI. The mesh, once built, is a :class:`HousingModel`; its matrices are over the
free (unconstrained) DOFs.

Public API
----------
HousingParams          geometry, material, mounting, mesh resolution
default_housing_params housing for a ring of given pitch radius / face width (seed defaults)
HousingModel           K, M, node coordinates, coupling and observation operators
build_housing_model    generate the mesh and assemble K and M
ModeSolution           eigen-solution record (omega^2, shapes, diagnostics)
solve_modes            sparse shift-invert eigen-solution below f_max with an inertia count
housing_modes          solve_modes on a housing model
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from typing import Any, Literal

import numpy as np
import scipy.sparse as sp
import scipy.sparse.linalg as sla
from numpy.typing import NDArray

from gearwhine.errors import GearwhineInputError

__all__ = [
    "HousingParams",
    "default_housing_params",
    "HousingModel",
    "build_housing_model",
    "ModeSolution",
    "solve_modes",
    "housing_modes",
    "direction_vector",
]

Mounting = Literal["rigid", "elastic", "free"]
Support = Literal["feet", "flange"]


@dataclass(frozen=True, slots=True, kw_only=True)
class HousingParams:
    """Housing geometry, material, mounting and mesh resolution (SI units).

    Defaults are the seed gear set's housing (ring pitch diameter 162 mm, module 1.5). The paper
    gives no housing dimensions; these are assumptions for a compact, thick, steel,
    foot-mounted test-bench housing:

    Parameters
    ----------
    inner_radius_m : float
        Radius of the inner cylindrical surface at the ring (the ring root circle, the teeth
        are not meshed). Default 0.083 m (root diameter of the seed ring 165.9 mm, rounded).
    wall_thickness_m : float
        Radial thickness of the wall around the ring ("thick housing"). Default 0.017 m
        (outer diameter 200 mm, the gear set's ring rim).
    length_m : float
        Overall axial length including the end plates. Default 0.090 m (six face widths:
        the ring, the carrier plates and the bearings).
    end_plate_thickness_m : float
        Thickness of each end plate (cover); 0 for an open cylinder. Default 0.012 m.
    bore_radius_in_m, bore_radius_out_m : float
        Radii of the shaft bores of the input (z = 0, sun shaft bearing, 62 mm outer
        diameter) and output (z = L, carrier shaft bearing, 80 mm) plates. Defaults 0.031 m and
        0.040 m.
    foot_angles_deg : tuple of float
        Angular positions of the mounting feet, degrees in the gear-set frame (0 deg = the
        reference planet at t = 0). Default (210, 330): two feet 60 deg either side of the
        bottom (270 deg), clear of the three planets' angles (0, 120, 240) so that the
        ``housing@planet{n}`` points lie on the free outer wall. An observation point over a
        foot is taken at the wall's outer radius (the foot/wall interface).
    foot_width_deg : float
        Angular width of each foot. Default 30 deg.
    foot_height_m : float
        Radial height of the feet (pads) below the wall. Default 0.012 m.
    ring_axial_position_m : float or None
        Axial position of the ring face-width centre; None = mid-length.
    face_width_m : float
        Face width of the ring mesh (axial extent of the mesh coupling patches).
        Default 0.015 m (the seed set's).
    youngs_modulus_pa, poisson_ratio, density_kg_m3 : float
        Material, default steel 210 GPa, 0.3, 7850 kg/m^3 (the ring is machined in the housing).
    mounting : {"rigid", "elastic", "free"}
        Support faces (feet bottoms or flange annulus) clamped, on an elastic foundation, or
        free. Default "rigid" (the paper assumes infinitely stiff bench connections).
        ``"flange"`` is accepted as shorthand for ``support="flange", mounting="rigid"``.
    support : {"feet", "flange"}
        What is mounted on the bench. ``"feet"`` (default; the demo and the virtual bench were
        made with it): the foot pads of ``foot_angles_deg``; breaks the axisymmetry (the wall
        under planet 2 at 240 deg is stiffened by the 210 and 330 deg feet). ``"flange"``: no
        feet; the annulus ``flange_inner_radius_m`` <= r <= outer radius of the end face
        ``flange_face`` is the bolted flange on the bench (clamped or elastic): axisymmetric
        housing and boundary conditions, as the paper assumes for the planet-pass modulation
        (eq. 30-32). The foot parameters are then ignored.
    flange_face : {"in", "out"}
        End face carrying the flange: ``"in"`` (z = 0, input / motor side, default) or
        ``"out"`` (z = length).
    flange_inner_radius_m : float or None
        Inner radius of the flange contact annulus, m; None = the wall's inner radius (the
        annulus is the wall's footprint on the end face, 83-100 mm for the seed housing, a
        17 mm wide bolted rim). Must lie in [bore or wall inner radius, outer radius).
    foundation_stiffness_n_per_m3 : float
        Elastic foundation stiffness per unit area (normal and tangential) for
        ``mounting="elastic"``. Default 1e12 N/m^3 (a bolted steel joint, ~1e9 N/m per cm^2).
    element_size_m : float
        Target element edge length. Default 0.020 m with ``corner_grading``: quadratic
        elements, ~5 per bending wavelength of the 12-17 mm walls at 10 kHz; every mode below
        10 kHz within 0.25 % of a 12 mm graded mesh and 0.6 % of a 9 mm one (bench).
    """

    inner_radius_m: float = 0.083
    wall_thickness_m: float = 0.017
    length_m: float = 0.090
    end_plate_thickness_m: float = 0.012
    bore_radius_in_m: float = 0.031
    bore_radius_out_m: float = 0.040
    foot_angles_deg: tuple[float, ...] = (210.0, 330.0)
    foot_width_deg: float = 30.0
    foot_height_m: float = 0.012
    ring_axial_position_m: float | None = None
    face_width_m: float = 0.015
    youngs_modulus_pa: float = 210e9
    poisson_ratio: float = 0.3
    density_kg_m3: float = 7850.0
    mounting: Mounting = "rigid"
    support: Support = "feet"
    flange_face: Literal["in", "out"] = "in"
    flange_inner_radius_m: float | None = None
    foundation_stiffness_n_per_m3: float = 1e12
    element_size_m: float = 0.020
    grid_angles_deg: tuple[float, ...] = ()
    refinement: int = 1
    corner_grading: bool = True

    def __post_init__(self) -> None:
        positive = (
            "inner_radius_m", "wall_thickness_m", "length_m", "face_width_m",
            "youngs_modulus_pa", "density_kg_m3", "element_size_m",
            "foundation_stiffness_n_per_m3", "foot_width_deg",
        )
        for name in positive:
            v = float(getattr(self, name))
            if not (math.isfinite(v) and v > 0):
                raise GearwhineInputError(f"housing {name}={v!r} must be > 0")
            object.__setattr__(self, name, v)
        for name in ("end_plate_thickness_m", "foot_height_m", "bore_radius_in_m",
                     "bore_radius_out_m"):
            v = float(getattr(self, name))
            if not (math.isfinite(v) and v >= 0):
                raise GearwhineInputError(f"housing {name}={v!r} must be >= 0")
            object.__setattr__(self, name, v)
        if not (-1.0 < float(self.poisson_ratio) < 0.5):
            raise GearwhineInputError(
                f"housing poisson_ratio={self.poisson_ratio} not in (-1, 0.5)")
        if self.mounting == "flange":  # shorthand: clamped flange
            object.__setattr__(self, "mounting", "rigid")
            object.__setattr__(self, "support", "flange")
        if self.mounting not in ("rigid", "elastic", "free"):
            raise GearwhineInputError(
                f"housing mounting={self.mounting!r} must be 'rigid', 'elastic', 'free' or "
                "'flange'"
            )
        if self.support not in ("feet", "flange"):
            raise GearwhineInputError(
                f"housing support={self.support!r} must be 'feet' or 'flange'")
        if self.flange_face not in ("in", "out"):
            raise GearwhineInputError(
                f"housing flange_face={self.flange_face!r} must be 'in' or 'out'")
        if self.flange_inner_radius_m is not None:
            object.__setattr__(self, "flange_inner_radius_m", float(self.flange_inner_radius_m))
        if self.end_plate_thickness_m > 0:
            if 2 * self.end_plate_thickness_m >= self.length_m:
                raise GearwhineInputError(
                    f"housing end_plate_thickness_m={self.end_plate_thickness_m} leaves no room "
                    f"inside length_m={self.length_m}"
                )
            for name in ("bore_radius_in_m", "bore_radius_out_m"):
                if not (0 < getattr(self, name) < self.inner_radius_m):
                    raise GearwhineInputError(
                        f"housing {name}={getattr(self, name)} must be in (0, inner_radius_m)"
                    )
        feet = tuple(float(a) for a in self.foot_angles_deg)
        object.__setattr__(self, "foot_angles_deg", feet)
        object.__setattr__(self, "grid_angles_deg", tuple(float(a) for a in self.grid_angles_deg))
        if int(self.refinement) != self.refinement or self.refinement < 1:
            raise GearwhineInputError(f"housing refinement={self.refinement!r} must be an int >= 1")
        object.__setattr__(self, "refinement", int(self.refinement))
        if self.support == "flange":
            rf, lo = self.flange_radius_m, self.flange_face_min_radius_m
            if not (math.isfinite(rf) and lo - 1e-12 <= rf < self.outer_radius_m):
                raise GearwhineInputError(
                    f"housing flange_inner_radius_m={rf} must be in [{lo}, {self.outer_radius_m})"
                    " (the end face's material)")
        elif self.mounting != "free" and (not feet or self.foot_height_m == 0):
            raise GearwhineInputError(
                f"housing mounting={self.mounting!r} needs feet (foot_angles_deg, foot_height_m)"
            )
        z = self.ring_z_m
        if not (0 <= z - self.face_width_m / 2 and z + self.face_width_m / 2 <= self.length_m):
            raise GearwhineInputError(
                f"housing ring_axial_position_m={z} +- face_width/2 lies outside the housing"
            )

    @property
    def outer_radius_m(self) -> float:
        """Outer radius of the wall, m."""
        return self.inner_radius_m + self.wall_thickness_m

    @property
    def has_feet(self) -> bool:
        """Whether the mesh has foot pads (``support="feet"`` with feet given)."""
        return self.support == "feet" and len(self.foot_angles_deg) > 0 and self.foot_height_m > 0

    @property
    def flange_radius_m(self) -> float:
        """Inner radius of the flange contact annulus, m (``support="flange"``)."""
        r = self.flange_inner_radius_m
        return self.inner_radius_m if r is None else float(r)

    @property
    def flange_face_min_radius_m(self) -> float:
        """Smallest radius of the flange's end face (its bore, or the wall without plates), m."""
        if self.end_plate_thickness_m == 0:
            return self.inner_radius_m
        return self.bore_radius_in_m if self.flange_face == "in" else self.bore_radius_out_m

    @property
    def flange_z_m(self) -> float:
        """Axial position of the flange face, m."""
        return 0.0 if self.flange_face == "in" else self.length_m

    @property
    def ring_z_m(self) -> float:
        """Axial position of the ring face-width centre, m."""
        z = self.ring_axial_position_m
        return 0.5 * self.length_m if z is None else float(z)


def default_housing_params(
    *,
    ring_pitch_radius_m: float = 0.081,
    module_m: float = 1.5e-3,
    face_width_m: float = 0.015,
    ring_root_radius_m: float | None = None,
    ring_rim_radius_m: float | None = None,
    **overrides: object,
) -> HousingParams:
    """Default housing for a ring gear of given pitch radius, module and face width.

    The inner radius is the ring's root radius (default r + 1.25 m), rounded to 0.5 mm; the
    outer radius the ring's rim radius if given, else the wall is 0.21 r thick ("thick
    housing": 17 mm for the seed set); the length six face widths (ring, carrier plates,
    bearings), the end plates 0.15 r thick, the bores 0.38 r and 0.49 r (bearing seats).

    Parameters
    ----------
    ring_pitch_radius_m : float
        Ring pitch radius, m (seed set 0.081 m).
    module_m : float
        Module, m.
    face_width_m : float
        Ring face width, m.
    ring_root_radius_m, ring_rim_radius_m : float, optional
        Ring root radius (H2's geometry) and rim outer radius (gear-set file), m.
    **overrides
        Any :class:`HousingParams` field.
    """
    r = float(ring_pitch_radius_m)
    if not (r > 0 and module_m > 0 and face_width_m > 0):
        raise GearwhineInputError(
            f"ring_pitch_radius_m={r}, module_m={module_m}, face_width_m={face_width_m} "
            "must be > 0"
        )
    root = r + 1.25 * module_m if ring_root_radius_m is None else float(ring_root_radius_m)
    inner = round(root * 2000) / 2000  # to 0.5 mm
    wall = (round(0.21 * r * 1000) / 1000 if ring_rim_radius_m is None
            else float(ring_rim_radius_m) - inner)
    kw: dict[str, object] = dict(
        inner_radius_m=inner,
        wall_thickness_m=wall,
        length_m=round(6.0 * face_width_m * 1000) / 1000,
        end_plate_thickness_m=round(0.15 * r * 1000) / 1000,
        bore_radius_in_m=round(0.38 * r * 1000) / 1000,
        bore_radius_out_m=round(0.49 * r * 1000) / 1000,
        face_width_m=float(face_width_m),
    )
    kw.update(overrides)
    return HousingParams(**kw)  # type: ignore[arg-type]


def direction_vector(direction: str | Sequence[float], angle_rad: float) -> NDArray[np.float64]:
    """Unit vector of a sensor direction at an angular position.

    Parameters
    ----------
    direction : str or sequence of 3 floats
        ``"radial"`` (outward), ``"tangential"`` (positive theta), ``"axial"`` (+z), ``"x"``,
        ``"y"``, ``"z"`` (optionally signed, ``"-radial"``), or a 3-vector.
    angle_rad : float
        Angular position of the point, rad.
    """
    if isinstance(direction, str):
        d = direction.strip().lower()
        sign = -1.0 if d.startswith("-") else 1.0
        d = d.lstrip("+-")
        c, s = math.cos(angle_rad), math.sin(angle_rad)
        table = {
            "radial": (c, s, 0.0), "r": (c, s, 0.0),
            "tangential": (-s, c, 0.0), "t": (-s, c, 0.0),
            "axial": (0.0, 0.0, 1.0), "z": (0.0, 0.0, 1.0),
            "x": (1.0, 0.0, 0.0), "y": (0.0, 1.0, 0.0),
        }
        if d not in table:
            raise GearwhineInputError(
                f"sensor direction={direction!r} is not radial/tangential/axial/x/y/z or a vector"
            )
        return sign * np.array(table[d])
    v = np.asarray(direction, dtype=float)
    if v.shape != (3,) or not np.all(np.isfinite(v)) or np.linalg.norm(v) == 0:
        raise GearwhineInputError(f"sensor direction={direction!r} must be a non-zero 3-vector")
    return v / np.linalg.norm(v)


@dataclass(frozen=True, slots=True, kw_only=True)
class HousingModel:
    """Assembled housing FE model (matrices over the free DOFs).

    Parameters
    ----------
    params : HousingParams
    stiffness, mass : scipy.sparse.csr_matrix, shape (n_free, n_free)
        K (N/m) and M (kg), symmetric.
    node_xyz : ndarray, shape (n_nodes, 3)
        Coordinates of the FE nodes, m. Nodal DOF ``3*i + c`` is component c (x, y, z) of node i.
    free_dofs : ndarray of int, shape (n_free,)
        Nodal DOF index of each free DOF (the clamped ones are removed).
    surface_matrix : scipy.sparse.csr_matrix, shape (n_surf, n_free)
        Row p = area-averaged outward normal displacement of radiating patch p.
    surface_area_m2, surface_centroid_m : ndarray, shapes (n_surf,), (n_surf, 3)
    surface_label : tuple of str
        Which face each patch lies on: "outer", "input_face", "output_face", "foot".
    n_elements : int
        Number of hexahedra.
    build_time_s : float
        Mesh generation + assembly time.
    """

    params: HousingParams
    stiffness: sp.csr_matrix
    mass: sp.csr_matrix
    node_xyz: NDArray[np.float64]
    free_dofs: NDArray[np.int64]
    surface_matrix: sp.csr_matrix
    surface_area_m2: NDArray[np.float64]
    surface_centroid_m: NDArray[np.float64]
    surface_label: tuple[str, ...]
    n_elements: int
    build_time_s: float
    _mesh: object = field(repr=False)
    _free_index: NDArray[np.int64] = field(repr=False)

    @property
    def n_dof(self) -> int:
        """Number of free DOFs."""
        return int(self.free_dofs.shape[0])

    @property
    def free_dof_xyz_m(self) -> NDArray[np.float64]:
        """Coordinates of each free DOF's node, shape (n_free, 3), m."""
        return self.node_xyz[self.free_dofs // 3]

    def _to_free(self, rows: sp.spmatrix) -> sp.csr_matrix:
        """Restrict a (n_rows, 3*n_nodes) operator to the free DOFs."""
        return sp.csr_matrix(rows.tocsc()[:, self.free_dofs])

    def observation_operator(
        self,
        angle_rad: float,
        axial_position_m: float,
        direction: str | Sequence[float] = "radial",
        *,
        radius_m: float | None = None,
    ) -> tuple[sp.csr_matrix, NDArray[np.float64]]:
        """Displacement along ``direction`` at the outer-surface node nearest a point.

        Parameters
        ----------
        angle_rad, axial_position_m : float
            Target point on the outer cylindrical surface (r = outer radius unless
            ``radius_m`` is given), rad and m.
        direction : str or 3-vector
            See :func:`direction_vector`; evaluated at the node's angle.

        Returns
        -------
        row : csr_matrix, shape (1, n_free)
            Displacement (m) per unit free-DOF vector.
        xyz : ndarray, shape (3,)
            The node actually used (the point is snapped to the nearest node of the quadratic
            mesh, within half an element).
        """
        p = self.params
        r = p.outer_radius_m if radius_m is None else float(radius_m)
        z = min(max(float(axial_position_m), 0.0), p.length_m)
        target = np.array([r * math.cos(angle_rad), r * math.sin(angle_rad), z])
        rad = np.hypot(self.node_xyz[:, 0], self.node_xyz[:, 1])
        on_surface = np.abs(rad - r) < 1e-6 * max(r, 1e-3)
        cand = np.flatnonzero(on_surface) if np.any(on_surface) else np.arange(len(rad))
        i = cand[np.argmin(np.linalg.norm(self.node_xyz[cand] - target, axis=1))]
        xyz = self.node_xyz[i]
        d = direction_vector(direction, math.atan2(xyz[1], xyz[0]))
        row = sp.csr_matrix((d, ([0, 0, 0], 3 * i + np.arange(3))), shape=(1, 3 * len(rad)))
        return self._to_free(row), xyz.copy()

    def ring_patch_operators(
        self, angles_rad: Sequence[float], *, half_width_rad: float | None = None
    ) -> list[tuple[sp.csr_matrix, NDArray[np.float64]]]:
        """:meth:`ring_patch_operator` at many angles, the facet quadrature built once."""
        p = self.params

        def selector(c):
            return _on_cylinder(c, p.inner_radius_m)

        fb = _facet_data(self._mesh, selector, intorder=13)
        return [self.ring_patch_operator(a, half_width_rad=half_width_rad, _facet_basis=fb)
                for a in angles_rad]

    def ring_patch_operator(
        self, angle_rad: float, *, half_width_rad: float | None = None, _facet_basis=None
    ) -> tuple[sp.csr_matrix, NDArray[np.float64]]:
        """Rigid-body average (t_x, t_y, theta_z) of an inner-ring-surface patch (RBE3-like).

        The patch is the inner cylindrical surface over the face width around the ring
        position, weighted by a Hann window cos^2(pi (theta - angle) / (2 w)) over
        |theta - angle| < w. Default w = wall thickness / inner radius: a tooth load spreads
        into the rim over about the rim thickness (11.7 deg, 3.5 tooth pitches, for the seed
        housing); mesh independent, so the coupling converges with refinement.

        Returns
        -------
        op : csr_matrix, shape (3, n_free)
            Rows: patch-averaged x and y translation (m) and in-plane rotation (rad) about the
            weighted patch centroid: least-squares rigid motion of the patch.
        centroid : ndarray, shape (3,)
            Weighted patch centroid, m.
        """
        p = self.params
        if half_width_rad is None:
            half_width_rad = p.wall_thickness_m / p.inner_radius_m
        w_half = float(half_width_rad)
        z0, b = p.ring_z_m, p.face_width_m

        def weight(x):
            ang = np.arctan2(x[1], x[0])
            dth = np.angle(np.exp(1j * (ang - angle_rad)))
            wt = np.where(np.abs(dth) < w_half, np.cos(np.pi * dth / (2 * w_half)) ** 2, 0.0)
            return wt * (np.abs(x[2] - z0) <= b / 2 + 1e-12)

        def selector(c):
            return _on_cylinder(c, p.inner_radius_m)

        ops, centroid = _facet_rigid_average(self._mesh, selector, weight, in_plane=True,
                                             facet_basis=_facet_basis)
        return self._to_free(ops), centroid

    def _bore_selector(self, side: Literal["in", "out"]):
        """Facet selector of the input or output bore surface (its end plate's cylinder)."""
        p = self.params
        if p.end_plate_thickness_m == 0:
            raise GearwhineInputError("housing has no end plates (end_plate_thickness_m=0)")
        rb = p.bore_radius_in_m if side == "in" else p.bore_radius_out_m
        zc = 0.5 * p.end_plate_thickness_m if side == "in" else (
            p.length_m - 0.5 * p.end_plate_thickness_m)

        def selector(c):
            return _on_cylinder(c, rb) & np.all(
                np.abs(c[2] - zc) < 0.5 * p.end_plate_thickness_m + 1e-9, axis=0)

        return selector

    def bore_operator(self, side: Literal["in", "out"]) -> sp.csr_matrix:
        """Area-averaged (t_x, t_y) translation of the input or output bore surface.

        Returns
        -------
        op : csr_matrix, shape (2, n_free)
            Rows: average x and y displacement of the bore (m) per unit free-DOF vector.
        """
        selector = self._bore_selector(side)
        ops, _ = _facet_rigid_average(self._mesh, selector, lambda x: np.ones(x.shape[1:]),
                                      in_plane=False)
        return self._to_free(ops[:2])

    def bore_rigid_operator(self, side: Literal["in", "out"]
                            ) -> tuple[sp.csr_matrix, NDArray[np.float64]]:
        r"""Least-squares rigid motion (t_x, t_y, t_z, theta_x, theta_y) of a bore surface.

        The bearing seat of the input (``"in"``) or output (``"out"``) end plate: the rigid
        motion u = t + theta x (x - c) closest (area-weighted) to the surface displacement,
        about the surface centroid c: t = mean of u, theta = J^{-1} \int (x - c) x u dA with
        J = \int (|x - c|^2 I - (x - c)(x - c)^T) dA. Used for the shaft bearings'
        outer rings (:mod:`gearwhine.simulate.drivetrain`, eq. D1).

        Returns
        -------
        op : csr_matrix, shape (5, n_free)
            Rows t_x, t_y, t_z (m) and theta_x, theta_y (rad) per unit free-DOF vector.
        centroid : ndarray, shape (3,)
            The bore surface centroid c, m.
        """
        selector = self._bore_selector(side)
        fb, _ = _facet_data(self._mesh, selector, intorder=5)
        if fb is None:
            raise GearwhineInputError(f"housing bore {side!r} selects no surface of the mesh")
        x = np.asarray(fb.global_coordinates())  # (3, nf, nq)
        wq = fb.dx
        total = wq.sum()
        c = (x * wq).sum(axis=(1, 2)) / total
        rel = x - c[:, None, None]
        jm = np.einsum("aq,q->", (rel**2).sum(axis=0).reshape(1, -1), wq.ravel()) * np.eye(3)
        jm = jm - np.einsum("afq,bfq,fq->ab", rel, rel, wq)
        jinv = np.linalg.pinv(jm)
        # (rel x u)_b = sum_comp cross[b][comp] u_comp
        cross = {0: {1: -rel[2], 2: rel[1]}, 1: {0: rel[2], 2: -rel[0]},
                 2: {0: -rel[1], 1: rel[0]}}
        nb = fb.Nbfun
        val = np.stack([np.asarray(fb.basis[i][0]) for i in range(nb)])  # (nb, nf, nq)
        edofs = fb.element_dofs  # (nb, nf)
        n = 3 * self._mesh.basis.N
        rows, cols, data = [], [], []
        for comp in range(3):  # translations: area means
            coef = (val * wq[None]).sum(axis=2) / total
            rows.append(np.full(coef.size, comp))
            cols.append((3 * edofs + comp).ravel())
            data.append(coef.ravel())
        for row, a in ((3, 0), (4, 1)):  # theta_x, theta_y
            for comp in range(3):
                w = sum(jinv[a, b] * cross[b][comp] for b in range(3) if comp in cross[b])
                coef = (val * (wq * w)[None]).sum(axis=2)
                rows.append(np.full(coef.size, row))
                cols.append((3 * edofs + comp).ravel())
                data.append(coef.ravel())
        op = sp.coo_matrix((np.concatenate(data), (np.concatenate(rows), np.concatenate(cols))),
                           shape=(5, n)).tocsr()
        return self._to_free(op), c

    def _mesh_n_theta(self) -> int:
        return int(self._mesh.n_theta)  # type: ignore[attr-defined]

    def mass_kg(self) -> float:
        """Total mass of the housing (free DOFs only, clamped nodes excluded), kg."""
        ux = np.zeros(self.n_dof)
        comp = self.free_dofs % 3 == 0
        ux[comp] = 1.0
        return float(ux @ (self.mass @ ux))


@dataclass(slots=True)
class _Mesh:
    """Structured quadratic hexahedral mesh + scalar basis (internal)."""

    mesh: object
    basis: object
    n_theta: int
    theta_rad: NDArray[np.float64]
    element_centre_rz: NDArray[np.float64]


def _on_cylinder(c: NDArray[np.float64], radius: float) -> NDArray[np.bool_]:
    """Facets (corners c, (3, 4, nf)) lying on the cylinder r = radius."""
    return np.all(np.abs(np.hypot(c[0], c[1]) - radius) < 1e-9 * max(radius, 1.0), axis=0)


def _on_plane_z(c: NDArray[np.float64], z: float) -> NDArray[np.bool_]:
    """Facets lying on the plane at axial position z."""
    return np.all(np.abs(c[2] - z) < 1e-12, axis=0)


def _support_facets(c: NDArray[np.float64], p: HousingParams) -> NDArray[np.bool_]:
    """Facets (corners c, (3, 4, nf)) on the bench: feet bottoms or the flange annulus."""
    if p.support == "flange":
        rad = np.hypot(c[0], c[1])
        return _on_plane_z(c, p.flange_z_m) & np.all(
            rad > p.flange_radius_m - 1e-9 * max(p.flange_radius_m, 1.0), axis=0)
    return _on_cylinder(c, p.outer_radius_m + p.foot_height_m)


def _levels(a: float, b: float, h: float, refine: int = 1) -> NDArray[np.float64]:
    n = max(1, math.ceil((b - a) / h - 1e-9)) * refine
    return np.linspace(a, b, n + 1)


def _generate_mesh(p: HousingParams) -> _Mesh:
    from skfem import Basis, ElementHexS2, MeshHex, MeshHex2

    h = p.element_size_m
    rf = p.refinement
    ri, ro = p.inner_radius_m, p.outer_radius_m
    has_plates = p.end_plate_thickness_m > 0
    has_feet = p.has_feet
    flange = p.support == "flange"
    # radial levels
    parts = []
    if has_plates:
        rb_lo, rb_hi = sorted((p.bore_radius_in_m, p.bore_radius_out_m))
        if rb_hi > rb_lo:
            parts.append(_levels(rb_lo, rb_hi, h, rf))
        parts.append(_levels(rb_hi, ri, h, rf))
    parts.append(_levels(ri, ro, h, rf))
    if has_feet:
        parts.append(_levels(ro, ro + p.foot_height_m, h, rf))
    if has_feet and p.corner_grading:
        dr = 0.25 * min(h, p.foot_height_m, p.wall_thickness_m) / rf
        parts.append(np.array([ro - dr, ro + dr, ro + p.foot_height_m - dr]))
    if has_plates and p.corner_grading:
        dr = 0.25 * min(h, p.end_plate_thickness_m, p.wall_thickness_m) / rf
        parts.append(np.array([ri - dr, ri + dr]))
    if flange:
        rfl = p.flange_radius_m
        parts.append(np.array([rfl]))
        if p.corner_grading and rfl > p.flange_face_min_radius_m + 1e-12:
            # a thin layer on each side of the clamp edge (a stress singularity)
            dr = 0.25 * min(h, p.wall_thickness_m) / rf
            parts.append(np.array([rfl - dr, rfl + dr]))
    rl = np.unique(np.concatenate(parts))
    # axial levels
    te, length = p.end_plate_thickness_m, p.length_m
    if has_plates:
        zl = np.unique(np.concatenate([
            _levels(0.0, te, h, rf), _levels(te, length - te, h, rf),
            _levels(length - te, length, h, rf)]))
        if p.corner_grading:  # thin layers at the plate/wall re-entrant corners
            dz = 0.25 * min(h, te) / rf
            zl = np.unique(np.r_[zl, te - dz, te + dz, length - te - dz, length - te + dz])
    else:
        zl = _levels(0.0, length, h, rf)
    if flange and p.corner_grading:  # thin layer under the flange face (clamp edge)
        dz = 0.25 * min(h, te if has_plates else h) / rf
        zl = np.unique(np.r_[zl, dz if p.flange_face == "in" else length - dz])
    # circumferential grid: the feet edges and the requested angles are grid lines, uniform
    # subdivision between them (element arc at the outer radius <= element_size_m); without
    # feet and with the N planet angles as grid angles (equally spaced) the grid is uniform with
    # a multiple of N divisions: the mesh is invariant under the planet-to-planet rotation
    breaks = {0.0}
    for a in p.foot_angles_deg if has_feet else ():
        breaks |= {(a - 0.5 * p.foot_width_deg) % 360.0, (a + 0.5 * p.foot_width_deg) % 360.0}
    breaks |= {float(a) % 360.0 for a in p.grid_angles_deg}
    if has_feet and p.corner_grading:
        # a thin element layer on each side of the foot edges (stress singularities)
        dg = 0.25 * math.degrees(h / ro) / rf
        for a in p.foot_angles_deg:
            for e in (a - 0.5 * p.foot_width_deg, a + 0.5 * p.foot_width_deg):
                breaks |= {(e - dg) % 360.0, (e + dg) % 360.0}
    b = np.array(sorted(round(x, 9) % 360.0 for x in breaks))
    b = np.unique(b)
    spans = np.diff(np.r_[b, b[0] + 360.0])
    dmax = math.degrees(h / ro)
    th_list = []
    for start_deg, span in zip(b, spans, strict=True):
        k = max(1, math.ceil(span / dmax - 1e-9)) * rf
        th_list.append(start_deg + span * np.arange(k) / k)
    thl = np.radians(np.concatenate(th_list))  # (n_theta,) node angles in [0, 2 pi)
    n_theta = len(thl)
    th_ext = np.r_[thl, thl[0] + 2 * np.pi]
    nr, nz = len(rl), len(zl)
    ii, jj, kk = np.meshgrid(np.arange(n_theta), np.arange(nr - 1), np.arange(nz - 1),
                             indexing="ij")
    ii, jj, kk = ii.ravel(), jj.ravel(), kk.ravel()
    rc = 0.5 * (rl[jj] + rl[jj + 1])
    zc = 0.5 * (zl[kk] + zl[kk + 1])
    tc = np.degrees(0.5 * (th_ext[ii] + th_ext[ii + 1]))
    tol = 1e-9
    active = (rc > ri - tol) & (rc < ro + tol)
    if has_plates:
        active |= (rc < ri) & (zc < te) & (rc > p.bore_radius_in_m)
        active |= (rc < ri) & (zc > length - te) & (rc > p.bore_radius_out_m)
    if has_feet:
        in_sector = np.zeros_like(active)
        for a in p.foot_angles_deg:
            d = (tc - a + 180.0) % 360.0 - 180.0
            in_sector |= np.abs(d) < 0.5 * p.foot_width_deg
        active |= (rc > ro) & in_sector
    ii, jj, kk = ii[active], jj[active], kk[active]
    if len(ii) == 0:
        raise GearwhineInputError("housing mesh is empty; check the housing dimensions")

    def nid(i, j, k):
        return ((i % n_theta) * nr + j) * nz + k

    # skfem hexahedron local order (x=r, y=theta, z): offsets (dr, dtheta, dz)
    offs = [(0, 0, 0), (1, 0, 0), (0, 1, 0), (0, 0, 1), (1, 1, 0), (1, 0, 1), (0, 1, 1),
            (1, 1, 1)]
    t = np.array([nid(ii + dt, jj + dr, kk + dz) for dr, dt, dz in offs])
    used, inv = np.unique(t, return_inverse=True)
    t = inv.reshape(t.shape)
    it, jr, kz = used // (nr * nz), (used // nz) % nr, used % nz
    # corner nodes in (r, theta, z); the quadratic nodes are the (r, theta, z) averages of the
    # corners of their edge / face / cell (theta unwrapped), mapped to x, y, z: the mesh is
    # isoparametric with its nodes on the exact cylinders and planes
    prtz = np.vstack([rl[jr], thl[it], zl[kz]])
    pts = np.vstack([prtz[0] * np.cos(prtz[1]), prtz[0] * np.sin(prtz[1]), prtz[2]])
    m1 = MeshHex(pts, t.astype(np.int32))

    def param_mean(conn):
        r = prtz[0][conn].mean(axis=0)
        z = prtz[2][conn].mean(axis=0)
        th = prtz[1][conn]
        th = th[0] + np.angle(np.exp(1j * (th - th[0]))).mean(axis=0)
        return np.vstack([r * np.cos(th), r * np.sin(th), z])

    doflocs = np.hstack([pts, param_mean(m1.edges), param_mean(m1.facets), param_mean(m1.t)])
    mesh = MeshHex2(doflocs, m1.t)
    basis = Basis(mesh, ElementHexS2(), intorder=4)
    return _Mesh(mesh=mesh, basis=basis, n_theta=n_theta, theta_rad=thl,
                 element_centre_rz=np.vstack([rc[active], zc[active]]))


def _assemble(basis, p: HousingParams, *, chunk: int = 256
              ) -> tuple[sp.csr_matrix, sp.csr_matrix]:
    """Vectorised assembly of linear elasticity K and consistent mass M (nodal DOF 3i+c).

    Elements are processed in blocks of ``chunk`` (the element matrices of the whole mesh,
    60 x 60 x 9 values per hexahedron with their indices, would take ~2 GB for the seed
    housing; a block of 256 takes ~0.2 GB), each block summed into the sparse result.
    """
    e, nu, rho = p.youngs_modulus_pa, p.poisson_ratio, p.density_kg_m3
    lam = e * nu / ((1 + nu) * (1 - 2 * nu))
    mu = e / (2 * (1 + nu))
    nb = basis.Nbfun
    dx_all = basis.dx  # (nel, nq)
    nel, nq = dx_all.shape
    n = 3 * basis.N
    eye3 = np.eye(3)[None, None, :, None, :]
    edofs_all = basis.element_dofs.T  # (nel, nb)
    k = sp.csr_matrix((n, n))
    m = sp.csr_matrix((n, n))
    for lo in range(0, nel, chunk):
        sl = slice(lo, min(lo + chunk, nel))
        ne = sl.stop - sl.start
        grad = np.stack([basis.basis[i][0].grad[:, sl] for i in range(nb)])  # (nb,3,ne,nq)
        val = np.stack([np.asarray(basis.basis[i][0])[sl] for i in range(nb)])  # (nb,ne,nq)
        sq = np.sqrt(dx_all[sl])
        g = np.transpose(grad * sq, (2, 0, 1, 3)).reshape(ne, nb * 3, nq)  # (ne, (i,a), q)
        prod = np.matmul(g, np.transpose(g, (0, 2, 1))).reshape(ne, nb, 3, nb, 3)
        lap = np.einsum("eicjc->eij", prod)
        ke = lam * prod + mu * np.transpose(prod, (0, 1, 4, 3, 2))
        ke = ke + mu * lap[:, :, None, :, None] * eye3
        v = np.transpose(val * sq, (1, 0, 2))  # (ne, nb, nq)
        me_s = rho * np.matmul(v, np.transpose(v, (0, 2, 1)))  # (ne, nb, nb)
        me = me_s[:, :, None, :, None] * eye3
        gd = (3 * edofs_all[sl][:, :, None] + np.arange(3)[None, None, :]).reshape(ne, nb * 3)
        rows = np.repeat(gd, nb * 3, axis=1).ravel()
        cols = np.tile(gd, (1, nb * 3)).ravel()
        k = k + sp.coo_matrix((ke.reshape(-1), (rows, cols)), shape=(n, n)).tocsr()
        m = m + sp.coo_matrix((me.reshape(-1), (rows, cols)), shape=(n, n)).tocsr()
    k = 0.5 * (k + k.T)
    m = 0.5 * (m + m.T)
    return k.tocsr(), m.tocsr()


def _facet_data(mesh_obj: _Mesh, selector, intorder: int = 5):
    """FacetBasis over boundary facets whose corners (3, 4, nf) satisfy ``selector``."""
    from skfem import ElementHexS2, FacetBasis

    mesh = mesh_obj.mesh
    bf = mesh.boundary_facets()
    corners = mesh.p[:, mesh.facets[:, bf]]  # (3, 4, nf): corner nodes lie on the exact surfaces
    facets = bf[selector(corners)]
    if len(facets) == 0:
        return None, facets
    fb = FacetBasis(mesh, ElementHexS2(), facets=facets, intorder=intorder)
    return fb, facets


def _facet_rigid_average(mesh_obj: _Mesh, selector, weight, *, in_plane: bool,
                         facet_basis=None):
    """Rows (t_x, t_y, t_z or theta_z) of the weighted least-squares rigid motion of a surface.

    ``facet_basis``: a ``_facet_data(mesh_obj, selector, intorder=13)`` result to reuse.
    """
    # 7 Gauss points per facet direction: the Hann-weighted patch edges do not fall on facet
    # edges, so the weight is integrated to ~1e-4 rather than exactly
    fb, facets = (_facet_data(mesh_obj, selector, intorder=13) if facet_basis is None
                  else facet_basis)
    n = 3 * mesh_obj.basis.N
    if fb is None:
        raise GearwhineInputError("housing coupling patch selects no surface of the mesh")
    x = np.asarray(fb.global_coordinates())  # (3, nf, nq)
    wq = weight(x) * fb.dx  # (nf, nq)
    total = wq.sum()
    if total <= 0:
        raise GearwhineInputError("housing coupling patch has zero area/weight")
    c = (x * wq).sum(axis=(1, 2)) / total
    rel = x - c[:, None, None]
    j = ((rel[0] ** 2 + rel[1] ** 2) * wq).sum()
    nb = fb.Nbfun
    val = np.stack([np.asarray(fb.basis[i][0]) for i in range(nb)])  # (nb, nf, nq)
    edofs = fb.element_dofs  # (nb, nf)
    rows, cols, data = [], [], []
    for comp in range(3):
        coef = (val * wq[None]).sum(axis=2) / total  # (nb, nf)
        rows.append(np.full(coef.size, comp))
        cols.append((3 * edofs + comp).ravel())
        data.append(coef.ravel())
    if in_plane:
        # theta = sum w (x dy - y dx) / J, with the patch-relative coordinates
        for comp, arm in ((0, -rel[1]), (1, rel[0])):
            coef = (val * (wq * arm)[None]).sum(axis=2) / j
            rows.append(np.full(coef.size, 2))
            cols.append((3 * edofs + comp).ravel())
            data.append(coef.ravel())
        rows[2] = rows[2][:0]
        cols[2] = cols[2][:0]
        data[2] = data[2][:0]
    op = sp.coo_matrix((np.concatenate(data), (np.concatenate(rows), np.concatenate(cols))),
                       shape=(3, n)).tocsr()
    return op, c


def _surface_patches(mesh_obj: _Mesh, p: HousingParams):
    """Radiating patches: exterior faces (outer wall, end faces, feet sides), one per facet."""
    ro, length = p.outer_radius_m, p.length_m
    foot_r = ro + p.foot_height_m

    def classify(c):
        outer = _on_cylinder(c, ro)
        ends = _on_plane_z(c, 0.0) | _on_plane_z(c, length)
        if p.support == "flange":
            foot_bottom = _support_facets(c, p)  # the flange annulus: on the bench
        elif p.foot_height_m > 0:
            foot_bottom = _on_cylinder(c, foot_r)
        else:
            foot_bottom = np.zeros_like(outer)
        beyond = np.all(np.hypot(c[0], c[1]) > ro - 1e-9, axis=0)
        foot_side = beyond & ~outer & ~foot_bottom & ~ends
        if p.support == "flange":
            ends = ends & ~foot_bottom
        return outer, ends, foot_bottom, foot_side

    def selector(c):
        outer, ends, foot_bottom, foot_side = classify(c)
        keep = outer | ends | foot_side
        if p.mounting == "free":
            keep |= foot_bottom
        return keep

    fb, facets = _facet_data(mesh_obj, selector)
    mesh = mesh_obj.mesh
    _, _, foot_bottom_f, foot_side_f = classify(mesh.p[:, mesh.facets[:, facets]])
    x = np.asarray(fb.global_coordinates())
    dx = fb.dx
    area = dx.sum(axis=1)
    nrm = fb.normals  # (3, nf, nq), outward
    nb = fb.Nbfun
    val = np.stack([np.asarray(fb.basis[i][0]) for i in range(nb)])  # (nb, nf, nq)
    edofs = fb.element_dofs
    nf = len(facets)
    rows, cols, data = [], [], []
    for comp in range(3):
        coef = (val * (nrm[comp] * dx)[None]).sum(axis=2) / area[None]  # (nb, nf)
        rows.append(np.broadcast_to(np.arange(nf), (nb, nf)).ravel())
        cols.append((3 * edofs + comp).ravel())
        data.append(coef.ravel())
    s = sp.coo_matrix((np.concatenate(data), (np.concatenate(rows), np.concatenate(cols))),
                      shape=(nf, 3 * mesh_obj.basis.N)).tocsr()
    centroid = ((x * dx).sum(axis=2) / area).T
    label = np.where(np.abs(centroid[:, 2]) < 1e-9, "input_face",
                     np.where(np.abs(centroid[:, 2] - length) < 1e-9, "output_face",
                              np.where(foot_side_f | foot_bottom_f, "foot", "outer")))
    return s, area, centroid, tuple(str(v) for v in label)


def build_housing_model(params: HousingParams | None = None, *,
                        progress: Callable[[int, int], None] | None = None) -> HousingModel:
    """Generate the housing mesh and assemble K and M (clamped feet removed when rigid).

    Parameters
    ----------
    params : HousingParams, optional
        Default :class:`HousingParams` ().
    progress : callable (done, total), optional
        After the mesh, the assembly, the supports and the radiating patches (total 4).

    Returns
    -------
    HousingModel
    """
    p = HousingParams() if params is None else params
    t0 = time.perf_counter()
    mesh_obj = _generate_mesh(p)
    if progress:
        progress(1, 4)
    k, m = _assemble(mesh_obj.basis, p)
    if progress:
        progress(2, 4)
    n_all = k.shape[0]
    if p.mounting != "free":
        def bottom(c):
            return _support_facets(c, p)

        fb, facets = _facet_data(mesh_obj, bottom)
        if fb is None:
            raise GearwhineInputError(f"housing {p.support} have no face to mount")
        if p.mounting == "rigid":
            nodes = mesh_obj.basis.get_dofs(facets).all()
            clamped = (3 * nodes[:, None] + np.arange(3)[None, :]).ravel()
        else:
            kf = p.foundation_stiffness_n_per_m3
            nb = fb.Nbfun
            val = np.stack([np.asarray(fb.basis[i][0]) for i in range(nb)])  # (nb, nf, nq)
            wv = val * np.sqrt(fb.dx)[None]
            ke_s = kf * np.einsum("ifq,jfq->fij", wv, wv)
            edofs = fb.element_dofs.T  # (nf, nb)
            blocks = []
            for comp in range(3):
                gd = 3 * edofs + comp
                blocks.append(sp.coo_matrix(
                    (ke_s.ravel(), (np.repeat(gd, nb, axis=1).ravel(),
                                    np.tile(gd, (1, nb)).ravel())), shape=(n_all, n_all)))
            k = (k + sum(blocks[1:], blocks[0])).tocsr()
            clamped = np.zeros(0, dtype=np.int64)
    else:
        clamped = np.zeros(0, dtype=np.int64)
    free = np.setdiff1d(np.arange(n_all), clamped)
    free_index = -np.ones(n_all, dtype=np.int64)
    free_index[free] = np.arange(len(free))
    kf_ = k[free][:, free].tocsr()
    mf_ = m[free][:, free].tocsr()
    if progress:
        progress(3, 4)
    s, area, centroid, label = _surface_patches(mesh_obj, p)
    s = sp.csr_matrix(s.tocsc()[:, free])
    node_xyz = np.asarray(mesh_obj.basis.doflocs.T, dtype=float)
    if progress:
        progress(4, 4)
    return HousingModel(
        params=p,
        stiffness=kf_,
        mass=mf_,
        node_xyz=node_xyz,
        free_dofs=free,
        surface_matrix=s,
        surface_area_m2=area,
        surface_centroid_m=centroid,
        surface_label=label,
        n_elements=int(mesh_obj.mesh.t.shape[1]),
        build_time_s=time.perf_counter() - t0,
        _mesh=mesh_obj,
        _free_index=free_index,
    )


@dataclass(frozen=True, slots=True, kw_only=True)
class ModeSolution:
    """Modes of a generalized symmetric problem K phi = omega^2 M phi.

    Parameters
    ----------
    omega2 : ndarray, shape (n_modes,)
        Eigenvalues omega^2, (rad/s)^2, ascending; rigid-body modes clipped to 0.
    shapes : ndarray, shape (n_dof, n_modes)
        Mass-normalised shapes (phi^T M phi = 1).
    n_below_fmax : int
        Number of eigenvalues below (2 pi f_max)^2 by Sylvester's law of inertia
        (negative pivots of an LDL^T of K - omega_max^2 M); equals n_modes when complete.
    fmax_hz : float
    solve_time_s : float
    static_solution : ndarray, shape (n_dof, n_rhs), optional
        :math:`x = K^{+} b` for the ``static_rhs`` asked of :func:`solve_modes`: the static
        response of the flexible part (M-orthogonal to the rigid-body modes), m per N.
    """

    omega2: NDArray[np.float64]
    shapes: NDArray[np.float64]
    n_below_fmax: int
    fmax_hz: float
    solve_time_s: float
    static_solution: NDArray[np.float64] | None = None

    @property
    def freq_hz(self) -> NDArray[np.float64]:
        """Natural frequencies, Hz."""
        return np.sqrt(self.omega2) / (2 * np.pi)


class _PermutedLU:
    """LU of ``A[perm][:, perm]`` in natural order, solving with A (the permutation hidden)."""

    def __init__(self, box: list, perm: NDArray[np.int64]) -> None:
        self.perm = perm
        # ``box`` holds the only reference to A, released here (A is a temporary K - s M:
        # ~60 MB less at the peak of the factorisation). Rows of the CSR, then columns of the
        # CSC: each a cheap major-axis selection, one temporary at a time.
        a = sp.csr_matrix(box.pop())[perm].tocsc()[:, perm]
        self._lu = sla.splu(a, permc_spec="NATURAL", diag_pivot_thresh=0.0,
                            options={"SymmetricMode": True})
        del a

    def solve(self, b):
        b = np.asarray(b, dtype=float)
        x = np.empty_like(b)
        x[self.perm] = self._lu.solve(np.ascontiguousarray(b[self.perm]))
        return x

    @property
    def U(self):  # SuperLU's name
        return self._lu.U


def _symmetric_lu(a: sp.spmatrix, perm: NDArray[np.int64] | None = None):
    """Symmetric-mode LU without pivoting (its pivots give the inertia).

    ``perm``: a fill-reducing symmetric permutation (:mod:`gearwhine.simulate.ordering`);
    None: SuperLU's minimum degree on A + A^T.
    """
    if perm is not None:
        box = [a]
        del a
        return _PermutedLU(box, perm)
    return sla.splu(
        sp.csc_matrix(a), permc_spec="MMD_AT_PLUS_A", diag_pivot_thresh=0.0,
        options={"SymmetricMode": True},
    )


class _ShiftInvert:
    """(K0 + U C U^T - s M)^-1 by a sparse LU of K0 - s M and the Woodbury identity.

    The low-rank part carries the springs that couple many housing DOFs at once (RBE3-like
    averages of the ring patches and bores): kept out of the sparse factorisation, they do not
    fill it in.
    """

    def __init__(self, k0, m, shift: float, u, c, perm=None) -> None:
        self.lu = _symmetric_lu(k0 - shift * m, perm)
        self.u = u
        if u is not None:
            # every column in one multi-right-hand-side solve (a drivetrain's bearings add
            # 5 columns each)
            w = self.lu.solve(np.asarray(u.toarray() if sp.issparse(u) else u, dtype=float))
            w = w.reshape(u.shape[0], u.shape[1])
            self.w = w
            utw = np.asarray(u.T @ w)
            self.g = np.diag(1.0 / c) + utw
            self.g_lu = __import__("scipy.linalg", fromlist=["lu_factor"]).lu_factor(self.g)
            # Sylvester: n_neg(A) = n_neg(A0) + n_neg(-C^-1 - U^T A0^-1 U) - r
            s_mat = -np.diag(1.0 / c) - 0.5 * (utw + utw.T)
            self.neg_correction = int(np.count_nonzero(np.linalg.eigvalsh(s_mat) < 0)) - len(c)
        else:
            self.neg_correction = 0

    def solve(self, b):
        import scipy.linalg as la

        x = self.lu.solve(np.asarray(b, dtype=float))
        if self.u is None:
            return x
        y = la.lu_solve(self.g_lu, np.asarray(self.u.T @ x))
        return x - self.w @ y

    def n_negative(self) -> int:
        d = self.lu.U.diagonal()
        return int(np.count_nonzero(d < 0)) + self.neg_correction


def solve_modes(
    stiffness: sp.spmatrix | NDArray[np.float64],
    mass: sp.spmatrix | NDArray[np.float64],
    fmax_hz: float,
    *,
    low_rank: tuple[sp.spmatrix, NDArray[np.float64]] | None = None,
    sigma_hz: float = -20.0,
    extra_modes: int = 4,
    static_rhs: NDArray[np.float64] | sp.spmatrix | None = None,
    ordering: Literal["auto", "nested-dissection", "mmd"] = "auto",
    dof_xyz_m: NDArray[np.float64] | None = None,
    progress: Callable[[int, int], None] | None = None,
) -> ModeSolution:
    r"""Every mode below ``fmax_hz`` by sparse shift-invert Lanczos (``eigsh`` with sigma).

    The number of modes below f_max is counted first by Sylvester's inertia of
    K - (2 pi f_max)^2 M (the signs of the pivots of a symmetric-mode LU without pivoting);
    then ``eigsh`` is asked for that many (plus ``extra_modes``) around a negative shift
    sigma = -(2 pi sigma_hz)^2 (so rigid-body modes are found). Dense or small matrices use
    ``scipy.linalg.eigh``.

    Parameters
    ----------
    stiffness, mass : sparse or dense, shape (n, n)
        Symmetric K0 (positive semi-definite) and M (positive definite).
    fmax_hz : float
        Upper frequency, Hz.
    low_rank : (U, c), optional
        Extra stiffness U diag(c) U^T (U sparse (n, r), c > 0 (r,)): K = K0 + U C U^T, handled
        by the Woodbury identity and the inertia of its Schur complement.
    sigma_hz : float
        Shift magnitude, Hz (the shift is negative).
    extra_modes : int
        Modes above f_max computed to check the gap (discarded).
    static_rhs : array_like or sparse, shape (n, n_rhs), optional
        Load vectors b (N) whose static responses :math:`K^{+} b` over the flexible part are
        wanted (``ModeSolution.static_solution``); b is first projected on the flexible
        subspace (its components on the rigid-body modes removed). Sparse: the shift-invert
        factorisation is reused: the kept modes' part is exact,
        :math:`\sum_k \phi_k \phi_k^T b/\omega_k^2`, and the rest y (modes above f_max) is
        the fixed point of :math:`(K - \sigma M) y = b_\perp - \sigma M y`, which contracts
        by :math:`|\sigma|/(\omega_{max}^2 + |\sigma|)` (~4e-6 for 20 Hz and 10 kHz) per
        iteration. Dense: one solve of :math:`K + M\Phi_0\Phi_0^T M` (rigid modes
        :math:`\Phi_0` lifted to 1), then the rigid part removed.
    ordering : {"auto", "nested-dissection", "mmd"}
        Fill-reducing order of the sparse factorisations: geometric nested dissection
        (:func:`gearwhine.simulate.ordering.nested_dissection`, needs ``dof_xyz_m``; about
        half the factorisation time of the seed housing) or SuperLU's minimum degree on
        A + A^T (``"mmd"``, the original path). ``"auto"``: nested dissection when
        ``dof_xyz_m`` is given. Both give the same modes to round-off.
    dof_xyz_m : ndarray, shape (n, 3), optional
        Location of each DOF's node, m (NaN rows: DOFs without one, e.g. lumped gear DOFs).
    progress : callable (done, total), optional
        Called after the inertia factorisation, the shift-invert factorisation, every
        Lanczos step (the expected count is about 2.5 x the modes asked) and the static
        solves; total 1000.

    Returns
    -------
    ModeSolution
        The modes below f_max, ascending, mass-normalised.

    Raises
    ------
    RuntimeError
        When the Lanczos solution misses a mode the inertia count found.
    """
    if not (math.isfinite(fmax_hz) and fmax_hz > 0):
        raise GearwhineInputError(f"fmax_hz={fmax_hz!r} must be > 0")
    t0 = time.perf_counter()
    lam_max = (2 * math.pi * fmax_hz) ** 2
    n = stiffness.shape[0]
    x_static = None
    if low_rank is not None:
        u, c = sp.csc_matrix(low_rank[0]), np.asarray(low_rank[1], dtype=float)
        if u.shape != (n, c.size) or np.any(c <= 0):
            raise GearwhineInputError("low_rank (U, c) must have U (n, r) and c > 0 (r,)")
    else:
        u, c = None, None
    if not sp.issparse(stiffness) or n <= 600:
        import scipy.linalg as la

        kd = stiffness.toarray() if sp.issparse(stiffness) else np.asarray(stiffness)
        if u is not None:
            ud = u.toarray()
            kd = kd + ud @ np.diag(c) @ ud.T
        md = mass.toarray() if sp.issparse(mass) else np.asarray(mass)
        w, v = la.eigh(kd, md)
        sel = w < lam_max
        w, v = w[sel], v[:, sel]
        count = int(sel.sum())
        if static_rhs is not None:
            scale0 = max(float(np.max(np.abs(w))) if w.size else 1.0, lam_max)
            x_static = _static_dense(kd, md, v[:, w < 1e-9 * scale0], static_rhs)
    else:
        k = sp.csc_matrix(stiffness)
        m = sp.csc_matrix(mass)
        if ordering not in ("auto", "nested-dissection", "mmd"):
            raise GearwhineInputError(f"{ordering=} must be 'auto', 'nested-dissection' or "
                                      "'mmd'")
        perm = None
        if ordering == "nested-dissection" or (ordering == "auto" and dof_xyz_m is not None):
            if dof_xyz_m is None:
                raise GearwhineInputError("ordering='nested-dissection' needs dof_xyz_m")
            from gearwhine.simulate.ordering import nested_dissection

            perm = nested_dissection(k + m, np.asarray(dof_xyz_m, dtype=float))

        def tick(done: float) -> None:
            if progress is not None:
                progress(int(round(1000 * done)), 1000)

        tick(0.0)
        try:
            count = _ShiftInvert(k, m, lam_max, u, c, perm).n_negative()
        except RuntimeError:  # exactly singular at f_max (a mode on the boundary): nudge it
            count = _ShiftInvert(k, m, lam_max * (1 + 1e-9), u, c, perm).n_negative()
        tick(0.3)
        sigma = -(2 * math.pi * sigma_hz) ** 2
        if count == 0:
            x_st = None
            if static_rhs is not None:
                si = _ShiftInvert(k, m, sigma, u, c, perm)
                x_st = _static_sparse(si, m, sigma, np.zeros(0), np.zeros((n, 0)), static_rhs)
            tick(1.0)
            return ModeSolution(omega2=np.zeros(0), shapes=np.zeros((n, 0)), n_below_fmax=0,
                                fmax_hz=float(fmax_hz), solve_time_s=time.perf_counter() - t0,
                                static_solution=x_st)
        si = _ShiftInvert(k, m, sigma, u, c, perm)
        tick(0.6)
        n_req = min(count + extra_modes, n - 2)
        n_expect = 2.5 * n_req  # Lanczos steps ARPACK takes with ncv = 2k + 1 (measured)
        n_op = [0]

        def opinv(b):
            n_op[0] += 1
            tick(0.6 + 0.35 * min(n_op[0] / n_expect, 1.0))
            return si.solve(b)

        op = sla.LinearOperator(k.shape, matvec=opinv, dtype=float)
        k_full = k if u is None else (k + u @ sp.diags(c) @ u.T).tocsc()
        w, v = sla.eigsh(k_full, k=n_req, M=m, sigma=sigma, OPinv=op, which="LM", tol=1e-10,
                         ncv=min(n - 1, max(2 * n_req + 1, n_req + 20)))
        order = np.argsort(w)
        w, v = w[order], v[:, order]
        sel = w < lam_max
        if int(sel.sum()) != count:
            raise RuntimeError(
                f"eigen-solution found {int(sel.sum())} modes below {fmax_hz} Hz, the inertia "
                f"count says {count}"
            )
        w, v = w[sel], v[:, sel]
        norms = np.sqrt(np.einsum("ik,ik->k", v, m @ v))
        v = v / norms
    scale = max(float(np.max(np.abs(w))) if w.size else 1.0, lam_max)
    w = np.where(w < 1e-9 * scale, 0.0, w)
    if sp.issparse(stiffness) and n > 600 and static_rhs is not None:
        x_static = _static_sparse(si, m, sigma, w, v, static_rhs)
    if progress is not None:
        progress(1000, 1000)
    return ModeSolution(omega2=w, shapes=v, n_below_fmax=count, fmax_hz=float(fmax_hz),
                        solve_time_s=time.perf_counter() - t0, static_solution=x_static)


def _as_dense_rhs(b: Any, n: int) -> NDArray[np.float64]:
    arr = b.toarray() if sp.issparse(b) else np.asarray(b, dtype=float)
    arr = np.asarray(arr, dtype=float)
    if arr.ndim == 1:
        arr = arr[:, None]
    if arr.ndim != 2 or arr.shape[0] != n or not np.all(np.isfinite(arr)):
        raise GearwhineInputError(f"static_rhs must be finite ({n}, n_rhs), got {arr.shape}")
    return arr


def _static_dense(k: NDArray, m: NDArray, v0: NDArray, b: Any) -> NDArray[np.float64]:
    """K^+ b on the flexible subspace; v0 (n, n_rigid) mass-normalised rigid-body modes."""
    import scipy.linalg as la

    bd = _as_dense_rhs(b, k.shape[0])
    mv0 = m @ v0
    b_flex = bd - mv0 @ (v0.T @ bd)  # force with no component on the rigid-body modes
    # K + s M V0 V0^T M is non-singular (rigid-body eigenvalues 0 -> s) and equals K on the
    # flexible subspace for any s > 0 (V0^T b_flex = 0 forces V0^T M x = 0); s of the size of
    # K's diagonal keeps it well conditioned (s = 1 left rcond ~1e-18 with stiff supports)
    shift = mv0 @ mv0.T
    tr = float(np.trace(shift))
    scale = float(np.trace(k)) / tr if tr > 0 else 1.0
    x = la.solve(k + scale * shift, b_flex, assume_a="sym")
    return x - v0 @ (mv0.T @ x)


def _static_sparse(si: _ShiftInvert, m: Any, sigma: float, w: NDArray, v: NDArray, b: Any,
                   *, rtol: float = 1e-10, max_iter: int = 30) -> NDArray[np.float64]:
    """K^+ b reusing the factorisation of K - sigma M (see :func:`solve_modes`).

    The iteration contracts by |sigma| / (omega_max^2 + |sigma|) (~4e-6) per step down to the
    round-off floor of the LU solves (~1e-12 relative change for the FE housing), hence
    ``rtol`` 1e-10 (reached in 2-3 steps).
    """
    bd = _as_dense_rhs(b, v.shape[0])
    flex = w > 0
    vtb = v.T @ bd
    x_kept = v[:, flex] @ (vtb[flex] / w[flex, None])
    b_rest = bd - m @ (v @ vtb)  # no component on the kept (rigid and flexible) modes
    y = np.zeros_like(bd)
    for _ in range(max_iter):
        y_new = si.solve(b_rest - sigma * (m @ y))
        y_new = y_new - v @ (v.T @ (m @ y_new))  # round-off drift back onto the kept modes
        done = np.linalg.norm(y_new - y) <= rtol * max(np.linalg.norm(y_new), 1e-300)
        y = y_new
        if done:
            break
    else:
        raise RuntimeError(f"static solve did not converge in {max_iter} iterations")
    return x_kept + y


def housing_modes(model: HousingModel, fmax_hz: float = 10_000.0, *,
                  ordering: Literal["auto", "nested-dissection", "mmd"] = "auto"
                  ) -> ModeSolution:
    """Modes of the housing alone below ``fmax_hz`` (see :func:`solve_modes`)."""
    return solve_modes(model.stiffness, model.mass, fmax_hz, dof_xyz_m=model.free_dof_xyz_m,
                       ordering=ordering)
