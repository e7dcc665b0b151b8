"""The virtual bench's time integrator against the spectral solver, on the seed set.

The virtual bench (campaigns/neufond2019-virtual-bench/make_virtual_bench.py) makes the demo's
"measurements" by integrating eq. 25 in time; the simulation solves the same equations in the
spectral domain (H4's ``solve_parametric`` through ``run_up``). At constant speed, with the
same band-limited excitation, no errors and no modulation, the two independent methods must
give the same stationary DTE: the issue's multi-DOF criterion is DTE RMS within 1 %.

Both sides include the static mesh compliance of the modes above the basis (residual
flexibility, ``docs/modal.md``): ``run_up`` by default (``residual_compliance="auto"``), the
bench through its own ``residual_mesh_compliance``. The test checks that the residual matters
at these speeds (the sun meshes' DTE without it is a fraction of the DTE with it), so it fails
if either side drops it.
"""

from __future__ import annotations

import importlib.util
from pathlib import Path
from types import SimpleNamespace

import numpy as np
import pytest

SCRIPT = (Path(__file__).resolve().parents[2] / "campaigns" / "neufond2019-virtual-bench"
          / "make_virtual_bench.py")


@pytest.fixture(scope="module")
def vb():
    spec = importlib.util.spec_from_file_location("make_virtual_bench", SCRIPT)
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod


@pytest.fixture(scope="module")
def seed_set():
    from gearwhine.simulate.excitation import compute_excitation
    from gearwhine.simulate.gearset import load_gearset
    from gearwhine.simulate.modal import build_modal_basis

    gs = load_gearset("neufond2019")
    exc = compute_excitation(gs, torque_nm=100.0)
    # the lumped model: the DTE is a gear-set quantity, and it keeps the test at seconds; it
    # carries the total static mesh compliance, so both sides have a residual to add
    basis = build_modal_basis(gs, mean_stiffness_n_per_m=exc.mean_stiffness_n_per_m,
                              model="lumped")
    assert basis.mesh_compliance_m_per_n is not None
    return gs, exc, basis


@pytest.mark.validation
@pytest.mark.parametrize("rpm", [1500.0, 2900.0])
def test_bench_integrator_matches_the_spectral_solver(vb, seed_set, rpm):
    from gearwhine.simulate.runup import run_up

    gs, exc, basis = seed_set
    keep = np.asarray(basis.freq_hz) > 5.0  # the bench drops rigid-body modes too
    om, ze, r = (np.asarray(basis.omega_rad_s)[keep], np.asarray(basis.zeta)[keep],
                 np.asarray(basis.r)[:, keep])
    fm = 21.6 * rpm / 60.0
    n_pos = exc.ste_m.shape[1]
    ck = vb.fourier_table(exc.k_mesh_n_per_m, n_pos // 2 - 1)
    cd = vb.fourier_table(exc.ste_m, n_pos // 2 - 1)
    band = {"f_pass_hz": 16_000.0, "f_stop_hz": 24_000.0}  # the bench's excitation band
    ph = np.arange(n_pos) / n_pos
    fm_tab = np.full(n_pos, fm)
    exc_bl = SimpleNamespace(
        k_mesh_n_per_m=vb.eval_fourier_table(ck, ph, mesh_frequency_hz=fm_tab, **band),
        ste_m=vb.eval_fourier_table(cd, ph, mesh_frequency_hz=fm_tab, **band),
        load_n=np.asarray(exc.load_n))
    # the simulation's path: run_up with its default residual ("auto": from the basis)
    ru = run_up(gs, exc_bl, basis, [rpm])
    ru0 = run_up(gs, exc_bl, basis, [rpm], residual_compliance=None)
    assert ru.converged[0] and ru0.converged[0]
    fs, dur = 102_400.0, 0.6  # the bench's integration rate; 0.6 s = 8 time constants of the
    # slowest flexible mode (112 Hz, zeta 0.02) after the quasi-static start
    t = np.arange(int(dur * fs)) / fs
    kt = vb.eval_fourier_table(ck, fm * t, mesh_frequency_hz=np.full(t.size, fm), **band)
    dt = vb.eval_fourier_table(cd, fm * t, mesh_frequency_hz=np.full(t.size, fm), **band)
    c_res = vb.residual_mesh_compliance(basis, {})  # design residual (no as-built factor)
    dte, _ = vb.integrate_modal(om, ze, r, kt, dt, 1 / fs, np.zeros((1, om.size)),
                                residual_compliance=c_res)
    tail = slice(-int(10 * fs / fm), None)  # the last ten mesh periods
    ph_t = fm * t[tail]

    def waveform(res):
        p, c = res.harmonic, res.dte_harmonics[0]
        return np.real(c[:, :1]) + 2 * np.real(
            c[:, 1:] @ np.exp(2j * np.pi * np.outer(p[1:], ph_t)))

    ism, ism0 = waveform(ru), waveform(ru0)
    mine = dte[:, tail]
    # 1 %: the multi-DOF criterion. The two schemes differ only by the bench's
    # first-order-hold interpolation of the input over a 9.8 us step (O((w h)^2 / 12) on the
    # highest excited harmonics, 16 kHz: ~1e-2 at most, much less on the RMS, which the low
    # harmonics dominate). Measured with the residual: RMS ratios 1.0000 (sun meshes) and
    # 0.999 / 0.995 (ring meshes, 1500 / 2900 rpm), waveform within 0.02-0.3 % of the range
    np.testing.assert_allclose(mine.std(axis=1), ism.std(axis=1), rtol=1e-2)
    assert np.all(np.abs(mine - ism).max(axis=1) < 1e-2 * np.ptp(ism, axis=1))
    # the residual is not negligible here: without it the solver's sun-mesh DTE RMS is 0.8 %
    # (1500 rpm) and 2.7 % (2900 rpm) of the bench's (the kept modes hold ~4 % of the sun
    # meshes' static compliance), so dropping it on either side fails the 1 % check above
    sun = slice(0, exc.n_planets)
    ratio0 = ism0[sun].std(axis=1) / mine[sun].std(axis=1)
    assert np.all(np.abs(ratio0 - 1.0) > 0.1), ratio0


@pytest.mark.validation
def test_bench_sensor_signal_matches_the_fixed_frame_transfer(vb):
    # The whole housing path on the seed set's FE basis (flange housing, the campaign's two
    # sensors): the bench (time integration of eq. 25, then the planets' mesh inputs as moving
    # loads through the housing modes, splines, time domain) against the simulation chain
    # (spectral run-up, then gearwhine.simulate.transfer's angular Fourier series, each line
    # at its own fixed-frame frequency). Same as-built gear set (the bench's pin-position
    # errors: unequal load sharing, so the per-planet lines n != 0 mod 3 are there), the
    # as-built structure, run-out and noise switched off; constant 1500 rpm.
    from gearwhine.io.cache import cached_excitation, cached_modal_basis
    from gearwhine.io.sector_cache import sector_influence_cached
    from gearwhine.simulate.excitation import compute_excitation
    from gearwhine.simulate.gearset import load_gearset
    from gearwhine.simulate.runup import housing_transfer, run_up

    design = load_gearset("neufond2019")
    sensors = vb.campaign_sensors()
    # the demo's basis (same cache keys as `gearwhine demo`: shared with tests/test_demo.py)
    exc_d = cached_excitation(design, torque_nm=100.0, n_positions="auto",
                              n_harmonics_converged=93, body_influence=sector_influence_cached)
    basis = cached_modal_basis(design, mean_stiffness_n_per_m=exc_d.mean_stiffness_n_per_m,
                               model="full", fmax_hz=10_000.0, sensors=sensors)
    gs = vb._as_built_gearset(design, vb.TRUTH)
    exc = compute_excitation(gs, torque_nm=100.0, n_positions=512,
                             body_influence=sector_influence_cached)
    assert np.ptp(exc.load_sharing) > 0.1  # the pin errors share the load unequally
    rpm, fc = 1500.0, 1500.0 / 60.0 * 27 / 135  # carrier 5 Hz, mesh 540 Hz
    truth = dict(vb.TRUTH, housing_frequency_factor=1.0, gear_frequency_factor=1.0,
                 residual_frequency_factor=1.0, damping_factor=1.0,
                 planet_runout_um=[0.0, 0.0, 0.0], accelerometer_noise_m_s2_rms=0.0,
                 settle_s=0.4, ramp={"rpm_start": rpm, "rpm_end": rpm, "duration_s": 1.0,
                                     "ripple_rpm": 0.0, "ripple_hz": 1.0, "hold_s": 0.2})
    run = vb.simulate_run(100.0, truth, excitation=exc, basis=basis, sensors=sensors)
    # the chain: every mesh harmonic below the bench's 16 kHz pass band
    ru = run_up(gs, exc, basis, [rpm], n_harmonics=29)
    spec = housing_transfer(ru, exc, basis, gs.ring.teeth, gs.planet_angles_rad, sensors,
                            fmax_hz=10_000.0)
    fs = truth["sample_rate_hz"]
    for name, *_ in sensors:
        x = run[name][int(0.2 * fs):]  # after the 0.2 s hold: 0.8 s = 4 carrier revolutions
        lines = 2 * np.abs(np.fft.rfft(x)) / x.size  # every carrier order on a bin (1.25 Hz)
        ms = spec[name]
        o = ms.carrier_order
        sel = (o > 0) & (o * fc < 10_000.0)
        want = 2 * np.abs(ms.coefficients[0][sel])
        got = lines[np.round(o[sel] * fc * x.size / fs).astype(int)]
        n_ok = (o[sel] % 3 == 0)
        # the power in the band within 5 % (0.2 dB). The two methods differ mainly by the
        # bench's first-order hold in the carrier-frame DTE integration: its input is linear
        # between samples, sinc^2(f h) on the dynamic response (measured on the ring meshes'
        # DTE: 0.2 % low at the first mesh harmonic, 2-4 % from the 11th, 6-10 kHz, where the
        # housing lines are strongest), which reaches the housing through the parametric part
        # g e of the mesh input; then the excitation's band taper (16-24 kHz) against the
        # chain's 29 harmonics and the splines through the 66 ring nodes (< 1e-3 for angular
        # orders <= 10). Measured: +1.6 % at both sensors (-2.6 % before issues 10 and 12 moved
        # the modes and stiffened the teeth: the sign follows where the resonances fall)
        assert abs((got**2).sum() / (want**2).sum() - 1.0) < 0.05, name
        # the lines that carry 90 % of the power (25 lines), each within 7 % (measured 2.5 %;
        # 4.0 % before issues 10 and 12)
        srt = np.argsort(-want)
        top = srt[: np.searchsorted(np.cumsum(want[srt] ** 2) / (want**2).sum(), 0.9) + 1]
        assert np.all(np.abs(got[top] / want[top] - 1.0) < 0.07), name
        # the per-planet lines (carrier orders n != 0 mod 3, from the unequal load sharing):
        # present in both (at 1500 rpm the strongest line of all is one of them), their power
        # within 12 % (measured +0.6 %, -6.0 % before issues 10 and 12: differences between
        # planets amplify the small differences above); a wrong planet angle or sensor
        # mapping moves them by factors, not per cent
        off = ~n_ok & (want > 1e-3 * want.max())
        assert want[~n_ok].max() > 1e-2 * want.max()
        assert abs((got[off] ** 2).sum() / (want[off] ** 2).sum() - 1.0) < 0.12, name
