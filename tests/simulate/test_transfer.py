"""Fixed-frame transfer (gearwhine.simulate.transfer): planets moving past fixed sensors.

The reference is a brute-force moving-load computation that shares nothing with the module
but the modal parameters: each planet's force is put on a lumped ring housing at its
instantaneous ring angle, sample by sample, and the housing's modal equations answer the
resulting (carrier-periodic) input exactly in the fixed frame (FFT over whole revolutions,
each bin divided by the modal dynamic stiffness at that bin's own frequency).
"""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest
from numpy.testing import assert_allclose

from gearwhine.errors import GearwhineInputError
from gearwhine.simulate.transfer import (
    AngularTransfer,
    angular_fourier,
    fixed_frame_signal,
    fixed_frame_spectrum,
    transfer_from_modal_basis,
    transfer_from_table,
)
from tests.lumped_ring import kernel, ring_housing

N = 3
PSI = 2 * np.pi * np.arange(N) / N


# ------------------------------------------------------------------ a lumped ring housing
def _ring_transfer(omega, zeta, phi, nodes, sensor_nodes, n_grid=64):
    """The module's AngularTransfer of the lumped ring (modal form, no static residual)."""
    grid = 2 * np.pi * np.arange(n_grid) / n_grid
    rho = kernel(grid, nodes) @ phi  # (n_grid, K): mode's input participation at theta
    orders, rho_k = angular_fourier(rho, grid)  # (n_k, K)
    c = phi[sensor_nodes][:, None, :] * rho_k[None]  # (n_s, n_k, K)
    return AngularTransfer(path="ring_mesh_force", sensor_names=tuple(
        f"s{i}" for i in sensor_nodes), angular_order=orders, kind="modal", omega_rad_s=omega,
        zeta=zeta, modal_coefficients=c, static_coefficients=np.zeros(c.shape[:2], complex))


def _brute_force(omega, zeta, phi, nodes, sensor_node, forces, psi, zr, fc, n_rev=2,
                 per_rev=2048, doppler=True):
    """Fixed-frame moving-load response, sample by sample, periodic steady state.

    forces: (N, P+1) two-sided harmonics. Returns the two-sided line coefficients at carrier
    orders 0 .. per_rev/2 - 1 (an integer number of revolutions: lines fall on bins).
    ``doppler=False`` evaluates the housing at the force's own frequency p*Omega instead (the
    frozen reading of H_s(theta_n(t), p Omega)), to show the test tells them apart.
    """
    n_t = n_rev * per_rev
    t = np.arange(n_t) / (per_rev * fc)
    p = np.arange(forces.shape[1])
    omega_m = 2 * np.pi * zr * fc
    if doppler:
        u = np.zeros((phi.shape[1], n_t))
        for n in range(forces.shape[0]):
            theta = psi[n] + 2 * np.pi * fc * t  # planet n's ring angle at each sample
            fn = 2 * (forces[n] @ np.exp(1j * np.outer(p, omega_m * t))).real - forces[n, 0].real
            u += (kernel(theta, nodes) @ phi).T * fn[None, :]  # modal input, sample by sample
        uk = np.fft.rfft(u, axis=1) / n_t
        bins = np.arange(uk.shape[1])
        w = 2 * np.pi * bins / n_rev * fc  # each bin at its own fixed-frame frequency
        h = 1.0 / (omega[:, None] ** 2 - w**2 + 2j * zeta[:, None] * omega[:, None] * w)
        x = -(w**2) * (phi[sensor_node] @ (h * uk))
    else:
        x_t = np.zeros(n_t)
        for n in range(forces.shape[0]):
            theta = psi[n] + 2 * np.pi * fc * t
            rho = kernel(theta, nodes) @ phi  # (n_t, K)
            for pp in range(1, forces.shape[1]):
                wp = pp * omega_m
                hm = 1.0 / (omega**2 - wp**2 + 2j * zeta * omega * wp)
                hs = -(wp**2) * (rho * (phi[sensor_node] * hm)[None]).sum(axis=1)
                x_t += 2 * (hs * forces[n, pp] * np.exp(1j * wp * t)).real
        x = np.fft.rfft(x_t) / n_t
    return x[::n_rev][: per_rev // 2]


def _identical(rng, zr, p=3):
    f0 = rng.normal(size=p + 1) + 1j * rng.normal(size=p + 1)
    f0[0] = f0[0].real
    # the project's mesh delays: planet n's harmonic p is planet 0's times e^{i p Zr psi_n}
    return f0[None, :] * np.exp(1j * np.outer(PSI, np.arange(p + 1)) * zr)


@pytest.fixture(scope="module")
def feet_ring():
    return ring_housing(feet=True)


# ------------------------------------------------------------------ the selection rule
@pytest.mark.parametrize("zr", [23, 100, 108])
def test_identical_planets_keep_only_multiples_of_n_on_a_footed_housing(feet_ring, zr, rng):
    omega, zeta, phi, nodes = feet_ring
    tr = _ring_transfer(omega, zeta, phi, nodes, [0, 5, 17])
    f = _identical(rng, zr)
    spec = fixed_frame_spectrum([tr], {"ring_mesh_force": f[None]}, zr, PSI, [10.0])
    for name, ms in spec.items():
        c2 = np.abs(ms.coefficients[0]) ** 2
        off = ms.carrier_order % N != 0
        # McFadden & Smith for ANY H_s(theta): the planet sum kills o != 0 (mod N); the issue
        # asks < 1e-6 of the power, the model gives rounding (~1e-30)
        assert c2[off].sum() < 1e-6 * c2.sum(), name
        assert c2[~off].sum() > 0
    # the feet make the housing far from axisymmetric (the rule is not trivially met by a
    # transfer without angular dependence): several angular orders carry > 1 % each
    h = np.abs(tr.coefficients(np.full(tr.angular_order.size, 2 * np.pi * 1000.0)))[0]
    assert (h > 0.01 * h.max()).sum() > 6
    # an unconverged speed (NaN inputs) gives NaN lines and leaves its neighbours alone
    both = fixed_frame_spectrum([tr], {"ring_mesh_force": np.stack([f, f * np.nan, f])}, zr,
                                PSI, [10.0, 11.0, 10.0])["s0"]
    assert np.isnan(both.coefficients[1]).all()
    assert_allclose(both.coefficients[[0, 2]], spec["s0"].coefficients[[0, 0]], rtol=1e-12)
    # the test can fail: a 1 deg pin-position error of planet 1 brings the other orders back
    psi_err = PSI + np.radians([0.0, 1.0, 0.0])
    bad = fixed_frame_spectrum([tr], {"ring_mesh_force": f[None]}, zr, psi_err, [10.0])["s0"]
    c2 = np.abs(bad.coefficients[0]) ** 2
    assert c2[bad.carrier_order % N != 0].sum() > 1e-6 * c2.sum()


def test_per_planet_errors_match_the_brute_force_moving_load(feet_ring, rng):
    omega, zeta, phi, nodes = feet_ring
    zr, fc = 23, 25.0  # mesh 575 Hz; the ring's modes 1.4-8.9 kHz, harmonics up to 3
    tr = _ring_transfer(omega, zeta, phi, nodes, [0, 7])
    f = _identical(rng, zr)
    # per-planet errors: load sharing +-15 %, phase errors, planet 1 pinned 1.5 deg late
    f = f * np.array([1.0, 1.15, 0.85])[:, None] * np.exp(1j * np.array([0.0, 0.2, -0.1]))[
        :, None] ** np.arange(f.shape[1])[None, :]
    psi = PSI + np.radians([0.0, -1.5, 0.0])
    spec = fixed_frame_spectrum([tr], {"ring_mesh_force": f[None]}, zr, psi, [fc])
    for s_i, node in enumerate([0, 7]):
        ref = _brute_force(omega, zeta, phi, nodes, node, f, psi, zr, fc)
        got = spec[f"s{node}"].coefficients[0]
        n_o = min(ref.size, got.size)
        o = np.arange(n_o)
        big = np.abs(ref[:n_o]).max()
        non_n = (o % N != 0) & (np.abs(ref[:n_o]) > 1e-3 * big)
        assert non_n.sum() > 10
        # the issue asks 1 %; the two computations differ only by the angular series'
        # truncation (|k| <= 31 of a kernel whose coefficients are ~1e-20 there) and rounding
        assert_allclose(got[:n_o][non_n], ref[:n_o][non_n], rtol=1e-6)
        assert_allclose(got[:n_o], ref[:n_o], rtol=0, atol=1e-9 * big)
        if s_i == 0:
            # the test can tell where the transfer is evaluated: reading H_s(theta_n(t), p Omega)
            # at the force's frequency (no Doppler shift k w_c) misses the lines by > 1 %
            frozen = _brute_force(omega, zeta, phi, nodes, node, f, psi, zr, fc, doppler=False)
            err = np.abs(frozen[:n_o][non_n] - ref[:n_o][non_n]) / np.abs(ref[:n_o][non_n])
            assert err.max() > 0.01


def test_time_signal_equals_the_line_spectrum(feet_ring, rng):
    omega, zeta, phi, nodes = feet_ring
    zr, fc, per_rev, n_rev = 23, 25.0, 2048, 2
    tr = _ring_transfer(omega, zeta, phi, nodes, [3])
    f = _identical(rng, zr) * np.array([1.0, 1.1, 0.9])[:, None]
    spec = fixed_frame_spectrum([tr], {"ring_mesh_force": f[None]}, zr, PSI, [fc])["s3"]
    t = np.arange(n_rev * per_rev) / (per_rev * fc)
    sig = fixed_frame_signal([tr], {"ring_mesh_force": np.stack([f, f])}, zr, PSI,
                             [fc, fc + 1.0], zr * fc * t, 2 * np.pi * fc * t,
                             np.full(t.size, fc), sensor="s3", rel_threshold=0.0)
    x = np.fft.rfft(sig) / sig.size
    lines = x[::n_rev][: spec.carrier_order.size]
    # two evaluations of (T1): rounding only
    assert_allclose(lines, spec.coefficients[0][: lines.size], rtol=0,
                    atol=1e-10 * np.abs(lines).max())


def test_table_transfer_matches_the_modal_one(feet_ring):
    # bring-your-own FRFs: H_s(theta_m, f) at 36 angles and a 2 Hz grid, interpolated
    omega, zeta, phi, nodes = feet_ring
    modal = _ring_transfer(omega, zeta, phi, nodes, [0, 9], n_grid=36)
    theta = 2 * np.pi * np.arange(36) / 36
    freq = np.arange(0.0, 12_000.0, 2.0)
    w = 2 * np.pi * freq
    hm = 1.0 / (omega[None] ** 2 - w[:, None] ** 2 + 2j * zeta * omega * w[:, None])  # (F, K)
    rho = kernel(theta, nodes) @ phi  # (36, K)
    acc = -(w**2)[None, None] * np.einsum("sk,mk,fk->smf", phi[[0, 9]], rho, hm)
    tab = transfer_from_table(theta, freq, acc, ["s0", "s9"])
    assert_allclose(tab.angular_order, modal.angular_order)
    probe = np.linspace(100.0, 11_000.0, 37)
    wk = np.broadcast_to(2 * np.pi * probe[:, None], (probe.size, tab.angular_order.size))
    a, b = tab.coefficients(wk), modal.coefficients(wk)
    # linear interpolation on a 2 Hz grid of resonances 2 % wide (>= 28 Hz): < 1 % of the peak
    assert_allclose(a, b, rtol=0, atol=0.01 * np.abs(b).max())
    # outside the table: nothing (not an extrapolated number)
    assert np.all(tab.coefficients(np.full((1, tab.angular_order.size), 2 * np.pi * 2e4)) == 0)
    with pytest.raises(GearwhineInputError, match="accelerance has shape"):
        transfer_from_table(theta, freq, acc[:, :5], ["s0", "s9"])


def test_angular_fourier_of_a_known_series():
    th = np.radians(np.arange(0, 360, 10.0)) + 0.3  # any start angle
    v = 2.0 + (1 - 2j) * np.exp(3j * th) + 0.5 * np.exp(-5j * th)
    k, c = angular_fourier(v, th)
    want = {0: 2.0, 3: 1 - 2j, -5: 0.5}
    for kk, cc in zip(k, c, strict=True):
        assert abs(cc - want.get(int(kk), 0.0)) < 1e-12  # exact for |k| < M/2: rounding
    with pytest.raises(GearwhineInputError):
        angular_fourier(v[:2], th[:2])


# ------------------------------------------------------------------ built-in, from the FE basis
@pytest.fixture(scope="module")
def seed():
    from gearwhine.simulate.gearset import load_gearset

    return load_gearset("neufond2019")


def _coarse(seed, support):
    from gearwhine.simulate.modal import build_modal_basis, housing_params_from_gearset

    hp = housing_params_from_gearset(seed, grid_angles_deg=(0.0, 120.0, 240.0))
    hp = dataclasses.replace(hp, element_size_m=0.03, corner_grading=False, support=support)
    return build_modal_basis(seed, housing=hp,
                             sensors=[("acc_axial", 45.0, 0.02, "axial")])


@pytest.fixture(scope="module")
def flange(seed):
    return _coarse(seed, "flange")


@pytest.fixture(scope="module")
def feet(seed):
    return _coarse(seed, "feet")


def _ring_rows(b, ring=0):
    pre = f"transfer{ring}@"
    rows = [i for i, s in enumerate(b.obs_names) if s.startswith(pre)]
    ang = np.radians([float(b.obs_names[i][len(pre):]) for i in rows])
    return rows, ang


def _carrier_frame_t(b, rows, j, w):
    """T_{phi, j}(w) of (T2) at the ring samples, from the basis directly."""
    om = b.omega_rad_s
    h = np.where(om > 0, 1 / (om**2 - w**2 + 2j * b.zeta * om * w + (om == 0)), 0.0)
    flex = om > 0
    u = b.obs_shapes[rows]
    res = b.obs_mesh_compliance_m_per_n[rows, j] - (u[:, flex] * b.r[j, flex] / om[flex] ** 2
                                                    ).sum(axis=1)
    return u @ (b.r[j] * h) + res


def test_flange_housing_sees_every_planet_alike_so_t3_holds(flange, feet):
    # (T3) rests on the axisymmetric housing: planet 1's ring mesh reaches the ring point at
    # phi exactly as planet 0's reaches phi - psi_1. Checked on the basis itself.
    for b, symmetric in ((flange, True), (feet, False)):
        rows, ang = _ring_rows(b)
        n = b.n_planets
        worst = 0.0
        for w in 2 * np.pi * np.array([800.0, 3000.0, 6500.0]):
            t0 = _carrier_frame_t(b, rows, n, w)
            t1 = _carrier_frame_t(b, rows, n + 1, w)
            shift = int(round(len(ang) / n))  # the ring's nodes are uniform, N-fold
            worst = max(worst, np.abs(np.roll(t0, shift) - t1).max() / np.abs(t0).max())
        if symmetric:
            assert worst < 1e-6  # exactly symmetric mesh: eigen-solver rounding (~1e-9)
        else:
            assert worst > 0.05  # the feet break it (the check can fail)


def test_builtin_transfer_selection_rule_and_window_agree_on_flange(seed, flange, feet, rng):
    from gearwhine.simulate.excitation import compute_excitation
    from gearwhine.simulate.runup import housing_modulation, housing_transfer, run_up

    exc = compute_excitation(seed, torque_nm=100.0, n_positions=64, n_slices=10)
    speeds = np.linspace(600.0, 3000.0, 7)
    ru = run_up(seed, exc, flange, speeds)
    sensors = [("s0", 0.0), ("s100", 100.0), ("acc_axial", 45.0, 0.02, "axial")]
    spec = housing_transfer(ru, exc, flange, seed.ring.teeth, seed.planet_angles_rad, sensors)
    win = housing_modulation(ru, seed.ring.teeth, seed.planet_angles_rad)
    for ms in (*spec.values(), win):
        c2 = np.abs(ms.coefficients) ** 2
        # the seed set's in-phase planets on the axisymmetric housing: both models keep only
        # carrier orders = 0 (mod 3) (rounding: < 1e-12 of the power)
        assert c2[:, ms.carrier_order % N != 0].sum() < 1e-12 * c2.sum()
    # the fixed-frame model puts the planets' 3-lobe ring deformation, turning with the
    # carrier, on the +-3 sidebands: they are not small against the mesh line (>= -20 dB)
    c = np.abs(spec["s0"].coefficients)
    zr = seed.ring.teeth
    assert np.all(np.maximum(c[:, zr - 3], c[:, zr + 3]) > 0.1 * c[:, zr])
    # any housing, feet included: the built-in transfer with identical synthetic inputs
    for b in (flange, feet):
        paths = transfer_from_modal_basis(b, sensors)
        f = {p.path: _identical(rng, zr, p=4)[None] for p in paths}
        out = fixed_frame_spectrum(paths, f, zr, seed.planet_angles_rad, [10.0])
        for ms in out.values():
            c2 = np.abs(ms.coefficients) ** 2
            assert c2[:, ms.carrier_order % N != 0].sum() < 1e-6 * c2.sum()


def test_transfer_needs_the_sensor_ring(flange):
    with pytest.raises(GearwhineInputError, match="no transfer ring"):
        transfer_from_modal_basis(flange, [("x", 10.0, 0.07, "tangential")])


def test_t3_frozen_reading_equals_the_carrier_frame_response(flange, rng):
    # (T3)'s mapping (sensor relative to each planet, sign and origin): evaluated at the
    # forces' own frequencies p*Omega (no carrier rotation) and summed over the angular
    # orders, the transfer must give exactly the carrier-frame response of the basis at the
    # sensor's point, sum_j T_{theta_s, j}(p Omega) F_j, for ANY per-planet excitation.
    b = flange
    rows, ang = _ring_rows(b)
    i_s = 5  # a ring node: the sensor sits exactly on a sample
    theta_s = float(np.degrees(ang[i_s]))
    paths = transfer_from_modal_basis(b, [("s", theta_s)])
    f = rng.normal(size=(2 * N, 4)) + 1j * rng.normal(size=(2 * N, 4))  # planets all differ
    omega_m = 2 * np.pi * 1500.0
    for p in range(1, 4):
        w = p * omega_m
        want = sum(_carrier_frame_t(b, [rows[i_s]], j, w)[0] * f[j, p] for j in range(2 * N))
        got = 0.0
        for tr in paths:
            fj = f[N:] if tr.path == "ring_mesh" else f[:N]
            h = tr.coefficients(np.full(tr.angular_order.size, w))[0]  # (n_k,) at p*Omega
            bsum = np.exp(1j * np.outer(PSI, tr.angular_order)).T @ fj[:, p]  # (n_k,)
            got += (h * bsum).sum()
        # acceleration = -w^2 displacement; the exactly symmetric mesh: rounding (1e-9)
        assert_allclose(got, -(w**2) * want, rtol=1e-6)


# ------------------------------------------------------------------ bring your own FRFs (HDF5)
def _table_arrays(feet_ring, quantity="acceleration"):
    omega, zeta, phi, nodes = feet_ring
    theta_deg = np.arange(0.0, 360.0, 10.0)
    freq = np.arange(0.0, 12_000.0, 5.0)
    w = 2 * np.pi * freq
    hm = 1.0 / (omega[None] ** 2 - w[:, None] ** 2 + 2j * zeta * omega * w[:, None])
    rho = kernel(np.radians(theta_deg), nodes) @ phi
    disp = np.einsum("sk,mk,fk->smf", phi[[0, 4]], rho, hm)  # m/N
    return theta_deg, freq, (disp if quantity == "displacement" else -(w**2) * disp)


def test_frf_table_round_trip_and_bad_files(feet_ring, tmp_path):
    import h5py

    from gearwhine.io.transfer_h5 import read_transfer_table, write_transfer_table

    th, f, acc = _table_arrays(feet_ring)
    p = write_transfer_table(tmp_path / "frf.h5", th, f, acc, ["acc_a", "acc_b"],
                             source="lumped ring test")
    got = read_transfer_table(p)
    want = transfer_from_table(np.radians(th), f, acc, ["acc_a", "acc_b"])
    assert got.sensor_names == ("acc_a", "acc_b") and "lumped ring test" in got.source
    assert_allclose(got.table, want.table, rtol=1e-12, atol=0)  # a file round trip: exact
    # a receptance export (m/N) reads as the same accelerance
    _, _, disp = _table_arrays(feet_ring, "displacement")
    p2 = write_transfer_table(tmp_path / "disp.h5", th, f, disp, ["acc_a", "acc_b"],
                              quantity="displacement")
    assert_allclose(read_transfer_table(p2).table, want.table, rtol=1e-9,
                    atol=1e-12 * np.abs(want.table).max())
    # bad files: one error naming the file and what is wrong
    with pytest.raises(GearwhineInputError, match="no such file"):
        read_transfer_table(tmp_path / "missing.h5")
    (tmp_path / "text.h5").write_text("not hdf5")
    with pytest.raises(GearwhineInputError, match="not an HDF5 file"):
        read_transfer_table(tmp_path / "text.h5")
    for edit, message in (
            (lambda fh: fh.attrs.__setitem__("format", "other"), "format"),
            (lambda fh: fh.__delitem__("frf_imag"), "missing dataset 'frf_imag'"),
            (lambda fh: (fh.__delitem__("freq_hz"),
                         fh.create_dataset("freq_hz", data=f[::-1])), "increasing"),
            (lambda fh: fh["frf_real"].__setitem__((0, 3, 7), np.nan),
             "not finite at sensor 'acc_a', theta 30 deg, 35 Hz"),
            (lambda fh: (fh.__delitem__("frf_real"),
                         fh.create_dataset("frf_real", data=acc.real[:, :5])), "shape")):
        bad = write_transfer_table(tmp_path / "bad.h5", th, f, acc, ["acc_a", "acc_b"])
        with h5py.File(bad, "r+") as fh:
            edit(fh)
        with pytest.raises(GearwhineInputError, match=message) as exc:
            read_transfer_table(bad)
        assert "bad.h5" in str(exc.value)


def test_cli_simulate_modulation_options(feet_ring, tmp_path, capsys):
    import json

    import h5py

    from gearwhine.cli import main
    from gearwhine.io.transfer_h5 import write_transfer_table

    th, f, acc = _table_arrays(feet_ring)
    frf = write_transfer_table(tmp_path / "frf.h5", th, f, acc, ["acc_a", "acc_b"])
    base = ["simulate", "neufond2019", "--model", "lumped", "--speeds-rpm", "1000,2000",
            "--torque-nm", "100", "--positions", "32"]
    runs = {"transfer": [], "window": ["--modulation", "window"],
            "byo": ["--transfer", str(frf), "--transfer-sensor", "acc_b"]}
    for name, extra in runs.items():
        out = tmp_path / f"{name}.h5"
        assert main([*base, "--out", str(out), *extra]) == 0
        err = capsys.readouterr().err
        with h5py.File(out, "r") as fh:
            meta = json.loads(fh.attrs["metadata_json"])
        assert meta["modulation"] == ("window" if name == "window" else "transfer")
        assert meta["modulation_description"] in err  # the run says which model it used
        if name == "byo":
            assert "FRF table" in meta["modulation_description"]
    # the bring-your-own housing moves (its FRFs are not the lumped rigid ring's): a real
    # waterfall, not rounding
    with h5py.File(tmp_path / "byo.h5", "r") as fh:
        assert np.nanmax(fh["waterfall"]["housing"][()]) > 1e-6
    for extra, message in ((["--modulation", "window", "--transfer", str(frf)], "need"),
                           (["--transfer", str(tmp_path / "none.h5")], "no such file"),
                           (["--transfer", str(frf), "--transfer-sensor", "zz"], "zz"),
                           (["--window-width", "4"], "window-width"),
                           (["--sensor-direction", "up"], "direction")):
        assert main([*base, "--out", str(tmp_path / "x.h5"), *extra]) == 2
        assert message in capsys.readouterr().err


def test_chain_on_a_footed_housing_keeps_identical_planets_identical(seed, feet):
    # the whole chain with the foot-mounted FE housing: the DTE on the angle-averaged basis
    # (identical planets stay identical although the feet are under planet 2), then the
    # fixed-frame transfer: only multiples of N at the sensor
    from gearwhine.simulate.excitation import compute_excitation
    from gearwhine.simulate.runup import housing_transfer, run_up, simulate_whine

    exc = compute_excitation(seed, torque_nm=100.0, n_positions=64, n_slices=10)
    speeds = np.linspace(600.0, 3000.0, 5)
    # the built-in transfer of a footed basis says that its feet turn with the carrier
    with pytest.warns(UserWarning, match="feet turn with the carrier"):
        w = simulate_whine(seed, exc, feet, speeds, critical_hz=700.0)
    assert w.dte_basis == "angle-averaged" and w.modulation == "transfer"
    c2 = np.abs(w.spectrum.coefficients) ** 2
    off = c2[:, w.spectrum.carrier_order % N != 0].sum() / c2.sum()
    assert off < 1e-6  # the bound; measured ~1e-20 (rounding)
    e = w.runup.dte_harmonics[:, :, 1:]
    # the three planets' DTE harmonics have equal magnitudes (rounding, 1e-6)
    assert_allclose(np.abs(e[:, :N]), np.abs(e[:, :1]).repeat(N, 1), rtol=1e-6, atol=1e-18)
    # the frozen feet basis (the test can fail): the planets differ and off-grid lines appear
    ru = run_up(seed, exc, feet, speeds, dte_basis="model")
    ms = housing_transfer(ru, exc, feet, seed.ring.teeth, seed.planet_angles_rad,
                          [("housing", 0.0)])["housing"]
    c2 = np.abs(ms.coefficients) ** 2
    assert c2[:, ms.carrier_order % N != 0].sum() > 1e-4 * c2.sum()


# ------------------------------------------------------------------ the FE housing alone
@pytest.fixture(scope="module")
def feet_housing_frf(seed):
    from gearwhine.simulate.modal import housing_params_from_gearset
    from gearwhine.simulate.transfer import housing_frf_transfer

    hp = dataclasses.replace(housing_params_from_gearset(seed), support="feet",
                             element_size_m=0.03, corner_grading=False)
    sensors = [("s0", 0.0), ("s120", 120.0)]
    return hp, housing_frf_transfer(seed, sensors, housing=hp, n_angles=36)


def test_housing_alone_frf_equals_a_direct_frequency_solve(seed, feet_housing_frf):
    import math

    import scipy.sparse.linalg as sla

    from gearwhine.simulate.housing import build_housing_model
    from gearwhine.simulate.lumped import lumped_params_from_gearset

    hp, tr = feet_housing_frf
    hm = build_housing_model(hp)
    p = lumped_params_from_gearset(seed)
    a_r = p.pressure_angle_ring_rad
    r_op = p.radii_m["ring_base"] / math.cos(a_r)
    th = 2 * np.pi * 7 / 36  # a grid angle: the angular series reproduces it exactly
    op, c = hm.ring_patch_operator(th)
    psi_r = th + a_r
    lever = (r_op * np.array([math.cos(th), math.sin(th)]) - c[:2]) @ np.array(
        [math.cos(psi_r), math.sin(psi_r)])
    rho = np.asarray((-math.sin(psi_r) * op[0] + math.cos(psi_r) * op[1] + lever * op[2]
                      ).toarray()).ravel()
    o = hm.observation_operator(0.0, hp.ring_z_m, "radial")[0]
    undamped = dataclasses.replace(tr, zeta=np.zeros_like(tr.zeta))
    for f_hz in (500.0, 3000.0):
        w = 2 * np.pi * f_hz
        x = sla.spsolve((hm.stiffness - w**2 * hm.mass).tocsc(), -rho)  # compressive force
        direct = -(w**2) * (o @ x)[0]
        got = undamped.evaluate([th], w)[0, 0]
        # modal superposition + static residual: exact as w -> 0, the modes above 10 kHz
        # answer (w / w_above)^2 more than statically (0.1 % at 500 Hz, 0.3 % at 3 kHz
        # measured): 1 %
        assert abs(got - direct) < 0.01 * abs(direct), f_hz


def test_housing_alone_frf_keeps_the_feet_in_the_fixed_frame(seed, feet_housing_frf, rng):
    _, tr = feet_housing_frf
    # physical feet: turning force and sensor together by 120 deg changes the transfer (the
    # feet stay where they are); an axisymmetric housing would give the same value
    w = 2 * np.pi * 3000.0
    th = np.radians(np.arange(0.0, 360.0, 10.0))
    h0 = tr.evaluate(th, w)[0]  # sensor at 0 deg
    h1 = tr.evaluate(th + 2 * np.pi / 3, w)[1]  # sensor at 120 deg, force turned alike
    assert np.abs(h1 - h0).max() > 0.05 * np.abs(h0).max()
    # and identical planets still give only multiples of N, for this physical transfer too
    f = _identical(rng, seed.ring.teeth, p=4)
    ms = fixed_frame_spectrum([tr], {"ring_mesh_force": f[None]}, seed.ring.teeth,
                              seed.planet_angles_rad, [10.0])
    for m in ms.values():
        c2 = np.abs(m.coefficients) ** 2
        assert c2[:, m.carrier_order % N != 0].sum() < 1e-6 * c2.sum()


def test_cli_housing_frf_on_a_footed_housing(tmp_path, capsys):
    import json
    from pathlib import Path

    import h5py

    from gearwhine.cli import main

    text = (Path(__file__).resolve().parents[2] / "gearwhine/simulate/data/neufond2019.toml"
            ).read_text()
    text = text.replace('support = "flange"', 'support = "feet"').replace(
        "[housing]\n", "[housing]\nelement_size_mm = 30.0\ncorner_grading = false\n", 1)
    f = tmp_path / "feet.toml"
    f.write_text(text)
    out = tmp_path / "sim.h5"
    assert main(["simulate", str(f), "--model", "lumped", "--speeds-rpm", "1000,2000",
                 "--torque-nm", "100", "--positions", "32", "--out", str(out),
                 "--housing-frf"]) == 0
    err = capsys.readouterr().err
    with h5py.File(out, "r") as fh:
        meta = json.loads(fh.attrs["metadata_json"])
        wf = fh["waterfall"]["housing"][()]
    assert "FE housing alone (feet" in meta["modulation_description"]
    assert meta["modulation_description"] in err
    assert np.nanmax(wf) > 1e-6  # the housing alone moves under the mesh forces
    assert main(["simulate", str(f), "--model", "lumped", "--speeds-rpm", "1000",
                 "--torque-nm", "100", "--out", str(out), "--housing-frf",
                 "--modulation", "window"]) == 2
    assert "need --modulation transfer" in capsys.readouterr().err
