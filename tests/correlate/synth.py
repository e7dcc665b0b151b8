"""Synthetic run-ups with known truth for the correlate tests (generated, never stored)."""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

__all__ = ["linear_runup", "tacho_signal", "resonance_gain", "make_recording"]


def linear_runup(fs: float, duration_s: float, rpm0: float, rpm1: float
                 ) -> tuple[NDArray[np.float64], NDArray[np.float64], NDArray[np.float64]]:
    """(t, rpm, revs) of a constant-acceleration run-up; revs is the exact integral."""
    t = np.arange(int(round(fs * duration_s))) / fs
    a = (rpm1 - rpm0) / duration_s
    rpm = rpm0 + a * t
    revs = (rpm0 * t + 0.5 * a * t**2) / 60.0
    return t, rpm, revs


def tacho_signal(revs: NDArray[np.float64], ppr: int, *, edge_sharpness: float = 40.0,
                 phase: float = 0.3) -> NDArray[np.float64]:
    """A square-ish tacho (tanh of a sine: finite rise time, so edges carry sub-sample
    information), rising edges where ``ppr * revs + phase/2pi`` is an integer."""
    return np.tanh(edge_sharpness * np.sin(2 * np.pi * ppr * revs + phase))


def resonance_gain(freq_hz: NDArray[np.float64], fn_hz: float, zeta: float) -> NDArray:
    """|H| of a single-DOF resonance normalised to 1 at low frequency (acceleration gain)."""
    r = freq_hz / fn_hz
    return 1.0 / np.sqrt((1 - r**2) ** 2 + (2 * zeta * r) ** 2)


def make_recording(path, *, fs: float = 12800.0, duration_s: float = 12.0,
                   rpm0: float = 600.0, rpm1: float = 3000.0, ppr: int = 1,
                   orders=(21.6, 43.2), amps=(1.0, 0.4), noise: float = 0.01,
                   seed: int = 1, sidebands: dict | None = None, resonance=None,
                   unit: str = "m/s^2"):
    """Write a recording (acceleration ``acc`` + tacho ``tacho`` on the sun) to ``path``."""
    from gearwhine.io import Channel, Recording, write_recording

    t, rpm, revs = linear_runup(fs, duration_s, rpm0, rpm1)
    x = np.zeros(t.size)
    for o, a in zip(orders, amps, strict=True):
        g = 1.0 if resonance is None else resonance_gain(o * rpm / 60, *resonance)
        x += a * g * np.sin(2 * np.pi * o * revs + 0.4)
    if sidebands:
        revs_c = revs * 27.0 / 135.0
        for q, a in sidebands.items():
            x += a * np.cos(2 * np.pi * q * revs_c + 0.1 * q)
    x += noise * np.random.default_rng(seed).standard_normal(t.size)
    rec = Recording(sample_rate_hz=fs, channels=(
        Channel(name="acc", unit=unit, quantity="acceleration", data=x),
        Channel(name="tacho", unit="V", quantity="tacho", data=5 * tacho_signal(revs, ppr),
                pulses_per_rev=ppr),
    ), source=str(path))
    write_recording(path, rec)
    return rec, rpm, revs
