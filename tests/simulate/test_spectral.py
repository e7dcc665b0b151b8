"""Iterative spectral method (eq. 26–29): analytic truths, solver agreement, stability."""

from __future__ import annotations

import numpy as np
import pytest
from numpy.testing import assert_allclose
from scipy.integrate import solve_ivp
from scipy.optimize import brentq

from gearwhine.errors import GearwhineInputError
from gearwhine.simulate import spectral as sp

NS = 64
PH = np.arange(NS) / NS
W0 = 2 * np.pi * 100.0  # natural frequency of the single-DOF oscillator (rad/s)


def mathieu(eps: float, zeta: float = 0.02):
    """q'' + 2 z w0 q' + w0^2 (1 + eps cos(Omega t)) q = k(t) delta(t), r = 1 (unit mass)."""
    k = (W0**2 * (1 + eps * np.cos(2 * np.pi * PH)))[None]
    d = (1e-5 * (1 + 0.5 * np.sin(2 * np.pi * PH) + 0.2 * np.cos(4 * np.pi * PH)))[None]
    return [W0], [zeta], [[1.0]], k, d


def test_harmonic_spectrum_of_a_sine_gives_its_amplitude() -> None:
    x = 1.0 + 3.0 * np.cos(2 * np.pi * 5 * PH + 0.3)
    c = sp.harmonic_spectrum(x[None])
    # two-sided coefficient of a cosine of amplitude 3 is 3/2 e^{i 0.3}; exact up to rounding
    assert_allclose(c[0, 5], 1.5 * np.exp(0.3j), rtol=1e-12)
    assert_allclose(c[0, 0], 1.0, rtol=1e-12)
    assert_allclose(sp.evaluate_harmonics(c, PH)[0], x, rtol=0, atol=1e-12)


def test_without_modulation_the_response_is_the_frf_times_the_force() -> None:
    w, z, r, k, d = mathieu(0.0)
    f = 73.0
    res = sp.solve_parametric(w, z, r, k, d, f, tol=1e-12)
    p = np.arange(res.harmonic.size)
    h = 1.0 / (W0**2 - (2 * np.pi * f * p) ** 2 + 2j * z[0] * W0 * 2 * np.pi * f * p)
    force = W0**2 * sp.harmonic_spectrum(d)[0]
    # linear time-invariant: E(p) = H(p Omega) F(p) exactly; rounding only
    assert_allclose(res.dte_harmonics[0], h * force, rtol=1e-10, atol=1e-22)
    assert res.converged and res.stable


@pytest.mark.parametrize("f", [30.0, 60.0, 150.0])
def test_ism_gmres_and_direct_harmonic_balance_agree(f: float) -> None:
    w, z, r, k, d = mathieu(0.3)
    out = {m: sp.solve_parametric(w, z, r, k, d, f, method=m, tol=1e-10, n_harmonics=24)
           for m in ("ism", "gmres", "direct")}
    ref = out["direct"].dte
    scale = np.abs(ref - ref.mean()).max()
    for m in ("ism", "gmres"):
        assert out[m].converged
        # both iterate to tol=1e-10 on the same Galerkin system: 1e-6 is the bar
        assert np.abs(out[m].dte - ref).max() / scale < 1e-6
        assert out[m].residuals[-1] < 1e-10


@pytest.mark.parametrize("f", [30.0, 150.0])
def test_ism_matches_time_integration_to_1e6(f: float) -> None:
    from gearwhine.simulate.timeint import steady_state_response

    w, z, r, k, d = mathieu(0.3, zeta=0.05)
    res = sp.solve_parametric(w, z, r, k, d, f, tol=1e-12)
    ref = steady_state_response(w, z, r, k, d, f, method="ivp", tol=1e-9, rtol=1e-11)
    assert ref.converged.all()
    scale = np.abs(res.dte - res.dte.mean()).max()
    # DOP853 at rtol 1e-11 and a transient below 1e-9: the spectral truncation (32 harmonics of
    # a 3-harmonic stiffness) is far below 1e-6, the bar
    assert np.abs(res.dte - ref.dte[0]).max() / scale < 1e-6


def _exact_max_multiplier(f: float, eps: float, zeta: float) -> float:
    big = 2 * np.pi * f

    def rhs(t, y):
        return [y[1], -2 * zeta * W0 * y[1] - W0**2 * (1 + eps * np.cos(big * t)) * y[0]]

    cols = [solve_ivp(rhs, (0, 1 / f), y0, method="DOP853", rtol=1e-12, atol=1e-14).y[:, -1]
            for y0 in ([1.0, 0.0], [0.0, 1.0])]
    return float(np.max(np.abs(np.linalg.eigvals(np.column_stack(cols)))))


def test_principal_tongue_is_unstable_and_its_boundary_matches_mathieu() -> None:
    eps, zeta = 0.3, 0.02
    w, z, r, k, d = mathieu(eps, zeta)
    f0 = W0 / (2 * np.pi)
    inside = sp.solve_parametric(w, z, r, k, d, 2 * f0, method="ism")
    # the fixed point converges (integer harmonics only) but the response is unstable
    assert inside.converged and inside.stable is False
    assert sp.solve_parametric(w, z, r, k, d, 1.6 * f0).stable is True

    def bisect(a, b):
        sa = sp.hill_stability(w, z, r, k, [a])[0]
        for _ in range(45):
            c = 0.5 * (a + b)
            if sp.hill_stability(w, z, r, k, [c])[0] == sa:
                a = c
            else:
                b = c
        return 0.5 * (a + b)

    lo, hi = bisect(1.5 * f0, 2 * f0), bisect(2.5 * f0, 2 * f0)
    lo_x = brentq(lambda f: _exact_max_multiplier(f, eps, zeta) - 1, 1.5 * f0, 2 * f0)
    hi_x = brentq(lambda f: _exact_max_multiplier(f, eps, zeta) - 1, 2 * f0, 2.5 * f0)
    # Hill determinant (8 harmonics, stiffness with one harmonic) vs exact Floquet multiplier
    # crossing -1: both converge exponentially; 1e-8 covers the bisection/brentq tolerances
    assert_allclose([lo, hi], [lo_x, hi_x], rtol=1e-8)
    # first-order harmonic balance of the damped Mathieu equation with x = a cos(Omega t/2) +
    # b sin(Omega t/2): (1 - nu^2)^2 + (2 zeta nu)^2 = (eps/2)^2, nu = Omega / (2 w0)
    # (Nayfeh & Mook 1979, Nonlinear Oscillations, sec. 5.4); its error is O(eps^2) = 0.09 in
    # the tongue half-width, i.e. ~0.5 % of the frequency here
    u = np.sort(np.roots([1.0, 4 * zeta**2 - 2.0, 1 - eps**2 / 4]).real)
    first = 2 * f0 * np.sqrt(u)
    assert_allclose([lo, hi], first, rtol=5e-3)
    # below the damping threshold eps < 4 zeta there is no tongue at all
    w2, z2, r2, k2, _ = mathieu(0.07, zeta)
    assert sp.hill_stability(w2, z2, r2, k2, np.linspace(1.8, 2.2, 41) * f0).all()


def test_hill_and_floquet_agree_on_a_frequency_scan() -> None:
    w, z, r, k, _ = mathieu(0.4, 0.02)
    f0 = W0 / (2 * np.pi)
    fs = np.linspace(0.6, 2.4, 19) * f0
    hill = sp.hill_stability(w, z, r, k, fs)
    flo = np.array([np.abs(sp.floquet_multipliers(w, z, r, k, f)).max() < 1 for f in fs])
    assert (hill == flo).all()
    assert (~hill).any() and hill.any()


def test_gmres_converges_where_the_fixed_point_diverges() -> None:
    # strong modulation, light damping, mesh frequency at half the natural frequency (the
    # 4th-order tongue is far narrower than the damping allows: stable) where harmonic 2 is
    # resonant and the ISM's spectral radius exceeds 1
    w, z, r, k, d = mathieu(0.45, 0.01)
    f = 0.5 * W0 / (2 * np.pi)
    ism = sp.solve_parametric(w, z, r, k, d, f, method="ism", max_iter=300)
    kry = sp.solve_parametric(w, z, r, k, d, f, method="gmres", tol=1e-9)
    ref = sp.solve_parametric(w, z, r, k, d, f, method="direct")
    assert kry.stable and not ism.converged
    assert np.isnan(ism.dte).all()  # never returned as if it were good
    assert kry.converged
    scale = np.abs(ref.dte - ref.dte.mean()).max()
    assert np.abs(kry.dte - ref.dte).max() / scale < 1e-7  # tol 1e-9 on a well-posed system


def test_multi_dof_gmres_matches_direct(rng) -> None:
    nk, m, ns = 12, 4, 48
    omega = 2 * np.pi * np.sort(rng.uniform(200, 3000, nk))
    zeta = rng.uniform(0.01, 0.05, nk)
    r = rng.normal(size=(m, nk)) * 1e-3
    ph = np.arange(ns) / ns
    kbar = 5e8
    k = kbar * (1 + 0.2 * np.sign(np.sin(2 * np.pi * (ph[None] + rng.uniform(size=(m, 1))))))
    d = 1e-5 * (1 + 0.1 * np.cos(2 * np.pi * (ph[None] + rng.uniform(size=(m, 1)))))
    # the mean-stiffness contribution must keep the modal system positive: scale r modestly
    fs = [150.0, 400.0]
    sw = sp.solve_parametric_sweep(omega, zeta, r, k, d, fs, tol=1e-10)
    for i, f in enumerate(fs):
        ref = sp.solve_parametric(omega, zeta, r, k, d, f, method="direct")
        assert sw.converged[i]
        scale = np.abs(ref.dte - ref.dte.mean(axis=1, keepdims=True)).max()
        assert np.abs(sw.dte[i] - ref.dte).max() / scale < 1e-7  # tol 1e-10
    # modal harmonics reproduce the DTE: e = r q
    assert_allclose(np.einsum("jk,skp->sjp", r, sw.modal_harmonics), sw.dte_harmonics,
                    rtol=1e-9, atol=1e-9 * np.abs(sw.dte_harmonics).max())


def test_result_is_frozen_and_read_only() -> None:
    w, z, r, k, d = mathieu(0.2)
    res = sp.solve_parametric(w, z, r, k, d, 50.0)
    with pytest.raises(ValueError):
        res.dte[0, 0] = 1.0
    with pytest.raises(AttributeError):
        res.converged = False  # type: ignore[misc]


@pytest.mark.parametrize(
    ("kwargs", "match"),
    [
        ({"zeta": [0.01, 0.02]}, "zeta"),
        ({"r": [[1.0, 2.0]]}, "r has shape"),
        ({"ste": np.zeros((1, 10))}, "ste has shape"),
        ({"k_mesh": np.full((1, NS), np.nan)}, "non-finite"),
        ({"method": "newton"}, "method"),
        ({"n_harmonics": 1000}, "n_harmonics"),
    ],
)
def test_bad_input_names_the_value(kwargs, match) -> None:
    w, z, r, k, d = mathieu(0.2)
    args = {"omega_rad_s": w, "zeta": z, "r": r, "k_mesh": k, "ste": d, "mesh_frequency_hz": 50.0}
    args.update(kwargs)
    with pytest.raises(GearwhineInputError, match=match):
        sp.solve_parametric(**args)


def test_residual_compliance_restores_the_truncated_modes(rng) -> None:
    # a 3-mode system; the basis keeps the 2 lowest modes, the third (12 kHz) is replaced by its
    # static compliance r r^T / w^2 (the residual flexibility, "static correction")
    omega = 2 * np.pi * np.array([300.0, 1100.0, 12_000.0])
    zeta = np.full(3, 0.03)
    r = rng.normal(size=(2, 3)) * np.array([1e-3, 1e-3, 8e-3])
    ph = np.arange(48) / 48
    k = 1e8 * (1 + 0.1 * np.cos(2 * np.pi * (ph[None] + np.array([[0.0], [0.4]]))))
    d = 1e-6 * (1 + 0.2 * np.sin(2 * np.pi * (ph[None] + np.array([[0.1], [0.3]]))))
    f = 60.0  # harmonics up to 24 * 60 = 1.4 kHz, far below the dropped mode
    full = sp.solve_parametric(omega, zeta, r, k, d, f, tol=1e-10)
    cut = sp.solve_parametric(omega[:2], zeta[:2], r[:, :2], k, d, f, tol=1e-10)
    res = np.outer(r[:, 2], r[:, 2]) / omega[2] ** 2
    fix = sp.solve_parametric(omega[:2], zeta[:2], r[:, :2], k, d, f, tol=1e-10,
                              residual_compliance=res)
    scale = np.abs(full.dte).max()
    err_cut = np.abs(cut.dte - full.dte).max() / scale
    err_fix = np.abs(fix.dte - full.dte).max() / scale
    # the dropped mode responds quasi-statically: its dynamic amplification at the highest
    # harmonic is 1/(1 - (1.44/12)^2) - 1 = 1.5 %, so the corrected basis is exact to ~1e-2
    # of that mode's share while the plain truncation misses the share itself
    assert err_fix < 0.02 * err_cut
    assert err_cut > 1e-2
    with pytest.raises(GearwhineInputError, match="residual_compliance"):
        sp.solve_parametric(omega[:2], zeta[:2], r[:, :2], k, d, f,
                            residual_compliance=np.eye(3))


def test_rigid_body_modes_do_not_make_floquet_neutral() -> None:
    # a free rigid-body mode (omega = 0, no mesh deflection) next to the Mathieu oscillator
    w, z, r, k, _ = mathieu(0.3, 0.02)
    f0 = W0 / (2 * np.pi)
    mu = sp.floquet_multipliers([0.0, W0], [0.0, 0.02], [[0.0, 1.0]], k, 1.6 * f0)
    assert mu.size == 2 and np.abs(mu).max() < 1  # stable; the neutral rigid mode left out
    res = sp.solve_parametric([0.0, W0], [0.0, 0.02], [[0.0, 1.0]], k, mathieu(0.3)[4],
                              1.6 * f0, stability="floquet")
    assert res.stable is True
