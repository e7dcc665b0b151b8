"""Round-trip property tests for every writer/reader pair (hypothesis)."""

from __future__ import annotations

import numpy as np
import pytest
from _io_strategies import assert_same_recording, make_recording, recordings
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from gearwhine.io import load_recording, write_recording
from gearwhine.io._raw import RawChannel, RawRecording
from gearwhine.io.csv import guess_quantity
from gearwhine.io.load import load_raw

# Generated recordings carry random clipped flags; loading a flagged channel warns, as it should.
pytestmark = pytest.mark.filterwarnings("ignore::gearwhine.io._raw.ClippingWarning")

SETTINGS = settings(max_examples=20, deadline=None,
                    suppress_health_check=[HealthCheck.function_scoped_fixture])
INT_RATES = st.sampled_from([1000.0, 10240.0, 25600.0, 48000.0, 51200.0])


@SETTINGS
@given(rec=recordings())
def test_mcap_round_trip_is_bit_exact(tmp_path, rec) -> None:
    path = tmp_path / "r.mcap"
    write_recording(path, rec)
    assert_same_recording(rec, load_recording(path))


@SETTINGS
@given(rec=recordings(rates=INT_RATES))
def test_wav_float64_round_trip_is_bit_exact(tmp_path, rec) -> None:
    path = tmp_path / "r.wav"
    write_recording(path, rec)
    back = load_recording(path)
    # Samples, names, units and quantities survive; sensor sensitivity is a conversion factor in
    # a sidecar, so a float WAV (already physical) does not carry it.
    assert_same_recording(rec, back, metadata=False)
    for a, b in zip(rec.channels, back.channels, strict=True):
        assert a.sensor.angle_deg == b.sensor.angle_deg
        assert a.sensor.direction == b.sensor.direction
        assert a.pulses_per_rev == b.pulses_per_rev
    assert back.start_time == rec.start_time


@SETTINGS
@given(rec=recordings(rates=INT_RATES, max_samples=200, max_abs=1e12),
       bits=st.sampled_from([16, 24, "int32"]))
def test_wav_integer_round_trip_within_half_lsb(tmp_path, rec, bits) -> None:
    path = tmp_path / "r.wav"
    write_recording(path, rec, bits=bits)
    back = load_recording(path)
    width = {16: 16, 24: 24, "int32": 32}[bits]
    for a, b in zip(rec.channels, back.channels, strict=True):
        peak = float(np.max(np.abs(a.data))) if a.data.size else 0.0
        # Quantisation to the channel's own peak: one code is peak / (2**(bits-1) - 1), so a
        # round trip is within half a code (plus float64 rounding of the scale, 1e-12 relative).
        lsb = (peak if peak > 0 else 1.0) / (2.0 ** (width - 1) - 1)
        np.testing.assert_allclose(b.data, a.data, rtol=0, atol=0.5 * lsb * (1 + 1e-9) + 1e-300)
        assert (b.name, b.unit, b.quantity) == (a.name, a.unit, a.quantity)


@SETTINGS
@given(rec=recordings(rates=st.sampled_from([1000.0, 10240.0, 51200.0, 12345.678])))
def test_csv_round_trip_is_bit_exact(tmp_path, rec) -> None:
    path = tmp_path / "r.csv"
    write_recording(path, rec)
    if rec.n_samples < 2:
        # One time stamp gives no rate: the reader says so instead of guessing.
        with pytest.raises(ValueError, match="sample rate|missing"):
            load_recording(path)
        return
    back = load_recording(path)
    assert back.sample_rate_hz == rec.sample_rate_hz
    assert back.channel_names == rec.channel_names
    for a, b in zip(rec.channels, back.channels, strict=True):
        # 17 significant digits print every float64 exactly.
        assert a.data.tobytes() == b.data.tobytes()
        assert b.unit == a.unit
        assert b.quantity == guess_quantity(a.name, a.unit)


@SETTINGS
@given(
    dtype=st.sampled_from(["int16", "int32", "uint8", "float32"]),
    n=st.integers(1, 500),
    scale=st.floats(1e-6, 10.0),
    seed=st.integers(0, 2**32 - 1),
    suffix=st.sampled_from([".h5", ".mcap"]),
)
def test_raw_samples_and_scale_round_trip(tmp_path, dtype, n, scale, seed, suffix) -> None:
    rng = np.random.default_rng(seed)
    info = np.iinfo(dtype) if dtype != "float32" else None
    raw = (rng.integers(info.min, info.max, n, endpoint=True, dtype=dtype) if info is not None
           else rng.standard_normal(n).astype(np.float32))
    rec = RawRecording(sample_rate_hz=25600.0, channels=(
        RawChannel(name="ai0", raw=raw, unit="V", quantity="voltage", scale=scale,
                   offset=-0.5 * scale),))
    path = tmp_path / f"raw{suffix}"
    write_recording(path, rec)
    back = load_raw(path)
    c = back.channels[0]
    # The stored samples keep their dtype and bits; the scale and offset keep every bit.
    assert c.raw.dtype == raw.dtype and c.raw.tobytes() == raw.tobytes()
    assert (c.scale, c.offset) == (scale, -0.5 * scale)
    assert back.to_recording(warn=False).channels[0].data.tobytes() == \
        rec.to_recording(warn=False).channels[0].data.tobytes()


def test_convert_chain_keeps_samples(tmp_path) -> None:
    # HDF5 -> MCAP -> WAV(float64) -> CSV -> HDF5: every hop is exact for float64 samples.
    rec = make_recording()
    paths = [tmp_path / n for n in ("a.h5", "b.mcap", "c.wav", "d.csv", "e.h5")]
    write_recording(paths[0], rec)
    for src, dst in zip(paths, paths[1:], strict=False):
        write_recording(dst, load_recording(src))
    assert_same_recording(rec, load_recording(paths[-1]), metadata=False)
