r"""Flexible drivetrain: shafts, bearings and planet pins assembled with the lumped gear set.

Methods
-------
The Lin & Parker planetary model of :mod:`gearwhine.simulate.lumped` (in-plane DOFs x, y and
u = r theta of every body) is extended by:

* the **input shaft** carrying the sun and the **output shaft** carrying the carrier:
  Timoshenko beams (:mod:`gearwhine.simulate.beams`, six DOFs per node) along the gear-set axis
  z. The sun (carrier) is a rigid disc at the node ``gear_at_mm``: its in-plane DOFs *are* that
  node's ``ux``, ``uy`` and ``r_b rz`` (``r_c rz`` for the carrier), eliminated by the
  transformation ``x_full = T q`` (``K = T^T K_full T``, same for M); its mass also acts on the
  node's ``uz`` and its diametral inertia I_d (eq. D2 below) on ``rx`` and ``ry``. Each
  shaft's coordinate starts at its bench end: the motor (brake) coupling acts between the
  motor (brake) inertia and the shaft's node 0 torsion, the same spring as today's k / r^2
  between u's;
* **rolling bearings** (:mod:`gearwhine.simulate.bearings`): diagonal springs (radial, radial,
  axial, tilt, tilt) on the node at ``position_mm`` over (ux, uy, uz, rx, ry). In the lumped
  model their outer rings are on the (carrier-frame) ground; in the full model they are
  returned as :class:`BearingCoupling` records (DOF indices, stiffnesses, axial position in
  the housing frame), which :mod:`gearwhine.simulate.modal` connects to the rigid-body motion
  of the housing bore of that shaft (input shaft -> input bore, output -> output bore): the
  outer ring moves as a rigid bearing seat with the bore (eq. D1 below);
* **planet pins and planet bearings**: the pin, a Timoshenko beam of ``[planet_pin]``
  diameter and length clamped at both ends in the carrier plates, with the planet bearings
  (``shaft = "planet"``, ``position_mm`` along the pin) as radial springs between the pin and
  the planet (kept parallel to the axis by its two spur meshes), is condensed statically into
  the planet's support stiffness, which replaces the single ``bearing_stiffness_n_per_m.planet``
  spring (radial and tangential, as before). Without ``[planet_pin]`` the pin is rigid and the
  planet bearings act in parallel; without planet bearings the lumped planet spring sits at
  mid-pin;
* **carrier compliance**: ``[output_shaft]`` keys ``carrier_torsional_stiffness_nm_per_rad``
  (a spring between the shaft node's rz and the carrier's in-plane rotation, which then stays
  a DOF of its own) and ``carrier_tilt_stiffness_nm_per_rad`` (the carrier's diametral inertia
  on two tilt DOFs of its own, springs to the node's rx, ry). Absent: rigid.

The gear set is spur and in-plane: the meshes act on ux, uy and rz of the gear nodes only; the
shafts' axial and tilting motions carry the out-of-plane inertia of the discs. Gyroscopic
terms are neglected (as in the lumped model). Axial positions: the sun and carrier lie in the
ring's mid-plane z_ring of the housing, so shaft position s is at housing z
``z_ring - (gear_at - s)`` for the input shaft (motor side, z < z_ring) and
``z_ring + (gear_at - s)`` for the output shaft.

Full-model bearing coupling (eq. D1): with (t, theta) the least-squares rigid motion of the
bore surface about its centroid c (``HousingModel.bore_rigid_operator``), the outer ring of a
bearing at housing z_b moves by

.. math::

    u_x = t_x + \theta_y (z_b - c_z),\quad u_y = t_y - \theta_x (z_b - c_z),\quad
    u_z = t_z,\quad r_x = \theta_x,\quad r_y = \theta_y                          (D1)

and the bearing adds ``sum_d k_d (x_shaft,d - u_d)^2 / 2``.

Diametral (tilt) inertia of the gear bodies (eq. D2), b the face width: the sun is a hollow
cylinder of length b, the carrier's mass sits at its two side plates (centres +-0.8 b, 0.6 b
thick, the lumped model's proportions):

.. math::

    I_{d,s} = \frac{I_{p,s}}{2} + \frac{m_s b^2}{12},\qquad
    I_{d,c} = \frac{I_{p,c}}{2} + m_c b^2 \left(0.8^2 + \frac{0.6^2}{12}\right)      (D2)

(a thin disc, I_p / 2, underestimates the seed sun's tilt inertia by 16 %; the sun-side
critical pair has the sun tilting on the overhung shaft end and is 2.4 % lower with D2).

Absent tables keep the lumped model exactly (:func:`drivetrain_params_from_gearset` returns
None and nothing here is used). The limit of infinitely stiff shafts (no mass), pins and
bearings placed at the gears reproduces the lumped model (tested to 5e-4).

TOML (all optional; lengths in mm from each shaft's bench end)::

    [input_shaft]                                  # carries the sun
    segments = [{length_mm = 30, outer_diameter_mm = 20, inner_diameter_mm = 0}, ...]
    gear_at_mm = 128.0
    [output_shaft]                                 # carries the carrier
    segments = [...]
    gear_at_mm = 100.0
    carrier_torsional_stiffness_nm_per_rad = 3.2e6 # optional
    carrier_tilt_stiffness_nm_per_rad = 1e5        # optional
    [[bearings]]
    shaft = "input"            # "input" | "output" | "planet"
    position_mm = 89.0         # along the shaft (planet: along the pin)
    radial_stiffness_n_per_m = 1.6e8
    axial_stiffness_n_per_m = 1.0e7
    tilt_stiffness_nm_per_rad = 2.6e3
    [planet_pin]
    diameter_mm = 18.0
    length_mm = 19.0

Public API
----------
DRIVETRAIN_TABLES           the TOML tables read here
ShaftParams, BearingParams, PlanetPinParams, DrivetrainParams  frozen records (SI)
drivetrain_params_from_dict parse the tables (every value checked, the key named)
drivetrain_params_from_gearset  the tables of a GearSet, or None when it has none
without_drivetrain          the same GearSet with rigid gear bodies (the tables removed)
planet_support_stiffness    pin + planet bearings condensed to one planet spring, N/m
diametral_inertia           tilt inertia of the sun / carrier body (eq. D2)
BearingCoupling             a bearing's shaft DOFs, stiffnesses and housing position
DrivetrainModel             M, K, R_j, DOF names, shaft mass, bearing couplings
build_drivetrain_model      assemble the flexible drivetrain with the lumped gear set
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass, field, replace
from typing import Any, Literal

import numpy as np
from numpy.typing import NDArray

from gearwhine.errors import GearwhineInputError
from gearwhine.simulate.beams import (
    DEFAULT_ELEMENT_LENGTH_M,
    NODE_DOFS,
    ShaftSegment,
    build_shaft,
)
from gearwhine.simulate.bearings import BEARING_DOFS, BearingStiffness
from gearwhine.simulate.lumped import LumpedParams, build_lumped_model

__all__ = [
    "DRIVETRAIN_TABLES",
    "ShaftParams",
    "BearingParams",
    "PlanetPinParams",
    "DrivetrainParams",
    "drivetrain_params_from_dict",
    "drivetrain_params_from_gearset",
    "without_drivetrain",
    "planet_support_stiffness",
    "diametral_inertia",
    "BearingCoupling",
    "DrivetrainModel",
    "build_drivetrain_model",
]

#: Gear-set TOML tables of the flexible drivetrain.
DRIVETRAIN_TABLES = ("input_shaft", "output_shaft", "bearings", "planet_pin")

_SHAFT_KEYS = {"segments", "gear_at_mm", "max_element_length_mm"}
_OUTPUT_EXTRA = {"carrier_torsional_stiffness_nm_per_rad", "carrier_tilt_stiffness_nm_per_rad"}
_SEGMENT_KEYS = {"length_mm", "outer_diameter_mm", "inner_diameter_mm"}
_BEARING_KEYS = {"shaft", "position_mm", "radial_stiffness_n_per_m", "axial_stiffness_n_per_m",
                 "tilt_stiffness_nm_per_rad", "name"}
_PIN_KEYS = {"diameter_mm", "length_mm"}


@dataclass(frozen=True, slots=True, kw_only=True)
class ShaftParams:
    """A shaft (SI): segments from its bench end, the gear seat, optional carrier compliance.

    Parameters
    ----------
    segments : tuple of ShaftSegment
    gear_at_m : float
        Position of the gear (sun or carrier) centre from the shaft's bench end, m.
    max_element_length_m : float
        Largest beam element, m.
    carrier_torsional_stiffness_nm_per_rad, carrier_tilt_stiffness_nm_per_rad : float or None
        Output shaft only: carrier body compliance between the hub node and the carrier
        (None = rigid).
    """

    segments: tuple[ShaftSegment, ...]
    gear_at_m: float
    max_element_length_m: float = DEFAULT_ELEMENT_LENGTH_M
    carrier_torsional_stiffness_nm_per_rad: float | None = None
    carrier_tilt_stiffness_nm_per_rad: float | None = None

    def __post_init__(self) -> None:
        object.__setattr__(self, "segments", tuple(self.segments))
        if not self.segments:
            raise GearwhineInputError("shaft segments must not be empty")
        g = float(self.gear_at_m)
        if not (math.isfinite(g) and 0 <= g <= self.length_m + 1e-12):
            raise GearwhineInputError(
                f"gear_at_mm={g * 1e3:g} must lie on the shaft (0 to {self.length_m * 1e3:g} mm)")
        object.__setattr__(self, "gear_at_m", g)
        for name in ("carrier_torsional_stiffness_nm_per_rad",
                     "carrier_tilt_stiffness_nm_per_rad"):
            v = getattr(self, name)
            if v is not None and not (math.isfinite(float(v)) and float(v) > 0):
                raise GearwhineInputError(f"{name}={v!r} must be > 0")

    @property
    def length_m(self) -> float:
        """Overall length, m."""
        return float(sum(s.length_m for s in self.segments))


@dataclass(frozen=True, slots=True, kw_only=True)
class BearingParams:
    """One bearing (SI).

    Parameters
    ----------
    shaft : {"input", "output", "planet"}
    position_m : float
        Along its shaft from the bench end (planet: along the pin from its first end), m.
    stiffness : BearingStiffness
    name : str
    """

    shaft: Literal["input", "output", "planet"]
    position_m: float
    stiffness: BearingStiffness
    name: str = ""

    def __post_init__(self) -> None:
        if self.shaft not in ("input", "output", "planet"):
            raise GearwhineInputError(
                f"bearing shaft={self.shaft!r} must be 'input', 'output' or 'planet'")
        p = float(self.position_m)
        if not (math.isfinite(p) and p >= 0):
            raise GearwhineInputError(f"bearing position={p!r} m must be >= 0")
        object.__setattr__(self, "position_m", p)


@dataclass(frozen=True, slots=True, kw_only=True)
class PlanetPinParams:
    """Planet pin: solid steel beam clamped in both carrier plates (SI)."""

    diameter_m: float
    length_m: float

    def __post_init__(self) -> None:
        for name in ("diameter_m", "length_m"):
            v = float(getattr(self, name))
            if not (math.isfinite(v) and v > 0):
                raise GearwhineInputError(f"planet pin {name}={v!r} must be > 0")
            object.__setattr__(self, name, v)


@dataclass(frozen=True, slots=True, kw_only=True)
class DrivetrainParams:
    """Every drivetrain value (SI); materials of the shafts and pins.

    Parameters
    ----------
    input_shaft, output_shaft : ShaftParams or None
    bearings : tuple of BearingParams
    planet_pin : PlanetPinParams or None
    young_modulus_pa, poisson_ratio, density_kg_m3 : float
        Shaft and pin material (the sun's material of the gear set; steel by default).
    gear_face_width_m : float
        Face width b of the gears, m: the axial extent of the sun and carrier bodies in their
        diametral (tilt) inertia, eq. D2. 0 = thin discs (I_d = I_p / 2).
    """

    input_shaft: ShaftParams | None = None
    output_shaft: ShaftParams | None = None
    bearings: tuple[BearingParams, ...] = ()
    planet_pin: PlanetPinParams | None = None
    young_modulus_pa: float = 210e9
    poisson_ratio: float = 0.3
    density_kg_m3: float = 7850.0
    gear_face_width_m: float = 0.0

    def __post_init__(self) -> None:
        object.__setattr__(self, "bearings", tuple(self.bearings))
        b = float(self.gear_face_width_m)
        if not (math.isfinite(b) and b >= 0):
            raise GearwhineInputError(f"gear face width {b!r} m must be >= 0")
        object.__setattr__(self, "gear_face_width_m", b)
        for b in self.bearings:
            sh = {"input": self.input_shaft, "output": self.output_shaft}.get(b.shaft)
            if b.shaft in ("input", "output"):
                if sh is None:
                    raise GearwhineInputError(
                        f"bearing {b.name or b.shaft!r} on the {b.shaft} shaft needs an "
                        f"[{b.shaft}_shaft] table")
                if b.position_m > sh.length_m + 1e-12:
                    raise GearwhineInputError(
                        f"bearing {b.name or b.shaft!r} position {b.position_m * 1e3:g} mm lies "
                        f"beyond the {b.shaft} shaft ({sh.length_m * 1e3:g} mm)")
            elif self.planet_pin is not None and b.position_m > self.planet_pin.length_m + 1e-12:
                raise GearwhineInputError(
                    f"planet bearing position {b.position_m * 1e3:g} mm lies beyond the pin "
                    f"({self.planet_pin.length_m * 1e3:g} mm)")
        for side, sh in (("input", self.input_shaft), ("output", self.output_shaft)):
            if sh is not None and not any(b.shaft == side for b in self.bearings):
                raise GearwhineInputError(
                    f"[{side}_shaft] needs at least one [[bearings]] with shaft = '{side}'")
        if self.input_shaft is not None and (
                self.input_shaft.carrier_torsional_stiffness_nm_per_rad is not None
                or self.input_shaft.carrier_tilt_stiffness_nm_per_rad is not None):
            raise GearwhineInputError("carrier_*_stiffness keys belong to [output_shaft]")

    def shaft(self, side: str) -> ShaftParams | None:
        """The ``"input"`` or ``"output"`` shaft."""
        return self.input_shaft if side == "input" else self.output_shaft


def _num(where: str, table: Mapping[str, Any], key: str, *, required: bool = True,
         positive: bool = True, default: float | None = None) -> float | None:
    if key not in table:
        if required:
            raise GearwhineInputError(f"{where} lacks the key {key!r}")
        return default
    v = table[key]
    if isinstance(v, bool) or not isinstance(v, int | float) or not math.isfinite(float(v)):
        raise GearwhineInputError(f"{where}.{key}={v!r} must be a finite number")
    v = float(v)
    if v < 0 or (positive and v == 0):
        raise GearwhineInputError(f"{where}.{key}={v!r} must be {'> 0' if positive else '>= 0'}")
    return v


def _check_keys(where: str, table: Any, allowed: set[str]) -> None:
    if not isinstance(table, Mapping):
        raise GearwhineInputError(f"{where} must be a table, got {type(table).__name__}")
    unknown = sorted(set(table) - allowed)
    if unknown:
        raise GearwhineInputError(
            f"{where} has unknown key {unknown[0]!r} (allowed: {', '.join(sorted(allowed))})")


def _shaft(where: str, table: Any, output: bool) -> ShaftParams:
    _check_keys(where, table, _SHAFT_KEYS | (_OUTPUT_EXTRA if output else set()))
    segs = table.get("segments")
    if not isinstance(segs, list | tuple) or not segs:
        raise GearwhineInputError(f"{where}.segments must be a non-empty array of tables "
                                  "{length_mm, outer_diameter_mm, inner_diameter_mm}")
    out = []
    for i, s in enumerate(segs):
        w = f"{where}.segments[{i}]"
        _check_keys(w, s, _SEGMENT_KEYS)
        try:
            out.append(ShaftSegment(
                length_m=_num(w, s, "length_mm") * 1e-3,
                outer_diameter_m=_num(w, s, "outer_diameter_mm") * 1e-3,
                inner_diameter_m=_num(w, s, "inner_diameter_mm", required=False,
                                      positive=False, default=0.0) * 1e-3))
        except GearwhineInputError as exc:
            raise GearwhineInputError(f"{w}: {exc}") from None
    h = _num(where, table, "max_element_length_mm", required=False,
             default=DEFAULT_ELEMENT_LENGTH_M * 1e3) * 1e-3
    try:
        return ShaftParams(
            segments=tuple(out), gear_at_m=_num(where, table, "gear_at_mm", positive=False) * 1e-3,
            max_element_length_m=h,
            carrier_torsional_stiffness_nm_per_rad=_num(
                where, table, "carrier_torsional_stiffness_nm_per_rad", required=False),
            carrier_tilt_stiffness_nm_per_rad=_num(
                where, table, "carrier_tilt_stiffness_nm_per_rad", required=False))
    except GearwhineInputError as exc:
        raise GearwhineInputError(f"{where}: {exc}") from None


def drivetrain_params_from_dict(
    tables: Mapping[str, Any],
    *,
    where: str = "",
    young_modulus_pa: float = 210e9,
    poisson_ratio: float = 0.3,
    density_kg_m3: float = 7850.0,
    face_width_m: float = 0.0,
) -> DrivetrainParams | None:
    """Parse ``[input_shaft]``, ``[output_shaft]``, ``[[bearings]]``, ``[planet_pin]``.

    Parameters
    ----------
    tables : mapping
        Any mapping holding (some of) :data:`DRIVETRAIN_TABLES` (other keys ignored).
    where : str
        File name for the messages.
    young_modulus_pa, poisson_ratio, density_kg_m3 : float
        Shaft and pin material.
    face_width_m : float
        Gear face width (the sun's and carrier's axial extent, eq. D2), m.

    Returns
    -------
    DrivetrainParams or None
        None when none of the tables is present (today's lumped model exactly).

    Raises
    ------
    GearwhineInputError
        Unknown key, missing key, bad value (named with its table), a bearing on a shaft
        that is not given, a shaft without bearings.
    """
    if not any(t in tables for t in DRIVETRAIN_TABLES):
        return None
    pre = f"{where}: " if where else ""
    ins = _shaft(f"{pre}[input_shaft]", tables["input_shaft"], False) if (
        "input_shaft" in tables) else None
    outs = _shaft(f"{pre}[output_shaft]", tables["output_shaft"], True) if (
        "output_shaft" in tables) else None
    raw = tables.get("bearings", ())
    if isinstance(raw, Mapping) or not isinstance(raw, list | tuple):
        raise GearwhineInputError(f"{pre}[[bearings]] must be an array of tables "
                                  "([[bearings]] in TOML)")
    bearings = []
    for i, b in enumerate(raw):
        w = f"{pre}[[bearings]][{i}]"
        _check_keys(w, b, _BEARING_KEYS)
        shaft = b.get("shaft")
        if shaft not in ("input", "output", "planet"):
            raise GearwhineInputError(
                f"{w}.shaft={shaft!r} must be 'input', 'output' or 'planet'")
        try:
            k = BearingStiffness(
                radial_n_per_m=_num(w, b, "radial_stiffness_n_per_m"),
                axial_n_per_m=_num(w, b, "axial_stiffness_n_per_m", required=False,
                                   positive=False, default=0.0),
                tilt_nm_per_rad=_num(w, b, "tilt_stiffness_nm_per_rad", required=False,
                                     positive=False, default=0.0))
        except GearwhineInputError as exc:
            raise GearwhineInputError(f"{w}: {exc}") from None
        name = b.get("name", f"{shaft}{sum(1 for x in bearings if x.shaft == shaft)}")
        if not isinstance(name, str):
            raise GearwhineInputError(f"{w}.name={name!r} must be a string")
        bearings.append(BearingParams(shaft=shaft, position_m=_num(
            w, b, "position_mm", positive=False) * 1e-3, stiffness=k, name=name))
    pin = None
    if "planet_pin" in tables:
        w = f"{pre}[planet_pin]"
        _check_keys(w, tables["planet_pin"], _PIN_KEYS)
        pin = PlanetPinParams(diameter_m=_num(w, tables["planet_pin"], "diameter_mm") * 1e-3,
                              length_m=_num(w, tables["planet_pin"], "length_mm") * 1e-3)
    try:
        return DrivetrainParams(input_shaft=ins, output_shaft=outs, bearings=tuple(bearings),
                                planet_pin=pin, young_modulus_pa=young_modulus_pa,
                                poisson_ratio=poisson_ratio, density_kg_m3=density_kg_m3,
                                gear_face_width_m=face_width_m)
    except GearwhineInputError as exc:
        raise GearwhineInputError(f"{pre}{exc}") from None


def drivetrain_params_from_gearset(gearset: Any) -> DrivetrainParams | None:
    """The drivetrain tables of a gear set (its ``extra``), or None when it has none."""
    extra = getattr(gearset, "extra", None) or {}
    mat = gearset.sun.material
    return drivetrain_params_from_dict(
        extra, where=str(getattr(gearset, "source", "")),
        young_modulus_pa=float(mat.young_modulus_pa), poisson_ratio=float(mat.poisson_ratio),
        density_kg_m3=float(mat.density_kg_m3),
        face_width_m=float(getattr(gearset, "face_width_m", 0.0) or 0.0))


def without_drivetrain(gearset: Any) -> Any:
    """The gear set with its drivetrain tables removed: today's rigid-body lumped model.

    For comparisons (bench/modal.py, tests) and for users who want the former model of a set
    whose file has the tables.
    """
    extra = {k: v for k, v in dict(gearset.extra).items() if k not in DRIVETRAIN_TABLES}
    return replace(gearset, extra=extra)


def planet_support_stiffness(dt: DrivetrainParams, lumped_planet_n_per_m: float) -> float:
    """Planet support stiffness (radial = tangential) from the pin and the planet bearings.

    The pin (``dt.planet_pin``) is a Timoshenko beam clamped at both ends; the planet, a rigid
    body kept parallel to the pin, is joined to it by the planet bearings' radial springs (at
    their ``position_mm``) or, without planet bearings, by ``lumped_planet_n_per_m`` at
    mid-pin. The compliance under a unit force on the planet is the static condensation.

    Returns
    -------
    float
        N/m; the sum of the bearings' radial stiffnesses for a rigid pin (no ``[planet_pin]``).
    """
    planet = [b for b in dt.bearings if b.shaft == "planet"]
    if dt.planet_pin is None:
        if not planet:
            return float(lumped_planet_n_per_m)
        return float(sum(b.stiffness.radial_n_per_m for b in planet))
    pin = dt.planet_pin
    if planet:
        pos = [b.position_m for b in planet]
        kr = [b.stiffness.radial_n_per_m for b in planet]
    else:
        pos, kr = [0.5 * pin.length_m], [float(lumped_planet_n_per_m)]
    shaft = build_shaft([ShaftSegment(length_m=pin.length_m, outer_diameter_m=pin.diameter_m)],
                        young_modulus_pa=dt.young_modulus_pa, poisson_ratio=dt.poisson_ratio,
                        density_kg_m3=dt.density_kg_m3, points_m=pos,
                        max_element_length_m=min(DEFAULT_ELEMENT_LENGTH_M, pin.length_m / 8))
    nn = shaft.n_nodes
    plane = np.sort(np.r_[6 * np.arange(nn), 6 * np.arange(nn) + 4])  # (ux, ry)
    free = plane[(plane // 6 != 0) & (plane // 6 != nn - 1)]  # clamped ends
    nf = free.size
    k = np.zeros((nf + 1, nf + 1))
    k[:nf, :nf] = shaft.stiffness[np.ix_(free, free)]
    for z, kb in zip(pos, kr, strict=True):
        node = shaft.node_at(z)
        if node in (0, nn - 1):  # a bearing at a clamped end: straight to the carrier
            k[nf, nf] += kb
            continue
        i = int(np.flatnonzero(free == 6 * node)[0])
        k[np.ix_([i, nf], [i, nf])] += kb * np.array([[1.0, -1.0], [-1.0, 1.0]])
    f = np.zeros(nf + 1)
    f[nf] = 1.0
    return float(1.0 / np.linalg.solve(k, f)[nf])


@dataclass(frozen=True, slots=True, kw_only=True)
class BearingCoupling:
    """A shaft bearing whose outer ring sits in a housing bore (full model) or on ground.

    Parameters
    ----------
    name : str
    shaft : {"input", "output"}
    bore : {"in", "out"}
        The housing bore carrying it (input shaft -> ``"in"``, output -> ``"out"``).
    dof_index : ndarray of int, shape (5,)
        Model DOFs of the inner ring (shaft node) over :data:`~gearwhine.simulate.bearings.
        BEARING_DOFS` (ux, uy, uz, rx, ry).
    stiffness : ndarray, shape (5,)
        (k_r, k_r, k_a, k_theta, k_theta), N/m and N m/rad.
    housing_z_m : float
        Axial position of the bearing in the housing frame (0 = input face), m.
    """

    name: str
    shaft: str
    bore: str
    dof_index: NDArray[np.int64]
    stiffness: NDArray[np.float64]
    housing_z_m: float


@dataclass(frozen=True, slots=True, kw_only=True)
class DrivetrainModel:
    """Assembled flexible drivetrain + gear set (same interface as ``LumpedModel``).

    Parameters
    ----------
    params : LumpedParams
        The gear set's lumped values (the planet spring replaced by the pin + bearings).
    drivetrain : DrivetrainParams
    mass, stiffness : ndarray, shape (n_dof, n_dof)
        M (consistent shaft mass + lumped bodies) and K (with the mean mesh stiffnesses and,
        when ``grounded``, the shaft bearings to ground).
    stiffness_mesh : ndarray, shape (2N, n_dof, n_dof)
    structural_vectors : ndarray, shape (2N, n_dof)
        R_j^T of eq. 23 over the model DOFs.
    mass_shaft : ndarray, shape (n_dof, n_dof)
        The part of M held by the shaft elements and the discs' out-of-plane inertia (for the
        ``"shaft"`` mode family).
    dof_names : tuple of str
        The lumped DOFs (``sun.x`` = the input shaft's gear-node ux, ...) then
        ``input_shaft.n{i}.{dof}``, ``output_shaft.n{i}.{dof}``, ``carrier.rx``/``.ry``.
    bearing_couplings : tuple of BearingCoupling
        The input and output shaft bearings.
    grounded : bool
        Whether the bearings' outer rings are on ground (lumped model) — then they are in K.
    shaft_node_z_m : mapping
        ``"input"``/``"output"``: housing-frame axial positions of the shaft nodes, m.
    """

    params: LumpedParams
    drivetrain: DrivetrainParams
    mass: NDArray[np.float64]
    stiffness: NDArray[np.float64]
    stiffness_mesh: NDArray[np.float64]
    structural_vectors: NDArray[np.float64]
    mass_shaft: NDArray[np.float64]
    dof_names: tuple[str, ...]
    bearing_couplings: tuple[BearingCoupling, ...]
    grounded: bool
    shaft_node_z_m: Mapping[str, NDArray[np.float64]] = field(default_factory=dict)

    @property
    def n_dof(self) -> int:
        return len(self.dof_names)

    def dof_index(self, name: str) -> int:
        """Index of the DOF called ``name``."""
        try:
            return self.dof_names.index(name)
        except ValueError:
            raise GearwhineInputError(f"no DOF named {name!r} in the drivetrain model") from None


def _disc_inertia(params: LumpedParams, body: str, r_key: str) -> tuple[float, float, float]:
    """(mass kg, polar inertia kg m^2, radius m) of a lumped body."""
    r = float(params.radii_m.get(r_key, 0.0))
    if r <= 0:
        raise GearwhineInputError(
            f"the drivetrain needs the {body} radius ({r_key}) of the gear geometry; a "
            "[lumped]-only input has none")
    return float(params.mass_kg[body]), float(params.inertia_over_r2_kg[body]) * r * r, r


#: Carrier plate centres at +-0.8 b from the gear plane, plates 0.6 b thick (the lumped
#: carrier's proportions, :func:`gearwhine.simulate.lumped.lumped_params_from_gearset`).
_CARRIER_AXIAL_FACTOR = 0.8**2 + 0.6**2 / 12


def diametral_inertia(mass_kg: float, polar_kg_m2: float, face_width_m: float,
                      body: str) -> float:
    """Diametral (tilt) inertia of the sun or carrier body about its centre, kg m^2 (eq. D2).

    Sun: a hollow cylinder of axial length b, ``I_d = I_p / 2 + m b^2 / 12`` (exact). Carrier:
    its mass at the two side plates of the lumped model (centres +-0.8 b, 0.6 b thick),
    ``I_d = I_p / 2 + m b^2 (0.8^2 + 0.6^2 / 12)`` (the pins, ~15 % of the mass, counted with
    the plates). ``b = 0`` gives the thin disc, ``I_p / 2``.
    """
    b2 = float(face_width_m) ** 2
    fac = 1.0 / 12.0 if body == "sun" else _CARRIER_AXIAL_FACTOR
    return 0.5 * float(polar_kg_m2) + float(mass_kg) * b2 * fac


def build_drivetrain_model(
    params: LumpedParams,
    drivetrain: DrivetrainParams,
    *,
    ground_bearings: bool = True,
    ring_z_m: float = 0.0,
) -> DrivetrainModel:
    """Assemble the shafts, bearings, pins and carrier compliance with the lumped gear set.

    Parameters
    ----------
    params : LumpedParams
        Gear set (with ``radii_m`` ``sun_base`` and ``carrier``).
    drivetrain : DrivetrainParams
    ground_bearings : bool
        True (lumped model): the shaft bearings' outer rings on ground, in K. False (full
        model): left out of K and returned in ``bearing_couplings`` for the housing bores.
    ring_z_m : float
        Housing-frame axial position of the gear plane (for ``housing_z_m``), m.

    Returns
    -------
    DrivetrainModel
    """
    dt = drivetrain
    kb = dict(params.bearing_stiffness_n_per_m)
    kb["planet"] = planet_support_stiffness(dt, kb["planet"])
    has_in, has_out = dt.input_shaft is not None, dt.output_shaft is not None
    if has_in:
        kb["sun"] = 0.0
    if has_out:
        kb["carrier"] = 0.0
    base = replace(params, bearing_stiffness_n_per_m=kb,
                   motor_coupling_n_per_m=0.0 if has_in else params.motor_coupling_n_per_m,
                   brake_coupling_n_per_m=0.0 if has_out else params.brake_coupling_n_per_m)
    lm = build_lumped_model(base)
    n_l = lm.n_dof
    names_full = list(lm.dof_names)
    blocks_k, blocks_m, blocks_ms = [lm.stiffness], [lm.mass], [np.zeros_like(lm.mass)]
    offsets: dict[str, int] = {}
    shafts: dict[str, Any] = {}
    node_z: dict[str, NDArray[np.float64]] = {}
    off = n_l
    for side, sp in (("input", dt.input_shaft), ("output", dt.output_shaft)):
        if sp is None:
            continue
        pts = [sp.gear_at_m, 0.0] + [b.position_m for b in dt.bearings if b.shaft == side]
        sh = build_shaft(sp.segments, young_modulus_pa=dt.young_modulus_pa,
                         poisson_ratio=dt.poisson_ratio, density_kg_m3=dt.density_kg_m3,
                         points_m=pts, max_element_length_m=sp.max_element_length_m)
        shafts[side], offsets[side] = sh, off
        sign = -1.0 if side == "input" else 1.0
        node_z[side] = ring_z_m + sign * (sp.gear_at_m - sh.node_z_m)
        names_full += [f"{side}_shaft.n{i}.{d}" for i in range(sh.n_nodes) for d in NODE_DOFS]
        blocks_k.append(np.array(sh.stiffness))
        blocks_m.append(np.array(sh.mass))
        blocks_ms.append(np.array(sh.mass))
        off += sh.n_dof
    carrier_tilt = has_out and dt.output_shaft.carrier_tilt_stiffness_nm_per_rad is not None
    if carrier_tilt:
        names_full += ["carrier.rx", "carrier.ry"]
        for b in (blocks_k, blocks_m, blocks_ms):
            b.append(np.zeros((2, 2)))
        off += 2
    n_full = off
    from scipy.linalg import block_diag

    k_full = block_diag(*blocks_k)
    m_full = block_diag(*blocks_m)
    ms_full = block_diag(*blocks_ms)

    def gidx(side: str, node: int, dof: str) -> int:
        return offsets[side] + shafts[side].dof(node, dof)

    def spring(i: int, j: int | None, k: float, a: float = 1.0, b: float = 1.0) -> None:
        """k (a x_i - b x_j)^2 / 2 (j None: to ground)."""
        if j is None:
            k_full[i, i] += k * a * a
            return
        k_full[np.ix_([i, j], [i, j])] += k * np.array([[a * a, -a * b], [-a * b, b * b]])

    # tie the gear bodies to their nodes: x_full = T q
    tied: dict[int, tuple[int, float]] = {}  # shaft DOF -> (lumped DOF, factor)
    if has_in:
        m_s, ip_s, r_bs = _disc_inertia(params, "sun", "sun_base")
        g = shafts["input"].node_at(dt.input_shaft.gear_at_m)
        tied[gidx("input", g, "ux")] = (lm.dof_index("sun.x"), 1.0)
        tied[gidx("input", g, "uy")] = (lm.dof_index("sun.y"), 1.0)
        tied[gidx("input", g, "rz")] = (lm.dof_index("sun.u"), 1.0 / r_bs)
        id_s = diametral_inertia(m_s, ip_s, dt.gear_face_width_m, "sun")  # eq. D2
        for d, val in (("uz", m_s), ("rx", id_s), ("ry", id_s)):
            i = gidx("input", g, d)
            m_full[i, i] += val
            ms_full[i, i] += val
        if params.has_motor:  # motor coupling: motor.u = r_bs theta_m against node 0's rz
            spring(lm.dof_index("motor.u"), gidx("input", 0, "rz"),
                   params.motor_coupling_n_per_m, 1.0, r_bs)
    if has_out:
        m_c, ip_c, r_c = _disc_inertia(params, "carrier", "carrier")
        sp = dt.output_shaft
        g = shafts["output"].node_at(sp.gear_at_m)
        tied[gidx("output", g, "ux")] = (lm.dof_index("carrier.x"), 1.0)
        tied[gidx("output", g, "uy")] = (lm.dof_index("carrier.y"), 1.0)
        i_rz = gidx("output", g, "rz")
        if sp.carrier_torsional_stiffness_nm_per_rad is None:
            tied[i_rz] = (lm.dof_index("carrier.u"), 1.0 / r_c)
        else:  # carrier.u stays: k_ct (u_c / r_c - rz)^2 / 2
            spring(lm.dof_index("carrier.u"), i_rz,
                   sp.carrier_torsional_stiffness_nm_per_rad / r_c**2, 1.0, r_c)
        iz = gidx("output", g, "uz")
        m_full[iz, iz] += m_c
        ms_full[iz, iz] += m_c
        id_c = diametral_inertia(m_c, ip_c, dt.gear_face_width_m, "carrier")  # eq. D2
        for d, extra in (("rx", n_full - 2), ("ry", n_full - 1)):
            i = gidx("output", g, d)
            tgt = extra if carrier_tilt else i
            m_full[tgt, tgt] += id_c
            ms_full[tgt, tgt] += id_c
            if carrier_tilt:
                spring(extra, i, sp.carrier_tilt_stiffness_nm_per_rad)
        if params.has_brake:
            spring(lm.dof_index("brake.u"), gidx("output", 0, "rz"),
                   params.brake_coupling_n_per_m, 1.0, r_c)
    couplings_full = []
    for b in dt.bearings:
        if b.shaft == "planet":
            continue
        sh = shafts[b.shaft]
        node = sh.node_at(b.position_m)
        idx = np.array([gidx(b.shaft, node, d) for d in BEARING_DOFS])
        kd = b.stiffness.diagonal
        if ground_bearings:
            k_full[idx, idx] += kd
        couplings_full.append((b, idx, kd, float(node_z[b.shaft][node])))
    free = [i for i in range(n_full) if i not in tied]
    col = {i: c for c, i in enumerate(free)}
    t = np.zeros((n_full, len(free)))
    for i in free:
        t[i, col[i]] = 1.0
    for i, (j, fac) in tied.items():
        t[i, col[j]] = fac
    k = t.T @ k_full @ t
    m = t.T @ m_full @ t
    ms = t.T @ ms_full @ t
    names = tuple(names_full[i] for i in free)
    rmat = lm.structural_vectors @ t[:n_l]
    kj = base.mesh_stiffness_n_per_m
    k_mesh = kj[:, None, None] * rmat[:, :, None] * rmat[:, None, :]
    couplings = []
    for b, idx, kd, z in couplings_full:
        ci = np.array([col[i] if i in col else -1 for i in idx])
        if np.any(ci < 0):  # a bearing on a tied DOF (at the gear node): its lumped DOF
            ci = np.array([col[i] if i in col else col[tied[i][0]] for i in idx])
        couplings.append(BearingCoupling(
            name=b.name, shaft=b.shaft, bore="in" if b.shaft == "input" else "out",
            dof_index=ci, stiffness=kd, housing_z_m=z))
    return DrivetrainModel(
        params=base, drivetrain=dt, mass=0.5 * (m + m.T), stiffness=0.5 * (k + k.T),
        stiffness_mesh=k_mesh, structural_vectors=rmat, mass_shaft=0.5 * (ms + ms.T),
        dof_names=names, bearing_couplings=tuple(couplings), grounded=ground_bearings,
        shaft_node_z_m=node_z)
