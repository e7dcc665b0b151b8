"""``gearwhine campaign ...`` and ``gearwhine convert``: output, JSON and exit codes."""

from __future__ import annotations

import json

import numpy as np
import pytest
from _io_helpers import write_small_campaign
from _io_strategies import make_recording

from gearwhine.cli import main
from gearwhine.io import load_recording, write_recording


def _err_line(capsys) -> str:
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1, err  # one line, no traceback
    return err[0]


def test_campaign_import_list_show_convert(example_campaign, tmp_path, capsys) -> None:
    store = tmp_path / "ex.h5"
    assert main(["campaign", "import", str(example_campaign), "--store", str(store)]) == 0
    out = capsys.readouterr().out
    assert "6 added" in out
    assert main(["campaign", "import", str(example_campaign), "--store", str(store),
                 "--json"]) == 0
    report = json.loads(capsys.readouterr().out)
    assert report["store_changed"] is False and len(report["unchanged"]) == 6

    assert main(["campaign", "list", str(store), "--json"]) == 0
    runs = json.loads(capsys.readouterr().out)
    assert {r["name"] for r in runs} >= {"runup-50Nm-wav", "rundown-50Nm-mcap"}
    assert all(r["synthetic"] for r in runs)
    assert main(["campaign", "list", str(store)]) == 0
    assert "runup-100Nm-h5" in capsys.readouterr().out

    assert main(["campaign", "show", str(store), "runup-50Nm-wav", "--json"]) == 0
    info = json.loads(capsys.readouterr().out)
    assert info["output_torque_nm"] == 50.0 and info["tacho_channel"] == "tacho"
    assert [c["stored_dtype"] for c in info["channel_details"]] == ["int16"] * 3
    assert main(["campaign", "show", str(store), "runup-50Nm-wav"]) == 0
    assert "acc_090deg" in capsys.readouterr().out

    out_mcap = tmp_path / "run.mcap"
    assert main(["convert", f"{store}:runup-50Nm-wav", str(out_mcap)]) == 0
    a = load_recording(f"{store}:runup-50Nm-wav")
    b = load_recording(out_mcap)
    assert a.channel("acc_000deg").data.tobytes() == b.channel("acc_000deg").data.tobytes()
    assert b.metadata["run"] == "runup-50Nm-wav"
    assert main(["campaign", "check", str(example_campaign)]) == 0
    assert "6 runs valid" in capsys.readouterr().out


def test_convert_csv_without_time(tmp_path, capsys) -> None:
    (tmp_path / "a.csv").write_text("acc [m/s^2]\n1\n2\n3\n")
    assert main(["convert", str(tmp_path / "a.csv"), str(tmp_path / "a.h5")]) == 2
    assert "sample_rate_hz" in _err_line(capsys)
    assert main(["convert", str(tmp_path / "a.csv"), str(tmp_path / "a.h5"),
                 "--sample-rate-hz", "100"]) == 0
    np.testing.assert_array_equal(load_recording(tmp_path / "a.h5").channel("acc").data,
                                  [1.0, 2.0, 3.0])


@pytest.mark.parametrize("case", ["missing_file", "unknown_key", "wrong_unit", "rate",
                                  "truncated", "no_pulses", "not_a_store", "missing_run",
                                  "changed"])
def test_bad_input_exits_2_with_one_line(tmp_path, capsys, case) -> None:
    root = write_small_campaign(tmp_path / "c")
    store = tmp_path / "s.h5"
    toml = root / "campaign.toml"
    args = ["campaign", "import", str(root), "--store", str(store)]
    expect = ""
    if case == "missing_file":
        toml.write_text(toml.read_text().replace('"run1.wav"', '"gone.wav"'))
        expect = "file 'gone.wav' does not exist"
    elif case == "unknown_key":
        toml.write_text(toml.read_text().replace("[runs.tacho]", "colour = 1\n[runs.tacho]"))
        expect = "unknown key 'colour'"
    elif case == "wrong_unit":
        toml.write_text(toml.read_text().replace('unit = "m/s^2"', 'unit = "ms-2"'))
        expect = "unit='ms-2'"
    elif case == "rate":
        toml.write_text(toml.read_text().replace("sample_rate_hz = 10240.0",
                                                 "sample_rate_hz = 51200.0"))
        expect = "sample-rate mismatch"
    elif case == "truncated":
        blob = (root / "run1.wav").read_bytes()
        (root / "run1.wav").write_bytes(blob[: len(blob) // 2])
        expect = "truncated"
    elif case == "no_pulses":
        from scipy.io import wavfile

        fs, codes = wavfile.read(root / "run1.wav")
        codes[:, 1] = 7  # a disconnected tacho: a constant offset
        wavfile.write(root / "run1.wav", fs, codes)
        expect = "tacho channel 'tacho' has no pulses"
    elif case == "not_a_store":
        write_recording(store, make_recording())
        expect = "is not a gearwhine campaign store"
    elif case == "missing_run":
        assert main(args) == 0
        capsys.readouterr()
        args = ["campaign", "show", str(store), "run9"]
        expect = "no run 'run9'"
    elif case == "changed":
        assert main(args) == 0
        capsys.readouterr()
        (root / "run1.wav.toml").write_text('full_scale = 5.0\nraw_unit = "V"\n')
        expect = "its WAV sidecar changed"
    before = store.read_bytes() if store.exists() else None
    assert main(args) == 2
    line = _err_line(capsys)
    assert expect in line, line
    assert line.startswith("gearwhine campaign: error: ")
    # No partial store: the store is exactly as before (absent, or unchanged).
    assert (store.read_bytes() if store.exists() else None) == before


def test_convert_bad_input_exits_2(tmp_path, capsys) -> None:
    (tmp_path / "x.wav").write_bytes(b"RIFF\0\0\0\0WAVEjunk")
    assert main(["convert", str(tmp_path / "x.wav"), str(tmp_path / "y.h5")]) == 2
    assert "x.wav" in _err_line(capsys)
    assert main(["convert", str(tmp_path / "nope.wav"), str(tmp_path / "y.h5")]) == 2
    assert "nope.wav" in _err_line(capsys)
    # A truncated MDF4: asammdf fails half-way; still one line (its __del__ noise is kept out).
    from asammdf import MDF, Signal

    t = np.arange(20000) / 1000.0
    mdf = MDF(version="4.10")
    mdf.append([Signal(np.sin(t), t, name="acc", unit="m/s^2")])
    mdf.save(tmp_path / "a.mf4", overwrite=True)
    blob = (tmp_path / "a.mf4").read_bytes()
    (tmp_path / "a.mf4").write_bytes(blob[: len(blob) // 2])
    assert main(["convert", str(tmp_path / "a.mf4"), str(tmp_path / "y.h5")]) == 2
    assert "a.mf4: not a readable MDF file" in _err_line(capsys)
    write_recording(tmp_path / "ok.h5", make_recording())
    assert main(["convert", str(tmp_path / "ok.h5"), str(tmp_path / "y.mf4")]) == 2
    assert "cannot write format" in _err_line(capsys)
    assert not (tmp_path / "y.h5").exists()


def test_campaign_without_subcommand_exits_2(capsys) -> None:
    assert main(["campaign"]) == 2
    assert "import" in capsys.readouterr().err  # the help lists the sub-commands
