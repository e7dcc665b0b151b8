"""The Recording data model."""

from __future__ import annotations

import numpy as np
import pytest

from gearwhine.errors import GearwhineInputError
from gearwhine.io import Channel, Recording


def _ch(name="a", n=10, **kw):
    return Channel(name=name, unit="m/s^2", quantity="acceleration", data=np.arange(n), **kw)


def test_channel_data_is_readonly_float64_view() -> None:
    src = np.arange(5.0)
    ch = Channel(name="x", unit="V", quantity="voltage", data=src)
    assert ch.data.dtype == np.float64
    with pytest.raises(ValueError):
        ch.data[0] = 1.0
    assert src.flags.writeable  # the caller's array is not frozen


def test_recording_rejects_bad_rate_and_mismatched_lengths() -> None:
    with pytest.raises(GearwhineInputError, match="sample_rate_hz"):
        Recording(sample_rate_hz=0.0, channels=(_ch(),))
    with pytest.raises(GearwhineInputError, match="differ in length"):
        Recording(sample_rate_hz=10.0, channels=(_ch("a", 10), _ch("b", 11)))
    with pytest.raises(GearwhineInputError, match="duplicate"):
        Recording(sample_rate_hz=10.0, channels=(_ch("a"), _ch("a")))


def test_channel_lookup_names_the_missing_channel() -> None:
    rec = Recording(sample_rate_hz=100.0, channels=(_ch("acc"),), source="x.wav")
    assert rec.channel("acc").n_samples == 10
    assert rec.duration_s == pytest.approx(0.1)
    with pytest.raises(GearwhineInputError, match="x.wav: no channel 'tacho'"):
        rec.channel("tacho")


def test_unknown_quantity_rejected() -> None:
    with pytest.raises(GearwhineInputError, match="quantity"):
        Channel(name="x", unit="V", quantity="voltagee", data=np.zeros(3))
