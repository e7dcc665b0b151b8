"""Planetary sideband families: survival theory checked against a brute-force planet sum,
and levels, energy ratio and asymmetry recovered from a synthetic run-up."""

from __future__ import annotations

import numpy as np
import pytest
from numpy.testing import assert_allclose

import gearwhine.correlate as gc
from gearwhine.errors import GearwhineInputError

SEED = gc.PlanetaryKinematics(z_sun=27, z_ring=108, n_planets=3)


def _planet_sum_spectrum(kin, mesh: str, harmonic: int, n_rev: int = 8, spr: int = 2048):
    """Sensor signal built planet by planet: window around the sensor times the mesh
    excitation with the planet's own geometric mesh phase; spectrum in carrier orders."""
    theta = 2 * np.pi * np.arange(n_rev * spr) / spr  # carrier angle
    psi = np.radians(kin.planet_angles_deg)

    def window(a):  # planet near the sensor (at angle 0): a smooth bump
        return np.exp(np.cos(a) * 2.0)

    def excitation(p):
        if mesh == "ring":
            arg = kin.z_ring * (theta + psi[p])
        else:  # sun mesh: Zr*theta_c - Zs*psi_p (sun angle relative to the planet)
            arg = kin.z_ring * theta - kin.z_sun * psi[p]
        return np.cos(harmonic * arg) + 0.3 * np.cos(2 * harmonic * arg + 0.4)

    one = window(theta) * excitation(0) if mesh == "ring" else None
    total = sum(window(theta + psi[p]) * excitation(p) for p in range(kin.n_planets))
    if one is None:
        one = window(theta) * np.cos(harmonic * kin.z_ring * theta) + 0.3 * window(theta) * \
            np.cos(2 * harmonic * kin.z_ring * theta + 0.4)
    X = np.abs(np.fft.rfft(total)) / total.size
    X0 = np.abs(np.fft.rfft(one)) / one.size
    return X, X0, n_rev


@pytest.mark.parametrize("kin", [
    SEED,                                                              # in phase (108/3)
    gc.PlanetaryKinematics(z_sun=28, z_ring=107, n_planets=3),          # sequential
    gc.PlanetaryKinematics(z_sun=31, z_ring=109, n_planets=4),          # sequential, N=4
    gc.PlanetaryKinematics(z_sun=27, z_ring=108, n_planets=3,
                           planet_angles_deg=(0.0, 118.0, 241.0)),      # unequal spacing
])
@pytest.mark.parametrize("mesh", ["ring", "sun"])
def test_survival_factor_matches_brute_force_planet_sum(kin, mesh):
    th = gc.sideband_theory(kin, harmonic=1, n_max=8, mesh=mesh)
    X, X0, n_rev = _planet_sum_spectrum(kin, mesh, 1)
    for q, f in zip(th.carrier_orders, th.factor, strict=True):
        k = int(q) * n_rev
        if X0[k] < 1e-6:
            continue
        # exact shift theorem: |X_q| = N |X0_q| * factor (FFT round-off only)
        assert_allclose(X[k] / (kin.n_planets * X0[k]), f, atol=1e-9)


def test_equally_spaced_survivors_are_multiples_of_n():
    for kin in (SEED, gc.PlanetaryKinematics(z_sun=28, z_ring=107, n_planets=3),
                gc.PlanetaryKinematics(z_sun=31, z_ring=109, n_planets=4)):
        for h in (1, 2, 3):
            th = gc.sideband_theory(kin, harmonic=h, n_max=7)
            surv = th.carrier_orders[np.array(th.labels) == "survives"]
            canc = th.carrier_orders[np.array(th.labels) == "cancels"]
            assert np.all(surv % kin.n_planets == 0)
            assert np.all(canc % kin.n_planets != 0)
            assert set(th.labels) <= {"survives", "cancels"}
    # in-phase seed set: the mesh harmonic and h*Zr + 3k survive
    th = gc.sideband_theory(SEED, harmonic=1, n_max=6)
    assert [int(q) for q, lab in zip(th.carrier_orders, th.labels, strict=True)
            if lab == "survives"] == [102, 105, 108, 111, 114]
    # sequential (Zr = 107, N = 3): the mesh frequency itself cancels (McFadden & Smith)
    th = gc.sideband_theory(gc.PlanetaryKinematics(z_sun=28, z_ring=107, n_planets=3))
    assert th.labels[list(th.offsets).index(0)] == "cancels"
    # unequal spacing: partial factors appear
    th = gc.sideband_theory(gc.PlanetaryKinematics(z_sun=27, z_ring=108, n_planets=3,
                                                   planet_angles_deg=(0, 118, 241)))
    assert "partial" in th.labels


def test_family_levels_energy_ratio_and_asymmetry(rng):
    fs = 12800.0
    T = 12.0
    t = np.arange(int(T * fs)) / fs
    rpm_sun = 600.0 + 2400.0 * t / T
    rpm_c = SEED.convert_rpm(rpm_sun, "sun", "carrier")
    revs_c = gc.revolutions_from_rpm(rpm_c, fs)
    lines = {108: 1.0, 105: 0.3, 111: 0.5, 102: 0.1, 114: 0.2}
    x = sum(a * np.cos(2 * np.pi * q * revs_c + 0.3 * q) for q, a in lines.items())
    x += 0.1 / np.sqrt(2) * 1e-2 * rng.standard_normal(t.size)  # 40 dB below the weakest
    # the map in sun orders: the family is converted with the kinematics
    m = gc.order_map(x, fs, rpm_sun, order_resolution=0.05, max_order=25.0)
    fam = gc.sideband_family(m, SEED, reference="sun", harmonic=1, n_max=6)
    for j, q in enumerate(fam.theory.carrier_orders):
        if int(q) in lines:
            db = 20 * np.log10(fam.amplitude[:, j] / (lines[int(q)] / np.sqrt(2)))
            assert np.max(np.abs(db)) < 0.2  # the order-amplitude tolerance
        else:  # cancelling lines read the noise floor, > 40 dB down
            assert fam.amplitude[:, j].max() < 0.1 / np.sqrt(2) * 10 ** (-30 / 20)
    e = {q: a**2 for q, a in lines.items()}
    ser = (e[102] + e[105] + e[111] + e[114]) / e[108]
    asym = (e[111] + e[114] - e[102] - e[105]) / (e[111] + e[114] + e[102] + e[105])
    assert_allclose(fam.energy_ratio, ser, rtol=0.01)   # 1 %: 0.2 dB on each line, squared
    assert_allclose(fam.asymmetry, asym, atol=0.01)
    df = fam.to_frame()
    assert list(df.columns[:3]) == ["rpm", "energy_ratio", "asymmetry"]
    assert "108" in df.columns


def test_family_needs_fine_resolution():
    t = np.arange(40000) / 8192.0
    m = gc.order_map(np.sin(t), 8192.0, np.full(t.size, 1500.0), order_resolution=0.25,
                     max_order=30.0)
    with pytest.raises(GearwhineInputError, match="too coarse"):
        gc.sideband_family(m, SEED, reference="sun")
