"""Multi-DOF validation: the spectral solver against time integration on the seed gear set."""

from __future__ import annotations

import numpy as np
import pytest

pytestmark = pytest.mark.validation


def test_ism_matches_newmark_on_the_seed_model() -> None:
    from gearwhine.simulate.excitation import compute_excitation
    from gearwhine.simulate.gearset import bundled_gearset_path, load_gearset
    from gearwhine.simulate.modal import build_modal_basis
    from gearwhine.simulate.runup import mesh_frequency_hz, run_up
    from gearwhine.simulate.timeint import steady_state_response

    gs = load_gearset(bundled_gearset_path("neufond2019"))
    exc = compute_excitation(gs, torque_nm=100.0, n_positions=128)
    # the lumped model (every mode below 10 kHz: 14) keeps this test fast; bench/runup.py runs
    # the same comparison on the full FE model
    modal = build_modal_basis(gs, mean_stiffness_n_per_m=exc.mean_stiffness_n_per_m,
                              model="lumped")
    speeds = np.array([900.0, 2400.0])
    # the same modal equations on both sides: the time integrator has no residual (static)
    # compliance of the modes above the basis, so the spectral run leaves it out too
    ru = run_up(gs, exc, modal, speeds, residual_compliance=None)
    assert ru.good.all()
    fm = mesh_frequency_hz(speeds, gs.sun.teeth, gs.ring.teeth)
    ti = steady_state_response(modal.omega_rad_s, modal.zeta, modal.r, exc.k_mesh_n_per_m,
                               exc.ste_m, fm, oversample=8, tol=1e-3)
    assert ti.converged.all()
    rms_sp = ru.dte.std(axis=-1)
    err = np.abs(ti.dte_rms - rms_sp) / rms_sp
    # issue 5: DTE rms within 1 %. Newmark with 1024 steps per mesh period has a period error
    # (w h)^2 / 12 < 2e-4 up to 8.4 kHz and the transient is below 1e-3 when it stops
    assert err.max() < 0.01, err
    # and the waveforms themselves agree to a few per cent of their fluctuation
    fluct = np.ptp(ru.dte, axis=-1)
    assert (np.abs(ti.dte - ru.dte).max(axis=-1) / fluct).max() < 0.03
