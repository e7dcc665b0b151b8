"""Tacho → rpm: sub-sample edges, repair of missing / extra pulses, encoder, tacho-less."""

from __future__ import annotations

import numpy as np
import pytest
from numpy.testing import assert_allclose

import gearwhine.correlate as gc
from gearwhine.errors import GearwhineInputError

from .synth import linear_runup, tacho_signal

FS = 51200.0


def _truth_edges(rpm0, rpm1, T, ppr, phase, n):
    # rising edges where ppr*revs(t) + phase/2pi = k (k integer): solve the quadratic
    a = (rpm1 - rpm0) / T / 120.0
    b = rpm0 / 60.0
    k = np.arange(1, n + 1) - phase / (2 * np.pi)
    t = (-b + np.sqrt(b * b + 4 * a * k / ppr)) / (2 * a)
    return t[t < T]


def test_edges_are_subsample_accurate():
    T = 4.0
    _, _, revs = linear_runup(FS, T, 600.0, 1800.0)
    x = tacho_signal(revs, 1, edge_sharpness=20.0)
    e = gc.edge_times(x, FS)
    truth = _truth_edges(600.0, 1800.0, T, 1, 0.3, e.size + 2)[: e.size]
    # linear interpolation of a tanh edge spread over ~10 samples: error << 1 sample
    assert e.size == truth.size
    assert np.max(np.abs(e - truth)) * FS < 0.05


def test_rpm_within_005_percent_with_jitter(rng):
    T = 8.0
    t, rpm, revs = linear_runup(FS, T, 300.0, 3000.0)
    ppr = 2
    # 2 us rms timing jitter on each pulse: phase jitter of the tacho wheel
    jitter = np.repeat(rng.normal(0, 2e-6, int(revs[-1] * ppr) + 2), 1)
    k = np.floor(ppr * revs).astype(int)
    revs_j = revs + jitter[k] * rpm / 60.0
    x = tacho_signal(revs_j, ppr) + 0.01 * rng.standard_normal(t.size)
    prof = gc.rpm_from_tacho(x, FS, pulses_per_rev=ppr)
    err = np.abs(prof.rpm / rpm - 1)
    # the tolerance: rpm within 0.05 %
    assert err.max() < 5e-4
    assert prof.pulses.n_inserted == 0 and prof.pulses.n_removed == 0


def test_missing_and_extra_pulses_repaired(rng):
    T = 8.0
    t, rpm, revs = linear_runup(FS, T, 600.0, 2400.0)
    ph = np.sin(2 * np.pi * revs + 0.3)
    x = tacho_signal(revs, 1) + 0.01 * rng.standard_normal(t.size)
    clean = gc.rpm_from_tacho(x, FS).pulses
    i0 = int(3.0 * FS)
    # ~2 pulses lost at ~1270 rpm (47 ms period); the gap ends while the tacho is low, so
    # its end is not an edge of its own
    i1 = np.flatnonzero((ph < -0.9) & (t > 3.07))[0]
    x[i0:i1] = -1.0
    for t_spike in (5.0, 6.5):          # spurious pulses in the low half of a period
        i = np.flatnonzero((ph < -0.9) & (t > t_spike))[0]
        x[i:i + 20] = 1.0
    prof = gc.rpm_from_tacho(x, FS)
    p = prof.pulses
    lost = int(np.count_nonzero((clean.time_s > 3.0) & (clean.time_s < t[i1])))
    assert p.n_inserted == lost >= 1
    assert p.n_removed == 2
    assert p.n_pulses == clean.n_pulses
    # inserted pulses follow the acceleration (cubic spline): within 20 us of the true ones
    assert_allclose(p.time_s[p.inserted], clean.time_s[p.inserted], atol=2e-5)
    assert np.all(p.confidence[p.inserted] <= 0.5)
    assert np.all(p.confidence[~p.inserted] >= 0.0)
    assert np.median(p.confidence) > 0.95
    # speed after repair still within 0.05 %
    assert np.max(np.abs(prof.rpm / rpm - 1)) < 5e-4


def test_uneven_wheel_cancelled_by_revolution_average():
    T = 4.0
    t, rpm, revs = linear_runup(FS, T, 900.0, 1500.0)
    ppr = 4
    # tooth-spacing error: teeth at 0, 0.27, 0.5, 0.73 rev (+-8 % of a pitch)
    frac = revs % 1.0
    k = np.floor(revs)
    edges = np.array([0.0, 0.27, 0.5, 0.73, 1.0])
    idx = np.searchsorted(edges, frac, side="right") - 1
    wheel = k * ppr + idx + (frac - edges[idx]) / np.diff(edges)[idx]
    x = np.tanh(40 * np.sin(2 * np.pi * wheel + 0.3))
    one_rev = gc.rpm_from_tacho(x, FS, pulses_per_rev=ppr, smoothing_revs=1.0)
    one_pulse = gc.rpm_from_tacho(x, FS, pulses_per_rev=ppr, smoothing_revs=0.25)
    # a whole revolution cancels the wheel error exactly; one pulse shows ~8 % ripple
    assert np.max(np.abs(one_rev.rpm / rpm - 1)) < 5e-4
    assert np.max(np.abs(one_pulse.rpm / rpm - 1)) > 0.03


def test_encoder_quadrature_sign():
    fs = 20000.0
    t, rpm, revs = linear_runup(fs, 2.0, 300.0, 600.0)
    ppr = 16
    a = np.tanh(30 * np.sin(2 * np.pi * ppr * revs))
    b_fwd = np.tanh(30 * np.sin(2 * np.pi * ppr * revs - np.pi / 2))  # A leads B
    b_rev = np.tanh(30 * np.sin(2 * np.pi * ppr * revs + np.pi / 2))
    fwd = gc.rpm_from_encoder(a, fs, pulses_per_rev=ppr, b=b_fwd)
    rev = gc.rpm_from_encoder(a, fs, pulses_per_rev=ppr, b=b_rev)
    assert np.max(np.abs(fwd.rpm / rpm - 1)) < 5e-4
    assert np.max(np.abs(rev.rpm / -rpm - 1)) < 5e-4


def test_rpm_channel_units():
    x = np.full(100, 50.0)
    assert_allclose(gc.rpm_from_channel(x, 1000.0, unit="Hz").rpm, 3000.0, rtol=1e-12)
    assert_allclose(gc.rpm_from_channel(x * 2 * np.pi, 1000.0, unit="rad/s").rpm, 3000.0,
                    rtol=1e-12)
    with pytest.raises(GearwhineInputError, match="unit"):
        gc.rpm_from_channel(x, 1000.0, unit="furlong")


def test_tacholess_rpm_from_order(rng):
    fs = 12800.0
    T = 10.0
    t, rpm, revs = linear_runup(fs, T, 900.0, 2700.0)
    x = np.sin(2 * np.pi * 21.6 * revs) + 0.3 * np.sin(2 * np.pi * 43.2 * revs)
    x += 0.03 * rng.standard_normal(t.size)  # ~27 dB SNR on the tracked order
    prof = gc.rpm_from_order(x, fs, order=21.6, rpm_range=(600.0, 3000.0))
    inner = slice(int(0.5 * fs), int((T - 0.5) * fs))
    # the ridge alone is a few tenths of a percent; the phase refinement reaches 0.05 %
    ridge = np.interp(t[inner], prof.diagnostics["ridge_time_s"], prof.diagnostics["ridge_rpm"])
    assert np.max(np.abs(ridge / rpm[inner] - 1)) < 0.01
    assert np.max(np.abs(prof.rpm[inner] / rpm[inner] - 1)) < 5e-4


def test_bad_tacho_is_an_input_error():
    with pytest.raises(GearwhineInputError, match="flat"):
        gc.rpm_from_tacho(np.zeros(1000), 1000.0)
    with pytest.raises(GearwhineInputError, match="pulses"):
        gc.rpm_from_tacho(np.r_[np.zeros(500), np.ones(500)], 1000.0)


def test_kinematics_seed_set():
    k = gc.PlanetaryKinematics(z_sun=27, z_ring=108, n_planets=3)
    # DESIGN.md cheat sheet: 3000 rpm sun -> carrier 10 Hz, mesh 1080 Hz, mesh = sun order 21.6
    assert_allclose(k.convert_rpm(3000.0, "sun", "carrier") / 60, 10.0, rtol=1e-12)
    assert_allclose(k.convert_rpm(3000.0, "sun", "mesh") / 60, 1080.0, rtol=1e-12)
    assert_allclose(k.mesh_order("sun"), 21.6, rtol=1e-12)
    assert_allclose(k.mesh_order("carrier", 2), 216.0, rtol=1e-12)
    assert_allclose(k.convert_order(1.0, "planet_pass", "carrier"), 3.0, rtol=1e-12)


def test_kinematics_from_bundled_gearset():
    gs_mod = pytest.importorskip("gearwhine.simulate.gearset")
    gs = gs_mod.load_gearset(gs_mod.bundled_gearset_path("neufond2019"))
    k = gc.kinematics_from_gearset(gs)
    assert (k.z_sun, k.z_ring, k.n_planets) == (27, 108, 3)
    assert_allclose(k.planet_angles_deg, [0.0, 120.0, 240.0], atol=1e-9)
