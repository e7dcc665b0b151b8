"""Validation: a planetary bench run-up built planet by planet, analysed end to end.

Each of the N = 3 planets of the seed set (Zs = 27, Zr = 108) contributes its ring-mesh
excitation (two mesh harmonics) seen through a window that follows the planet around the
housing, ``x = Σ_p w(θ_c + ψ_p) g(Z_r (θ_c + ψ_p))``; the sun tacho has timing jitter and a
lost pulse; noise sits 40 dB below the weakest line checked. Truth: the carrier-order line
amplitudes are ``N · 2 |F_q|`` for ``q ≡ 0 (mod N)`` and 0 otherwise, with ``F_q`` the Fourier
coefficients of one planet's ``w(θ) g(Z_r θ)`` (computed here by an FFT over one revolution).
The pipeline (tacho → rpm → carrier-order map → sideband family) must recover every surviving
line within 0.2 dB and put every cancelling line far below; then a "simulation" with the
housing mode 5 % higher must be scored with a 5 % crossing-frequency error.
"""

from __future__ import annotations

import numpy as np
import pytest
from numpy.testing import assert_allclose

import gearwhine.correlate as gc

pytestmark = pytest.mark.validation

FS = 12800.0
KIN = gc.PlanetaryKinematics(z_sun=27, z_ring=108, n_planets=3)
HARM = {1: (1.0, 0.3), 2: (0.4, 1.1)}  # mesh harmonic: (amplitude, phase)


def _window(theta):
    return np.exp(1.5 * np.cos(theta)) / np.exp(1.5)


def _one_planet(theta):
    g = sum(a * np.cos(h * KIN.z_ring * theta + ph) for h, (a, ph) in HARM.items())
    return _window(theta) * g


def _truth_rms(q: int) -> float:
    m = 1 << 16
    th = 2 * np.pi * np.arange(m) / m
    F = np.fft.rfft(_one_planet(th)) / m
    return float(np.sqrt(2) * KIN.n_planets * np.abs(F[q])) if q % KIN.n_planets == 0 else 0.0


def _bench(duration=12.0, seed=7, mode_hz=None):
    rng = np.random.default_rng(seed)
    t = np.arange(int(duration * FS)) / FS
    rpm_sun = 900.0 + 1800.0 * t / duration
    revs_sun = gc.revolutions_from_rpm(rpm_sun, FS)
    theta_c = 2 * np.pi * revs_sun * KIN.carrier_ratio
    psi = np.radians(KIN.planet_angles_deg)
    x = sum(_one_planet(theta_c + p) for p in psi)
    if mode_hz is not None:  # a housing mode: gain on everything via the mesh frequency
        f_mesh = KIN.convert_rpm(rpm_sun, "sun", "mesh") / 60.0
        x = x * (1.0 / np.abs(1 - (f_mesh / mode_hz) ** 2 + 0.1j * f_mesh / mode_hz))
    x = x + 1e-4 * rng.standard_normal(t.size)
    # sun tacho, 1 ppr, 1 us rms jitter, one pulse lost at 6 s
    k = np.floor(revs_sun).astype(int)
    jit = rng.normal(0, 1e-6, k.max() + 2)[k] * rpm_sun / 60.0
    tacho = np.tanh(40 * np.sin(2 * np.pi * (revs_sun + jit) + 0.3))
    i0 = int(6.0 * FS)  # ~1950 rpm: 31 ms per pulse; blank 40 ms, ending while low
    low = np.flatnonzero((np.sin(2 * np.pi * revs_sun + 0.3) < -0.9) & (t > t[i0] + 0.04))
    tacho[i0:low[0]] = -1.0
    return t, rpm_sun, x, tacho


def test_bench_runup_sideband_family_end_to_end():
    t, rpm_true, x, tacho = _bench()
    prof = gc.rpm_from_tacho(tacho, FS, pulses_per_rev=1)
    assert prof.pulses.n_inserted == 1
    assert np.max(np.abs(prof.rpm / rpm_true - 1)) < 5e-4  # 0.05 %
    # The tacho's timing jitter is phase noise of the reference, multiplied by the order:
    # at carrier order 216 (mesh harmonic 2) a 1-rev speed average leaves sidebands of the
    # strong mesh line that move the 26-dB-weaker +-3 lines by up to 0.25 dB. Averaging the
    # speed over 4 revolutions (exact for this constant acceleration) brings it to 0.05 dB.
    prof = gc.rpm_from_tacho(tacho, FS, pulses_per_rev=1, smoothing_revs=4.0)
    rpm_c = KIN.convert_rpm(prof.rpm, "sun", "carrier")
    cmap = gc.order_map(x, FS, rpm_c, order_resolution=0.25, max_order=240.0)
    for h in HARM:
        fam = gc.sideband_family(cmap, KIN, reference="carrier", harmonic=h, n_max=6)
        truth = np.array([_truth_rms(int(q)) for q in fam.theory.carrier_orders])
        surv = np.array([lab == "survives" for lab in fam.theory.labels])
        assert_allclose(surv, truth > 0)
        strong = surv & (truth > 1e-2 * truth.max())
        db = 20 * np.log10(fam.amplitude[:, strong] / truth[strong])
        assert np.max(np.abs(db)) < 0.2  # the order-amplitude tolerance
        # cancelling lines: leakage of the Hann window from neighbours 1 order away, > 40 dB
        assert fam.amplitude[:, ~surv].max() < 1e-2 * truth.max()
        e = truth**2
        ser = e[fam.theory.offsets != 0].sum() / e[fam.theory.offsets == 0][0]
        assert_allclose(np.median(fam.energy_ratio), ser, rtol=0.02)


def test_bench_resonance_shift_is_scored():
    _, rpm_m, xm, tm = _bench(mode_hz=650.0)
    _, rpm_s, xs, ts = _bench(mode_hz=650.0 * 1.05, seed=8)
    cuts = []
    for x, tacho in ((xm, tm), (xs, ts)):
        rpm = gc.rpm_from_tacho(tacho, FS).rpm
        m = gc.order_map(x, FS, rpm, order_resolution=0.1, max_order=60.0, rpm_step=20.0)
        cuts.append((m, gc.order_cuts(m, [21.6])))
    (mm, meas), (_, sim) = cuts
    df = gc.resonance_scores(sim, meas, noise_floor=gc.noise_floor_cuts(mm, meas))
    row = df.dropna(subset=["freq_error_pct"]).iloc[0]
    # the mode is crossed by the mesh order at 650 Hz (measured) and 682.5 Hz (sim):
    # 5 % within 1 % (20-rpm bins and 10-revolution frames around a Q = 10 peak)
    assert_allclose(row["meas_freq_hz"], 650.0, rtol=0.01)
    assert_allclose(row["freq_error_pct"], 5.0, atol=1.0)
