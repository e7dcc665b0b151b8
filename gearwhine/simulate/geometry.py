"""Involute geometry of the planetary set: profile shift, radii, paths of contact, kinematics.

Formulas are those of ISO 21771:2007 (cylindrical involute gears, concepts and geometry) with its
sign convention for internal gears (for the ring, z2 = -Zr in the centre-distance equations;
a positive profile-shift coefficient thickens the ring's teeth and reduces its tip diameter).
Both meshes share one operating centre distance ``a`` (Neufond et al. 2019, Table 1:
a = 50.8 mm while m (Zs + Zp) / 2 = 50.25 mm and m (Zr - Zp) / 2 = 51.0 mm), so

* sun-planet (external):  inv a_w = inv a_t + 2 tan a_n (x_s + x_p) / (Zs + Zp),
  cos a_w = (Zs + Zp) m_t cos a_t / (2 a);
* planet-ring (internal): inv a_w' = inv a_t + 2 tan a_n (x_p + x_r) / (Zp - Zr),
  cos a_w' = (Zr - Zp) m_t cos a_t / (2 a).

These fix x_s + x_p and x_p + x_r; the third condition is the *split*
(``GearSet.profile_shift_split``): ``"equal"`` (default) sets x_s = x_p, ``"planet-zero"`` sets
x_p = 0. Any explicitly given shift takes precedence and the others follow; explicit values that
contradict the centre distance are rejected. No tip shortening is applied (default tip
diameters d +/- 2 m (h_a* + x)); the tip clearance of all four tip/root pairs is checked.

Positions along a line of action are *planet roll lengths* rho (m): the distance from the
planet's base-circle tangent point of that line, so a point at radius r on the planet has
rho = sqrt(r^2 - r_bp^2). On the sun-planet line the sun's roll length is a sin a_w - rho, on the
planet-ring line the ring's is rho + a sin a_w'. With the sun driving, contact on the sun line
runs from the planet tip (largest rho) down; on the ring line (planet driving the ring in the
carrier frame) it runs from the ring tip (smallest rho) up to the planet tip.

Kinematics (ring fixed, sun input, carrier output): f_c = f_s Zs / (Zs + Zr),
f_mesh = Zr f_c = Zs (f_s - f_c), planet pass = N f_c, planet spin relative to the carrier
-(f_s - f_c) Zs / Zp.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray

from gearwhine.errors import GearwhineInputError
from gearwhine.simulate.gearset import GearSet

__all__ = [
    "involute",
    "inverse_involute",
    "GearGeometry",
    "MeshGeometry",
    "Geometry",
    "Kinematics",
    "profile_shifts",
    "operating_pressure_angles",
    "compute_geometry",
    "kinematics",
    "mesh_frequency_hz",
    "half_thickness_angle",
]


def involute(alpha: ArrayLike) -> NDArray[np.float64] | float:
    """inv(alpha) = tan(alpha) - alpha (alpha in rad)."""
    a = np.asarray(alpha, dtype=float)
    out = np.tan(a) - a
    return float(out) if out.ndim == 0 else out


def inverse_involute(y: float) -> float:
    """The angle alpha in (0, pi/2) with inv(alpha) = y (Newton, to machine precision)."""
    if not y > 0:
        raise ValueError(f"inverse_involute: {y=} must be > 0")
    a = (3.0 * y) ** (1.0 / 3.0)  # inv(a) ~ a^3/3 for small a
    a = min(a, 1.5)
    for _ in range(60):
        f = math.tan(a) - a - y
        d = math.tan(a) ** 2
        step = f / d
        a -= step
        if a <= 0:
            a = 1e-6
        if abs(step) < 1e-15:
            break
    return a


@dataclass(frozen=True, slots=True, kw_only=True)
class GearGeometry:
    """Transverse geometry of one gear (SI, radii in m).

    Attributes
    ----------
    role : str
    teeth : int
    internal : bool
    profile_shift : float
        x (ISO 21771 sign convention).
    reference_radius_m, base_radius_m, tip_radius_m, root_radius_m : float
        For the ring the tip radius is the inner (smaller) one, the root radius the outer one.
    form_radius_m : float
        Radius where the usable involute ends on the root side (external gears: generated form
        circle of the rack, ISO 21771 eq. for d_Ff; ring: root radius minus the fillet).
    reference_thickness_m : float
        Transverse circular tooth thickness at the reference circle.
    base_thickness_angle_rad : float
        beta = s_b / r_b = s / r + 2 inv(alpha_t) (paper eq. 4); for the ring, the angle of its
        tooth at its base circle (it may be negative: the ring's involute does not reach the
        base circle).
    undercut : bool
        True when the generating rack undercuts the tooth (form circle at the base circle).
    """

    role: str
    teeth: int
    internal: bool
    profile_shift: float
    reference_radius_m: float
    base_radius_m: float
    tip_radius_m: float
    root_radius_m: float
    form_radius_m: float
    reference_thickness_m: float
    base_thickness_angle_rad: float
    undercut: bool

    @property
    def tip_roll_length_m(self) -> float:
        """sqrt(r_a^2 - r_b^2): roll length of the tip point on this gear's base circle."""
        return math.sqrt(max(self.tip_radius_m**2 - self.base_radius_m**2, 0.0))

    @property
    def form_roll_length_m(self) -> float:
        """sqrt(r_Ff^2 - r_b^2): roll length of the form (active-profile limit) point."""
        return math.sqrt(max(self.form_radius_m**2 - self.base_radius_m**2, 0.0))


@dataclass(frozen=True, slots=True, kw_only=True)
class MeshGeometry:
    """One of the two mesh types (all N sun-planet meshes are alike, so are the ring ones).

    Attributes
    ----------
    kind : {"sun_planet", "planet_ring"}
    operating_pressure_angle_rad : float
        Transverse operating pressure angle alpha_wt.
    line_of_action_length_m : float
        a sin(alpha_wt): distance between the two base tangent points T1 T2.
    path_start_m, path_end_m : float
        Planet roll lengths rho (see module docstring) where contact starts and ends, in the
        order contact runs (sun line: start > end; ring line: start < end).
    path_length_m : float
        g_alpha = |path_end - path_start|.
    base_pitch_m : float
        Transverse base pitch p_bt = pi m_t cos(alpha_t).
    contact_ratio : float
        Transverse contact ratio eps_alpha = g_alpha / p_bt.
    overlap_ratio : float
        eps_beta = b sin(beta) / (pi m_n).
    operating_pitch_radius_planet_m : float
        Planet's operating pitch radius in this mesh.
    tip_clearance_m : tuple of float
        (clearance under the mate's tip at the planet root, under the planet tip at the mate's
        root), m.
    """

    kind: str
    operating_pressure_angle_rad: float
    line_of_action_length_m: float
    path_start_m: float
    path_end_m: float
    path_length_m: float
    base_pitch_m: float
    contact_ratio: float
    overlap_ratio: float
    operating_pitch_radius_planet_m: float
    tip_clearance_m: tuple[float, float]

    @property
    def total_contact_ratio(self) -> float:
        """eps_gamma = eps_alpha + eps_beta."""
        return self.contact_ratio + self.overlap_ratio

    @property
    def direction(self) -> int:
        """+1 when rho grows as contact runs (ring line), -1 when it decreases (sun line)."""
        return 1 if self.path_end_m > self.path_start_m else -1


@dataclass(frozen=True, slots=True, kw_only=True)
class Geometry:
    """Complete geometry of a planetary set.

    Attributes
    ----------
    sun, planet, ring : GearGeometry
    sun_planet, planet_ring : MeshGeometry
    transverse_module_m : float
    transverse_pressure_angle_rad : float
    base_helix_angle_rad : float
    center_distance_m : float
    face_width_m : float
    """

    sun: GearGeometry
    planet: GearGeometry
    ring: GearGeometry
    sun_planet: MeshGeometry
    planet_ring: MeshGeometry
    transverse_module_m: float
    transverse_pressure_angle_rad: float
    base_helix_angle_rad: float
    center_distance_m: float
    face_width_m: float

    @property
    def base_pitch_m(self) -> float:
        """Transverse base pitch, common to all three gears, m."""
        return self.sun_planet.base_pitch_m

    @property
    def base_radii_m(self) -> tuple[float, float, float]:
        """(sun, planet, ring) base radii, m."""
        return (self.sun.base_radius_m, self.planet.base_radius_m, self.ring.base_radius_m)

    @property
    def operating_pressure_angles_rad(self) -> tuple[float, float]:
        """(sun-planet, planet-ring) transverse operating pressure angles, rad."""
        return (self.sun_planet.operating_pressure_angle_rad,
                self.planet_ring.operating_pressure_angle_rad)

    def mesh(self, kind: str) -> MeshGeometry:
        """``"sun_planet"`` or ``"planet_ring"``."""
        if kind == "sun_planet":
            return self.sun_planet
        if kind == "planet_ring":
            return self.planet_ring
        raise ValueError(f"{kind=} must be 'sun_planet' or 'planet_ring'")


def _transverse(gs: GearSet) -> tuple[float, float, float]:
    beta = gs.helix_angle_rad
    m_t = gs.module_m / math.cos(beta)
    alpha_t = math.atan(math.tan(gs.pressure_angle_rad) / math.cos(beta))
    beta_b = math.atan(math.tan(beta) * math.cos(alpha_t))
    return m_t, alpha_t, beta_b


def operating_pressure_angles(gs: GearSet) -> tuple[float, float]:
    """Transverse operating pressure angles (sun-planet, planet-ring) at the shared centre
    distance, rad: cos a_w = |a_0| cos a_t / a with a_0 = m_t (Zs + Zp) / 2, m_t (Zr - Zp) / 2.

    Raises
    ------
    GearwhineInputError
        When the centre distance cannot be reached (|cos a_w| >= 1).
    """
    m_t, alpha_t, _ = _transverse(gs)
    a = gs.center_distance_m
    zs, zp, zr = gs.sun.teeth, gs.planet.teeth, gs.ring.teeth
    out = []
    for kind, a0 in (("sun-planet", m_t * (zs + zp) / 2), ("planet-ring", m_t * (zr - zp) / 2)):
        c = a0 * math.cos(alpha_t) / a
        if not 0.5 < c < 1.0:
            raise GearwhineInputError(
                f"{gs.source}: [gearset] center_distance_mm={a * 1e3:g} gives cos(alpha_w)={c:.4g}"
                f" for the {kind} mesh (reference centre distance {a0 * 1e3:g} mm): not reachable"
            )
        out.append(math.acos(c))
    return out[0], out[1]


def profile_shifts(gs: GearSet) -> tuple[float, float, float]:
    """Profile-shift coefficients (x_sun, x_planet, x_ring) consistent with the centre distance.

    The sums follow from the no-backlash meshing equations (ISO 21771, module docstring);
    the split is: explicit values first, then ``gs.profile_shift_split`` ("equal":
    x_sun = x_planet; "planet-zero": x_planet = 0).

    Raises
    ------
    GearwhineInputError
        Explicit shifts contradicting the centre distance (by more than 1e-4).
    """
    _, alpha_t, _ = _transverse(gs)
    aw_sp, aw_pr = operating_pressure_angles(gs)
    zs, zp, zr = gs.sun.teeth, gs.planet.teeth, gs.ring.teeth
    tan_n = math.tan(gs.pressure_angle_rad)
    sum_sp = (zs + zp) * (involute(aw_sp) - involute(alpha_t)) / (2 * tan_n)
    sum_pr = (zp - zr) * (involute(aw_pr) - involute(alpha_t)) / (2 * tan_n)
    xs, xp, xr = gs.sun.profile_shift, gs.planet.profile_shift, gs.ring.profile_shift
    if xp is None:
        if xs is not None:
            xp = sum_sp - xs
        elif xr is not None:
            xp = sum_pr - xr
        elif gs.profile_shift_split == "equal":
            xp = sum_sp / 2.0
        else:
            xp = 0.0
    xs_d = sum_sp - xp
    xr_d = sum_pr - xp
    for role, given, derived in (("sun", xs, xs_d), ("ring", xr, xr_d)):
        if given is not None and abs(given - derived) > 1e-4:
            raise GearwhineInputError(
                f"{gs.source}: [{role}] profile_shift={given:g} contradicts the centre distance "
                f"{gs.center_distance_m * 1e3:g} mm (with x_planet={xp:.6g} it must be "
                f"{derived:.6g}); omit it to derive it"
            )
    return float(xs_d), float(xp), float(xr_d)


def half_thickness_angle(g: GearGeometry, radius_m: ArrayLike, alpha_t: float) -> NDArray:
    """Half the angular thickness of a tooth at ``radius_m`` (rad), shape of ``radius_m``.

    External gear: psi(r) = s / (2 r_ref) + inv(alpha_t) - inv(alpha(r)); ring (internal):
    psi(r) = pi / Zr - [e / (2 r_ref) + inv(alpha_t) - inv(alpha(r))] with the space width
    e = pi m_t - s. alpha(r) = arccos(r_b / r), radii below the base circle use alpha = 0.
    """
    r = np.asarray(radius_m, dtype=float)
    cos_a = np.clip(g.base_radius_m / r, -1.0, 1.0)
    inv_r = np.tan(np.arccos(cos_a)) - np.arccos(cos_a)
    if not g.internal:
        return g.reference_thickness_m / (2 * g.reference_radius_m) + involute(alpha_t) - inv_r
    e = math.pi * g.reference_radius_m * 2 / g.teeth - g.reference_thickness_m
    return math.pi / g.teeth - (e / (2 * g.reference_radius_m) + involute(alpha_t) - inv_r)


def _gear_geometry(gs: GearSet, role: str, x: float, m_t: float, alpha_t: float) -> GearGeometry:
    gear = getattr(gs, role)
    mn = gs.module_m
    z = gear.teeth
    r = z * m_t / 2.0
    rb = r * math.cos(alpha_t)
    ha, hf = gs.addendum_coefficient, gs.dedendum_coefficient
    rho_tool = gs.tool_tip_radius_coefficient * mn
    s = m_t * (math.pi / 2.0 + 2.0 * x * math.tan(gs.pressure_angle_rad))
    internal = gear.internal
    if not internal:
        ra = gear.tip_diameter_m / 2 if gear.tip_diameter_m else r + mn * (ha + x)
        rf = gear.root_diameter_m / 2 if gear.root_diameter_m else r - mn * (hf - x)
        # ISO 21771 generated form circle: the rack's straight flank ends h_FfP below datum
        h_ffp = hf * mn - rho_tool * (1.0 - math.sin(gs.pressure_angle_rad))
        q = r * math.sin(alpha_t) - (h_ffp - x * mn) / math.sin(alpha_t)
        undercut = q < 0
        r_ff = math.sqrt(rb**2 + max(q, 0.0) ** 2)
        r_ff = max(r_ff, rf)
    else:
        ra = gear.tip_diameter_m / 2 if gear.tip_diameter_m else r - mn * (ha + x)
        rf = gear.root_diameter_m / 2 if gear.root_diameter_m else r + mn * (hf - x)
        r_ff = rf - rho_tool  # pinion-type cutter: usable involute up to the fillet
        undercut = False
    if not internal and not rf < ra:
        raise GearwhineInputError(f"{gs.source}: [{role}] root diameter {2 * rf * 1e3:.4g} mm must"
                                  f" be below the tip diameter {2 * ra * 1e3:.4g} mm")
    if internal and not ra < rf:
        raise GearwhineInputError(f"{gs.source}: [ring] tip diameter {2 * ra * 1e3:.4g} mm must be"
                                  f" below the root diameter {2 * rf * 1e3:.4g} mm")
    if not internal and rf <= 0:
        raise GearwhineInputError(f"{gs.source}: [{role}] root diameter must be > 0")
    if internal and ra <= rb:
        raise GearwhineInputError(
            f"{gs.source}: [ring] tip diameter {2 * ra * 1e3:.4g} mm reaches inside the base "
            f"circle {2 * rb * 1e3:.4g} mm (no involute there)"
        )
    if gear.bore_diameter_m is not None and gear.bore_diameter_m / 2 >= rf - mn:
        raise GearwhineInputError(
            f"{gs.source}: [{role}] bore_diameter_mm={gear.bore_diameter_m * 1e3:g} leaves a rim "
            f"thinner than one module under the root ({2 * rf * 1e3:.4g} mm)"
        )
    if gear.rim_outer_diameter_m is not None and gear.rim_outer_diameter_m / 2 <= rf + mn:
        raise GearwhineInputError(
            f"{gs.source}: [ring] rim_outer_diameter_mm={gear.rim_outer_diameter_m * 1e3:g} leaves"
            f" a rim thinner than one module over the root ({2 * rf * 1e3:.4g} mm)"
        )
    beta_b = (s / r + 2 * involute(alpha_t)) if not internal else (
        2 * math.pi / z - ((math.pi * 2 * r / z - s) / r + 2 * involute(alpha_t))
    )
    geo = GearGeometry(
        role=role, teeth=z, internal=internal, profile_shift=x, reference_radius_m=r,
        base_radius_m=rb, tip_radius_m=ra, root_radius_m=rf, form_radius_m=r_ff,
        reference_thickness_m=s, base_thickness_angle_rad=float(beta_b), undercut=undercut,
    )
    # pointed teeth: the tooth must keep a positive thickness at its tip
    psi_tip = float(half_thickness_angle(geo, ra, alpha_t))
    if psi_tip <= 0:
        raise GearwhineInputError(
            f"{gs.source}: [{role}] teeth are pointed at the tip (profile_shift={x:.4g}, tip "
            f"diameter {2 * ra * 1e3:.4g} mm): reduce the tip diameter or the profile shift"
        )
    return geo


def compute_geometry(gs: GearSet) -> Geometry:
    """Geometry of both mesh types at the shared centre distance.

    Parameters
    ----------
    gs : GearSet

    Returns
    -------
    Geometry

    Raises
    ------
    GearwhineInputError
        Unreachable centre distance, inconsistent profile shifts, pointed teeth, negative tip
        clearance, or a contact path that runs off the usable involute (interference).
    """
    m_t, alpha_t, beta_b = _transverse(gs)
    xs, xp, xr = profile_shifts(gs)
    aw_sp, aw_pr = operating_pressure_angles(gs)
    sun = _gear_geometry(gs, "sun", xs, m_t, alpha_t)
    planet = _gear_geometry(gs, "planet", xp, m_t, alpha_t)
    ring = _gear_geometry(gs, "ring", xr, m_t, alpha_t)
    a = gs.center_distance_m
    pbt = math.pi * m_t * math.cos(alpha_t)
    eps_b = gs.face_width_m * abs(math.sin(gs.helix_angle_rad)) / (math.pi * gs.module_m)
    src = gs.source

    # sun-planet, external
    L = a * math.sin(aw_sp)
    start = planet.tip_roll_length_m           # planet tip: contact starts (sun driving)
    end = L - sun.tip_roll_length_m            # sun tip: contact ends
    if end < planet.form_roll_length_m - 1e-9:
        raise GearwhineInputError(
            f"{src}: sun-planet mesh: the sun tip reaches below the planet's form circle "
            f"(interference; roll {end * 1e3:.4g} mm < {planet.form_roll_length_m * 1e3:.4g} mm)")
    if L - start < sun.form_roll_length_m - 1e-9:
        raise GearwhineInputError(
            f"{src}: sun-planet mesh: the planet tip reaches below the sun's form circle "
            "(interference)")
    if not start > end:
        raise GearwhineInputError(f"{src}: sun-planet mesh has no path of contact")
    clear_sp = (a - sun.tip_radius_m - planet.root_radius_m,
                a - planet.tip_radius_m - sun.root_radius_m)
    sp = MeshGeometry(
        kind="sun_planet", operating_pressure_angle_rad=aw_sp, line_of_action_length_m=L,
        path_start_m=start, path_end_m=end, path_length_m=start - end, base_pitch_m=pbt,
        contact_ratio=(start - end) / pbt, overlap_ratio=eps_b,
        operating_pitch_radius_planet_m=a * planet.teeth / (sun.teeth + planet.teeth),
        tip_clearance_m=clear_sp,
    )

    # planet-ring, internal
    L = a * math.sin(aw_pr)
    start = ring.tip_roll_length_m - L         # ring tip: contact starts (planet drives ring)
    end = planet.tip_roll_length_m             # planet tip: contact ends
    if start < planet.form_roll_length_m - 1e-9:
        raise GearwhineInputError(
            f"{src}: planet-ring mesh: the ring tip reaches below the planet's form circle "
            f"(interference; roll {start * 1e3:.4g} mm < {planet.form_roll_length_m * 1e3:.4g} mm)")
    if end + L > ring.form_roll_length_m + 1e-9:
        raise GearwhineInputError(
            f"{src}: planet-ring mesh: the planet tip reaches beyond the ring's form circle "
            "(interference)")
    if not end > start:
        raise GearwhineInputError(f"{src}: planet-ring mesh has no path of contact")
    clear_pr = (ring.tip_radius_m - a - planet.root_radius_m,
                ring.root_radius_m - a - planet.tip_radius_m)
    pr = MeshGeometry(
        kind="planet_ring", operating_pressure_angle_rad=aw_pr, line_of_action_length_m=L,
        path_start_m=start, path_end_m=end, path_length_m=end - start, base_pitch_m=pbt,
        contact_ratio=(end - start) / pbt, overlap_ratio=eps_b,
        operating_pitch_radius_planet_m=a * planet.teeth / (ring.teeth - planet.teeth),
        tip_clearance_m=clear_pr,
    )
    for mesh in (sp, pr):
        if min(mesh.tip_clearance_m) <= 0:
            raise GearwhineInputError(
                f"{src}: {mesh.kind} mesh: tip clearance {min(mesh.tip_clearance_m) * 1e3:.4g} mm"
                " <= 0: give smaller tip diameters (tip_diameter_mm) or larger root diameters"
            )
        if mesh.contact_ratio < 1.0:
            raise GearwhineInputError(
                f"{src}: {mesh.kind} mesh: transverse contact ratio {mesh.contact_ratio:.4g} < 1"
            )
    return Geometry(
        sun=sun, planet=planet, ring=ring, sun_planet=sp, planet_ring=pr,
        transverse_module_m=m_t, transverse_pressure_angle_rad=alpha_t,
        base_helix_angle_rad=beta_b, center_distance_m=a, face_width_m=gs.face_width_m,
    )


@dataclass(frozen=True, slots=True, kw_only=True)
class Kinematics:
    """Frequencies at one input (sun) speed, ring fixed, carrier output (Hz, absolute frame
    unless said otherwise).

    Attributes
    ----------
    input_speed_rpm, sun_frequency_hz, carrier_frequency_hz, mesh_frequency_hz,
    planet_pass_frequency_hz : float
    planet_spin_frequency_hz : float
        Absolute planet spin (signed; positive = same sense as the sun).
    planet_spin_relative_hz : float
        Planet spin relative to the carrier (signed, negative: opposite to the sun).
    ratio : float
        Carrier / sun speed ratio Zs / (Zs + Zr).
    """

    input_speed_rpm: float
    sun_frequency_hz: float
    carrier_frequency_hz: float
    mesh_frequency_hz: float
    planet_pass_frequency_hz: float
    planet_spin_frequency_hz: float
    planet_spin_relative_hz: float
    ratio: float

    @property
    def mesh_order_sun(self) -> float:
        """Mesh frequency in orders of the input (sun) speed."""
        return self.mesh_frequency_hz / self.sun_frequency_hz

    @property
    def mesh_order_carrier(self) -> float:
        """Mesh frequency in orders of the carrier speed (= Zr)."""
        return self.mesh_frequency_hz / self.carrier_frequency_hz


def kinematics(gs: GearSet, input_speed_rpm: float | None = None) -> Kinematics:
    """Kinematics at ``input_speed_rpm`` (default ``gs.input_speed_rpm``).

    Examples
    --------
    >>> from gearwhine.simulate.gearset import load_gearset
    >>> k = kinematics(load_gearset("neufond2019"), 3000.0)
    >>> round(k.mesh_frequency_hz, 6), round(k.planet_pass_frequency_hz, 6)
    (1080.0, 30.0)
    """
    rpm = gs.input_speed_rpm if input_speed_rpm is None else float(input_speed_rpm)
    if not (math.isfinite(rpm) and rpm > 0):
        raise GearwhineInputError(f"{input_speed_rpm=} must be > 0")
    zs, zp, zr = gs.sun.teeth, gs.planet.teeth, gs.ring.teeth
    fs = rpm / 60.0
    ratio = zs / (zs + zr)
    fc = fs * ratio
    f_rel = -(fs - fc) * zs / zp
    return Kinematics(
        input_speed_rpm=rpm, sun_frequency_hz=fs, carrier_frequency_hz=fc,
        mesh_frequency_hz=zr * fc, planet_pass_frequency_hz=gs.n_planets * fc,
        planet_spin_frequency_hz=fc + f_rel, planet_spin_relative_hz=f_rel, ratio=ratio,
    )


def mesh_frequency_hz(gs: GearSet, input_speed_rpm: ArrayLike) -> NDArray[np.float64] | float:
    """Mesh frequency (Hz) at input (sun) speed(s) in rpm: f_mesh = Zr Zs / (Zs + Zr) * rpm / 60.

    Vectorised over ``input_speed_rpm`` (any shape); a scalar in gives a float.
    """
    rpm = np.asarray(input_speed_rpm, dtype=float)
    zs, zr = gs.sun.teeth, gs.ring.teeth
    f = rpm / 60.0 * zs * zr / (zs + zr)
    return float(f) if f.ndim == 0 else f
