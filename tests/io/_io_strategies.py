"""Hypothesis strategies and helpers shared by the io tests."""

from __future__ import annotations

from datetime import datetime

import numpy as np
from hypothesis import strategies as st
from hypothesis.extra import numpy as hnp

from gearwhine.io import Channel, Recording, Sensor

__all__ = ["recordings", "assert_same_recording", "make_recording"]

_finite = st.floats(allow_nan=False, allow_infinity=False, width=64)
_names = st.text(
    alphabet=st.characters(min_codepoint=33, max_codepoint=0x2FF, blacklist_characters=",[]\"'"),
    min_size=1, max_size=12,
).filter(lambda s: s.strip() == s and s not in ("time", "time_s"))
_sensors = st.builds(
    Sensor,
    angle_deg=st.none() | st.floats(-360, 360),
    direction=st.none() | st.sampled_from(["radial", "tangential", "axial", "+z"]),
    sensitivity=st.none() | st.floats(1e-4, 10.0),
    sensitivity_unit=st.none() | st.just("V/(m/s^2)"),
    serial=st.none() | st.text("ABC0123456789", min_size=1, max_size=6),
)


@st.composite
def recordings(draw, *, max_channels: int = 4, max_samples: int = 300, rates=None,
               max_abs: float | None = None):
    """Recordings with arbitrary finite float64 samples and metadata."""
    rates = rates if rates is not None else st.sampled_from(
        [1000.0, 25600.0, 48000.0, 51200.0, 12345.678])
    n_ch = draw(st.integers(1, max_channels))
    n = draw(st.integers(0, max_samples))
    names = draw(st.lists(_names, min_size=n_ch, max_size=n_ch, unique=True))
    chans = []
    for name in names:
        # With a bound, magnitudes below 1e-200 (other than 0) are left out: integer WAV
        # scaling refuses peaks under 1e-300 by design.
        elements = _finite if max_abs is None else st.floats(-max_abs, max_abs, width=64).filter(
            lambda x: x == 0.0 or abs(x) > 1e-200)
        data = draw(hnp.arrays(np.float64, n, elements=elements))
        quantity = draw(st.sampled_from(["acceleration", "tacho", "torque", "voltage"]))
        unit = {"acceleration": "m/s^2", "tacho": "V", "torque": "N*m", "voltage": "V"}[quantity]
        chans.append(Channel(
            name=name, unit=unit, quantity=quantity, data=data, sensor=draw(_sensors),
            pulses_per_rev=draw(st.none() | st.integers(1, 60)) if quantity == "tacho" else None,
            clipped=draw(st.booleans()),
            metadata=draw(st.dictionaries(st.sampled_from(["a", "b", "note"]),
                                          st.integers(-5, 5) | st.text(max_size=5), max_size=2)),
        ))
    start = draw(st.none() | st.datetimes(min_value=datetime(2000, 1, 1),
                                          max_value=datetime(2100, 1, 1)))
    return Recording(sample_rate_hz=draw(rates), channels=tuple(chans), start_time=start,
                     metadata=draw(st.dictionaries(st.sampled_from(["rig", "torque_nm"]),
                                                   st.integers(0, 9) | st.text(max_size=4),
                                                   max_size=2)))


def make_recording(n: int = 2048, fs: float = 51200.0, seed: int = 7) -> Recording:
    """A small deterministic recording: a 1 kHz accelerometer sine and a 1-pulse tacho."""
    rng = np.random.default_rng(seed)
    t = np.arange(n) / fs
    acc = 3.0 * np.sin(2 * np.pi * 1000.0 * t) + 0.1 * rng.standard_normal(n)
    tacho = np.where(np.sin(2 * np.pi * 50.0 * t) > 0.99, 5.0, 0.0)
    return Recording(sample_rate_hz=fs, channels=(
        Channel(name="acc", unit="m/s^2", quantity="acceleration", data=acc,
                sensor=Sensor(angle_deg=0.0, direction="radial")),
        Channel(name="tacho", unit="V", quantity="tacho", data=tacho, pulses_per_rev=1),
    ))


def assert_same_recording(a: Recording, b: Recording, *, metadata: bool = True) -> None:
    """Everything a writer claims to keep is kept, samples bit for bit."""
    assert a.sample_rate_hz == b.sample_rate_hz
    assert a.channel_names == b.channel_names
    for ca, cb in zip(a.channels, b.channels, strict=True):
        # Bit-exact: compare the bytes, so -0.0 vs 0.0 and NaN payloads would be caught.
        assert ca.data.tobytes() == cb.data.tobytes(), ca.name
        assert (ca.unit, ca.quantity) == (cb.unit, cb.quantity)
        if metadata:
            assert ca.sensor == cb.sensor
            assert ca.pulses_per_rev == cb.pulses_per_rev
            assert ca.clipped == cb.clipped
            assert dict(ca.metadata) == dict(cb.metadata)
    if metadata:
        assert a.start_time == b.start_time
        assert dict(a.metadata) == dict(b.metadata)
