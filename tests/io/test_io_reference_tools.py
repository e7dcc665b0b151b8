"""Cross-checks against files written (or read) by the reference tools themselves."""

from __future__ import annotations

import json
import struct

import h5py
import numpy as np
import pandas as pd
import pytest
import soundfile as sf
from _io_helpers import bench_signals
from _io_strategies import make_recording
from scipy.io import wavfile

from gearwhine.io import load_recording, write_recording
from gearwhine.io.load import load_raw


@pytest.mark.parametrize("dtype,norm", [("int16", 32768.0), ("int32", 2.0**31),
                                        ("float32", 1.0), ("float64", 1.0)])
def test_wav_written_by_scipy(tmp_path, rng, dtype, norm) -> None:
    n, nch = 3000, 5  # 5 channels: scipy writes WAVE_FORMAT_EXTENSIBLE for > 2 channels
    if dtype.startswith("int"):
        info = np.iinfo(dtype)
        data = rng.integers(info.min // 2, info.max // 2, (n, nch), dtype=dtype)
    else:
        data = (0.5 * rng.standard_normal((n, nch))).astype(dtype)
    path = tmp_path / "scipy.wav"
    wavfile.write(path, 48000, data)
    rec = load_recording(path)
    assert rec.sample_rate_hz == 48000.0
    assert rec.channel_names == tuple(f"ch{k + 1}" for k in range(nch))
    for k, c in enumerate(rec.channels):
        # Integer codes normalised by 2**(bits-1): exact in float64.
        np.testing.assert_array_equal(c.data, data[:, k].astype(np.float64) / norm)


def test_wav_uint8_written_by_scipy(tmp_path, rng) -> None:
    data = rng.integers(0, 256, (1000, 2), dtype=np.uint8)
    wavfile.write(tmp_path / "u8.wav", 8000, data)
    rec = load_recording(tmp_path / "u8.wav")
    # 8-bit WAV is unsigned with 128 as zero.
    np.testing.assert_array_equal(rec.channels[1].data, (data[:, 1].astype(float) - 128) / 128)


@pytest.mark.parametrize("subtype", ["PCM_16", "PCM_24", "PCM_32", "FLOAT", "DOUBLE"])
def test_wav_written_by_soundfile(tmp_path, rng, subtype) -> None:
    x = np.clip(0.3 * rng.standard_normal((2000, 3)), -0.99, 0.99)
    path = tmp_path / "sf.wav"
    sf.write(path, x, 51200, subtype=subtype)
    # soundfile reads its own file back as float64 normalised the same way (1.0 = full scale).
    ref, fs = sf.read(path, dtype="float64", always_2d=True)
    rec = load_recording(path)
    assert rec.sample_rate_hz == fs
    for k, c in enumerate(rec.channels):
        np.testing.assert_array_equal(c.data, ref[:, k])


def test_wav_sidecar_names_and_calibrates(tmp_path) -> None:
    s = bench_signals()
    codes = np.column_stack([np.round(s["acc"] * 0.0102 / 10 * 32768),
                             np.round(s["tacho"] / 10 * 32768)]).astype(np.int16)
    wavfile.write(tmp_path / "r.wav", 10240, codes)
    (tmp_path / "r.wav.toml").write_text("""
full_scale = 10.0
raw_unit = "V"
[channels.ch1]
name = "acc"
quantity = "acceleration"
unit = "m/s^2"
sensitivity = 0.0102
angle_deg = 45.0
[channels.ch2]
name = "tacho"
quantity = "tacho"
unit = "V"
pulses_per_rev = 2
""")
    rec = load_recording(tmp_path / "r.wav")
    assert rec.channel_names == ("acc", "tacho")
    acc = rec.channel("acc")
    assert (acc.unit, acc.quantity, acc.sensor.angle_deg) == ("m/s^2", "acceleration", 45.0)
    assert rec.channel("tacho").pulses_per_rev == 2
    # 16-bit codes of a +/-10 V range over 10.2 mV/(m/s^2): one code is 0.03 m/s^2, so the
    # physical value is within half a code of the signal.
    lsb = 10.0 / 32768 / 0.0102
    np.testing.assert_allclose(acc.data, s["acc"], rtol=0, atol=0.5 * lsb + 1e-12)
    np.testing.assert_array_equal(acc.data, codes[:, 0] * ((10.0 / 32768) / 0.0102))


def test_csv_written_by_pandas(tmp_path) -> None:
    s = bench_signals()
    df = pd.DataFrame({"time_s": s["t"], "acc_radial [m/s^2]": s["acc"],
                       "tacho [V]": s["tacho"], "torque [N*m]": np.full(s["t"].size, 250.0)})
    df.to_csv(tmp_path / "p.csv", index=False)
    rec = load_recording(tmp_path / "p.csv")
    assert rec.sample_rate_hz == 10240.0
    assert rec.channel_names == ("acc_radial", "tacho", "torque")
    assert [c.quantity for c in rec.channels] == ["acceleration", "tacho", "torque"]
    assert [c.unit for c in rec.channels] == ["m/s^2", "V", "N*m"]
    # pandas prints shortest round-trip repr: exact.
    np.testing.assert_array_equal(rec.channel("acc_radial").data, s["acc"])
    # Without a time column the rate must be given.
    df.drop(columns="time_s").to_csv(tmp_path / "q.csv", index=False)
    with pytest.raises(ValueError, match="sample_rate_hz"):
        load_recording(tmp_path / "q.csv")
    rec2 = load_recording(tmp_path / "q.csv", sample_rate_hz=10240.0)
    np.testing.assert_array_equal(rec2.channel("acc_radial").data, s["acc"])


def test_csv_time_rounded_to_microseconds(tmp_path) -> None:
    # Acquisition software often prints time to 6 decimals (1 us): at 51.2 kHz a stamp is then
    # off the grid by up to 0.5 us = 2.6 % of a period. The rate must still come out exact.
    n, fs = 20000, 51200.0
    t = np.arange(n) / fs
    df = pd.DataFrame({"time": t, "acc [m/s^2]": np.sin(t)})
    df.to_csv(tmp_path / "us.csv", index=False, float_format="%.6f")
    rec = load_recording(tmp_path / "us.csv")
    assert rec.sample_rate_hz == fs


def test_mdf4_written_by_asammdf(tmp_path, rng) -> None:
    from asammdf import MDF, Signal

    n, fs = 5000, 20000.0
    t = np.arange(n) / fs
    acc = rng.standard_normal(n)
    codes = rng.integers(-2000, 2000, n).astype(np.int16)
    mdf = MDF(version="4.10")
    mdf.append([Signal(acc, t, name="acc_x", unit="m/s^2"),
                Signal(codes, t, name="tacho", unit="V")])
    mdf.save(tmp_path / "a.mf4", overwrite=True)
    rec = load_recording(tmp_path / "a.mf4")
    assert rec.sample_rate_hz == fs
    assert rec.channel_names == ("acc_x", "tacho")
    np.testing.assert_array_equal(rec.channel("acc_x").data, acc)
    np.testing.assert_array_equal(rec.channel("tacho").data, codes)
    assert load_raw(tmp_path / "a.mf4").channels[1].raw.dtype == np.int16


def test_tdms_written_by_nptdms(tmp_path, rng) -> None:
    from nptdms import ChannelObject, TdmsWriter

    n, fs = 4000, 25600.0
    a = rng.standard_normal(n)
    b = rng.standard_normal(n).astype(np.float32)
    with TdmsWriter(tmp_path / "a.tdms") as w:
        w.write_segment([
            ChannelObject("run1", "acc", a, properties={"wf_increment": 1 / fs,
                                                        "unit_string": "m/s^2"}),
            ChannelObject("run1", "mic", b, properties={"wf_increment": 1 / fs,
                                                        "unit_string": "Pa"}),
        ])
    rec = load_recording(tmp_path / "a.tdms")
    assert rec.sample_rate_hz == fs
    assert [c.quantity for c in rec.channels] == ["acceleration", "sound_pressure"]
    np.testing.assert_array_equal(rec.channel("acc").data, a)
    np.testing.assert_array_equal(rec.channel("mic").data, b.astype(np.float64))


def test_uff58_written_by_pyuff(tmp_path, rng) -> None:
    import pyuff

    n, fs = 1024, 51200.0
    t = np.arange(n) / fs
    sets = []
    for k, name in enumerate(["acc_a", "acc_b"]):
        sets.append(pyuff.prepare_58(
            func_type=1, rsp_node=k + 1, rsp_dir=3, ref_node=0, ref_dir=0,
            data=rng.standard_normal(n), x=t, id1=name, rsp_ent_name=name, ref_ent_name="none",
            ordinate_axis_units_lab="m/s^2", abscissa_spacing=1, binary=0,
            orddenom_spec_data_type=0, abscissa_spec_data_type=17, ordinate_spec_data_type=12,
            abscissa_axis_units_lab="s"))
    pyuff.UFF(str(tmp_path / "a.uff")).write_sets(sets, "overwrite")
    rec = load_recording(tmp_path / "a.uff")
    # ASCII UFF prints the increment with 6 digits; the reader recovers the integer rate.
    assert rec.sample_rate_hz == fs
    assert rec.channel_names == ("acc_a", "acc_b")
    assert rec.channel("acc_a").sensor.direction == "+z"
    # pyuff prints ASCII ordinates in E format with 12 significant digits: half a unit of the
    # last digit is 5e-12 relative (plus float64 rounding of the parse).
    for s, c in zip(sets, rec.channels, strict=True):
        np.testing.assert_allclose(c.data, s["data"], rtol=5.1e-12, atol=0)


def test_gearwhine_mcap_read_by_the_mcap_library(tmp_path) -> None:
    from mcap.reader import make_reader

    rec = make_recording()
    path = tmp_path / "r.mcap"
    write_recording(path, rec, rpm=(np.array([0.0, 0.01]), np.array([1000.0, 1010.0])))
    with open(path, "rb") as f:
        reader = make_reader(f, validate_crcs=True)
        meta = {m.name: m.metadata for m in reader.iter_metadata()}
        assert meta["gearwhine.recording"]["gearwhine_format"] == "recording"
        got: dict[str, list[np.ndarray]] = {}
        rpm = []
        for _schema, channel, message in reader.iter_messages(log_time_order=True):
            if channel.topic == "/gearwhine/rpm":
                assert channel.message_encoding == "json"
                rpm.append(json.loads(message.data)["rpm"])
                continue
            assert channel.message_encoding == "gearwhine.sample_block.v1"
            magic, version, code, _, first, count, _ = struct.unpack_from("<4sHBBQII",
                                                                         message.data)
            assert (magic, version, code) == (b"GWSB", 1, 7)
            assert message.log_time == round(first * 1e9 / rec.sample_rate_hz)
            got.setdefault(channel.metadata["name"], []).append(
                np.frombuffer(message.data, "<f8", count, 24))
            assert channel.metadata["unit"] == rec.channel(channel.metadata["name"]).unit
    for c in rec.channels:
        np.testing.assert_array_equal(np.concatenate(got[c.name]), c.data)
    assert rpm == [1000.0, 1010.0]


def test_gearwhine_hdf5_read_by_plain_h5py(tmp_path) -> None:
    rec = make_recording()
    write_recording(tmp_path / "r.h5", rec)
    with h5py.File(tmp_path / "r.h5") as f:
        for c in rec.channels:
            ds = f["channels"][c.name]
            np.testing.assert_array_equal(ds[()] * ds.attrs["scale_factor"]
                                          + ds.attrs["add_offset"], c.data)
