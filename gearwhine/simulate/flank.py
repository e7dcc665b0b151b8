"""Unloaded gaps of the real tooth flanks: extended contact and micro-geometry (ISO 21771).

The contact model (:mod:`gearwhine.simulate.contact`) needs, for every node of a contact line,
the initial gap e: how far the two flanks are apart, measured along the line of action, before
load. On the theoretical path of contact the unmodified involutes touch (e = 0) and the gap is
the sum of both gears' micro-geometry there. Outside the theoretical path one gear's involute
has ended at its tip edge; a loaded, deflected pair still touches there (the tip edge against
the mate's flank: *extended* or *premature / prolonged* contact; Munro 1967, Seager 1967;
Lin, Wang & Houser 1994, J Mech Des 116:1069, DOI 10.1115/1.2919490 for the STE consequence)
if the deflection exceeds this gap.

**Gap of a point against an involute (exact).** Both flanks are involutes whose normals are
tangent to the base circles, and the involutes of one base circle form a family of parallel
curves: a point P at radius r has the involute phase phi(P) = theta(P) - inv(alpha(r)),
alpha = arccos(r_b / r), and its distance, along the involute normal, from the involute of phase
phi_0 is r_b |phi(P) - phi_0| exactly. Rotating that gear by omega changes the phase by omega:
the gap r_b (phi(P) - phi_0) is the rotation (times r_b) the mate must make to touch P, i.e. an
approach along its line of action, the unit of the STE.

**Gap of a tooth pair at line position x.** The pair is placed by its conjugate point C on the
line of action (planet roll x, as in :mod:`gearwhine.simulate.geometry`); both gears' flank
members through C are known. For each gear G the real working profile (involute from the form
circle to the tip, the tip edge rounding of radius r_K or a 45 deg chamfer of height h_K
replacing the corner) is sampled as points Q, each carrying G's micro-geometry e_G(Q) (material
removed). The gap of the pair is

    e(x) = min_Q [ g_F(Q; x) + e_G(Q) ]_{G = gear 1} + min_Q [ g_F(Q; x) + e_G(Q) ]_{G = gear 2}

with g_F(Q; x) >= 0 the exact gap of Q against the mate's unmodified involute through C (zero
only at Q = C). Inside the path both minima sit at C and e = e_1(C) + e_2(C), the classical
gap; beyond gear G's tip, G's minimum sits at its tip edge and grows roughly quadratically with
the distance beyond the path (sharp edge), more slowly with a rounding. The additive treatment
of e_G (micrometres against a profile curvature of millimetres) is first order; the tip-edge
geometry itself is exact. Load transmitted at an extended node is taken along the line of
action (its real normal turns by the small angle between the line of action and the tangent
from the tip edge to the mate's base circle: a second-order effect in the extension length).

**Micro-geometry** (:class:`~gearwhine.simulate.gearset.ToothModification`, ISO 21771:2007
section 7 terms): tip relief C_a over L_Ca (roll length from the tip) or from the diameter
d_Ca; root relief C_f over L_Cf from the start of the active profile or from d_Cf; linear or
parabolic; crowning C_beta; end relief C_I = C_II over b_I = b_II; helix angle modification
C_Hbeta (lead slope) and helix slope deviation f_Hbeta (both a linear gap across the face).
The planet's sun-side and ring-side flanks are opposite flanks and may be modified separately.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from gearwhine.simulate.gearset import Gear, GearSet, ToothModification
from gearwhine.simulate.geometry import GearGeometry, Geometry

__all__ = [
    "FlankGapTable",
    "flank_gap_tables",
    "involute_phase",
    "tooth_profile_points",
    "profile_relief_m",
    "lead_gap_m",
    "mesh_gears",
]

_N_TABLE = 401
_N_PROFILE = 320


def involute_phase(points: NDArray, centre: tuple[float, float], base_radius_m: float) -> NDArray:
    """Involute phase theta - inv(alpha(r)) of points (..., 2) about ``centre`` (rad).

    Points inside the base circle get alpha = 0.
    """
    dx = points[..., 0] - centre[0]
    dy = points[..., 1] - centre[1]
    r = np.hypot(dx, dy)
    c = np.clip(base_radius_m / r, -1.0, 1.0)
    a = np.arccos(c)
    return np.arctan2(dy, dx) - (np.tan(a) - a)


def _inv_r(g: GearGeometry, r: NDArray) -> NDArray:
    a = np.arccos(np.clip(g.base_radius_m / r, -1.0, 1.0))
    return np.tan(a) - a


def _wrap(a: NDArray) -> NDArray:
    return (a + np.pi) % (2.0 * np.pi) - np.pi


def tooth_profile_points(g: GearGeometry, gear: Gear, r_start_m: float,
                         n: int = _N_PROFILE) -> tuple[NDArray, NDArray]:
    """Working-flank profile of gear ``g`` in its flank frame: points (m, 2) and their radii.

    The frame has the flank's involute at phase 0 (polar angle inv(alpha(r))) with the tooth
    interior at larger polar angles for external gears and smaller ones for the internal ring.
    The profile runs from ``r_start_m`` (active-profile start) to the tip, the tip edge replaced
    by the rounding (radius ``gear.tip_rounding_m``) or the 45 deg chamfer
    (``gear.tip_chamfer_m``) when given.
    """
    r_end, edge = _tip_edge(g, gear)
    r_lo, r_hi = sorted((r_start_m, r_end))
    rr = np.linspace(r_lo, r_hi, n)
    t = _inv_r(g, rr)
    pts = np.concatenate([np.stack([rr * np.cos(t), rr * np.sin(t)], axis=-1), edge], axis=0)
    return pts, np.hypot(pts[:, 0], pts[:, 1])



def _tip_edge(g: GearGeometry, gear: Gear) -> tuple[float, NDArray]:
    """Where the involute ends (radius) and the tip-edge points beyond it (flank frame)."""
    ra = g.tip_radius_m
    rb = g.base_radius_m
    sig = -1.0 if g.internal else 1.0
    toward_tip = -1.0 if g.internal else 1.0

    def inv_pt(r):
        t = _inv_r(g, r)
        return np.stack([r * np.cos(t), r * np.sin(t)], axis=-1)

    # the tip-edge geometry: where the involute ends (r_end) and the edge points beyond it
    edge = np.zeros((0, 2))
    r_end = ra
    if gear.tip_rounding_m > 0 or gear.tip_chamfer_m > 0:
        if gear.tip_rounding_m > 0:
            rk = gear.tip_rounding_m
            rz = ra - toward_tip * rk
            z = np.array([rz * math.cos(float(_inv_r(g, rz)) + sig * rk / rb),
                          rz * math.sin(float(_inv_r(g, rz)) + sig * rk / rb)])
            rr = np.linspace(rz - 3 * rk, rz + 3 * rk, 4001) if not g.internal else \
                np.linspace(rz - 3 * rk, rz + 3 * rk, 4001)
            rr = rr[(rr > rb * 1.000001)]
            pts = inv_pt(rr)
            k = int(np.argmin(np.hypot(*(pts - z).T)))
            y = pts[k]
            r_end = float(rr[k])
            a1 = math.atan2(y[1] - z[1], y[0] - z[0])
            d_tip = z / np.hypot(*z) * toward_tip
            a2 = math.atan2(d_tip[1], d_tip[0])
            da = (a2 - a1 + math.pi) % (2 * math.pi) - math.pi
            t = a1 + da * np.linspace(0.0, 1.0, 81)[1:]
            edge = z[None, :] + rk * np.stack([np.cos(t), np.sin(t)], axis=-1)
        else:
            hk = gear.tip_chamfer_m
            r_end = ra - toward_tip * hk
            y = inv_pt(np.array(r_end))
            y2 = inv_pt(np.array(r_end + toward_tip * 1e-7))
            tan = (y2 - y) / np.hypot(*(y2 - y))
            nrm = np.array([-tan[1], tan[0]])
            # interior side: larger polar angle (sig=+1) or smaller (sig=-1)
            probe = y + 1e-7 * nrm
            if sig * (math.atan2(probe[1], probe[0]) - math.atan2(y[1], y[0])) < 0:
                nrm = -nrm
            c = (tan + nrm) / math.sqrt(2.0)
            # intersect y + s c with |p| = ra
            b = 2 * float(y @ c)
            cc = float(y @ y) - ra * ra
            s = (-b + math.sqrt(b * b - 4 * cc)) / 2 if not g.internal else \
                (-b - math.sqrt(max(b * b - 4 * cc, 0.0))) / 2
            if s < 0:
                s = (-b + math.sqrt(max(b * b - 4 * cc, 0.0))) / 2
            edge = y[None, :] + np.linspace(0.0, s, 41)[1:, None] * c[None, :]
    return r_end, edge


def _relief(dist: NDArray, depth: float, length: float, shape: str) -> NDArray:
    """Depth of a relief at distance ``dist`` from its end (tip or active-profile start)."""
    if depth <= 0 or length <= 0:
        return np.zeros_like(dist)
    t = np.clip(1.0 - dist / length, 0.0, 1.0)
    return depth * (t if shape == "linear" else t * t)


def profile_relief_m(mod: ToothModification, g: GearGeometry, roll_m: NDArray,
                     active_start_roll_m: float) -> NDArray:
    """Tip + root relief (m) of gear ``g`` at its own roll lengths ``roll_m`` (ISO 21771).

    Distances are measured along the roll length (line of action) from the tip (tip relief)
    and from the start of the active profile ``active_start_roll_m`` (root relief); a relief
    given by its start diameter d_C gets the length |rho(d_C / 2) - rho(end)|. Beyond its end
    (outside the flank) a relief keeps its end depth.
    """
    rho = np.asarray(roll_m, dtype=float)
    rb = g.base_radius_m
    tip = g.tip_roll_length_m
    out = np.zeros_like(rho)

    def roll_at(d):
        return math.sqrt(max((d / 2) ** 2 - rb * rb, 0.0))

    toward = -1.0 if g.internal else 1.0            # roll grows from the root to the tip
    if mod.tip_relief_m > 0:
        length = mod.tip_relief_length_m or abs(tip - roll_at(mod.tip_relief_start_diameter_m))
        dist = np.maximum(toward * (tip - rho), 0.0)
        out += _relief(dist, mod.tip_relief_m, length, mod.tip_shape)
    if mod.root_relief_m > 0:
        length = mod.root_relief_length_m or abs(
            roll_at(mod.root_relief_start_diameter_m) - active_start_roll_m)
        dist = np.maximum(toward * (rho - active_start_roll_m), 0.0)
        out += _relief(dist, mod.root_relief_m, length, mod.root_shape)
    return out


def lead_gap_m(mod: ToothModification, z_m: NDArray, face_width_m: float) -> NDArray:
    """Lead (face-width) micro-geometry (m) at z (-b/2..b/2): crowning, end relief, C_Hbeta,
    f_Hbeta (ISO 21771)."""
    z = np.asarray(z_m, dtype=float)
    b = face_width_m
    out = mod.crowning_m * (2.0 * z / b) ** 2
    if mod.end_relief_m > 0:
        dist = b / 2 - np.abs(z)
        out = out + _relief(dist, mod.end_relief_m, mod.end_relief_length_m, mod.end_relief_shape)
    return out + (mod.lead_slope_m + mod.helix_slope_deviation_m) * z / b


def mesh_gears(gs: GearSet, geo: Geometry, kind: str):
    """The two gears of mesh ``kind`` with their line-frame data.

    Returns a list of two tuples (GearGeometry, Gear, ToothModification, centre (x, y),
    roll-of-gear function of the planet roll x, active-start roll on that gear).
    Line frame: line of action on the x axis, x = planet roll, the planet's base-circle tangent
    point at the origin, planet centre (0, -r_bp); sun centre (L, r_bs); ring centre (-L, -r_br).
    """
    mesh = geo.mesh(kind)
    L = mesh.line_of_action_length_m
    lo, hi = sorted((mesh.path_start_m, mesh.path_end_m))
    p = geo.planet
    if kind == "sun_planet":
        s = geo.sun
        return [
            (s, gs.sun, gs.sun.flank_modification(kind), (L, s.base_radius_m),
             lambda x: L - x, L - hi),
            (p, gs.planet, gs.planet.flank_modification(kind), (0.0, -p.base_radius_m),
             lambda x: x, lo),
        ]
    r = geo.ring
    return [
        (p, gs.planet, gs.planet.flank_modification(kind), (0.0, -p.base_radius_m),
         lambda x: x, lo),
        (r, gs.ring, gs.ring.flank_modification(kind), (-L, -r.base_radius_m),
         lambda x: x + L, hi + L),
    ]


@dataclass(frozen=True, slots=True, kw_only=True)
class FlankGapTable:
    """Profile gap of one mesh type tabulated along its line of action.

    Attributes
    ----------
    kind : str
    x_m : ndarray (n,)
        Planet roll lengths of the conjugate point, covering the theoretical path and the
        extensions beyond both ends (m).
    gap_m : ndarray (n,)
        Profile gap (tip-edge geometry + both gears' profile modifications), m.
    geometric_gap_m : ndarray (n,)
        The same without micro-geometry (tip-edge geometry only), m.
    extension_m : (float, float)
        Lengths of the extensions beyond the start and the end of the theoretical path (m),
        in the order contact runs.
    """

    kind: str
    x_m: NDArray[np.float64]
    gap_m: NDArray[np.float64]
    geometric_gap_m: NDArray[np.float64]
    extension_m: tuple[float, float]

    def __post_init__(self) -> None:
        for name in ("x_m", "gap_m", "geometric_gap_m"):
            a = np.array(getattr(self, name), dtype=float)
            a.setflags(write=False)
            object.__setattr__(self, name, a)

    def __call__(self, x_m: NDArray) -> NDArray:
        """Gap at planet roll lengths ``x_m`` (linear interpolation), m."""
        return np.interp(x_m, self.x_m, self.gap_m)


def _pair_gap(gears, x: NDArray, with_mods: bool) -> NDArray:
    """min over each gear's profile of [gap against the mate's involute + relief], summed."""
    c = np.stack([x, np.zeros_like(x)], axis=-1)                     # conjugate points
    total = np.zeros_like(x)
    for i in (0, 1):
        g, gear, mod, o, roll_of, start = gears[i]
        gf, _, _, of, _, _ = gears[1 - i]
        pts, rad = tooth_profile_points(g, gear, _profile_start_radius(g, start))
        n_inv = rad.size - _tip_edge(g, gear)[1].shape[0]
        ph_c = involute_phase(c, o, g.base_radius_m)                 # (n,)
        th = np.arctan2(pts[:, 1], pts[:, 0])                        # local polar angles
        ang = ph_c[:, None] + th[None, :]
        q = np.stack([o[0] + rad[None, :] * np.cos(ang), o[1] + rad[None, :] * np.sin(ang)],
                     axis=-1)                                        # (n, m, 2)
        sign = 1.0 if gf.internal else -1.0
        dphi = _wrap(involute_phase(q, of, gf.base_radius_m)
                     - involute_phase(c, of, gf.base_radius_m)[:, None])
        gap = sign * gf.base_radius_m * dphi
        # a point can only touch the mate's involute between its form circle and its tip
        r_f = np.hypot(q[..., 0] - of[0], q[..., 1] - of[1])
        f_lo, f_hi = sorted((gf.form_radius_m, gf.tip_radius_m))
        gap = np.where((r_f >= f_lo) & (r_f <= f_hi), gap, np.inf)
        # the conjugate point itself, where it lies on this gear's profile: gap exactly 0
        r_c = np.hypot(x - o[0], o[1])
        p_lo, p_hi = sorted((_profile_start_radius(g, start), _profile_end_radius(g, gear)))
        on = (r_c >= p_lo) & (r_c <= p_hi)
        at_c = np.where(on, 0.0, np.inf)
        if with_mods:
            roll_q = np.sqrt(np.maximum(rad**2 - g.base_radius_m**2, 0.0))
            gap = gap + profile_relief_m(mod, g, roll_q, start)[None, :]
            at_c = at_c + profile_relief_m(mod, g, roll_of(x), start)
        total += np.minimum(_refined_min(gap, n_inv), at_c)
    return total


def _refined_min(gap: NDArray, n_uniform: int) -> NDArray:
    """Row minima of ``gap`` (n, m), refined by a parabola through the sample and its two
    neighbours where the minimum lies inside the first ``n_uniform`` (uniformly spaced)
    samples: the sampled bowl of a smooth separation is then exact to third order."""
    k = np.argmin(gap, axis=1)
    rows = np.arange(gap.shape[0])
    g0 = gap[rows, k]
    inner = (k > 0) & (k < n_uniform - 1)
    km, kp = np.clip(k - 1, 0, None), np.clip(k + 1, None, gap.shape[1] - 1)
    gm, gp = gap[rows, km], gap[rows, kp]
    with np.errstate(invalid="ignore", divide="ignore"):
        curv = gm - 2 * g0 + gp
        ok = inner & np.isfinite(gm) & np.isfinite(gp) & (curv > 0)
        ref = g0 - (gp - gm) ** 2 / (8.0 * curv)
    return np.where(ok, np.minimum(ref, g0), g0)


def _profile_end_radius(g: GearGeometry, gear: Gear) -> float:
    """Radius where the involute part of the profile ends (tip, or the edge break's start)."""
    return _tip_edge(g, gear)[0]


def _profile_start_radius(g: GearGeometry, active_start_roll: float) -> float:
    """Radius where the sampled profile starts: the form circle (the flank is a real involute
    down to it, below the active-profile start, and a loaded tip edge of the mate slides on
    it beyond the path; stopping short of it made the gap jump where a loaded tip edge reached
    the sampled end, e.g. 0.29 -> 0.71 um at 0.26 mm beyond the planet-ring path)."""
    return g.form_radius_m


_MEMO: dict = {}
_GEO_MEMO: dict = {}


def flank_gap_tables(gs: GearSet, geo: Geometry, *, max_gap_m: float = 30e-6
                     ) -> tuple[FlankGapTable, FlankGapTable]:
    """Gap tables of the sun-planet and planet-ring meshes (extended contact, micro-geometry).

    Parameters
    ----------
    gs : GearSet
    geo : Geometry
    max_gap_m : float
        The extensions beyond the theoretical path reach where the tip-edge gap attains this
        value (default 30 um, about 20x the mean STE of the seed set at 100 N m) or one base
        pitch, whichever comes first; nodes there are never loaded at sane loads, and the
        contact model warns if they are.

    Returns
    -------
    (FlankGapTable, FlankGapTable)
    """
    edges = tuple((g.tip_rounding_m, g.tip_chamfer_m) for g in gs.gears)
    geo_key = (geo.sun, geo.planet, geo.ring, geo.sun_planet, geo.planet_ring, max_gap_m, edges)
    mods = tuple((g.flank_modification("sun_planet"), g.flank_modification("planet_ring"))
                 for g in gs.gears)
    key = geo_key + mods
    if key in _MEMO:
        return _MEMO[key]
    if geo_key not in _GEO_MEMO:
        _GEO_MEMO[geo_key] = _geometric_tables(gs, geo, max_gap_m)
    out = []
    for m_idx, kind in enumerate(("sun_planet", "planet_ring")):
        x, geo_gap, e_lo_hi = _GEO_MEMO[geo_key][m_idx]
        gears = mesh_gears(gs, geo, kind)
        if all(gr[2].is_perfect for gr in gears):
            gap = geo_gap
        else:
            big = 10.0 * max_gap_m
            gap = np.minimum(np.maximum(_pair_gap(gears, x, True), 0.0), big)
        out.append(FlankGapTable(kind=kind, x_m=x, gap_m=gap, geometric_gap_m=geo_gap,
                                 extension_m=e_lo_hi))
    for memo in (_MEMO, _GEO_MEMO):          # in-process memo of the last few gear sets
        while len(memo) > 32:
            memo.pop(next(iter(memo)))
    _MEMO[key] = (out[0], out[1])
    return out[0], out[1]


def _geometric_tables(gs: GearSet, geo: Geometry, max_gap_m: float):
    """Per mesh type: table abscissae, tip-edge gap without micro-geometry, extensions."""
    out = []
    for kind in ("sun_planet", "planet_ring"):
        mesh = geo.mesh(kind)
        gears = mesh_gears(gs, geo, kind)
        lo, hi = sorted((mesh.path_start_m, mesh.path_end_m))
        pb = geo.base_pitch_m
        ext = []
        for sgn, x0 in ((-1.0, lo), (1.0, hi)):
            u = np.linspace(0.0, pb, 241)
            gg = _pair_gap(gears, x0 + sgn * u, with_mods=False)
            k = np.nonzero(gg >= max_gap_m)[0]
            ext.append(float(u[k[0]]) if k.size else float(pb))
        # dense in the extensions (the gap grows like u^2 there), coarser along the path
        x = np.unique(np.concatenate([
            np.linspace(lo - ext[0], lo, _N_TABLE), np.linspace(lo, hi, _N_TABLE),
            np.linspace(hi, hi + ext[1], _N_TABLE)]))
        big = 10.0 * max_gap_m      # no flank to touch: never loaded
        geo_gap = np.minimum(np.maximum(_pair_gap(gears, x, False), 0.0), big)
        e_lo_hi = (ext[0], ext[1]) if mesh.direction > 0 else (ext[1], ext[0])
        out.append((x, geo_gap, e_lo_hi))
    return out
