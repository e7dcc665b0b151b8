"""The default tooth model (sector FE at Weber's point + Weber Hertz) against ISO 6336-1.

ISO 6336-1 method B: c'_th = 1 / q' is the theoretical single-pair stiffness of solid steel spur
gears (a fit of Weber/Schmidt-type theory); c' = c'_th C_M C_R C_B with C_M = 0.8 the ratio of
measured to theoretical stiffness of real gears. An ideal plane-strain elastic tooth on a
clamped bore, at ISO's reference load (100 N/mm, no low-load factor), has no reason to be softer
than real measured gears nor stiffer than the theory ISO fits: it must lie in [c', c'_th].
(The analytical potential-energy + Sainsot model, body_coupling = "none", is below c' for the
sun-planet mesh: 11.3 against 13.9 N/(mm um); the default is 14.8 and 17.9 N/(mm um).)
"""

from __future__ import annotations

import numpy as np

from gearwhine.simulate.contact import build_contact_model
from gearwhine.simulate.gearset import load_gearset
from gearwhine.simulate.geometry import compute_geometry


def _iso_q(z1, z2, x1, x2):
    """ISO 6336-1 q' (mm um / N); z2 None: internal gear, z_n2 taken as infinite (a rack)."""
    iz2 = 0.0 if z2 is None else 1.0 / z2
    return (0.04723 + 0.15551 / z1 + 0.25791 * iz2 - 0.00635 * x1 - 0.11654 * x1 / z1
            - 0.00193 * x2 - 0.24188 * x2 * iz2 + 0.00529 * x1**2 + 0.00182 * x2**2)


def test_default_single_pair_stiffness_between_iso_c_prime_and_c_th():
    gs = load_gearset("neufond2019")
    geo = compute_geometry(gs)
    cm = build_contact_model(gs)                       # the bundled default: sector
    xs, xp, xr = geo.sun.profile_shift, geo.planet.profile_shift, geo.ring.profile_shift
    c_b = 1 + 0.5 * (1.2 - 1.25)                       # C_B, basic rack h_fP = 1.25 m, tip 1.0 m
    q = {"sun_planet": _iso_q(gs.sun.teeth, gs.planet.teeth, xs, xp),
         "planet_ring": _iso_q(gs.planet.teeth, None, xp, xr)}
    for comp in cm.compliance:
        assert comp.structural_m2_per_n is not None    # the FE tooth is what is tested
        c_th = 1.0 / q[comp.kind]                      # N/(mm um)
        c_iso = 0.8 * c_b * c_th                       # C_M = 0.8, C_R = 1 (solid), C_B
        w = 100e3                                      # ISO's reference load, N/m
        c_model = 1e-9 / np.min(comp.single_pair_compliance_m2_per_n(comp.roll_m, w))
        # measured: sun-planet 14.8 in [13.9, 17.8], planet-ring 17.9 in [15.7, 20.1]
        assert c_iso < c_model < c_th, (comp.kind, c_iso, c_model, c_th)
