"""Synthetic run-ups with known order content, shared by the review tests."""

from __future__ import annotations

import numpy as np
import pytest

from gearwhine.io import Channel, Recording, Sensor

#: Seed set: mesh = sun order Zr Zs / (Zs + Zr) = 108 * 27 / 135.
MESH_ORDER = 21.6


def make_runup(*, fs: float = 8192.0, duration_s: float = 8.0, rpm0: float = 600.0,
               rpm1: float = 3000.0, amplitudes=(1.0, 0.5), noise: float = 1e-3,
               seed: int = 5, angles_deg=(0.0, 100.0)) -> Recording:
    """A linear run-up: mesh harmonics h of peak amplitude ``amplitudes[h-1]`` (m/s^2) on each
    accelerometer, white noise of ``noise`` rms, a 1-pulse-per-rev 5 V tacho on the sun."""
    rng = np.random.default_rng(seed)
    n = int(fs * duration_s)
    t = np.arange(n) / fs
    rpm = rpm0 + (rpm1 - rpm0) * t / duration_s
    revs = np.cumsum(rpm / 60.0) / fs
    chans = []
    for k, ang in enumerate(angles_deg):
        x = sum(a * np.sin(2 * np.pi * (h + 1) * MESH_ORDER * revs + 0.3 * k)
                for h, a in enumerate(amplitudes))
        x = x + rng.normal(0.0, noise, n)
        chans.append(Channel(name=f"acc_{int(ang):03d}deg", unit="m/s^2",
                             quantity="acceleration", data=x,
                             sensor=Sensor(angle_deg=float(ang), direction="radial")))
    tacho = 5.0 * (np.mod(revs, 1.0) < 0.1)
    chans.append(Channel(name="tacho", unit="V", quantity="tacho", data=tacho,
                         pulses_per_rev=1))
    return Recording(sample_rate_hz=fs, channels=tuple(chans), source="synthetic run-up",
                     metadata={"synthetic": True, "gearset": "bundled:neufond2019"})


@pytest.fixture(scope="session")
def runup() -> Recording:
    return make_runup()


@pytest.fixture(scope="session")
def runup_factory():
    """:func:`make_runup`, for tests that need other parameters."""
    return make_runup
