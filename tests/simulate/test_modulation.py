"""Planet-pass modulation (eq. 30–32): sideband families against McFadden & Smith 1985 and
Inalpolat & Kahraman 2009."""

from __future__ import annotations

import numpy as np
import pytest
from numpy.testing import assert_allclose

from gearwhine.errors import GearwhineInputError
from gearwhine.simulate.modulation import (
    lines_to_grid,
    modulated_signal,
    modulated_spectrum,
    window_coefficients,
)


def _planets(n: int, zr: int, a0: np.ndarray, angles=None) -> np.ndarray:
    """Identical planets with the project's mesh delays (gearwhine.simulate.phasing): planet
    n's ring mesh lags planet 0's by gamma_r = frac(-Zr psi_n / 2 pi) mesh periods, so its mesh
    harmonic p is planet 0's times exp(-2 pi i p gamma_r) = exp(+i p Zr psi_n)."""
    psi = 2 * np.pi * np.arange(n) / n if angles is None else np.asarray(angles, float)
    gamma_r = np.mod(-zr * psi / (2 * np.pi), 1.0)
    p = np.arange(a0.size)
    return np.stack([a0 * np.exp(-2j * np.pi * p * g) for g in gamma_r])


def _a0(rng, p=4):
    a = (rng.normal(size=p + 1) + 1j * rng.normal(size=p + 1))
    a[0] = 0.0
    return a


def test_closed_form_equals_dft_of_the_time_signal(rng) -> None:
    zr, fc, n_rev, fs_per_rev = 23, 10.0, 3, 4096
    ang = np.deg2rad([0.0, 100.0, 250.0])  # unequal spacing: the general case
    a = rng.normal(size=(3, 4)) + 1j * rng.normal(size=(3, 4))
    a[:, 0] = a[:, 0].real
    spec = modulated_spectrum(a, zr, ang, fc, width=1.3, n_sidebands=8 * zr)
    n_t = n_rev * fs_per_rev
    t = np.arange(n_t) / (fs_per_rev * fc)
    sig = modulated_signal(a, zr * fc * t, 2 * np.pi * fc * t, ang, width=1.3)
    x = np.fft.rfft(sig) / n_t
    orders = spec.carrier_order
    dft = x[orders * n_rev]
    # orders beyond the kept sidebands (~k^-3 tails) and the time sampling of the Hann edges
    # limit agreement to ~1e-6 of the largest line
    assert_allclose(dft, spec.coefficients[0], rtol=0, atol=1e-6 * np.abs(dft).max())
    # between the carrier orders the DFT of an integer number of revolutions is empty
    # (bins that are not multiples of n_rev, up to the last kept order: beyond it the true
    # carrier-order tails are not in `orders`)
    bins = np.arange(orders.max() * n_rev)
    off = bins[bins % n_rev != 0]
    assert np.abs(x[off]).max() < 1e-12 * np.abs(dft).max()  # periodic signal: rounding only


def test_in_phase_seed_set_sidebands_at_multiples_of_planet_pass(rng) -> None:
    # Zr = 108, N = 3 equally spaced: Zr / N integer, planets in phase (Parker & Lin 2004)
    zr, n = 108, 3
    ang = 2 * np.pi * np.arange(n) / n
    a = _planets(n, zr, _a0(rng))
    spec = modulated_spectrum(a, zr, ang, 10.0, n_sidebands=2 * zr)
    mag = np.abs(spec.coefficients[0])
    big = mag.max()
    o = spec.carrier_order
    # McFadden & Smith: only carrier orders that are multiples of N survive (rounding only)
    assert mag[o % n != 0].max() < 1e-12 * big
    # sum of the paper's windows is 1/2 - 1/2 cos(N w_c t): each mesh harmonic keeps
    # sidebands at +-N only, half its amplitude (exact)
    for m in range(1, 5):
        c = a[0, m]
        assert_allclose(spec.coefficients[0, m * zr], 0.5 * c, rtol=1e-12)
        assert_allclose(np.abs(spec.coefficients[0, m * zr + n]), 0.25 * abs(c), rtol=1e-12)
        assert_allclose(np.abs(spec.coefficients[0, m * zr - n]), 0.25 * abs(c), rtol=1e-12)
        assert mag[m * zr + 2 * n] < 1e-12 * big
    # at 3000 rpm (f_carrier = 10 Hz): mesh 1080 Hz, sidebands every 30 Hz
    f = spec.freq_hz[0]
    assert f[zr] == pytest.approx(1080.0)
    lines = f[mag > 1e-9 * big]
    assert_allclose(np.mod(lines, 30.0), 0.0, atol=1e-9)


@pytest.mark.parametrize("zr", [107, 109, 110])
def test_sequential_phasing_moves_the_mesh_harmonic_to_the_nearest_multiple_of_n(
    zr: int, rng
) -> None:
    n = 3
    ang = 2 * np.pi * np.arange(n) / n
    a = _planets(n, zr, _a0(rng))
    spec = modulated_spectrum(a, zr, ang, 10.0, width=1.0, n_sidebands=2 * zr)
    mag = np.abs(spec.coefficients[0])
    o = spec.carrier_order
    assert mag[o % n != 0].max() < 1e-12 * mag.max()
    for m in range(1, 4):
        om = m * zr
        if om % n:
            # the mesh harmonic itself is suppressed (McFadden & Smith 1985, sequential)
            assert mag[om] < 1e-12 * mag.max()
            near = [om - (om % n), om + (n - om % n)]
            assert min(mag[near]) > 1e-3 * abs(a[0, m])
        else:
            assert mag[om] > 0.1 * abs(a[0, m])


def test_unequal_spacing_produces_every_carrier_order(rng) -> None:
    zr, n = 108, 3
    ang = np.deg2rad([0.0, 115.0, 245.0])
    a = _planets(n, zr, _a0(rng))
    spec = modulated_spectrum(a, zr, ang, 10.0)
    mag = np.abs(spec.coefficients[0])
    # Inalpolat & Kahraman 2009: unequal spacing breaks the cancellation: orders not
    # multiple of N appear next to each mesh harmonic with a visible share of the energy
    assert mag[zr + 1] > 1e-2 * mag[zr]
    assert mag[zr - 1] > 1e-2 * mag[zr]


def test_overlapping_windows_of_width_two_sum_to_one(rng) -> None:
    zr, n = 108, 3
    ang = 2 * np.pi * np.arange(n) / n
    a = _planets(n, zr, _a0(rng))
    spec = modulated_spectrum(a, zr, ang, 10.0, width=2.0, n_sidebands=zr)
    # Hann windows overlapping by half sum to 1: no modulation at all, a(t) = A(t)
    expected = np.zeros(spec.carrier_order.size, complex)
    expected[np.arange(a.shape[1]) * zr] = a[0]
    assert_allclose(spec.coefficients[0], expected, rtol=0, atol=1e-12 * np.abs(a).max())
    c = window_coefficients(np.arange(-9, 10), ang, width=2.0).sum(axis=0)
    assert_allclose(c, (np.arange(-9, 10) == 0).astype(float), atol=1e-14)


def test_lines_to_grid_conserves_power() -> None:
    f = np.array([[10.0, 10.2, 35.0, 1e6]])
    a = np.array([[3.0, 4.0, 1.0, 9.0]])
    grid = np.arange(0, 100, 1.0)
    g = lines_to_grid(f, a, grid)
    assert_allclose(g[0, 10], 5.0)  # sqrt(3^2 + 4^2): two lines in one bin
    assert_allclose(g[0, 35], 1.0)
    assert_allclose((g**2).sum(), 26.0)  # the 1 MHz line is off the grid


def test_bad_geometry() -> None:
    with pytest.raises(GearwhineInputError, match="width"):
        window_coefficients([0, 1], [0.0, np.pi], width=3.0)
    with pytest.raises(GearwhineInputError, match="planet_angles_rad"):
        modulated_spectrum(np.zeros((3, 4)), 108, [0.0, 1.0], 10.0)


def test_window_signals_match_the_harmonic_form(rng) -> None:
    from gearwhine.simulate.modulation import window_signals

    zr, fc = 23, 10.0
    ang = np.deg2rad([0.0, 100.0, 250.0])
    a = rng.normal(size=(3, 4)) + 1j * rng.normal(size=(3, 4))
    t = np.arange(5000) / 25_000.0
    ph, ca = zr * fc * t, 2 * np.pi * fc * t
    planets = np.stack([2 * (a[i] @ np.exp(2j * np.pi * np.outer(np.arange(4), ph))).real
                        - a[i, 0].real for i in range(3)])
    direct = (window_signals(ca, ang, width=1.3) * planets).sum(axis=0)
    # two spellings of eq. 30: rounding only
    assert_allclose(direct, modulated_signal(a, ph, ca, ang, width=1.3), rtol=0,
                    atol=1e-12 * np.abs(direct).max())


def _theory_check(zs, zr, angles_deg, mesh, width, rng):
    """|X_{hZr+m}| of modulated_spectrum against sideband_theory's planet-sum factor."""
    from types import SimpleNamespace

    from gearwhine.correlate.kinematics import PlanetaryKinematics
    from gearwhine.correlate.sidebands import sideband_theory
    from gearwhine.simulate.phasing import planet_phases

    n = len(angles_deg)
    psi = np.deg2rad(angles_deg)
    # the project's mesh delays, from phasing.planet_phases itself (needs teeth and angles)
    gs = SimpleNamespace(sun=SimpleNamespace(teeth=zs), ring=SimpleNamespace(teeth=zr),
                         planet_angles_rad=psi)
    g_s, g_r = planet_phases(gs)
    gamma = g_s if mesh == "sun" else g_r
    a0 = _a0(rng, p=3)
    p = np.arange(a0.size)
    a = a0[None, :] * np.exp(-2j * np.pi * p[None, :] * gamma[:, None])
    nsb = 6
    spec = modulated_spectrum(a, zr, psi, 10.0, width=width, n_sidebands=nsb)
    kin = PlanetaryKinematics(z_sun=zs, z_ring=zr, n_planets=n,
                              planet_angles_deg=tuple(angles_deg))
    mag_w = np.abs(window_coefficients(np.arange(-nsb, nsb + 1), psi, width=width)[0])
    for h in range(1, 4):
        th = sideband_theory(kin, harmonic=h, n_max=nsb, mesh=mesh)
        got = np.abs(spec.coefficients[0, th.carrier_orders])
        # |X| = |A_0(h)| |c(m)| N factor: the windows' magnitude is the same for every planet
        want = abs(a0[h]) * mag_w * n * th.factor
        # nsb << Zr: no other harmonic reaches these lines; rounding only
        assert_allclose(got, want, rtol=1e-9, atol=1e-12 * abs(a0[h]))
    return spec


@pytest.mark.parametrize("mesh", ["ring", "sun"])
def test_sidebands_agree_with_correlate_theory_for_a_ring_count_not_divisible_by_n(
    mesh, rng
) -> None:
    # Zs = 26, Zr = 100, N = 3 equally spaced ((Zs + Zr) / 3 = 42: assembles); Zr = 1 mod 3
    spec = _theory_check(26, 100, [0.0, 120.0, 240.0], mesh, 1.3, rng)
    mag = np.abs(spec.coefficients[0])
    big = mag.max()
    # McFadden & Smith: around the mesh order 100 only 96, 99, 102 survive (o = 0 mod 3)
    near = np.arange(94, 107)
    alive = near[mag[near] > 1e-9 * big]
    assert (alive % 3 == 0).all() and {96, 99, 102}.issubset(alive)
    # with the paper's width-1 windows the same selection holds
    spec1 = _theory_check(26, 100, [0.0, 120.0, 240.0], mesh, 1.0, rng)
    m1 = np.abs(spec1.coefficients[0])
    assert m1[spec1.carrier_order % 3 != 0].max() < 1e-12 * m1.max()


@pytest.mark.parametrize("mesh", ["ring", "sun"])
def test_sidebands_agree_with_correlate_theory_for_unequal_spacing(mesh, rng) -> None:
    # Zs + Zr = 126: planet angles on multiples of 360/126 deg assemble; unequal spacing
    ang = [0.0, 40 * 360 / 126, 85 * 360 / 126]
    spec = _theory_check(26, 100, ang, mesh, 1.0, rng)
    mag = np.abs(spec.coefficients[0])
    # Inalpolat & Kahraman: every order around the mesh harmonic is back
    assert (mag[95:106] > 1e-6 * mag.max()).all()


def test_window_maximum_is_when_the_planet_faces_the_sensor() -> None:
    from gearwhine.simulate.modulation import pass_times_s, window_signals

    # planet at psi = 100 deg moving forwards reaches a sensor at 130 deg after 30 deg of
    # carrier rotation: t = (theta_s - psi) / w_c
    psi = np.deg2rad([0.0, 100.0, 250.0])
    t = pass_times_s(psi, 10.0, sensor_angle_rad=np.deg2rad(130.0))
    assert_allclose(t, np.array([130.0, 30.0, 240.0]) / 360.0 / 10.0, rtol=1e-12)
    ca = np.deg2rad(np.array([130.0, 30.0, 240.0]))
    w = window_signals(ca, psi, width=1.0, sensor_angle_rad=np.deg2rad(130.0))
    assert_allclose(np.diag(w), 1.0, rtol=1e-12)  # each window peaks at its pass


def test_time_signal_of_sequential_planets_has_only_multiples_of_n(rng) -> None:
    # eq. 30 in the time domain (what synthesize_run records), Zs = 26, Zr = 100, N = 3
    # 3072 samples per revolution: the three windows are sampled alike (1024 samples apart)
    zr, n, fc, n_rev, fs_per_rev = 100, 3, 10.0, 2, 3072
    ang = 2 * np.pi * np.arange(n) / n
    a = _planets(n, zr, _a0(rng, p=3))
    t = np.arange(n_rev * fs_per_rev) / (fs_per_rev * fc)
    sig = modulated_signal(a, zr * fc * t, 2 * np.pi * fc * t, ang)
    x = np.abs(np.fft.rfft(sig)) / sig.size
    orders = np.arange(x.size) / n_rev
    whole = np.mod(orders, 1.0) == 0
    line = x[whole]
    o = orders[whole].astype(int)
    # McFadden & Smith: carrier orders not multiple of N cancel (rounding only: the three
    # planets' signals are sampled alike, so even the aliased Hann-edge tails cancel)
    assert line[o % n != 0].max() < 1e-12 * line.max()
    assert (line[[96, 99, 102]] > 1e-3 * line.max()).all()
    assert line[[98, 100, 101]].max() < 1e-12 * line.max()
