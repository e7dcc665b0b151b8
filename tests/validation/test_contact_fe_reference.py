"""Independent reference for the loaded contact: a 2-D plane-strain FE contact model of the
seed set's sun-planet tooth pairs (scikit-fem), written only for this test.

Reference model (nothing from gearwhine.simulate.contact / compliance / flank / sector):
* both gears meshed whole (clamped at the bore, as the model's body coupling), P2 triangles,
  with the loaded flanks of the teeth in mesh refined to ~15 um along and across the surface
  (the Hertz half-width is ~30 um at 22 N/mm), coarse teeth elsewhere;
* the gears placed by their involute kinematics (conjugate points on the line of action) and the
  contact found between the sun's flank nodes and the planet's flank surface (and the planet's
  tip corner against the sun's flank), gaps from the placed FE boundaries (Euclidean);
* contact forces, both bodies' FE influence coefficients, a rigid rotation of the planet and its
  torque balance solved as a linear complementarity problem (active-set loop).
The model under test (compute_excitation, one slice, default extended contact + body coupling)
is compared at 16 mesh positions over one mesh period (double contact, the transition and
single contact): the STE at 100 and 300 N m and the load share of each pair at 100 N m (the
issue's 5 %), and the extended-contact length (directly, and through its sqrt(deflection)
scaling).

Before the model took the loaded tooth's own compliance from the sector FE (at Weber's
reference point; the analytical potential-energy + Sainsot sum is 25-35 % softer than the FE
tooth), its STE was 21 % (double contact, 1.480 vs 1.219 um) and 28 % (single, 2.200 vs
1.720 um) above this reference; now 1-4 % below it (measured when writing the test).
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from gearwhine.simulate.gearset import load_gearset
from gearwhine.simulate.geometry import compute_geometry, half_thickness_angle

pytestmark = pytest.mark.validation


def _inv(rb, r):
    a = np.arccos(np.clip(rb / r, -1, 1))
    return np.tan(a) - a


def _gear_mesh(g, alpha_t, bore_r, fine_teeth, h_fine=15e-6, n_c=16, n_body=9):
    """Whole-gear mesh; tooth k centred at 2 pi k / z; loaded flank at theta_c - psi(r)."""
    z = g.teeth
    rb, ra, rf, rff = g.base_radius_m, g.tip_radius_m, g.root_radius_m, g.form_radius_m
    hp = math.pi / z
    body = bore_r + (rf - bore_r) * (1 - (1 - np.linspace(0, 1, n_body)) ** 1.7)
    fil = np.linspace(rf, rff, 4)[1:]
    coarse_fl = np.linspace(rff, ra, 9)[1:]
    pts, tris, flank, bore = [], [], {}, []
    base = 0
    for k in range(z):
        if k in fine_teeth:
            n_f = int(math.ceil((ra - rff) / h_fine))
            fl = np.linspace(rff, ra, n_f + 1)[1:]
            # columns graded towards the loaded flank (xi = -1): first spacing ~ h_fine
            width = 2 * float(half_thickness_angle(g, np.array(rff), alpha_t)) * rff
            d0 = h_fine / width * 2
            q = 1.0
            for _ in range(200):                      # sum d0 q^i = 2 -> q
                q_new = (1 + 2 * (q - 1) / d0) ** (1 / n_c) if q > 1 else 1.3
                if abs(q_new - q) < 1e-12:
                    break
                q = q_new
            steps = d0 * q ** np.arange(n_c)
            xi = -1 + np.concatenate([[0.0], np.cumsum(steps)]) * 2 / steps.sum()
        else:
            fl = coarse_fl
            xi = np.linspace(-1, 1, 7)
        radii = np.concatenate([body, fil, fl])
        psi = np.asarray(half_thickness_angle(g, np.maximum(radii, rb * (1 + 1e-12)), alpha_t))
        t = np.clip((radii - rf) / (rff - rf), 0, 1) ** 0.5
        hw = np.where(radii > rf, hp + (psi - hp) * t, hp)
        th = 2 * hp * k + xi[None, :] * hw[:, None]
        x, y = radii[:, None] * np.cos(th), radii[:, None] * np.sin(th)
        n_r, n_x = x.shape
        pts.append(np.stack([x.ravel(), y.ravel()]))
        idx = base + np.arange(n_r * n_x).reshape(n_r, n_x)
        a, b, c, d = idx[:-1, :-1], idx[:-1, 1:], idx[1:, 1:], idx[1:, :-1]
        tris += [np.stack([a.ravel(), b.ravel(), c.ravel()]), np.stack([a.ravel(), c.ravel(),
                                                                          d.ravel()])]
        n_body_fil = body.size + fil.size
        flank[k] = idx[n_body_fil - 1:, 0]             # from the form circle to the tip
        bore.append(idx[0])
        base += n_r * n_x
    p = np.concatenate(pts, axis=1)
    t = np.concatenate(tris, axis=1)
    key = np.round(p / 1e-10).astype(np.int64)
    _, first, inv = np.unique(key.T, axis=0, return_index=True, return_inverse=True)
    inv = inv.ravel()
    p, t = p[:, first], inv[t]
    v1, v2 = p[:, t[1]] - p[:, t[0]], p[:, t[2]] - p[:, t[0]]
    neg = (v1[0] * v2[1] - v1[1] * v2[0]) < 0
    t[1:, neg] = t[2:0:-1, neg]
    return p, t, {k: inv[v] for k, v in flank.items()}, np.unique(inv[np.concatenate(bore)])


class _Body:
    """One gear's FE: factorised stiffness, unit-load responses on demand."""

    def __init__(self, g, alpha_t, bore_r, fine_teeth, material, **mesh_kw):
        from scipy.sparse.linalg import splu
        from skfem import Basis, ElementTriP2, ElementVector, MeshTri, asm
        from skfem.models.elasticity import lame_parameters, linear_elasticity

        p, t, self.flank, bore = _gear_mesh(g, alpha_t, bore_r, fine_teeth, **mesh_kw)
        self.n_nodes = p.shape[1]
        self.p = p
        mesh = MeshTri(np.ascontiguousarray(p), np.ascontiguousarray(t))
        basis = Basis(mesh, ElementVector(ElementTriP2()))
        k = asm(linear_elasticity(*lame_parameters(material.young_modulus_pa,
                                                   material.poisson_ratio)), basis)
        self.nd = basis.nodal_dofs
        fixed = set(self.nd[:, bore].ravel().tolist())
        fac = mesh.facets
        both = np.isin(fac[0], bore) & np.isin(fac[1], bore)
        fixed.update(basis.facet_dofs[:, both].ravel().tolist())
        self.free = np.setdiff1d(np.arange(basis.N), np.fromiter(fixed, dtype=np.int64))
        self.n = basis.N
        self.lu = splu(k[self.free][:, self.free].tocsc())

    def compliance(self, loads):
        """loads: list of [(vertex, weight)], unit normal m (2,) per load, rotation R of the
        placement. Returns C[i, j] = m_i . u(at load i's points) for unit load j."""
        n_c = len(loads)
        f = np.zeros((self.n, n_c))
        for j, (verts, m) in enumerate(loads):
            for v, w in verts:
                f[self.nd[0, v], j] += w * m[0]
                f[self.nd[1, v], j] += w * m[1]
        u = np.zeros_like(f)
        u[self.free] = self.lu.solve(f[self.free])
        c = np.zeros((n_c, n_c))
        for i, (verts, m) in enumerate(loads):
            for v, w in verts:
                c[i] += w * (m[0] * u[self.nd[0, v]] + m[1] * u[self.nd[1, v]])
        return 0.5 * (c + c.T)


def _lcp(c, g, a, force):
    """min 1/2 p C p + g p, p >= 0, a p = F: active-set loop; returns p, delta."""
    act = g < np.median(g)
    for _ in range(200):
        idx = np.nonzero(act)[0]
        n = idx.size
        kk = np.zeros((n + 1, n + 1))
        kk[:n, :n] = c[np.ix_(idx, idx)]
        kk[:n, n] = -a[idx]
        kk[n, :n] = a[idx]
        rhs = np.concatenate([-g[idx], [force]])
        sol = np.linalg.solve(kk, rhs)
        p = np.zeros(g.size)
        p[idx] = sol[:n]
        delta = sol[n]
        gap = c @ p + g - a * delta
        neg = act & (p < -1e-12 * force)
        pen = ~act & (gap < -1e-15)
        if not neg.any() and not pen.any():
            return p, delta
        if neg.any():
            act[np.argmin(np.where(neg, p, np.inf))] = False
        else:
            act[np.argmin(np.where(pen, gap, np.inf))] = True
    raise RuntimeError("reference LCP did not converge")


def _place(body, centre, angle):
    c, s = math.cos(angle), math.sin(angle)
    x = c * body.p[0] - s * body.p[1] + centre[0]
    y = s * body.p[0] + c * body.p[1] + centre[1]
    return np.stack([x, y]), np.array([[c, -s], [s, c]])


@pytest.fixture(scope="module")
def setup():
    gs = load_gearset("neufond2019")
    geo = compute_geometry(gs)
    at = geo.transverse_pressure_angle_rad
    # 30 um along the flank, 10 graded columns: converged to 0.9 % (15 um / 16 columns and
    # 10 um / 20 columns lower the STE by 0.1 % and 0.3 % in double contact, 0.8 % and 0.9 % in
    # single contact: positions 8 and 48 of 64, re-measured in the physics review; the
    # reference only gets stiffer with refinement, so the model's 1-4 % deficit shrinks by
    # 0.2-0.9 % on the 10 um mesh: 2.5 -> 2.3 % and 1.9 -> 1.0 % at those positions)
    kw = dict(h_fine=30e-6, n_c=10, n_body=7)
    bs = _Body(geo.sun, at, gs.sun.bore_diameter_m / 2, {0, 1, 26}, gs.sun.material, **kw)
    bp = _Body(geo.planet, at, gs.planet.bore_diameter_m / 2, {0, 1, 39}, gs.planet.material,
               **kw)
    return gs, geo, bs, bp


def _reference(setup, x0, force_per_width, max_gap=4e-6):
    """Reference contact with pair 0's conjugate point at planet roll x0 on the sun line; the
    pairs at x0 + m p_b (m = -1, 0, 1). Returns STE (m), load per pair {m: N/m}."""
    gs, geo, bs, bp = setup
    sun, pl = geo.sun, geo.planet
    mesh = geo.sun_planet
    L = mesh.line_of_action_length_m
    pb = geo.base_pitch_m
    o_s, o_p = np.array([L, sun.base_radius_m]), np.array([0.0, -pl.base_radius_m])
    at = geo.transverse_pressure_angle_rad

    def tooth_angle(g, o, x):
        # centre angle of the tooth whose loaded flank (theta_c - psi) passes through C = (x, 0)
        d = np.array([x, 0.0]) - o
        r = math.hypot(*d)
        return math.atan2(d[1], d[0]) + float(half_thickness_angle(g, np.array(r), at))

    th_s = tooth_angle(sun, o_s, x0)
    th_p = tooth_angle(pl, o_p, x0)
    ps, _ = _place(bs, o_s, th_s)          # sun tooth 0 -> pair 0
    pp, _ = _place(bp, o_p, th_p)
    # which tooth of each gear belongs to pair m: the one whose flank crosses x0 + m p_b
    pairs = {}
    for m in (-1, 0, 1):
        ks = round((tooth_angle(sun, o_s, x0 + m * pb) - th_s) / (2 * math.pi / sun.teeth))
        kp = round((tooth_angle(pl, o_p, x0 + m * pb) - th_p) / (2 * math.pi / pl.teeth))
        pairs[m] = (ks % sun.teeth, kp % pl.teeth)
    contacts = []      # (pair, sun loads, planet loads, normal m (B->A), gap, a_i)
    for m, (ks, kp) in pairs.items():
        if ks not in bs.flank or kp not in bp.flank:
            continue
        fs, fp = bs.flank[ks], bp.flank[kp]
        poly_p = pp[:, fp].T
        poly_s = ps[:, fs].T
        for slave, poly, verts_other, is_sun in ((ps[:, fs].T, poly_p, fp, True),
                                                  (pp[:, fp[-1:]].T, poly_s, fs, False)):
            seg = poly[1:] - poly[:-1]
            sl2 = np.sum(seg**2, axis=1)
            for q_i, q in enumerate(slave):
                tt = np.clip(np.sum((q - poly[:-1]) * seg, axis=1) / sl2, 0, 1)
                proj = poly[:-1] + tt[:, None] * seg
                dist = np.hypot(*(q - proj).T)
                j = int(np.argmin(dist))
                if tt[j] <= 0 or tt[j] >= 1:
                    continue                      # beyond the other flank's ends
                nrm = np.array([-seg[j, 1], seg[j, 0]]) / math.sqrt(sl2[j])
                gap_vec = q - proj[j]
                if dist[j] > max_gap:
                    continue
                # outward normal of the other body: its loaded flank (theta_c - psi) has the
                # tooth interior at larger polar angles about its centre
                o_other = o_p if is_sun else o_s
                rr = proj[j] - o_other
                e_th = np.array([-rr[1], rr[0]]) / math.hypot(*rr)
                if np.dot(nrm, e_th) > 0:
                    nrm = -nrm
                g0 = float(np.dot(gap_vec, nrm))
                w = [(int(verts_other[j]), 1 - tt[j]), (int(verts_other[j + 1]), tt[j])]
                v_slave = int((fs if is_sun else fp[-1:])[q_i])
                if is_sun:
                    m_vec = nrm                    # from planet (B) to sun (A)
                    contacts.append((m, [(v_slave, 1.0)], w, m_vec, g0, proj[j]))
                else:
                    m_vec = -nrm                   # slave is on the planet: B->A is -nrm
                    contacts.append((m, w, [(v_slave, 1.0)], m_vec, g0, q))
    # rotate the normals into each body's own (unplaced) frame for the FE loads
    rot_s = np.array([[math.cos(th_s), math.sin(th_s)], [-math.sin(th_s), math.cos(th_s)]])
    rot_p = np.array([[math.cos(th_p), math.sin(th_p)], [-math.sin(th_p), math.cos(th_p)]])
    loads_s = [(c[1], rot_s @ c[3]) for c in contacts]
    loads_p = [(c[2], rot_p @ (-c[3])) for c in contacts]
    cc = bs.compliance(loads_s) + bp.compliance(loads_p)
    g = np.array([c[4] for c in contacts])
    a = np.array([(np.cross([0, 0, 1], np.r_[c[5] - o_p, 0])[:2] @ c[3]) / pl.base_radius_m
                  for c in contacts])
    if np.median(a) < 0:
        a = -a
    p, delta = _lcp(cc, g, a, force_per_width)
    load = {m: float(sum(pi * ai for pi, ai, c in zip(p, a, contacts, strict=True)
                         if c[0] == m)) for m in pairs}
    return delta, load


@pytest.fixture(scope="module")
def model():
    from gearwhine.simulate.excitation import compute_excitation

    gs = load_gearset("neufond2019")
    return compute_excitation(gs, torque_nm=100.0, n_positions=64, n_slices=1)


def _pairs(exc, k):
    roll = exc.contact_roll_m[0, k, :, 0]
    ld = exc.load_distribution_n[0, k, :, 0]
    ok = np.isfinite(roll)
    return roll[ok], ld[ok]


def test_load_sharing_between_pairs_agrees_with_the_fe_reference(setup, model):
    gs, geo, _, _ = setup
    b = gs.face_width_m
    f = model.load_n[0, 0]                         # per planet: exactly F_T / 3 (symmetry)
    for k in (3, 20):                              # double contact, early and mid period
        roll, ld = _pairs(model, k)
        _, load = _reference(setup, roll[0], f / b)
        ref = np.array([load.get(0, 0.0), load.get(-1, 0.0)]) * b   # pairs at x0, x0 - p_b
        assert abs(ref.sum() - f) < 1e-9 * f                  # the reference balances F
        # each pair's share of the mesh load: the 5 %
        share_model, share_ref = ld[:2] / f, ref / f
        assert np.max(np.abs(share_model - share_ref)) < 0.05, (k, share_model, share_ref)


@pytest.mark.parametrize("torque_nm", [100.0, 300.0])
def test_ste_agrees_with_the_fe_reference(setup, model, torque_nm):
    # the 5 %, at every 4th of the 64 positions of a mesh period (both double-contact
    # phases, the transition around k = 40, single contact), at the design load and 3x it. The
    # reference is converged to 0.5 % at 100 N m and 0.6 % at 300 N m (15 um / 16 columns,
    # measured when writing the test; at 30 N m, Hertz half-width ~16 um, this 30 um mesh is
    # not: 3 % off). Measured: the model is 1.1-4.2 % (100 N m) and 0.7-4.0 % (300 N m) below
    # the reference.
    from gearwhine.simulate.excitation import compute_excitation

    gs, geo, _, _ = setup
    b = gs.face_width_m
    exc = model if torque_nm == 100.0 else compute_excitation(
        gs, torque_nm=torque_nm, n_positions=64, n_slices=1)
    f = exc.load_n[0, 0]
    ratios = []
    for k in range(0, 64, 4):
        roll, _ = _pairs(exc, k)
        delta_ref, _ = _reference(setup, roll[0], f / b)
        ratios.append(exc.ste_m[0, k] / delta_ref)
    ratios = np.array(ratios)
    assert np.all(np.abs(ratios - 1) < 0.05), ratios
    # both regimes are covered: single contact (one pair loaded) has the larger STE
    assert exc.ste_m[0, 48] > 1.3 * exc.ste_m[0, 20]


@pytest.fixture(scope="module")
def model_fine():
    from gearwhine.simulate.excitation import compute_excitation

    # the model's extended length is the largest loaded distance beyond the path over the
    # sampled positions: 512 positions resolve it to p_b / 512 = 9 um (64 would give 69 um
    # steps of a ~0.18 mm length)
    return compute_excitation(load_gearset("neufond2019"), torque_nm=100.0, n_positions=512,
                              n_slices=1)


def test_extended_contact_in_the_fe_reference(setup, model, model_fine):
    # A pair 0.13 mm beyond the end of the theoretical path (the sun's tip edge against the
    # planet flank) carries load in the FE reference too. A sharp edge opens like u^2, so the
    # loaded length beyond the path scales like sqrt(deflection): the ratio of the two models'
    # extended lengths squared equals the ratio of their STEs at that position (15 %: the
    # bisection resolves 5 um of 0.18 mm, the model's sampling 9 um, and the deflection is not
    # exactly uniform).
    gs, geo, _, _ = setup
    b = gs.face_width_m
    f = model.load_n[0, 0]
    lo = geo.sun_planet.path_end_m
    roll, ld = _pairs(model, 40)
    assert roll[-1] < lo and ld[-1] > 0                    # model: loaded beyond the end
    delta_ref, load = _reference(setup, roll[0], f / b)
    assert load.get(-1, 0.0) > 0                           # reference: also loaded there

    def ext_reference():
        a, z = 0.0, 0.6e-3                                 # loaded at a, not at z (beyond lo)
        for _ in range(7):
            m = 0.5 * (a + z)
            _, ld_m = _reference(setup, lo - m + geo.base_pitch_m, f / b)
            a, z = (m, z) if ld_m.get(-1, 0.0) > 0 else (a, m)
        return 0.5 * (a + z)

    ext_ref = ext_reference()
    fine = model_fine
    ext_model = fine.diagnostics["extended_contact_m"][0]
    ratio_sq = (ext_model / ext_ref) ** 2
    k_at = int(np.argmin(np.abs(fine.contact_roll_m[0, :, 1, 0] - (lo - ext_model))))
    ste_ratio = fine.ste_m[0, k_at] / _reference(
        setup, fine.contact_roll_m[0, k_at, 0, 0], f / b)[0]
    # the lengths themselves agree: the two resolutions (9 um + 5 um of 0.18 mm, 8 %) plus the
    # STE difference (<= 5 %, i.e. <= 2.5 % in the square root); measured 2.5 %
    assert 0.0 < ext_ref and abs(ext_model / ext_ref - 1) < 0.08 + 0.025, (ext_model, ext_ref)
    assert abs(ratio_sq / ste_ratio - 1) < 0.15, (ext_model, ext_ref, ratio_sq, ste_ratio)
