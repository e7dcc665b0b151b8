"""Property tests (hypothesis): scaling truths hold for any amplitude, order, speed, window."""

from __future__ import annotations

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st
from numpy.testing import assert_allclose

import gearwhine.correlate as gc

FS = 4096.0


@settings(max_examples=25, deadline=None)
@given(amp=st.floats(1e-3, 1e3), k=st.integers(8, 120), rpm=st.floats(600.0, 2400.0),
       window=st.sampled_from(["hann", "hamming", "blackmanharris", "flattop"]),
       phase=st.floats(0, 2 * np.pi))
def test_on_bin_order_reads_a_over_sqrt2(amp, k, rpm, window, phase):
    # order k * 0.25 on bin k: the rms scaling reads A/sqrt2 for any window (cubic
    # interpolation and the anti-aliasing filter: < 1e-3 relative below 0.07 fs)
    order = 0.25 * k
    t = np.arange(int(3 * FS)) / FS
    x = amp * np.sin(2 * np.pi * order * rpm / 60 * t + phase)
    m = gc.order_map(x, FS, np.full(t.size, rpm), order_resolution=0.25, max_order=40.0,
                     window=window)
    assert_allclose(m.amplitude[:, k], amp / np.sqrt(2), rtol=1e-3)


@settings(max_examples=25, deadline=None)
@given(amp=st.floats(1e-3, 1e3), order=st.floats(3.0, 30.0), bw_pct=st.floats(5.0, 20.0))
def test_band_cut_reads_a_over_sqrt2_anywhere(amp, order, bw_pct):
    # off-bin lines: band energy (fractional-bin edges) removes the scalloping loss
    t = np.arange(int(4 * FS)) / FS
    rpm = np.full(t.size, 1200.0)
    x = amp * np.sin(2 * np.pi * order * 20.0 * t)
    m = gc.order_map(x, FS, rpm, order_resolution=0.125, max_order=40.0)
    c = gc.order_cuts(m, [order], bandwidth=max(bw_pct / 100 * order, 0.5),
                      bandwidth_unit="order")
    assert_allclose(c.amplitude[:, 0], amp / np.sqrt(2), rtol=0.02)  # 0.2 dB


@settings(max_examples=15, deadline=None)
@given(scale=st.floats(1e-3, 1e3), shift_db=st.floats(-20, 20))
def test_scores_are_scale_invariant_and_see_offsets(scale, shift_db):
    rng = np.random.default_rng(0)
    t = np.arange(int(6 * FS)) / FS
    rpm = 900.0 + 200.0 * t
    revs = gc.revolutions_from_rpm(rpm, FS)
    x = scale * (np.sin(2 * np.pi * 10 * revs) + 1e-3 * rng.standard_normal(t.size))
    m = gc.order_map(x, FS, rpm, order_resolution=0.25, max_order=30.0, rpm_step=50.0)
    g = 10 ** (shift_db / 20)
    m2 = gc.order_map(g * x, FS, rpm, order_resolution=0.25, max_order=30.0, rpm_step=50.0)
    df = gc.order_cut_scores(gc.order_cuts(m2, [10.0]), gc.order_cuts(m, [10.0]))
    assert_allclose(df["mean_db_error"], shift_db, atol=1e-6)
