"""Second-generation Vold-Kalman filter: bandwidth, joint orders, AM, waveforms."""

from __future__ import annotations

import numpy as np
import pytest
from numpy.testing import assert_allclose

import gearwhine.correlate as gc
from gearwhine.errors import GearwhineInputError

from .synth import linear_runup

FS = 8192.0


def _inner(a, fs=FS, s=1.0):
    k = int(s * fs)
    return a[..., k:-k]


@pytest.mark.parametrize("decimation", [1, "auto"])
def test_minus_3_db_at_half_bandwidth(decimation):
    t = np.arange(int(20 * FS)) / FS
    rpm = np.full(t.size, 1200.0)
    B = 4.0
    for off, want in ((B / 2, 1 / np.sqrt(2)), (0.0, 1.0)):
        x = np.cos(2 * np.pi * (200.0 + off) * t)
        r = gc.vold_kalman(x, FS, rpm, [10.0], bandwidth_hz=B, decimation=decimation)
        # |H| = 1/sqrt2 at +-B/2 by construction of r (Tuma 2005); 1e-3: hat basis + ends
        assert_allclose(np.median(np.abs(_inner(r.envelope[0], s=5.0))), want, rtol=1e-3)


def test_runup_three_orders_jointly_within_02_db(rng):
    t, rpm, revs = linear_runup(FS, 10.0, 600.0, 3000.0)
    orders = [21.6, 43.2, 5.0]
    amps = np.array([1.0, 0.5, 0.25])
    x = sum(a * np.sin(2 * np.pi * o * revs + i)
            for i, (o, a) in enumerate(zip(orders, amps, strict=True)))
    x += 0.25 / np.sqrt(2) * 10 ** (-40 / 20) * rng.standard_normal(t.size)  # 40 dB SNR
    r = gc.vold_kalman(x, FS, rpm, orders, bandwidth_hz=3.0)
    env = np.abs(_inner(r.envelope))
    db = 20 * np.log10(env / amps[:, None])
    assert np.max(np.abs(db)) < 0.2  # the 0.2 dB at 40 dB SNR
    assert_allclose(np.median(_inner(r.amplitude_rms), axis=1), amps / np.sqrt(2), rtol=2e-3)
    # the waveforms add up to the signal (noise and edges aside)
    resid = _inner(r.waveform.sum(axis=0) - x)
    assert np.sqrt(np.mean(resid**2)) < 3 * 0.25 / np.sqrt(2) * 1e-2


@pytest.mark.parametrize("decimation", ["auto", 1])
def test_crossing_orders_need_the_joint_solve(decimation):
    # two orders closer than the bandwidth (their frequencies stay within the band during the
    # whole run-up, the worst case of a crossing): only the joint solve separates them
    t, rpm, revs = linear_runup(FS, 10.0, 1200.0, 1800.0)
    x = 1.0 * np.cos(2 * np.pi * 10.0 * revs) + 0.5 * np.cos(2 * np.pi * 10.1 * revs)
    joint = gc.vold_kalman(x, FS, rpm, [10.0, 10.1], bandwidth_hz=6.0, decimation=decimation)
    single = gc.vold_kalman(x, FS, rpm, [10.0], bandwidth_hz=6.0)
    # 0.1 orders = 2-3 Hz offset, inside the 6 Hz band: one-at-a-time beats with the other
    assert np.ptp(np.abs(_inner(single.envelope[0]))) > 0.3
    e = np.abs(_inner(joint.envelope))
    # 5e-3: leakage between the two unknowns through the finite record ends
    assert_allclose(e, np.broadcast_to([[1.0], [0.5]], e.shape), atol=5e-3)


def test_am_envelope_is_recovered():
    t, rpm, revs = linear_runup(FS, 8.0, 900.0, 1800.0)
    env = 1.0 + 0.5 * np.cos(2 * np.pi * 1.0 * t)
    x = env * np.cos(2 * np.pi * 12.0 * revs)
    r = gc.vold_kalman(x, FS, rpm, [12.0], bandwidth_hz=10.0)
    # 1 Hz AM well inside a 10 Hz band (|H(1 Hz)| > 0.9999 for p=2): envelope to 0.2 %
    assert_allclose(_inner(np.abs(r.envelope[0])), _inner(env), atol=2e-3)


def test_percent_bandwidth_and_decimation_agree():
    t, rpm, revs = linear_runup(FS, 6.0, 600.0, 2400.0)
    x = np.cos(2 * np.pi * 8.0 * revs) + 0.1 * np.cos(2 * np.pi * 900.0 * t)
    a = gc.vold_kalman(x, FS, rpm, [8.0], bandwidth_percent=5.0)
    b = gc.vold_kalman(x, FS, rpm, [8.0], bandwidth_percent=5.0, decimation=1)
    assert a.decimation > 1 and b.decimation == 1
    # hat basis vs full rate: same filter to < 0.01 dB away from the record's ends
    assert_allclose(np.abs(_inner(a.envelope)), np.abs(_inner(b.envelope)), rtol=1.2e-3)
    cuts = a.cuts_by_rpm(100.0)
    assert cuts.method == "vkf" and cuts.labels == ("8",)
    far = np.abs(8 * cuts.rpm / 60 - 900) > 60  # the crossing with the 900 Hz line aside
    assert_allclose(cuts.amplitude[far, 0][1:-1], 1 / np.sqrt(2), rtol=5e-3)


def test_vkf_bad_inputs():
    x = np.zeros(4096)
    rpm = np.full(4096, 600.0)
    with pytest.raises(GearwhineInputError, match="exactly one"):
        gc.vold_kalman(x, 1000.0, rpm, [1.0])
    with pytest.raises(GearwhineInputError, match="distinct"):
        gc.vold_kalman(x, 1000.0, rpm, [1.0, 1.0], bandwidth_hz=1.0)
    with pytest.raises(GearwhineInputError, match="filter_order"):
        gc.vold_kalman(x, 1000.0, rpm, [1.0], bandwidth_hz=1.0, filter_order=5)
