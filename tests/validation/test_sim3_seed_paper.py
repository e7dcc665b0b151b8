"""Seed gear set against Neufond et al. 2019 (DOI 10.1177/0954406219853313), full FE model.

Prints where the critical modes, the DTE peaks and the sound power fall (docs/simulation.md
discusses the differences from the paper). Assertions are the physical truths the paper's
statements rest on, at tolerances set by what the model does not know (housing geometry,
damping, bench boundary conditions).
"""

from __future__ import annotations

import numpy as np
import pytest
from numpy.testing import assert_allclose

pytestmark = pytest.mark.validation


@pytest.fixture(scope="module")
def seed():
    from gearwhine.simulate.excitation import compute_excitation
    from gearwhine.simulate.gearset import bundled_gearset_path, load_gearset
    from gearwhine.simulate.modal import build_modal_basis

    gs = load_gearset(bundled_gearset_path("neufond2019"))
    exc = compute_excitation(gs, torque_nm=100.0, n_positions=128)
    modal = build_modal_basis(gs, mean_stiffness_n_per_m=exc.mean_stiffness_n_per_m,
                              model="full", fmax_hz=10_000.0)
    return gs, exc, modal


# PAPER: the comparisons with the paper use its model, the modes below 10 kHz without the
# residual (static) compliance of the modes above (docs/simulation.md, "Residual flexibility")


def test_kinematics_and_planet_pass_sidebands(seed) -> None:
    from gearwhine.simulate.modulation import modulated_spectrum
    from gearwhine.simulate.runup import planet_housing_acceleration, run_up

    gs, exc, modal = seed
    n, zr = gs.n_planets, gs.ring.teeth
    ru = run_up(gs, exc, modal, [3000.0], residual_compliance=None)  # PAPER below
    assert_allclose(ru.mesh_frequency_hz[0], 1080.0, rtol=1e-12)
    assert_allclose(ru.carrier_frequency_hz[0], 10.0, rtol=1e-12)
    a = planet_housing_acceleration(ru, n)  # (1, N, P+1)
    p = np.arange(a.shape[2])
    # the paper's axisymmetric housing: every planet's housing point sees the reference
    # planet's signal with planet n's mesh delay (phasing.planet_phases: ring mesh lags by
    # frac(-Zr psi_n / 2 pi), i.e. leads by k Zr / N cycles)
    sym = np.stack([a[0, 0] * np.exp(2j * np.pi * p * k * zr / n) for k in range(n)])[None]
    for label, arr in (("axisymmetric", sym), ("FE housing points", a)):
        spec = modulated_spectrum(arr, zr, gs.planet_angles_rad, 10.0, n_sidebands=zr)
        power = spec.rms[0] ** 2
        on = spec.carrier_order % n == 0
        share = power[~on].sum() / power.sum()
        print(f"3000 rpm, {label}: power share off the 30 Hz grid {share:.2e}")
        if label == "axisymmetric":
            # in-phase planets (Zs/N = 9, Zr/N = 36): only multiples of N f_c = 30 Hz
            # survive (McFadden & Smith 1985); rounding only
            assert share < 1e-20
            lines = spec.freq_hz[0][power > 1e-12 * power.max()]
            assert_allclose(np.mod(lines, 30.0), 0.0, atol=1e-9)
        else:
            # the bundled housing is the paper's axisymmetric one (flange): H3's FE housing
            # points in front of the three planets see the same motion, so eq. 30-32 keeps
            # only multiples of N f_c too (eigen-solver rounding ~1e-9 in amplitude)
            assert share < 1e-12
    # the default fixed-frame transfer (planets moving past a fixed sensor): the same rule
    from gearwhine.simulate.runup import housing_transfer

    for ms in housing_transfer(ru, exc, modal, zr, gs.planet_angles_rad,
                               [("s0", 0.0), ("s100", 100.0)]).values():
        power = ms.rms[0] ** 2
        share = power[ms.carrier_order % n != 0].sum() / power.sum()
        print(f"3000 rpm, fixed-frame transfer: power share off the 30 Hz grid {share:.2e}")
        assert share < 1e-12


def test_critical_modes_and_dte_peaks(seed) -> None:
    from gearwhine.simulate.runup import run_up

    gs, exc, modal = seed
    er = modal.energy_ratio
    n = gs.n_planets
    sun_e, ring_e = er[:n].sum(axis=0), er[n:].sum(axis=0)
    k_sun, k_ring = int(np.argmax(sun_e)), int(np.argmax(ring_e))
    f_sun, f_ring = modal.freq_hz[k_sun], modal.freq_hz[k_ring]
    print(f"critical modes: sun side {f_sun:.0f} Hz (energy {sun_e[k_sun]:.3f}; paper ~6300), "
          f"ring side {f_ring:.0f} Hz (energy {ring_e[k_ring]:.3f}; paper ~8300)")
    # the flexible drivetrain (shafts, bearings, pins: issue 10) brings part of the sun side
    # into the 10 kHz basis: the modes kept hold 0.13 of each sun mesh's static compliance
    # (rigid gear bodies: 0.04; docs/modal.md); with the default (FE-based) tooth compliance
    # its sun-side pairs sit just above, at 10.0 kHz (summed sun-mesh ratio 0.17) and 11.4 kHz
    # (0.57) (docs/simulation.md)
    held = er[:n].sum(axis=1)
    print(f"sun meshes: share of the static compliance held below 10 kHz {held.round(3)}")
    assert modal.metadata["drivetrain"] and np.all(held > 0.1)
    # the ring-planet critical modes: within 10 % of the paper's 8300 Hz (housing dimensions
    # and the bench mounting are assumptions of the model)
    assert abs(f_ring / 8300.0 - 1) < 0.10
    fm = np.arange(100.0, 4000.0, 10.0)
    speeds = fm * 60.0 / (gs.ring.teeth * gs.sun.teeth / (gs.sun.teeth + gs.ring.teeth))
    ru = run_up(gs, exc, modal, speeds, n_harmonics=64, residual_compliance=None)  # PAPER
    assert ru.good.all()
    rms = ru.dte.std(axis=-1)
    i_ring = int(np.argmax(rms[:, n]))
    i_sum = int(np.argmax((ru.dte[:, 0] + ru.dte[:, n]).std(axis=-1)))
    print(f"DTE max (mesh frequency < 4 kHz): ring mesh at {fm[i_ring]:.0f} Hz, "
          f"e1 + e4 at {fm[i_sum]:.0f} Hz (paper: 2100 Hz)")
    # a DTE peak is the resonant excitation of a mode with mesh energy by a mesh harmonic:
    # p * f_peak within 1.5 % (the 10 Hz step over 2 kHz, plus the peak shift of a 2 % damped
    # resonance under a parametric excitation) of a mode carrying ring-mesh energy
    strong = modal.freq_hz[ring_e > 0.05]
    p = np.arange(1, 9)
    assert np.min(np.abs(np.outer(p, [fm[i_ring]]) / strong[None, :] - 1)) < 0.015


def test_sound_power_level(seed) -> None:
    from gearwhine.simulate.runup import acoustic_setup, simulate_whine

    gs, exc, modal = seed
    ac = acoustic_setup(gs)
    speeds = np.arange(500.0, 3001.0, 50.0)
    wh = simulate_whine(gs, exc, modal, speeds, critical_hz=ac["critical_hz"], n_harmonics=64,
                        residual_compliance=None)  # PAPER
    lw = wh.power.lw_db
    hi = lw[speeds >= 1100]
    print(f"Lw above 1100 rpm: mean {hi.mean():.1f} dB, range {hi.min():.1f}-{hi.max():.1f} dB "
          f"(paper: about 65 dB); f_c = {ac['critical_hz']:.0f} Hz")
    # same order as the paper's 65 dB: the radiating area, wall thickness, damping and the
    # radiation factor are assumptions (docs/simulation.md); 12 dB is a factor 16 in power
    assert abs(hi.mean() - 65.0) < 12.0
    # the paper's plateau: above 1100 rpm the level varies within a band, not a trend of tens
    # of dB; below, it is lower
    assert hi.max() - hi.min() < 20.0
    assert lw[speeds < 700].mean() < hi.mean()


def test_seed_is_stable_by_hill_and_by_floquet(seed) -> None:
    from gearwhine.simulate.spectral import floquet_multipliers, hill_stability

    _, exc, modal = seed
    fm = np.array([200.0, 600.0, 1080.0])  # 555, 1667 and 3000 rpm
    hill = hill_stability(modal.omega_rad_s, modal.zeta, modal.r, exc.k_mesh_n_per_m, fm)
    mu = [np.abs(floquet_multipliers(modal.omega_rad_s, modal.zeta, modal.r,
                                     exc.k_mesh_n_per_m, f)).max() for f in fm]
    print(f"seed, full model: max |Floquet multiplier| {np.round(mu, 4).tolist()}")
    assert hill.all()
    assert max(mu) < 1.0
