"""Silent wrong answers the CLI now refuses or flags: a tacho-less speed pinned on an edge of
--rpm-range, and a comparison against a rounding-level simulation or another torque."""

from __future__ import annotations

import dataclasses
import json
from pathlib import Path

import numpy as np
import pandas as pd
import pytest

from gearwhine.cli import main

from .synth import make_recording

FS = 4096.0
_ROOT = Path(__file__).resolve().parents[2]
_CANDIDATES = (_ROOT.parent / "shared" / "real-data",          # CI: shared/ beside the clone
               _ROOT.parent.parent / "shared" / "real-data")   # a worktree under wt/
REAL = next((p for p in _CANDIDATES if p.is_dir()), _CANDIDATES[0])


@pytest.fixture(scope="module")
def constant(tmp_path_factory):
    """8 s at 1797 rpm, a mesh line (order 23, 689 Hz) 40 dB over white noise."""
    from gearwhine.io import Channel, Recording, write_recording

    d = tmp_path_factory.mktemp("qa")
    t = np.arange(int(8 * FS)) / FS
    x = (np.sin(2 * np.pi * 23 * 1797.0 / 60.0 * t)
         + 0.01 * np.random.default_rng(5).standard_normal(t.size))
    rec = Recording(channels=(Channel(name="acc", data=x, unit="m/s^2",
                                      quantity="acceleration"),), sample_rate_hz=FS)
    write_recording(d / "c.h5", rec)
    return d


def test_track_order_refuses_a_speed_pinned_on_the_range_edge(constant, capsys):
    rec, out = constant / "c.h5", constant / "o.csv"
    # the line (1797 rpm) lies 7 rpm above the range: the ridge stops on the edge, 1790 rpm,
    # with a high confidence (the line's leakage); it used to be returned as the speed
    rc = main(["orders", str(rec), "--track-order", "23", "--rpm-range", "1000,1790",
               "--orders", "23", "--csv", str(out)])
    err = capsys.readouterr().err.strip().splitlines()
    assert rc == 2 and len(err) == 1, err
    assert "edge of --rpm-range 1000,1790" in err[0] and "--track-order 23" in err[0]
    assert not out.exists()
    # a range around the speed: accepted, the speed right (0.1 %: well inside one STFT bin
    # of 16 rpm, the refined speed is much closer)
    assert main(["orders", str(rec), "--track-order", "23", "--rpm-range", "1000,2400",
                 "--orders", "23", "--csv", str(out)]) == 0
    rpm = pd.read_csv(out)["rpm"]
    assert np.all(np.abs(rpm / 1797.0 - 1.0) < 1e-3)


@pytest.mark.skipif(not (REAL / "gear0_2000rpm_chan01.mat").exists(),
                    reason="real recordings absent (shared/real-data beside the clone)")
def test_track_order_on_a_wrong_range_of_the_real_gear_rig(tmp_path, capsys):
    # the real spur rig turns at 2000 rpm; searched in 5000-6000 rpm, order 23 meets the
    # third mesh harmonic (2300 Hz) at the 6000 rpm edge: a speed three times too high was
    # written with confidence 0.7
    rc = main(["orders", str(REAL / "gear0_2000rpm_chan01.mat"), "--channel", "Data1",
               "--track-order", "23", "--rpm-range", "5000,6000", "--orders", "23",
               "--csv", str(tmp_path / "o.csv")])
    err = [ln for ln in capsys.readouterr().err.strip().splitlines() if "stored more" not in ln]
    assert rc == 2 and len(err) == 1 and "5000,6000" in err[0], err
    assert not (tmp_path / "o.csv").exists()


def test_compare_warns_of_rounding_level_sim_and_torque_mismatch(tmp_path, capsys):
    import h5py

    from gearwhine.io import load_recording
    from gearwhine.io.hdf5 import write_recording_hdf5

    make_recording(tmp_path / "m.h5", fs=8192.0, duration_s=4.0)
    make_recording(tmp_path / "s.h5", fs=8192.0, duration_s=4.0, seed=2)
    meas = load_recording(tmp_path / "m.h5")
    meas = dataclasses.replace(meas, metadata={**dict(meas.metadata), "output_torque_nm": 25.0})
    write_recording_hdf5(tmp_path / "m25.h5", meas)

    def simfile(name, level, torque):
        p = tmp_path / name
        with h5py.File(p, "w") as f:
            f.attrs["format"] = "gearwhine-simulation"
            f.attrs["metadata_json"] = json.dumps({"modulation": "transfer", "model": "lumped",
                                                   "torque_nm": torque,
                                                   "housing_relative_level": level})
            write_recording_hdf5(f.create_group("recording"),
                                 load_recording(tmp_path / "s.h5"))
        return p

    def warnings_of(sim):
        assert main(["compare", "--sim", str(sim), "--measured", str(tmp_path / "m25.h5"),
                     "--out", str(tmp_path / sim.stem), "--orders", "21.6",
                     "--harmonics", "1", "--modulation", "transfer"]) == 0
        return [ln for ln in capsys.readouterr().err.splitlines() if "warning" in ln]

    quiet = warnings_of(simfile("quiet.h5", 1.8e-11, 100.0))
    assert len(quiet) == 2, quiet
    assert "rounding level (1.8e-11" in quiet[0] and "--model full" in quiet[0]
    assert "at 100 N m output torque, the measured run at 25 N m" in quiet[1]
    # a physical housing level at the run's torque: no warning
    assert warnings_of(simfile("ok.h5", 3e-4, 25.0)) == []


@pytest.fixture(scope="module")
def runup(tmp_path_factory):
    d = tmp_path_factory.mktemp("qa_runup")
    make_recording(d / "r.h5", fs=8192.0, duration_s=4.0)
    return d / "r.h5"


@pytest.mark.parametrize("argv, needle", [
    # a negative or zero top frequency: an empty (0-bin) waterfall CSV, or a traceback
    (["waterfall", "{r}", "--csv", "{o}", "--max-freq", "-5"], "max_freq_hz=-5.0"),
    (["waterfall", "{r}", "--csv", "{o}", "--max-freq", "0"], "max_freq_hz=0.0"),
    (["spectrum", "{r}", "--csv", "{o}", "--rpm", "1000", "--max-freq", "-5"], "max_freq_hz=-5.0"),
    # 0 was read as "not given" (the default used instead)
    (["orders", "{r}", "--orders", "21.6", "--csv", "{o}", "--ppr", "0"], "--ppr=0"),
    (["spectrum", "{r}", "--csv", "{o}", "--ppr", "0"], "--ppr=0"),
    (["review", "{r}", "--rrd", "{o}", "--ppr", "0"], "--ppr=0"),
    (["spectrum", "{r}", "--csv", "{o}", "--rpm", "1000", "--mesh-order", "0"], "--mesh-order=0"),
    (["spectrum", "{r}", "--csv", "{o}", "--rpm", "1000", "--sideband-spacing", "0"],
     "--sideband-spacing=0"),
    # one message per bad value ("harmonic=1 must be >= 1, n_max=-1 >= 0" blamed harmonic)
    (["sidebands", "{r}", "--csv", "{o}", "--n-max", "-1"], "error: n_max=-1 must be >= 0"),
    (["sidebands", "{r}", "--csv", "{o}", "--harmonics", "0"], "error: harmonic=0 must be >= 1"),
    # an accelerometer as the tacho: its zero crossings were read as pulses
    (["orders", "{r}", "--orders", "21.6", "--csv", "{o}", "--tacho", "acc"],
     "--tacho 'acc' is an acceleration channel"),
    (["spectrum", "{r}", "--csv", "{o}", "--tacho", "acc"],
     "--tacho 'acc' is an acceleration channel"),
    # an order given twice wrote one column silently
    (["orders", "{r}", "--orders", "21.6,43.2,21.6", "--csv", "{o}"],
     "names order 21.6 twice"),
])
def test_bad_numbers_and_channels_are_one_line_exit_2(runup, tmp_path, capsys, argv, needle):
    out = tmp_path / "out.csv"
    argv = [a.format(r=runup, o=out) for a in argv]
    assert main(argv) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and needle in err[0], err
    assert not out.exists()


def test_compare_without_speed_overlap_writes_nothing(runup, tmp_path, capsys):
    # simulated 4000-5000 rpm against a 600-3000 rpm run: exit 2 used to come after
    # order_scores.csv, resonances.csv and simulation_info.csv were written (all empty rows)
    sim = tmp_path / "s.h5"
    make_recording(sim, fs=8192.0, duration_s=4.0, rpm0=4000.0, rpm1=5000.0, seed=3)
    out = tmp_path / "cmp"
    assert main(["compare", "--sim", str(sim), "--measured", str(runup), "--out", str(out),
                 "--orders", "21.6", "--harmonics", "1"]) == 2
    err = [ln for ln in capsys.readouterr().err.strip().splitlines()
           if not ln.startswith("compare: ")]
    assert len(err) == 1 and "do not overlap" in err[0] and "measured" in err[0], err
    assert not out.exists()


def test_spectrum_says_not_above_the_floor_instead_of_minus_inf(tmp_path, capsys):
    # white noise only: the mesh bands hold the floor's energy, snr_db is -inf for some
    # (band energy below the floor's expectation); stderr said "-inf dB over the local floor"
    from gearwhine.io import Channel, Recording, write_recording

    x = np.random.default_rng(11).standard_normal(int(8 * FS))
    write_recording(tmp_path / "n.h5", Recording(channels=(Channel(
        name="acc", data=x, unit="m/s^2", quantity="acceleration"),), sample_rate_hz=FS))
    assert main(["spectrum", str(tmp_path / "n.h5"), "--rpm", "1500", "--harmonics", "1,2,3",
                 "--lines", "5,7,9,11", "--csv", str(tmp_path / "s.csv"),
                 "--png", str(tmp_path / "s.png")]) == 0
    err = capsys.readouterr().err
    snr = pd.read_csv(tmp_path / "s.lines.csv")["snr_db"]
    assert np.isneginf(snr).any()  # the case is exercised
    assert "inf dB" not in err and "not above the local floor" in err


def test_compare_brings_g_to_m_s2_and_refuses_other_units(runup, tmp_path, capsys):
    # the same numbers in g (measured) and m/s^2 (simulated) were scored 0.0 dB apart; the
    # measured side is 9.80665 times larger: -20 log10(9.80665) = -19.83 dB (0.2 dB: the
    # order-amplitude tolerance of the comparison tests)
    meas_g, sim_v = tmp_path / "g.h5", tmp_path / "v.h5"
    make_recording(meas_g, fs=8192.0, duration_s=4.0, unit="g")
    out = tmp_path / "cmp"
    assert main(["compare", "--sim", str(runup), "--measured", str(meas_g), "--out", str(out),
                 "--orders", "21.6", "--harmonics", "1"]) == 0
    err = capsys.readouterr().err
    score = pd.read_csv(out / "order_scores.csv")["mean_db_error"]
    assert abs(float(score.iloc[0]) + 20 * np.log10(9.80665)) < 0.2, (score, err)
    # a velocity simulation against an acceleration: refused, nothing written
    make_recording(sim_v, fs=8192.0, duration_s=4.0, unit="m/s")
    out2 = tmp_path / "cmp2"
    assert main(["compare", "--sim", str(sim_v), "--measured", str(meas_g), "--out", str(out2),
                 "--orders", "21.6", "--harmonics", "1"]) == 2
    err = [ln for ln in capsys.readouterr().err.strip().splitlines() if "error" in ln]
    assert len(err) == 1 and "is in m/s, the measured 'acc' in m/s^2" in err[0], err
    assert not out2.exists()


@pytest.mark.parametrize("argv", [
    ["waterfall", "{r}", "--csv", "{t}/ok.csv", "--png", "{t}/afile/x.png"],
    ["spectrum", "{r}", "--csv", "{t}/ok.csv", "--png", "{t}/afile/x.png"],
    ["orders", "{r}", "--orders", "21.6", "--csv", "{t}/afile/x.csv"],
    ["sidebands", "{r}", "--csv", "{t}/afile/x.csv"],
    ["compare", "--sim", "{r}", "--measured", "{r}", "--out", "{t}/afile/c"],
])
def test_output_under_a_file_fails_before_anything_is_written(runup, tmp_path, capsys, argv):
    # waterfall/spectrum wrote the CSV, then failed on the PNG with "[Errno 17] File exists"
    (tmp_path / "afile").write_text("not a folder")
    assert main([a.format(r=runup, t=tmp_path) for a in argv]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and f"{tmp_path}/afile is a file, not a folder" in err[0], err
    assert sorted(p.name for p in tmp_path.iterdir()) == ["afile"]


def test_spectrum_figure_in_db_re_1e6_m_s2(constant, monkeypatch, capsys):
    # the spectrum figure said "dB re 1 m/s^2" while every other figure (and the README) uses
    # dB re 1e-6 m/s^2 for acceleration
    from matplotlib.figure import Figure

    seen = {}
    save = Figure.savefig

    def spy(self, fname, *a, **k):
        ax = self.axes[0]
        seen["ylabel"] = ax.get_ylabel()
        seen["max_db"] = max(float(np.max(ln.get_ydata())) for ln in ax.get_lines()
                             if len(ln.get_ydata()) > 100)
        return save(self, fname, *a, **k)

    monkeypatch.setattr(Figure, "savefig", spy)
    assert main(["spectrum", str(constant / "c.h5"), "--rpm", "1797", "--mesh-order", "23",
                 "--png", str(constant / "s.png")]) == 0
    assert seen["ylabel"] == "dB re 1e-6 m/s^2 (rms)"
    # a unit sine: 0.7071 m/s^2 rms = 117.0 dB re 1e-6; its line (688.85 Hz) falls between
    # 1 Hz bins, so the Hann peak reads up to 1.42 dB low (scalloping loss)
    assert 117.0 - 1.45 < seen["max_db"] < 117.0 + 0.05, seen
