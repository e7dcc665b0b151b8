"""Reference time integration (Newmark, DOP853) of the parametric modal equations."""

from __future__ import annotations

import numpy as np
import pytest
from numpy.testing import assert_allclose

from gearwhine.errors import GearwhineInputError
from gearwhine.simulate import spectral as sp
from gearwhine.simulate.timeint import MeshTables, integrate_newmark, steady_state_response

NS = 32
PH = np.arange(NS) / NS
W0 = 2 * np.pi * 100.0


def system(eps: float, zeta: float = 0.05):
    k = (W0**2 * (1 + eps * np.cos(2 * np.pi * PH)))[None]
    d = (1e-5 * (1 + 0.5 * np.sin(2 * np.pi * PH)))[None]
    return [W0], [zeta], [[1.0]], k, d


def _lti_steady(f, zeta):
    p = np.arange(NS // 2 + 1)
    w = 2 * np.pi * f * p
    h = 1.0 / (W0**2 - w**2 + 2j * zeta * W0 * w)
    force = W0**2 * sp.harmonic_spectrum(system(0.0, zeta)[4])[0]
    return sp.evaluate_harmonics(h * force, PH)


def test_newmark_is_second_order_on_the_lti_oscillator() -> None:
    f = 37.0
    ref = _lti_steady(f, 0.05)
    errs = []
    for ovs in (2, 4, 8):
        res = steady_state_response(*system(0.0), [f], oversample=ovs, tol=1e-9)
        assert res.converged.all()
        errs.append(np.abs(res.dte[0, 0] - ref).max() / np.abs(ref - ref.mean()).max())
    rates = np.log2(np.array(errs[:-1]) / np.array(errs[1:]))
    # trapezoidal rule: global error O(h^2), so halving h divides the error by 4 (rate 2);
    # +-0.2 allows the pre-asymptotic range at 2 steps per sample
    assert_allclose(rates, 2.0, atol=0.2)


def test_newmark_steady_state_matches_the_spectral_solution() -> None:
    args = system(0.3)
    ism = sp.solve_parametric(*args, 45.0, tol=1e-12)
    res = steady_state_response(*args, [45.0, 140.0], oversample=8, tol=1e-7)
    ism2 = sp.solve_parametric(*args, 140.0, tol=1e-12)
    for i, ref in enumerate((ism, ism2)):
        scale = np.abs(ref.dte - ref.dte.mean()).max()
        # 256 steps per mesh period: the trapezoidal phase error (w h)^2/12 is ~1e-4 at the
        # highest relevant harmonic; 1e-3 bounds it with margin
        assert np.abs(res.dte[i] - ref.dte).max() / scale < 1e-3


def test_tables_interpolate_through_their_samples() -> None:
    _, _, _, k, d = system(0.3)
    for interp in ("trig", "linear"):
        t = MeshTables(k_mesh=k, ste=d, interpolation=interp)
        g, f = t.at(PH + 3.0)  # periodic: three periods later
        assert_allclose(g, k - k.mean(), rtol=0, atol=1e-9 * k.max())
        assert_allclose(f, k * d, rtol=1e-10)


def test_slow_speed_ramp_follows_the_quasi_stationary_response() -> None:
    w, z, r, k, d = system(0.2, zeta=0.05)
    tables = MeshTables(k_mesh=k, ste=d)
    f0, f1, dur = 20.0, 30.0, 4.0  # slow: 100 mesh periods, far from resonances (50, 100 Hz)

    def phase(t):
        return f0 * t + 0.5 * (f1 - f0) / dur * t**2

    dt = 1.0 / (f1 * 64)
    n = int(dur / dt)
    res = integrate_newmark(w, z, r, tables, dt=dt, n_steps=n, mesh_phase=phase,
                            record_from=n - int(1 / (f1 * dt)))
    amp_sim = np.ptp(res.dte[0, 0])
    ref = sp.solve_parametric(w, z, r, k, d, f1)
    amp_ref = np.ptp(ref.dte[0])
    # the ramp changes f by 0.25 % over the last period and the transient of a 100 Hz mode with
    # zeta 0.05 decays in ~30 ms: a quasi-stationary response to within 1 %
    assert_allclose(amp_sim, amp_ref, rtol=1e-2)


def test_constant_phase_callable_equals_constant_frequency() -> None:
    w, z, r, k, d = system(0.2)
    tables = MeshTables(k_mesh=k, ste=d)
    a = integrate_newmark(w, z, r, tables, dt=1e-4, n_steps=500, mesh_phase=[40.0])
    b = integrate_newmark(w, z, r, tables, dt=1e-4, n_steps=500, mesh_phase=lambda t: 40.0 * t)
    assert_allclose(a.dte, b.dte, rtol=1e-12, atol=0)  # same arithmetic, two spellings


def test_bad_inputs() -> None:
    w, z, r, k, d = system(0.2)
    with pytest.raises(GearwhineInputError, match="mesh_frequency_hz"):
        steady_state_response(w, z, r, k, d, [0.0])
    with pytest.raises(GearwhineInputError, match="dt"):
        integrate_newmark(w, z, r, MeshTables(k_mesh=k, ste=d), dt=-1.0, n_steps=3,
                          mesh_phase=[10.0])
    with pytest.raises(GearwhineInputError, match="interpolation"):
        MeshTables(k_mesh=k, ste=d, interpolation="cubic")


def test_default_step_resolves_a_lightly_damped_resonance() -> None:
    from gearwhine.simulate.timeint import newmark_oversample

    # a 1 kHz mode, zeta = 1 %, hit at resonance by the 7th harmonic of a square-wave STE
    ns = 32
    ph = np.arange(ns) / ns
    w0, zeta, fm = 2 * np.pi * 1000.0, 0.01, 1000.0 / 7
    k = (w0**2 * (1 + 0.1 * np.cos(2 * np.pi * ph)))[None]
    d = (1e-6 * (1 + 0.5 * np.sign(np.sin(2 * np.pi * ph))))[None]
    args = ([w0], [zeta], [[1.0]], k, d)
    ref = sp.solve_parametric(*args, fm, method="direct")
    scale = np.ptp(ref.dte[0])

    def err(oversample):
        res = steady_state_response(*args, [fm], oversample=oversample, tol=1e-6)
        assert res.converged.all()
        return np.abs(res.dte[0, 0] - ref.dte[0]).max() / scale

    # (w h)^2 / 12 <= zeta / 30 at the mode: 22 steps per sample
    assert newmark_oversample([w0], [zeta], ns, [fm]) == 22
    # the default detunes the resonance by ~zeta/30: ~3 % of the resonant harmonic, 1.4 % of
    # the waveform measured; the old fixed oversample 4 (detuning 0.7 zeta) was off by 30 %
    assert err(None) < 0.03
    assert err(4) > 0.2
    # modes above the STE's last harmonic respond quasi-statically: they do not set the step
    # (the step is set at the STE's highest harmonic, ns / 2 mesh orders: pi / sqrt(0.4 zeta))
    stiff = newmark_oversample([w0, 1e3 * w0], [zeta, zeta], ns, [fm])
    assert stiff == newmark_oversample([2 * np.pi * fm * ns / 2], [zeta], ns, [fm])
    assert stiff == int(np.ceil(np.pi / np.sqrt(0.4 * zeta)))
