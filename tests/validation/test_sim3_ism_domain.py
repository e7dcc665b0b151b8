"""How much the Krylov solve widens the domain where the spectral method converges."""

from __future__ import annotations

import numpy as np
import pytest

from gearwhine.simulate import spectral as sp

pytestmark = pytest.mark.validation


@pytest.mark.parametrize(("eps", "zeta"), [(0.45, 0.01), (0.5, 0.03), (0.3, 0.01)])
def test_gmres_converges_at_every_stable_point(eps: float, zeta: float) -> None:
    ns = 64
    ph = np.arange(ns) / ns
    w0 = 2 * np.pi * 100.0
    k = (w0**2 * (1 + eps * np.cos(2 * np.pi * ph)))[None]
    d = (1e-5 * (1 + 0.5 * np.sin(2 * np.pi * ph)))[None]
    fs = np.linspace(10.0, 260.0, 501)  # 0.1 .. 2.6 times the natural frequency
    ism = sp.solve_parametric_sweep([w0], [zeta], [[1.0]], k, d, fs, method="ism",
                                    max_iter=300)
    kry = sp.solve_parametric_sweep([w0], [zeta], [[1.0]], k, d, fs, method="gmres")
    stable = kry.stable
    n_st = int(stable.sum())
    n_ism = int((ism.converged & stable).sum())
    n_kry = int((kry.converged & stable).sum())
    print(f"eps={eps} zeta={zeta}: stable {n_st}/{fs.size}; converged where stable: ISM "
          f"{n_ism}, GMRES {n_kry}")
    assert n_kry == n_st  # the Krylov solve converges wherever the response is stable
    assert n_ism < n_st  # the fixed point does not (resonant harmonics, eq. 29 divergence)
    # and where both converge they agree (tol 1e-6 each)
    both = ism.converged & kry.converged
    scale = np.ptp(kry.dte[both], axis=-1).max()
    assert np.abs(ism.dte[both] - kry.dte[both]).max() / scale < 1e-4
