"""Run-up composition, planet-pass waterfall, recording synthesis."""

from __future__ import annotations

from types import SimpleNamespace

import numpy as np
import pytest
from numpy.testing import assert_allclose

from gearwhine.errors import GearwhineInputError
from gearwhine.simulate import runup as ru
from gearwhine.simulate import spectral as sp

N = 3
NS = 64


def _setup(rng):
    """A synthetic 3-planet set: 5 modes, sun/ring meshes, housing points that move."""
    gs = SimpleNamespace(sun=SimpleNamespace(teeth=27), ring=SimpleNamespace(teeth=108),
                         planet_angles_rad=(0.0, 2 * np.pi / 3, 4 * np.pi / 3), n_planets=N)
    ph = np.arange(NS) / NS
    shift = np.array([0, 0, 0, 0.3, 0.3, 0.3])[:, None]
    k = 2e8 * (1 + 0.15 * np.cos(2 * np.pi * (ph[None] - shift)))
    d = 1e-6 * (1 + 0.3 * np.sin(2 * np.pi * (ph[None] - shift)))
    # static load of a linear mesh compressed by the loaded STE (for a real set: H2's load_n)
    exc = SimpleNamespace(ste_m=d, k_mesh_n_per_m=k, load_n=k * d)
    nk = 5
    freq = np.array([0.0, 900.0, 2500.0, 4100.0, 6300.0])
    r = rng.normal(size=(2 * N, nk)) * 1e-3
    r[:, 0] = 0.0  # rigid-body mode: no mesh deflection
    obs = rng.normal(size=(N, nk)) * 0.1
    modal = SimpleNamespace(
        omega_rad_s=2 * np.pi * freq, zeta=np.full(nk, 0.02), r=r, fmax_hz=10_000.0,
        obs_names=tuple(f"housing@planet{n}" for n in range(N)), obs_shapes=obs,
        surface_shapes=rng.normal(size=(8, nk)) * 0.05, surface_area_m2=np.full(8, 0.01))
    return gs, exc, modal


def test_kinematics_of_the_seed_set() -> None:
    # DESIGN.md: 3000 rpm -> f_sun 50 Hz, f_carrier 10 Hz, f_mesh 1080 Hz, planet pass 30 Hz
    assert_allclose(ru.carrier_frequency_hz(3000.0, 27, 108), 10.0, rtol=1e-14)
    assert_allclose(ru.mesh_frequency_hz(3000.0, 27, 108), 1080.0, rtol=1e-14)


def test_parse_speeds() -> None:
    assert_allclose(ru.parse_speeds_rpm("100:3000:10"), np.arange(100, 3001, 10.0))
    assert_allclose(ru.parse_speeds_rpm("500, 1000"), [500.0, 1000.0])
    assert_allclose(ru.parse_speeds_rpm("1500"), [1500.0])
    # a run-down: START > STOP, the step as a spacing (or negative)
    assert_allclose(ru.parse_speeds_rpm("3000:300:10"), np.arange(3000, 299, -10.0))
    assert_allclose(ru.parse_speeds_rpm("3000:300:-10"), np.arange(3000, 299, -10.0))
    for bad in ("abc", "300:3000:-10", "1:2", "100:200:0", "-5"):
        with pytest.raises(GearwhineInputError, match="speeds-rpm"):
            ru.parse_speeds_rpm(bad)


def test_run_up_is_the_solver_per_speed(rng) -> None:
    gs, exc, modal = _setup(rng)
    speeds = np.array([0.0, 800.0, 3000.0])
    res = ru.run_up(gs, exc, modal, speeds)
    assert_allclose(res.mesh_frequency_hz[-1], 1080.0)
    for i, s in enumerate(speeds):
        one = sp.solve_parametric(modal.omega_rad_s, modal.zeta, modal.r, exc.k_mesh_n_per_m,
                                  exc.ste_m, ru.mesh_frequency_hz(s, 27, 108))
        # same computation, batched differently: rounding only
        assert_allclose(res.dte[i], one.dte, rtol=1e-9, atol=1e-9 * np.abs(one.dte).max())
    assert res.good.all()
    # mesh force linearised about the quasi-static state: F = F_static + k (e - delta), with
    # the DTE e and the STE delta both compressions; exact up to rounding
    want = exc.load_n + exc.k_mesh_n_per_m * (res.dte - exc.ste_m)
    assert_allclose(res.mesh_force, want, rtol=0, atol=1e-12 * np.abs(want).max())
    # observation by name equals observation by shape rows; acceleration = -w^2 displacement
    a_name = res.response("housing@planet1", "acceleration")
    a_rows = res.response(modal.obs_shapes[1:2], "acceleration")
    assert_allclose(a_name, a_rows, rtol=1e-12)
    w = 2 * np.pi * res.freq_hz[:, None, :]
    assert_allclose(res.response("housing@planet1", "velocity"),
                    1j * w * res.response("housing@planet1", "displacement"), rtol=1e-12)
    with pytest.raises(GearwhineInputError, match="observation"):
        res.response("nowhere")


def test_unconverged_speeds_are_marked_and_nan(rng) -> None:
    gs, exc, modal = _setup(rng)
    whine = ru.simulate_whine(gs, exc, modal, [500.0, 2500.0], critical_hz=700.0,
                              modulation="window", method="ism", stability="none")
    assert whine.runup.converged.all()
    bad = ru.simulate_whine(gs, exc, modal, [500.0, 2500.0], critical_hz=700.0,
                            modulation="window", method="ism", stability="none", n_harmonics=8)
    assert np.isfinite(bad.waterfall).all()
    cut = ru.run_up(gs, exc, modal, [500.0, 2500.0], method="ism", max_iter=1)
    assert not cut.converged.any()
    assert np.isnan(cut.dte).all() and np.isnan(cut.modal_harmonics).all()


def test_waterfall_lines_sit_on_multiples_of_the_planet_pass_frequency(rng) -> None:
    gs, exc, modal = _setup(rng)
    # in-phase planets (seed set: Zs/N, Zr/N integers) with identical meshes and housing points
    # that see the same motion: A_n identical, the symmetric case of McFadden & Smith
    modal.obs_shapes = np.repeat(modal.obs_shapes[:1], N, axis=0)
    modal.r = np.vstack([np.repeat(modal.r[:1], N, axis=0), np.repeat(modal.r[N:N + 1], N, 0)])
    # the synthetic basis has housing@planet points only: eq. 30-32's windows (the default
    # fixed-frame transfer needs the basis' transfer rings, tests/simulate/test_transfer.py)
    whine = ru.simulate_whine(gs, exc, modal, [3000.0], critical_hz=700.0, n_harmonics=10,
                              freq_resolution_hz=1.0, fmax_hz=5000.0, modulation="window")
    wf = whine.waterfall[0]
    on = wf > 1e-9 * wf.max()
    # equally spaced planets with identical meshes: only multiples of N f_c = 30 Hz survive
    assert_allclose(np.mod(whine.freq_hz[on], 30.0), 0.0, atol=1e-9)
    assert wf[1080] > 0 and wf[2160] > 0
    # the waterfall keeps the spectrum's power: lines summed in quadrature
    spec_rms = whine.spectrum.rms[0]
    keep = whine.spectrum.freq_hz[0] <= 5000.0
    assert_allclose(np.sum(wf**2), np.sum(spec_rms[keep] ** 2), rtol=1e-12)
    assert np.isfinite(whine.power.lw_db).all()


def test_constant_speed_recording_reproduces_the_line_spectrum(rng) -> None:
    gs, exc, modal = _setup(rng)
    whine = ru.simulate_whine(gs, exc, modal, [3000.0], critical_hz=700.0, n_harmonics=10,
                              n_sidebands=4 * 108, modulation="window")
    fs, dur = 25_600.0, 2.0  # 20 carrier revolutions at 10 Hz
    run = ru.synthesize_run(whine, gs, duration_s=dur, sample_rate_hz=fs)
    x = np.fft.rfft(run.acceleration) / run.acceleration.size
    orders = whine.spectrum.carrier_order
    ok = orders * 10.0 < fs / 2
    lines = x[(orders[ok] * 20)]
    want = whine.spectrum.coefficients[0, ok]
    # only harmonics below Nyquist are synthesised; the line spectrum there must be exact up to
    # the trapezoidal phase integration (exact at constant speed) and the Hann gate sampling
    big = np.abs(want).max()
    keep = orders[ok] * 10.0 < fs / 2 - 1080.0 * 0.5
    assert_allclose(lines[keep], want[keep], rtol=0, atol=2e-5 * big)
    # tacho: one rising edge per sun revolution, 50 Hz
    edges = np.flatnonzero(np.diff(run.tacho_v) > 2.5)
    assert edges.size == pytest.approx(dur * 50.0, abs=1)
    assert_allclose(np.diff(edges) / fs, 1 / 50.0, atol=1.5 / fs)


def test_acoustic_setup_reads_overrides() -> None:
    from gearwhine.simulate.gearset import bundled_gearset_path, gearset_from_dict, load_gearset

    gs = load_gearset(bundled_gearset_path("neufond2019"))
    base = ru.acoustic_setup(gs)
    # eq. 36 for the default 17 mm steel wall: f_c * h ~ 12 Hz m
    assert_allclose(base["critical_hz"] * base["thickness_m"], 11.96, rtol=1e-2)
    import tomllib

    d = tomllib.loads(bundled_gearset_path("neufond2019").read_text())
    d["acoustics"] = {"critical_frequency_hz": 1080.0}
    assert ru.acoustic_setup(gearset_from_dict(d))["critical_hz"] == 1080.0
    d["acoustics"] = {"critical_frequency": 1080.0}
    with pytest.raises(GearwhineInputError, match="critical_frequency"):
        ru.acoustic_setup(gearset_from_dict(d))


def test_residual_compliance_is_taken_from_the_basis_when_it_has_the_total(rng) -> None:
    gs, exc, modal = _setup(rng)
    assert ru.residual_compliance_of(modal) is None
    w = modal.omega_rad_s[1:]
    kept = (modal.r[:, 1:] / w**2) @ modal.r[:, 1:].T
    extra = np.diag(np.full(2 * N, 1e-9))  # 1e-9 m/N of static compliance above the basis
    modal.mesh_compliance_m_per_n = kept + extra
    assert_allclose(ru.residual_compliance_of(modal), extra, rtol=1e-9, atol=1e-22)
    auto = ru.run_up(gs, exc, modal, [600.0])
    explicit = ru.run_up(gs, exc, modal, [600.0], residual_compliance=extra)
    plain = ru.run_up(gs, exc, modal, [600.0], residual_compliance=None)
    assert_allclose(auto.dte, explicit.dte, rtol=1e-6, atol=1e-6 * np.abs(auto.dte).max())
    assert np.abs(auto.dte - plain.dte).max() > 1e-3 * np.abs(plain.dte).max()


def _seed_lumped():
    from gearwhine.simulate.excitation import compute_excitation
    from gearwhine.simulate.gearset import bundled_gearset_path, load_gearset
    from gearwhine.simulate.lumped import build_lumped_model, lumped_params_from_gearset
    from gearwhine.simulate.modal import build_modal_basis

    gs = load_gearset(bundled_gearset_path("neufond2019"))
    exc = compute_excitation(gs, torque_nm=100.0, n_positions=64)
    kbar = exc.mean_stiffness_n_per_m
    modal = build_modal_basis(gs, mean_stiffness_n_per_m=kbar, model="lumped")
    model = build_lumped_model(lumped_params_from_gearset(gs, mean_stiffness_n_per_m=kbar))
    return gs, exc, modal, model


def test_static_mesh_compliance_is_the_sum_over_all_modes() -> None:
    import scipy.linalg as sla

    _, exc, _, model = _seed_lumped()
    k, m, rm = model.stiffness, model.mass, model.structural_vectors
    lam, phi = sla.eigh(k, m)  # every mode of the 20-DOF model, mass-normalised
    flex = lam > 1e-9 * lam.max()
    assert (~flex).sum() == 1  # the drive line turns freely (sun and carrier unsupported)
    r = rm @ phi[:, flex]
    modal_sum = (r / lam[flex]) @ r.T
    c = ru.static_mesh_compliance(k, rm)
    # two factorisations of the same matrix: rounding (condition number ~1e4)
    assert_allclose(c, modal_sum, rtol=1e-9, atol=1e-9 * np.abs(c).max())
    assert_allclose(c, c.T, rtol=0, atol=0)
    # the meshes hold most of their own static compliance: 0 < k_j C_jj < 1
    kc = exc.mean_stiffness_n_per_m * np.diag(c)
    assert np.all((kc > 0.5) & (kc < 1.0))


def test_static_mesh_compliance_of_a_free_chain_and_a_mesh_on_a_rigid_mode() -> None:
    # free-free chain of 3 unit springs (k = 2, 3): rigid translation in the null space;
    # "meshes" = spring elongations x1 - x0 and x2 - x1; the static compliance of a series
    # pair under end loads is diag(1/k) (each spring only carries its own force pair)
    kmat = np.array([[2.0, -2.0, 0.0], [-2.0, 5.0, -3.0], [0.0, -3.0, 3.0]])
    rm = np.array([[-1.0, 1.0, 0.0], [0.0, -1.0, 1.0]])
    assert_allclose(ru.static_mesh_compliance(kmat, rm), np.diag([0.5, 1 / 3]), rtol=1e-12,
                    atol=1e-15)
    # an absolute displacement sees the rigid translation: infinite compliance, refused
    with pytest.raises(GearwhineInputError, match="rigid-body"):
        ru.static_mesh_compliance(kmat, np.array([[1.0, 0.0, 0.0]]))


def test_quasi_static_mesh_force_is_the_static_load_and_balances_each_planet() -> None:
    gs, exc, modal, model = _seed_lumped()
    w = modal.omega_rad_s
    fl = w > 0
    kept = (modal.r[:, fl] / w[fl] ** 2) @ modal.r[:, fl].T
    residual = ru.static_mesh_compliance(model.stiffness, model.structural_vectors) - kept
    res = ru.run_up(gs, exc, modal, [5.0], residual_compliance=residual)  # f_mesh 1.8 Hz
    f = res.mesh_force[0]
    load = exc.load_n
    # quasi-static: the total mesh force is the static load (H2's contact solution) ...
    # the mean: the static problem itself (3e-8 measured: GMRES tolerance)
    assert_allclose(f.mean(axis=1), load.mean(axis=1), rtol=1e-6)
    # sample-wise: the STE's harmonics up to 32 x 1.8 Hz approach the 112 Hz drive-line mode
    # and are slightly amplified (1e-4 of the load measured)
    assert_allclose(f, load, rtol=0, atol=1e-3 * load.mean())
    # ... and each planet is in moment balance (eq. 17): F_n = F_{n+N} (the planet rotation
    # is unsupported, so only the planets' inertia breaks it: 4e-5 of the load measured)
    n = gs.n_planets
    assert_allclose(f[:n], f[n:], rtol=0, atol=1e-3 * load.mean())


def test_housing_at_rounding_level_warns(rng) -> None:
    import warnings

    gs, exc, modal = _setup(rng)
    with warnings.catch_warnings():
        warnings.simplefilter("error", ru.HousingRoundoffWarning)  # a moving housing: silent
        whine = ru.simulate_whine(gs, exc, modal, [1500.0], critical_hz=700.0, n_harmonics=8,
                                  modulation="window")
    assert min(whine.housing_level) > 1e-3
    # a housing that only sees rounding (shapes 1e-16 of the mesh vectors, like the rigid ring
    # of the lumped model under in-phase planets) is flagged, not printed as a level
    modal.obs_shapes = modal.obs_shapes * 1e-15
    modal.surface_shapes = modal.surface_shapes * 1e-15
    with pytest.warns(ru.HousingRoundoffWarning, match="rounding level.*--model full"):
        whine = ru.simulate_whine(gs, exc, modal, [1500.0], critical_hz=700.0, n_harmonics=8,
                                  modulation="window")
    assert max(whine.housing_level) < ru.ROUNDOFF_LEVEL


def test_lumped_seed_set_housing_is_flagged_as_rounding() -> None:
    gs, exc, modal, _ = _seed_lumped()
    # in-phase planets (Zr / N = 36) load the rigid ring torsionally only: its radial
    # translation is ~1e-15 of the mesh deflections (rounding of the mode shapes)
    with pytest.warns(ru.HousingRoundoffWarning, match="lumped model's rigid ring"):
        whine = ru.simulate_whine(gs, exc, modal, [2000.0], critical_hz=700.0,
                                  n_harmonics=16, stability="none")
    # the bundled set has a flexible drivetrain (549 DOFs): its mode shapes round off at
    # ~1e-13 instead of ~1e-15, still 9+ orders below any physical housing level of this set
    # (0.1-10 m/s^2 in the full model at 2000 rpm)
    assert max(whine.housing_level) < 1e-9
    # the rigid-body lumped model (17 DOFs) of the same set: rounding of the mode shapes only
    from gearwhine.simulate.drivetrain import without_drivetrain
    from gearwhine.simulate.modal import build_modal_basis

    rigid = without_drivetrain(gs)
    modal_r = build_modal_basis(rigid, mean_stiffness_n_per_m=exc.mean_stiffness_n_per_m,
                                model="lumped")
    with pytest.warns(ru.HousingRoundoffWarning, match="lumped model's rigid ring"):
        whine_r = ru.simulate_whine(rigid, exc, modal_r, [2000.0], critical_hz=700.0,
                                    n_harmonics=16, stability="none")
    assert max(whine_r.housing_level) < 1e-12


def test_modal_basis_reaches_beyond_the_response_band() -> None:
    from gearwhine.errors import GearwhineInputError
    from gearwhine.simulate.runup import BASIS_FACTOR, basis_fmax_hz

    assert basis_fmax_hz(10_000.0) == BASIS_FACTOR * 10_000.0 == 15_000.0
    assert basis_fmax_hz(10_000.0, 12_000.0) == 12_000.0
    assert basis_fmax_hz(10_000.0, 10_000.0) == 10_000.0     # the former basis, on request
    for bad in (9_000.0, float("nan")):
        with pytest.raises(GearwhineInputError, match="basis cut-off"):
            basis_fmax_hz(10_000.0, bad)
