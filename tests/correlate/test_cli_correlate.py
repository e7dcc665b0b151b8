"""The correlate CLI as a user runs it: orders, waterfall, sidebands, compare, bad input."""

from __future__ import annotations

import numpy as np
import pandas as pd
import pytest
from numpy.testing import assert_allclose

from gearwhine.cli import main

from .synth import make_recording

AMPS = (1.0, 0.4)


@pytest.fixture(scope="module")
def recs(tmp_path_factory):
    d = tmp_path_factory.mktemp("rec")
    meas = d / "meas.h5"
    sim = d / "sim.h5"
    # noise 40 dB below the weaker order's rms
    make_recording(meas, fs=8192.0, duration_s=8.0, noise=0.4 / np.sqrt(2) * 1e-2)
    # for compare: a resonance at 700 Hz in both, so the order cuts have a shape to correlate
    res = (700.0, 0.05)
    make_recording(d / "meas_r.h5", fs=8192.0, duration_s=8.0, resonance=res,
                   noise=0.4 / np.sqrt(2) * 1e-2)
    make_recording(sim, fs=8192.0, duration_s=8.0, amps=(2.0, 0.4), seed=2, resonance=res,
                   noise=0.4 / np.sqrt(2) * 1e-2)
    return d, meas, sim


def _levels_ok(df, cols):
    for c, a in zip(cols, AMPS, strict=True):
        # rms in the channel's unit, within the 0.2 dB
        db = 20 * np.log10(df[c].to_numpy() / (a / np.sqrt(2)))
        assert np.max(np.abs(db)) < 0.2, (c, db)


def test_orders_cot_csv(recs, capsys):
    d, meas, _ = recs
    out = d / "o.csv"
    rc = main(["orders", str(meas), "--channel", "acc", "--tacho", "tacho", "--ppr", "1",
               "--orders", "21.6,43.2", "--csv", str(out)])
    assert rc == 0
    df = pd.read_csv(out, dtype={"rpm": float})
    assert list(df.columns) == ["rpm", "21.6", "43.2"]  # headed by the orders as given
    assert df["rpm"].min() >= 600 and df["rpm"].max() <= 3000
    _levels_ok(df, ["21.6", "43.2"])


def test_orders_vkf_and_carrier_reference(recs):
    d, meas, _ = recs
    out = d / "v.csv"
    assert main(["orders", str(meas), "--orders", "21.6,43.20", "--method", "vkf",
                 "--bandwidth", "3", "--csv", str(out)]) == 0
    df = pd.read_csv(out)
    assert list(df.columns) == ["rpm", "21.6", "43.20"]
    _levels_ok(df.iloc[2:-2], ["21.6", "43.20"])  # the filter's first/last 2 bins aside
    out2 = d / "c.csv"
    assert main(["orders", str(meas), "--reference", "carrier", "--orders", "108",
                 "--rpm-step", "2", "--csv", str(out2)]) == 0
    c = pd.read_csv(out2)
    assert_allclose(c["rpm"].to_numpy() * 5, c["rpm"].to_numpy() * 135 / 27, rtol=1e-12)
    db = 20 * np.log10(c["108"].to_numpy() / (AMPS[0] / np.sqrt(2)))
    assert np.max(np.abs(db)) < 0.2  # mesh = carrier order 108 = sun order 21.6


def test_orders_tacholess_and_teeth(recs):
    d, meas, _ = recs
    out = d / "t.csv"
    # no tacho: follow the mesh order itself (ridge + phase refinement)
    assert main(["orders", str(meas), "--track-order", "21.6", "--rpm-range", "500,3100",
                 "--orders", "21.6,43.2", "--csv", str(out)]) == 0
    df = pd.read_csv(out)
    _levels_ok(df.iloc[1:-1], ["21.6", "43.2"])  # end rows: the ridge's first/last frames
    # plain tooth counts instead of the gear set: ZS,ZR,N
    out2 = d / "t2.csv"
    assert main(["orders", str(meas), "--teeth", "27,108,3", "--reference", "mesh",
                 "--orders", "1,2", "--csv", str(out2)]) == 0
    m = pd.read_csv(out2)
    assert list(m.columns) == ["rpm", "1", "2"]
    _levels_ok(m, ["1", "2"])


def test_waterfall_png_and_csv(recs):
    d, meas, _ = recs
    png, csv = d / "w.png", d / "w.csv"
    assert main(["waterfall", str(meas), "--png", str(png), "--csv", str(csv),
                 "--orders", "21.6", "--max-freq", "2000", "--rpm-step", "50"]) == 0
    assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    df = pd.read_csv(csv)
    assert df.columns[0] == "rpm" and float(df.columns[-1]) <= 2000.0
    assert main(["waterfall", str(meas), "--kind", "order", "--max-order", "50",
                 "--png", str(d / "wo.png")]) == 0


def test_sidebands_csv(recs):
    d, meas, _ = recs
    out = d / "sb.csv"
    assert main(["sidebands", str(meas), "--csv", str(out), "--n-max", "4"]) == 0
    df = pd.read_csv(out)
    assert list(df.columns[:3]) == ["rpm", "energy_ratio_h1", "asymmetry_h1"]
    assert [c for c in df.columns[3:]] == [str(q) for q in range(104, 113)]
    lines = pd.read_csv(d / "sb.lines.csv")
    assert list(lines.loc[lines["theory"] == "survives", "carrier_order"]) == [105, 108, 111]
    # the synthetic mesh order 21.6 = carrier order 108 holds the energy
    assert lines.loc[lines["carrier_order"] == 108, "mean_level_db"].iloc[0] > \
        lines["mean_level_db"].drop(index=lines.index[lines["carrier_order"] == 108]).max() + 20


def test_compare_writes_scores_and_figures(recs):
    import h5py

    from gearwhine.io import load_recording
    from gearwhine.io.hdf5 import write_recording_hdf5

    d, meas, sim = recs
    # a simulation file holding its simulated recording under /recording
    simfile = d / "simulation.h5"
    with h5py.File(simfile, "w") as f:
        f.attrs["format"] = "gearwhine-simulation"
        write_recording_hdf5(f.create_group("recording"), load_recording(sim))
    for source in (str(sim), str(simfile), f"{simfile}:recording"):
        out = d / ("cmp_" + str(abs(hash(source))))
        assert main(["compare", "--sim", source, "--measured", str(d / "meas_r.h5"),
                     "--out", str(out),
                     "--orders", "21.6,43.2", "--harmonics", "1"]) == 0
        for name in ("order_scores.csv", "resonances.csv", "waterfall_similarity.csv",
                     "sideband_scores.csv", "sideband_summary.csv", "order_cuts.png",
                     "waterfalls.png"):
            assert (out / name).exists(), name
        sc = pd.read_csv(out / "order_scores.csv")
        # the simulation has twice the first order: +6.02 dB, the second order equal (0.2 dB:
        # the order-amplitude tolerance), and the same resonance shape (correlation ~ 1)
        assert_allclose(sc["mean_db_error"], [20 * np.log10(2), 0.0], atol=0.2)
        assert_allclose(sc["correlation"], 1.0, atol=0.01)
        res = pd.read_csv(out / "resonances.csv").dropna(subset=["rpm_error"])
        assert len(res) >= 1
        assert_allclose(res["freq_error_hz"], 0.0, atol=10.0)  # same mode: < 2 bins


@pytest.mark.parametrize("argv, needle", [
    (["orders", "{meas}", "--channel", "nope", "--orders", "21.6", "--csv", "{d}/x.csv"],
     "nope"),
    (["orders", "{meas}", "--tacho", "missing", "--orders", "21.6", "--csv", "{d}/x.csv"],
     "missing"),
    (["orders", "{meas}", "--orders", "21.6,abc", "--csv", "{d}/x.csv"], "--orders"),
    (["orders", "{d}/absent.h5", "--orders", "21.6", "--csv", "{d}/x.csv"], "absent.h5"),
    (["orders", "{meas}", "--tacho", "acc", "--orders", "21.6", "--csv", "{d}/x.csv",
      "--method", "vkf", "--bandwidth-unit", "order"], "vkf"),
    (["waterfall", "{meas}"], "--png"),
    (["orders", "{meas}", "--teeth", "27,108", "--orders", "1", "--csv", "{d}/x.csv"],
     "--teeth"),
    (["orders", "{meas}", "--track-order", "21.6", "--orders", "1", "--csv", "{d}/x.csv"],
     "--rpm-range"),
    (["compare", "--sim", "{d}/absent.h5", "--measured", "{meas}", "--out", "{d}/c"],
     "absent.h5"),
])
def test_bad_input_is_one_line_exit_2(recs, capsys, argv, needle):
    d, meas, _ = recs
    argv = [a.format(meas=meas, d=d) for a in argv]
    assert main(argv) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and needle in err[0], err


def test_orders_from_a_campaign_store_run(recs):
    # REC may be STORE.h5:RUN (H1's campaign store): import one run, then analyse it
    d, meas, _ = recs
    camp = d / "camp"
    camp.mkdir()
    (camp / "run.h5").write_bytes(meas.read_bytes())
    (camp / "campaign.toml").write_text(
        'schema_version = 1\n[campaign]\nname = "correlate-test"\nsynthetic = true\n'
        'gearset = "bundled:neufond2019"\n[bench]\nname = "synthetic"\n'
        '[defaults.tacho]\nchannel = "tacho"\npulses_per_rev = 1\nshaft = "sun"\n'
        '[[runs]]\nname = "r1"\nfile = "run.h5"\noutput_torque_nm = 500.0\n'
        'direction = "run-up"\ndate = 2026-12-01T09:00:00\nsample_rate_hz = 8192.0\n')
    store = d / "store.h5"
    assert main(["campaign", "import", str(camp), "--store", str(store)]) == 0
    out = d / "store.csv"
    assert main(["orders", f"{store}:r1", "--orders", "21.6,43.2", "--csv", str(out)]) == 0
    _levels_ok(pd.read_csv(out), ["21.6", "43.2"])
