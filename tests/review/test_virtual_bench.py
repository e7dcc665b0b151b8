"""The virtual bench's own numerics (campaigns/neufond2019-virtual-bench/make_virtual_bench.py).

The script is not part of the package (campaigns are never imported by it); the tests load it
from its path to check the time integrator, the planet/sensor weights, the tacho and the
excitation tables against analytic truths and against the simulation's own time integrator.
"""

from __future__ import annotations

import importlib.util
from pathlib import Path

import numpy as np
import pytest
from numpy.testing import assert_allclose

from tests.lumped_ring import kernel, ring_housing

SCRIPT = (Path(__file__).resolve().parents[2] / "campaigns" / "neufond2019-virtual-bench"
          / "make_virtual_bench.py")


@pytest.fixture(scope="module")
def vb():
    spec = importlib.util.spec_from_file_location("make_virtual_bench", SCRIPT)
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod


def test_integrator_single_dof_harmonic_response(vb):
    # q'' + 2 z w q' + w^2 q = k delta, delta = sin(W t): steady amplitude k / |w^2 - W^2 + 2izwW|
    w, z, fs = 2 * np.pi * 1000.0, 0.02, 51200.0
    t = np.arange(int(0.6 * fs)) / fs
    big_w = 2 * np.pi * 900.0
    k = np.full((1, t.size), 1e3)
    d = np.sin(big_w * t)[None]
    dte, acc = vb.integrate_modal(np.array([w]), np.array([z]), np.array([[1.0]]), k, d,
                                  1 / fs, np.array([[1.0]]))
    h = 1e3 / abs(w**2 - big_w**2 + 2j * z * w * big_w)
    tail = slice(-int(0.1 * fs), None)  # 0.5 s = 60 time constants 1/(z w): transient gone
    # amplitude from a least-squares sine fit (not the sample maximum): the first-order-hold
    # input interpolation error is O((W h)^2 / 12) ~ 1e-3 at 57 samples per period
    basis = np.stack([np.sin(big_w * t[tail]), np.cos(big_w * t[tail])], axis=1)
    amp = np.hypot(*np.linalg.lstsq(basis, dte[0, tail], rcond=None)[0])
    assert_allclose(amp, h, rtol=2e-3)
    amp_a = np.hypot(*np.linalg.lstsq(basis, acc[0, tail], rcond=None)[0])
    assert_allclose(amp_a, h * big_w**2, rtol=2e-3)


def test_integrator_agrees_with_newmark_on_a_parametric_system(vb):
    # the same 3-mode, 2-mesh parametric system (stiffness fluctuation +-15 %, modal mesh
    # stiffness r^2 k comparable to omega^2) at constant mesh frequency, integrated by the
    # bench's exact-FOH scheme and by the simulation's Newmark scheme
    # (gearwhine.simulate.timeint): two independent second-order schemes must converge to one
    # answer, their difference falling as dt^2
    timeint = pytest.importorskip("gearwhine.simulate.timeint")
    rng = np.random.default_rng(7)
    omega = 2 * np.pi * np.array([800.0, 1900.0, 3100.0])
    zeta = np.array([0.03, 0.03, 0.04])
    r = rng.normal(size=(2, 3)) * 0.3
    n_pos = 64
    ph = np.arange(n_pos) / n_pos
    k_tab = 2e8 * (1 + 0.15 * np.sign(np.sin(2 * np.pi * ph)))[None].repeat(2, 0)
    k_tab[1] = np.roll(k_tab[1], 16)
    ste_tab = 1e-6 * (1 + 0.3 * np.cos(2 * np.pi * ph))[None].repeat(2, 0)
    coeff_k = vb.fourier_table(k_tab, 32)
    coeff_d = vb.fourier_table(ste_tab, 32)
    tables = timeint.MeshTables(k_mesh=vb.eval_fourier_table(coeff_k, ph),
                                ste=vb.eval_fourier_table(coeff_d, ph))
    f_mesh, dur = 600.0, 0.15
    errs = []
    for fs in (102400.0, 204800.0):
        n = int(dur * fs)
        t = np.arange(n) / fs
        dte, _ = vb.integrate_modal(omega, zeta, r, vb.eval_fourier_table(coeff_k, f_mesh * t),
                                    vb.eval_fourier_table(coeff_d, f_mesh * t), 1 / fs,
                                    np.eye(3))
        res = timeint.integrate_newmark(omega, zeta, r, tables, dt=1 / fs, n_steps=n - 1,
                                        mesh_phase=np.array([f_mesh]))
        # last 5 mesh periods: 0.14 s = 21 time constants of the slowest mode (1/(zeta omega)
        # = 6.6 ms), transients gone
        tail = slice(-int(5 * fs / f_mesh), None)
        ref = res.dte[0][:, tail]
        span = ref.max(axis=1) - ref.min(axis=1)
        errs.append(np.abs(dte[:, tail] - ref).max(axis=1) / span)
    # measured: 8.6e-3 / 1.0e-3 at 102.4 kHz, 2.1e-3 / 2.5e-4 at 204.8 kHz (of the DTE range)
    assert np.all(errs[1] < 5e-3)
    # second order: halving dt divides the difference by ~4 (3 allows for the last digits)
    assert np.all(errs[0] / errs[1] > 3.0)


def test_fourier_table_is_exact_for_band_limited_tables(vb):
    ph = np.arange(32) / 32
    tab = np.stack([1.0 + 0.5 * np.cos(2 * np.pi * 3 * ph + 0.3), np.sin(2 * np.pi * ph)])
    c = vb.fourier_table(tab, 8)
    back = vb.eval_fourier_table(c, ph)
    assert_allclose(back, tab, rtol=0, atol=1e-12)
    # between the samples too: a band-limited table is its own trigonometric interpolant
    x = np.array([0.0123, 0.5, 0.777])
    assert_allclose(vb.eval_fourier_table(c, x)[0], 1.0 + 0.5 * np.cos(2 * np.pi * 3 * x + 0.3),
                    rtol=0, atol=1e-12)


# ------------------------------------------------------------------ moving loads on a housing
N = 3
PSI = 2 * np.pi * np.arange(N) / N


@pytest.fixture(scope="module")
def ring():
    return ring_housing(feet=True)


def _influence(ring, sensor_node, n_grid=64):
    omega, zeta, phi, nodes = ring
    grid = 2 * np.pi * np.arange(n_grid) / n_grid
    rho = kernel(grid, nodes) @ phi  # (n_grid, K): each mode's participation at the load
    return grid, rho, {"theta": grid, "dyn": {"ring_mesh_force": phi[sensor_node] * rho},
                       "res": {"ring_mesh_force": np.zeros(n_grid)}}


def _forces(rng, zr, identical, p=3):
    f0 = rng.normal(size=p + 1) + 1j * rng.normal(size=p + 1)
    f0[0] = f0[0].real
    f = f0[None, :] * np.exp(1j * np.outer(PSI, np.arange(p + 1)) * zr)  # the mesh delays
    if not identical:  # load sharing +-15 %, mesh phase errors
        f = f * np.array([1.0, 1.15, 0.85])[:, None] * np.exp(
            1j * np.array([0.0, 0.2, -0.1]))[:, None] ** np.arange(p + 1)[None, :]
    return f


def _bench_lines(vb, ring, node, f, psi, zr, fc, per_rev=3072, n_rev=2, settle_rev=5):
    """The bench's moving-load signal at constant carrier speed, as two-sided lines at carrier
    orders 0 .. per_rev/2 - 1 (whole revolutions after a settling interval, and one before
    the end: the equaliser leaves the last sample as it is)."""
    omega, zeta, _, _ = ring
    fs = per_rev * fc
    n_t = (settle_rev + n_rev + 1) * per_rev
    t = np.arange(n_t) / fs
    th_c = 2 * np.pi * fc * t
    p = np.arange(f.shape[1])
    # each planet's force in time, its mesh phase the integral of the speed (Zr theta_c)
    sig = np.stack([2 * (fn @ np.exp(1j * np.outer(p, zr * th_c))).real - fn[0].real
                    for fn in f])
    _, _, infl = _influence(ring, node)
    a = vb.moving_load_acceleration(omega, zeta, infl, {"ring_mesh_force": sig}, psi, th_c,
                                    1 / fs)
    x = np.fft.rfft(a[settle_rev * per_rev:(settle_rev + n_rev) * per_rev]) / (n_rev * per_rev)
    return x[::n_rev][: per_rev // 2]


def test_moving_loads_keep_only_multiples_of_n_for_identical_planets(vb, ring, rng):
    # McFadden & Smith: identical, equally spaced planets leave only carrier orders = 0 mod N
    # at a fixed sensor for ANY housing (feet here). In the bench each planet's contribution
    # is planet 0's shifted by T_c / N (1024 samples of 3072 per revolution: exactly), so the
    # other orders cancel to rounding (measured 4e-26 of the power)
    zr, fc = 23, 25.0
    lines = _bench_lines(vb, ring, 0, _forces(rng, zr, identical=True), PSI, zr, fc)
    o = np.arange(lines.size)
    c2 = np.abs(lines) ** 2
    assert c2[o % N != 0].sum() < 1e-12 * c2.sum()
    # the test can fail: planet 1 pinned 1.5 deg late brings the other orders back (1e-3)
    bad = _bench_lines(vb, ring, 0, _forces(rng, zr, identical=True),
                       PSI + np.radians([0.0, -1.5, 0.0]), zr, fc)
    c2 = np.abs(bad) ** 2
    assert c2[o % N != 0].sum() > 1e-4 * c2.sum()


def test_moving_loads_match_the_fixed_frame_line_spectrum(vb, ring, rng):
    # two independent computations of the same physics: the bench (time domain, moving loads,
    # splines, first-order-hold oscillators) and gearwhine.simulate.transfer (angular Fourier
    # series, each line's transfer at its own fixed-frame frequency)
    from gearwhine.simulate.transfer import AngularTransfer, angular_fourier, fixed_frame_spectrum

    omega, zeta, phi, nodes = ring
    zr, fc = 23, 25.0  # mesh 575 Hz, harmonics up to 3; the ring's modes 1.4-8.9 kHz
    f = _forces(rng, zr, identical=False)
    psi = PSI + np.radians([0.0, -1.5, 0.0])
    for node in (0, 7):
        grid, rho, _ = _influence(ring, node)
        orders, rho_k = angular_fourier(rho, grid)
        tr = AngularTransfer(path="ring_mesh_force", sensor_names=("s",), angular_order=orders,
                             kind="modal", omega_rad_s=omega, zeta=zeta,
                             modal_coefficients=phi[node][None, None, :] * rho_k[None],
                             static_coefficients=np.zeros((1, orders.size), complex))
        want = fixed_frame_spectrum([tr], {"ring_mesh_force": f[None]}, zr, psi, [fc])[
            "s"].coefficients[0]
        got = _bench_lines(vb, ring, node, f, psi, zr, fc)
        n_o = min(want.size, got.size)
        big = np.abs(want[:n_o]) > 1e-3 * np.abs(want[:n_o]).max()
        o = np.arange(n_o)
        assert (big & (o % N != 0)).sum() > 10  # the per-planet lines are there and compared
        # 2e-3: the bench's spline through 64 load angles (the kernel's angular orders fall as
        # I_k(4) / I_0(4): ~1e-3 at k = 6, interpolated to (k h)^4 ~ 1e-2 of that), the
        # first-order hold after its equaliser (< 1e-3 below 9 kHz) and rounding. Measured:
        # 3e-4 (sensor node 0) and 1e-4 (node 7) at worst over the lines above 1e-3 of the
        # strongest. Without the equaliser the first-order hold alone is 2 % off at 8.6 kHz
        err = np.abs(got[:n_o][big] - want[:n_o][big]) / np.abs(want[:n_o][big])
        assert err.max() < 2e-3, (node, err.max())


def test_oscillator_filters_and_equaliser_give_the_modal_accelerance(vb):
    # a sine input through one mode: the steady acceleration is -W^2 / (w^2 - W^2 + 2i z w W)
    fs, w, z = 102_400.0, 2 * np.pi * 3000.0, 0.02
    b, a = vb.oscillator_filters(np.array([w, 0.0]), np.array([z, 0.0]), 1 / fs)
    assert np.all(b[1] == 0.0)  # a rigid-body mode passes nothing
    t = np.arange(int(0.3 * fs)) / fs
    for f_in in (1000.0, 8600.0, 12_000.0):
        big_w = 2 * np.pi * f_in
        u = np.sin(big_w * t)
        y = u + vb.foh_equalise(signal_lfilter(b[0], a[0], u) - u)  # as the bench does
        tail = slice(-int(0.05 * fs), None)  # 0.25 s = 94 time constants: transient gone
        fit = np.stack([np.sin(big_w * t[tail]), np.cos(big_w * t[tail])], axis=1)
        amp = np.hypot(*np.linalg.lstsq(fit, y[tail], rcond=None)[0])
        want = big_w**2 / abs(w**2 - big_w**2 + 2j * z * w * big_w)
        # the equalised first-order hold: 8e-4 at 8.6 kHz, 3e-3 at 12 kHz (its docstring);
        # without the equaliser the hold alone is 2.3 % low at 8.6 kHz
        assert abs(amp / want - 1.0) < 4e-3, f_in


def signal_lfilter(b, a, x):
    from scipy import signal

    return signal.lfilter(b, a, x)


def test_second_derivative_and_periodic_spline(vb):
    fs = 102_400.0
    t = np.arange(4096) / fs
    w = 2 * np.pi * 9000.0
    d2 = vb.second_derivative(np.sin(w * t), 1 / fs)
    # the 9-point stencil: 1.4e-5 relative at 9 kHz (its docstring); interior samples
    assert_allclose(d2[4:-4], -(w**2) * np.sin(w * t[4:-4]), rtol=0, atol=2e-5 * w**2)
    # a non-uniform ring: 48 angles jittered by up to 0.3 of their spacing
    ang = (np.arange(48) + np.random.default_rng(2).uniform(-0.3, 0.3, 48)) * 2 * np.pi / 48
    f = vb.periodic_spline(ang, np.stack([np.cos(2 * ang), np.sin(3 * ang)], axis=1))
    x = np.linspace(-7.0, 7.0, 501)  # any angle range, wrapped
    got = f(x)
    # a periodic cubic spline through 48 points: (k h)^4 / 384-ish error, < 2e-3 for k <= 3
    assert_allclose(got, np.stack([np.cos(2 * x), np.sin(3 * x)], axis=1), rtol=0, atol=2e-3)
    assert got.shape == (501, 2)
    # the equaliser works along time (the last axis), row by row
    x2 = np.random.default_rng(4).normal(size=(3, 50))
    assert_allclose(vb.foh_equalise(x2), np.stack([vb.foh_equalise(r) for r in x2]), rtol=1e-15)


def test_campaign_sensors_are_the_manifests_and_the_recordings(vb):
    import json

    sensors = vb.campaign_sensors()
    # campaign.toml: two radial accelerometers at 0 and 100 deg, axial position not given
    assert sensors == [("acc_000deg", 0.0, None, "radial"), ("acc_100deg", 100.0, None, "radial")]
    # the recordings in the repository were made for these sensors (truth.json says which):
    # editing campaign.toml without regenerating fails here
    truth = json.loads((SCRIPT.parent / "truth.json").read_text())
    for run in truth["runs"].values():
        assert [tuple(s) for s in run["sensors"]] == sensors
    assert "window_sharpness" not in truth and "window_floor" not in truth
    # every as-built difference is explained beside its value
    for key in ("planet_position_error_um", "planet_runout_um", "housing_frequency_factor",
                "gear_frequency_factor", "residual_frequency_factor", "damping_factor"):
        assert key in truth and truth["notes"][key], key


def test_tacho_pulses_match_the_shaft(vb):
    fs = 25600.0
    rpm = np.linspace(600.0, 1800.0, int(2 * fs))
    ang = vb.shaft_angle_rad(rpm, 1 / fs)
    rng = np.random.default_rng(3)
    wave, t_true = vb.tacho_waveform(ang, fs, pulses_per_rev=1, rng=rng, jitter_s=0.0,
                                     noise_v=0.0)
    # revolutions of a linear ramp: integral of rpm / 60 over 2 s = (600 + 1800) / 2 / 60 * 2
    assert t_true.size == int(np.floor(ang[-1] / (2 * np.pi))) == 39
    # rising edges of the waveform (5 V pulses) at the true pulse times within a sample
    up = np.flatnonzero((wave[1:] >= 2.5) & (wave[:-1] < 2.5)) + 1
    assert up.size == t_true.size
    assert np.all(np.abs(up / fs - t_true) <= 1.0 / fs)
    assert wave.max() <= 5.0 + 1e-12 and wave.min() >= 0.0


def test_ramp_is_monotonic_and_hits_its_ends(vb):
    t = np.linspace(0.0, 12.0, 10001)
    rpm = vb.speed_ramp_rpm(t, rpm_start=300.0, rpm_end=3000.0, duration_s=12.0, ripple_rpm=6.0,
                            settle_s=0.5)
    assert_allclose([rpm[0], rpm[-1]], [300.0, 3000.0], rtol=0, atol=1e-9)
    assert np.all(np.diff(rpm) > -1e-9)  # ripple 6 rpm is smaller than the ramp's slope
    # non-linear: a quarter into the ramp the S-shape lags the linear ramp by
    # 2700 * 0.12 / (2 pi) = 52 rpm (less the ripple, 6 rpm)
    assert abs(np.interp(3.0, t, rpm) - (300.0 + 2700.0 * 2.5 / 11.5)) > 20.0


def test_excitation_band_limit_follows_the_mesh_frequency(vb):
    # harmonics 1..6 of unit amplitude; mesh at 1 kHz: pass 3 kHz, stop 5 kHz -> harmonics
    # 1-3 kept whole, 4 halved (mid-taper: raised cosine = 0.5), 5 and 6 removed
    ph = np.arange(64) / 64
    tab = sum(np.cos(2 * np.pi * h * ph) for h in range(1, 7))[None]
    c = vb.fourier_table(tab, 31)
    x = np.linspace(0.0, 3.0, 1001)
    got = vb.eval_fourier_table(c, x, mesh_frequency_hz=np.full(x.size, 1000.0),
                                f_pass_hz=3000.0, f_stop_hz=5000.0)[0]
    want = sum(np.cos(2 * np.pi * h * x) for h in (1, 2, 3)) + 0.5 * np.cos(2 * np.pi * 4 * x)
    assert_allclose(got, want, rtol=0, atol=1e-11)


def _stand_in_basis(rng, n_ring=36):
    """A 4-mode stand-in of the coupled basis (the real one takes 30 s): mesh vectors, and
    a radial transfer ring whose shapes carry angular orders 0..3 (housing-like lobes)."""
    from types import SimpleNamespace

    f_modes = np.array([900.0, 1700.0, 2600.0, 3900.0])
    ang = np.arange(n_ring) * 360.0 / n_ring
    lobes = np.array([0, 1, 2, 3])
    u = 0.05 * np.cos(np.outer(np.radians(ang), lobes) + rng.uniform(0, 2 * np.pi, 4))
    return SimpleNamespace(
        freq_hz=f_modes, omega_rad_s=2 * np.pi * f_modes, zeta=np.full(4, 0.03),
        r=rng.normal(size=(6, 4)) * 0.05, mode_type=("housing",) * 4, n_planets=3,
        planet_angles_rad=PSI, obs_names=tuple(f"transfer0@{a:.6f}" for a in ang),
        obs_shapes=u, metadata={"housing_support": "flange", "transfer_rings": [
            {"axial_position_m": 0.045, "direction_local": [1.0, 0.0, 0.0]}]})


def test_bench_run_puts_mesh_lines_and_planet_pass_at_the_kinematic_frequencies(vb):
    # a constant 1500 rpm "ramp" on the stand-in structure: the sensor must show the mesh
    # frequency Zr fc = 540 Hz and the planet-pass lines where the kinematics put them, at
    # carrier orders 108 + n with n = 0 mod 3 (fc = 5 Hz); the tacho one pulse per sun
    # revolution (25 Hz)
    from types import SimpleNamespace

    n_pos = 64
    ph = np.arange(n_pos) / n_pos
    k = 2.4e8 * (1 + 0.1 * np.sign(np.sin(2 * np.pi * ph)))
    ste = 1e-6 * (1 + 0.2 * np.sign(np.sin(2 * np.pi * ph)))
    # the same table on every mesh: in phase, which is the seed set's phasing (Zr / N = 36)
    exc = SimpleNamespace(k_mesh_n_per_m=np.tile(k, (6, 1)), ste_m=np.tile(ste, (6, 1)),
                          mean_stiffness_n_per_m=np.full(6, k.mean()))
    basis = _stand_in_basis(np.random.default_rng(1))
    truth = dict(vb.TRUTH, ramp={"rpm_start": 1500.0, "rpm_end": 1500.0, "duration_s": 1.2,
                                 "ripple_rpm": 0.0, "ripple_hz": 1.0, "hold_s": 0.2},
                 settle_s=0.2, excitation_stop_hz=8000.0, excitation_pass_hz=6000.0)
    sensors = [("acc_000deg", 0.0, None, "radial"), ("acc_100deg", 100.0, None, "radial")]
    run = vb.simulate_run(100.0, truth, excitation=exc, basis=basis, sensors=sensors)
    fs = truth["sample_rate_hz"]
    x = run["acc_000deg"]
    assert x.size == int(1.2 * fs) and np.all(np.isfinite(x))
    # exactly 6 carrier revolutions (1.2 s at fc = 5 Hz): every carrier order on a bin
    spec = np.abs(np.fft.rfft(x * np.hanning(x.size)))
    f = np.fft.rfftfreq(x.size, 1 / fs)
    band = (f > 100) & (f < 4000)
    top = f[np.argmax(spec[band]) + np.argmax(band)]
    # the strongest line is a multiple of fc = 5 Hz within a bin (0.83 Hz)
    assert abs(top / 5.0 - round(top / 5.0)) * 5.0 < 0.9, top
    floor = np.median(spec[band])

    def at(fq):
        return spec[np.argmin(np.abs(f - fq))]

    # the mesh line and the planet-pass sidebands n = +-3 (540 -+ 15 Hz: the 3-lobe shape
    # of the housing seen by the planets moving past) stand out of the floor by > 20 dB
    for fq in (540.0, 525.0, 555.0):
        assert at(fq) > 10 * floor, fq
    # n = +-1 (535 / 545 Hz) cancel for in-phase, equally spaced planets whatever the housing;
    # the pin-position errors (sub-micron) and the run-out (at the planet's spin, 2.7 fc,
    # not a carrier order) leave them > 20 dB under the n = +-3 lines
    assert max(at(535.0), at(545.0)) < 0.1 * min(at(525.0), at(555.0))
    # tacho: rising edges 25 per second
    t = run["tacho"]
    edges = np.count_nonzero((t[1:] > 2.5) & (t[:-1] <= 2.5))
    assert edges in (29, 30)  # 1.2 s at 25 Hz, the first pulse may sit at t = 0


def test_integrator_quasi_static_limit_includes_the_residual_compliance(vb):
    # 2 meshes, 2 kept modes (1.1 and 2.3 kHz) and a residual compliance of the modes above
    # the basis; a 4 Hz mesh excitation is quasi-static for the kept modes ((f / f_n)^2 <
    # 1.4e-5), so e(t) = (I + C diag(g(t)))^-1 C p(t) with C = r Omega^-2 r^T + C_res, the
    # total static compliance: the deflection a truncated basis misses comes back
    omega = 2 * np.pi * np.array([1100.0, 2300.0])
    zeta = np.array([0.02, 0.02])
    r = np.array([[2e-3, 1.5e-3], [-1e-3, 3e-3]])
    c_kept = (r / omega**2) @ r.T
    c_res = np.array([[6e-9, 1e-9], [1e-9, 4e-9]])  # PSD, ~1/(2e8 N/m), 100x c_kept
    fs, f_mesh = 20_000.0, 4.0
    t = np.arange(int(0.5 * fs)) / fs
    ph = 2 * np.pi * f_mesh * t
    k = 2e8 * (1 + 0.1 * np.stack([np.cos(ph), np.cos(ph + 2.0)]))
    ste = 1e-6 * (1 + 0.3 * np.stack([np.sin(ph), np.sin(ph + 1.0)]))
    g = k - k.mean(axis=1, keepdims=True)
    p = k * ste

    def static(c):
        return np.stack([np.linalg.solve(np.eye(2) + c * g[:, i], c @ p[:, i])
                         for i in range(t.size)], axis=1)

    dte, _ = vb.integrate_modal(omega, zeta, r, k, ste, 1 / fs, np.eye(2),
                                residual_compliance=c_res)
    # after 0.1 s = 14 time constants 1 / (zeta omega) of the slowest mode: the start from
    # rest (the quasi-static state has a velocity, so a transient of relative size
    # 0.3 f / f_n ~ 1e-3 rings down) is gone
    tail = slice(int(0.1 * fs), None)
    want = static(c_kept + c_res)
    # quasi-static to (f / f_n)^2 ~ 1.4e-5 and a damping phase lag 2 zeta f / f_n ~ 1.5e-4 of
    # the kept modes' share of the response: 1e-4 of the DTE
    assert_allclose(dte[:, tail], want[:, tail], rtol=0, atol=1e-4 * np.abs(want).max())
    # without the residual the integrator gives the kept modes' (here 1 %) share only
    dte0, _ = vb.integrate_modal(omega, zeta, r, k, ste, 1 / fs, np.eye(2))
    want0 = static(c_kept)
    # the same, now on the kept modes' response alone: 1.5e-4 lag + 1.4e-5 -> 5e-4
    assert_allclose(dte0[:, tail], want0[:, tail], rtol=0, atol=5e-4 * np.abs(want0).max())
    assert np.abs(dte0).max() < 0.05 * np.abs(dte).max()
    with pytest.raises(ValueError, match="residual_compliance"):
        vb.integrate_modal(omega, zeta, r, k, ste, 1 / fs, np.eye(2),
                           residual_compliance=np.eye(3))


def test_residual_mesh_compliance_is_total_minus_kept_modes(vb):
    from types import SimpleNamespace

    omega = 2 * np.pi * np.array([0.0, 700.0, 1900.0])  # a rigid-body mode (r = 0) first
    r = np.array([[0.0, 2e-3, 1e-3], [0.0, -1e-3, 2.5e-3]])
    flex = omega > 0
    kept = (r[:, flex] / omega[flex] ** 2) @ r[:, flex].T
    extra = np.array([[5e-9, 1e-9], [1e-9, 3e-9]])
    basis = SimpleNamespace(omega_rad_s=omega, r=r, mesh_compliance_m_per_n=kept + extra)
    assert_allclose(vb.residual_mesh_compliance(basis, {}), extra, rtol=1e-9)
    # as built, the modes above the basis are 1 % lower: compliance / 0.99^2
    got = vb.residual_mesh_compliance(basis, vb.TRUTH)
    assert vb.TRUTH["residual_frequency_factor"] == 0.99
    assert_allclose(got, extra / 0.99**2, rtol=1e-9)
    assert vb.residual_mesh_compliance(SimpleNamespace(omega_rad_s=omega, r=r), {}) is None
