"""gearwhine's HDF5 recording layout: round trips, groups in other files, generic mode."""

from __future__ import annotations

import h5py
import numpy as np
import pytest
from _io_strategies import assert_same_recording, make_recording, recordings
from hypothesis import HealthCheck, given, settings

from gearwhine.errors import GearwhineInputError
from gearwhine.io import load_recording, write_recording
from gearwhine.io.hdf5 import FORMAT_VERSION, write_recording_hdf5

# Generated recordings carry random clipped flags; loading a flagged channel warns, as it should.
pytestmark = pytest.mark.filterwarnings("ignore::gearwhine.io._raw.ClippingWarning")

SETTINGS = settings(max_examples=25, deadline=None,
                    suppress_health_check=[HealthCheck.function_scoped_fixture])


@SETTINGS
@given(rec=recordings())
def test_hdf5_round_trip_is_bit_exact(tmp_path, rec) -> None:
    path = tmp_path / "r.h5"
    write_recording(path, rec)
    assert_same_recording(rec, load_recording(path))


@pytest.mark.parametrize("compression", ["lzf", "gzip"])
def test_compressed_round_trip(tmp_path, compression) -> None:
    rec = make_recording()
    path = tmp_path / "c.h5"
    write_recording(path, rec, compression=compression)
    assert_same_recording(rec, load_recording(path))
    with h5py.File(path) as f:
        assert f["channels/acc"].compression == compression


def test_recording_in_a_group_of_another_file(tmp_path) -> None:
    rec = make_recording()
    path = tmp_path / "SIM.h5"
    with h5py.File(path, "w") as f:
        f.create_dataset("other", data=np.arange(3))
        write_recording_hdf5(f.create_group("recording"), rec)
    back = load_recording(f"{path}:recording")
    assert_same_recording(rec, back)
    assert back.source == f"{path}:recording"
    with pytest.raises(GearwhineInputError, match="no group 'nothere'"):
        load_recording(f"{path}:nothere")
    # The root of that file is not a recording: the message says how to read it generically.
    with pytest.raises(GearwhineInputError, match="not a gearwhine recording"):
        load_recording(path)


def test_layout_attributes_are_documented_names(tmp_path) -> None:
    rec = make_recording()
    path = tmp_path / "r.h5"
    write_recording(path, rec)
    with h5py.File(path) as f:
        assert f.attrs["gearwhine_format"] == "recording"
        assert f.attrs["gearwhine_format_version"] == FORMAT_VERSION
        assert list(f.attrs["channel_names"]) == [b"acc", b"tacho"] or list(
            f.attrs["channel_names"]) == ["acc", "tacho"]
        ds = f["channels/acc"]
        assert ds.dtype == np.dtype("<f8") and ds.chunks is not None
        assert ds.attrs["unit"] == "m/s^2" and ds.attrs["quantity"] == "acceleration"
        assert ds.attrs["sample_rate_hz"] == rec.sample_rate_hz
        assert ds.attrs["sensor_direction"] == "radial"


def test_write_refuses_a_group_that_already_holds_a_recording(tmp_path) -> None:
    rec = make_recording()
    with h5py.File(tmp_path / "x.h5", "w") as f:
        write_recording_hdf5(f, rec)
        with pytest.raises(GearwhineInputError, match="already holds a recording"):
            write_recording_hdf5(f, rec)


def test_generic_mode_reads_named_datasets(tmp_path) -> None:
    path = tmp_path / "daq.h5"
    x = np.linspace(-1, 1, 500)
    with h5py.File(path, "w") as f:
        f["/daq/ai0"] = x
        f["/daq/ai0"].attrs["unit"] = "V"
        f["/daq/ai1"] = (x * 1000).astype(np.int16)
    rec = load_recording(path, datasets=["/daq/ai0", "/daq/ai1"], sample_rate_hz=2000.0)
    assert rec.channel_names == ("ai0", "ai1")
    assert rec.channel("ai0").unit == "V"
    np.testing.assert_array_equal(rec.channel("ai1").data, (x * 1000).astype(np.int16))
    with pytest.raises(GearwhineInputError, match="no sample-rate attribute"):
        load_recording(path, datasets=["/daq/ai0"])
    with pytest.raises(GearwhineInputError, match="no dataset '/daq/ai9'"):
        load_recording(path, datasets=["/daq/ai9"], sample_rate_hz=2000.0)


def test_corrupt_and_truncated_hdf5(tmp_path) -> None:
    rec = make_recording(n=300_000)
    path = tmp_path / "r.h5"
    write_recording(path, rec)
    blob = path.read_bytes()
    trunc = tmp_path / "trunc.h5"
    trunc.write_bytes(blob[: len(blob) // 2])
    with pytest.raises(GearwhineInputError, match="trunc.h5"):
        load_recording(trunc)
    junk = tmp_path / "junk.h5"
    junk.write_bytes(b"not an hdf5 file at all" * 10)
    with pytest.raises(GearwhineInputError, match="junk.h5: not a readable HDF5"):
        load_recording(junk)


def test_direct_chunk_reads_match_hdf5_reads(tmp_path) -> None:
    from gearwhine.io._raw import RawChannel, RawRecording
    from gearwhine.io.hdf5 import CHUNK_SAMPLES, read_raw_hdf5

    rng = np.random.default_rng(5)
    n = 2 * CHUNK_SAMPLES + 123  # a partial last chunk
    raw = RawRecording(sample_rate_hz=1000.0, channels=(
        RawChannel(name="f", raw=rng.standard_normal(n)),
        RawChannel(name="i", raw=rng.integers(-3000, 3000, n).astype(np.int16), scale=1e-3),
    ))
    # A user block shifts every HDF5 address: the direct reader must add it.
    path = tmp_path / "ub.h5"
    with h5py.File(path, "w", userblock_size=512) as f:
        write_recording_hdf5(f, raw)
    with h5py.File(path, "r") as f:
        direct = read_raw_hdf5(f, direct=True)
        lib = read_raw_hdf5(f, direct=False)
    for a, b, c in zip(direct.channels, lib.channels, raw.channels, strict=True):
        assert a.raw.tobytes() == b.raw.tobytes() == c.raw.tobytes()
