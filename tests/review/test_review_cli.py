"""``gearwhine review``: a recording (and a simulation) to a verified .rrd; bad input exits 2."""

from __future__ import annotations

import os
import shutil
import subprocess
import sys

import numpy as np
import pytest
import rrd_structure as S

from gearwhine.cli import main
from gearwhine.io import write_recording


def _entities(path):
    return set(S.entity_components(path))


@pytest.fixture(scope="module")
def rec_path(tmp_path_factory, runup_factory):
    p = tmp_path_factory.mktemp("review") / "runup.h5"
    write_recording(p, runup_factory(duration_s=6.0))
    return p


@pytest.fixture(scope="module")
def sim_path(rec_path):
    # a simulation file holding the recording's own harmonics as line spectra, 3 dB higher
    from gearwhine.io.simulation_h5 import Simulation, write_simulation
    from gearwhine.simulate.modulation import lines_to_grid

    speeds = np.arange(700.0, 2951.0, 25.0)
    fm = 21.6 * speeds / 60.0
    grid = np.arange(0.0, 4000.0, 2.5)
    amp = np.tile(np.array([1.0, 0.5]) / np.sqrt(2) * 10 ** (3 / 20), (speeds.size, 1))
    wf = lines_to_grid(np.stack([fm, 2 * fm], axis=1), amp, grid)
    s = speeds.size
    sim = Simulation(speed_rpm=speeds, mesh_frequency_hz=fm, carrier_frequency_hz=fm / 108,
                     freq_hz=grid, waterfall={"acc_000deg": wf, "acc_100deg": wf},
                     lw_db=np.full(s, 60.0), harmonic=np.arange(3),
                     lw_harmonic_db=np.full((s, 3), 55.0),
                     dte_harmonics=np.zeros((s, 6, 3), complex), converged=np.ones(s, bool),
                     stable=np.ones(s, bool), n_iter=np.ones(s, int), gearset_name="neufond2019")
    p = rec_path.parent / "sim.h5"
    write_simulation(p, sim)
    return p


def test_review_recording_only_writes_a_verified_rrd(rec_path, tmp_path):
    out = tmp_path / "review.rrd"
    # RERUN_STRICT=1 in a fresh interpreter: any misuse of the logging API is an error
    env = dict(os.environ, RERUN_STRICT="1")
    res = subprocess.run([sys.executable, "-m", "gearwhine.cli", "review", str(rec_path),
                          "--rrd", str(out), "--max-freq-hz", "4000"],
                         capture_output=True, text=True, env=env, timeout=300)
    assert res.returncode == 0, res.stderr
    assert "rerun " in res.stderr
    ents = _entities(out)
    assert {"/rpm", "/spectrum/measured", "/waterfall/measured/image", "/info",
            "/accel/acc_000deg/upper", "/accel/acc_100deg/lower"} <= ents
    assert "/spectrum/simulated" not in ents
    cli = shutil.which("rerun")
    if cli:
        v = subprocess.run([cli, "rrd", "verify", str(out)], capture_output=True, text=True,
                           timeout=120)
        assert v.returncode == 0, v.stderr


def test_review_with_simulation_logs_both_sides_and_scores(rec_path, sim_path, tmp_path):
    out = tmp_path / "cmp.rrd"
    assert main(["review", str(rec_path), "--sim", str(sim_path), "--rrd", str(out),
                 "--max-freq-hz", "4000", "--channel", "acc_100deg"]) == 0
    ents = _entities(out)
    assert {"/spectrum/simulated", "/waterfall/difference/image", "/scores/order_cuts",
            "/scores/waterfall"} <= ents
    assert any(e.startswith("/orders/") and e.endswith("/simulated") for e in ents)
    # the scores document says the simulation is ~3 dB above the recording for H1
    import rerun.chunk as rc

    store = rc.RrdReader(out).store()
    texts = []
    for chunk in store.stream().to_chunks():
        batch = chunk.to_record_batch()
        for i, name in enumerate(batch.schema.names):
            if name.endswith("TextDocument:text"):
                texts += [v for row in batch.column(i).to_pylist() for v in (row or [])]
    table = next(t for t in texts if t.startswith("### order_cuts"))
    row = next(ln for ln in table.splitlines() if "H1 (21.6)" in ln)
    header = next(ln for ln in table.splitlines() if ln.startswith("|"))
    cols = [c.strip() for c in header.strip("|").split("|")]
    vals = [c.strip() for c in row.strip("|").split("|")]
    mean_err = float(vals[cols.index("mean_db_error")])
    # +3 dB by construction; the STFT reads the recording within 0.3 dB (test_comparison)
    assert abs(mean_err - 3.0) < 0.3


@pytest.mark.parametrize("argv, message", [
    (["review", "{missing}", "--rrd", "{out}"], "No such file"),
    (["review", "{rec}", "--rrd", "{tmp}/x.png"], "must end in .rrd"),
    (["review", "{rec}", "--rrd", "{out}", "--channel", "nope"], "'nope'"),
    (["review", "{rec}", "--rrd", "{out}", "--tacho", "acc_000deg", "--ppr", "1"], "tacho"),
    (["review", "{rec}", "--sim", "{tmp}/none.h5", "--rrd", "{out}"], "no such simulation"),
    (["review", "{rec}", "--sim", "{rec}", "--rrd", "{out}"], "not a gearwhine simulation"),
])
def test_review_bad_input_one_line_exit_2(argv, message, rec_path, tmp_path, capsys):
    fill = {"missing": str(tmp_path / "missing.h5"), "out": str(tmp_path / "o.rrd"),
            "rec": str(rec_path), "tmp": str(tmp_path)}
    rc = main([a.format(**fill) for a in argv])
    err = capsys.readouterr().err.strip().splitlines()
    assert rc == 2
    assert err[-1].startswith("gearwhine review: error:") and message in err[-1]


def test_review_spawn_without_viewer_is_a_clear_error(rec_path, tmp_path, capsys, monkeypatch):
    import shutil as _shutil

    monkeypatch.setattr(_shutil, "which", lambda name: None)
    out = tmp_path / "s.rrd"
    assert main(["review", str(rec_path), "--rrd", str(out), "--spawn",
                 "--max-freq-hz", "4000"]) == 2
    assert out.is_file()  # the file is written first; only the viewer is missing
    assert "rerun viewer is not on PATH" in capsys.readouterr().err.splitlines()[-1]


def test_review_ids_name_the_run(rec_path, sim_path, tmp_path):
    import rerun.chunk as rc

    out = tmp_path / "review.rrd"
    assert main(["review", str(rec_path), "--sim", str(sim_path), "--rrd", str(out),
                 "--max-freq-hz", "4000", "--channel", "acc_100deg"]) == 0
    reader = rc.RrdReader(out)
    (rec,) = reader.recordings()
    assert rec.application_id == "gearwhine-review runup"
    assert rec.recording_id == "runup acc_100deg vs simulated acc_100deg"
    # PlayState.Paused == 1: the viewer opens paused at the start (not playing past it)
    assert _time_panel(reader) == {"timeline": "time", "play_state": 1}
    # --timeline rpm: the viewer opens on the rpm timeline, paused
    assert main(["review", str(rec_path), "--rrd", str(out), "--max-freq-hz", "4000",
                 "--timeline", "rpm"]) == 0
    assert _time_panel(rc.RrdReader(out))["timeline"] == "rpm"


def _time_panel(reader) -> dict:
    """The default blueprint's time-panel settings (timeline name, play state enum)."""
    (bp,) = reader.blueprints()
    got = {}
    for ch in reader.store(store=bp).stream().to_chunks():
        if ch.entity_path != "/time_panel":
            continue
        b = ch.to_record_batch()
        for i, n in enumerate(b.schema.names):
            if n.startswith("TimePanelBlueprint:"):
                vals = [v for row in b.column(i).to_pylist() for v in (row or [])]
                got[n.split(":", 1)[1]] = vals[-1]
    return {k: got[k] for k in ("timeline", "play_state")}


def test_review_screenshot_without_xvfb_is_one_clear_line(rec_path, tmp_path, capsys,
                                                          monkeypatch):
    import shutil as _shutil

    real = _shutil.which
    monkeypatch.setattr(_shutil, "which", lambda name: None if name == "xvfb-run" else real(name))
    out = tmp_path / "s.rrd"
    assert main(["review", str(rec_path), "--rrd", str(out), "--max-freq-hz", "4000",
                 "--screenshot", str(tmp_path / "s.png")]) == 2
    assert out.is_file() and not (tmp_path / "s.png").exists()
    last = capsys.readouterr().err.strip().splitlines()[-1]
    assert last.startswith("gearwhine review: error:") and "xvfb-run is not installed" in last
    assert main(["review", str(rec_path), "--rrd", str(out), "--screenshot",
                 str(tmp_path / "s.jpg")]) == 2
    assert "must end in .png" in capsys.readouterr().err.splitlines()[-1]
    assert main(["review", str(rec_path), "--rrd", str(out), "--screenshot",
                 str(tmp_path / "s.png"), "--screenshot-size", "big"]) == 2
    assert "WIDTHxHEIGHT" in capsys.readouterr().err.splitlines()[-1]


def _viewer_reason():
    from gearwhine.review.screenshot import viewer_unavailable_reason

    return viewer_unavailable_reason()


@pytest.mark.skipif(_viewer_reason() is not None,
                    reason=f"the headless viewer cannot run here: {_viewer_reason()}")
def test_review_screenshot_in_the_real_viewer(rec_path, sim_path, tmp_path):
    """The viewer renders every view: no error banner, spectra, waterfalls, difference map."""
    from PIL import Image

    from gearwhine.review.rerun_export import _MASKED_RGB, _lut

    out, png = tmp_path / "v.rrd", tmp_path / "v.png"
    # 1280 x 720: the same layout as 1920 x 1080 at less than half the software-rendering cost
    assert main(["review", str(rec_path), "--sim", str(sim_path), "--rrd", str(out),
                 "--max-freq-hz", "4000", "--screenshot", str(png),
                 "--screenshot-size", "1280x720"]) == 0
    a = np.asarray(Image.open(png).convert("RGB"))
    assert a.shape[0] >= 720 and a.shape[1] >= 1280
    flat = a.reshape(-1, 3).astype(np.int64)
    code = (flat[:, 0] << 16) | (flat[:, 1] << 8) | flat[:, 2]

    def share(rgbs) -> float:
        rgbs = np.asarray(rgbs, dtype=np.int64).reshape(-1, 3)
        return np.isin(code, (rgbs[:, 0] << 16) | (rgbs[:, 1] << 8) | rgbs[:, 2]).mean()

    # the viewer's error banner ("Can only show one text document at a time ...") is filled
    # with (56, 10, 25): the old layout had 1.4 % of the screen in that colour; none now
    assert share([(56, 10, 25)]) < 1e-4
    # both waterfall images drawn (viridis cells; old layout 1.6 %, now ~5 %), the difference
    # map with its masked cells (grey; 0.01 % before, ~1.4 % now) and its diverging colours
    assert share(_lut("viridis")) > 0.03
    assert share([_MASKED_RGB]) > 0.005
    assert share(_lut("RdBu_r")) > 0.001
    # the time-series views: the rpm trace (light grey) and the order cuts in their colours
    # (H1 blue, H2 green)
    assert share([(220, 220, 220)]) > 1e-4
    assert share([(31, 119, 180), (44, 160, 44)]) > 1e-3
    # the simulated spectrum's bars at t = 0 (the grid's first row, held from the start): orange
    # hue, which no other series has. Here two lines (H1, H2) one 50 Hz bin wide: ~0.12 % of
    # the screen (1 Hz wide bars, as before, were invisible); ~1.7 % on the virtual bench
    f = flat / 255.0
    mx, mn = f.max(axis=1), f.min(axis=1)
    sat = (mx - mn) / np.maximum(mx, 1e-9)
    hue = np.degrees(np.arctan2(np.sqrt(3) * (f[:, 1] - f[:, 2]),
                                2 * f[:, 0] - f[:, 1] - f[:, 2])) % 360
    assert ((hue > 18) & (hue < 38) & (sat > 0.6) & (mx > 0.3)).mean() > 5e-4


def _without_tacho(rec, scale_after_s=None):
    """The recording without its tacho; optionally the accelerometers faded to noise after
    ``scale_after_s`` (the mesh line lost: the tacho-less speed cannot be trusted there)."""
    import dataclasses

    rng = np.random.default_rng(11)
    chans = []
    for c in rec.channels:
        if c.quantity == "tacho":
            continue
        if scale_after_s is not None:
            t = np.arange(c.data.size) / rec.sample_rate_hz
            lost = 1e-3 * c.data + rng.normal(0.0, 0.05, c.data.size)
            c = dataclasses.replace(c, data=np.where(t < scale_after_s, c.data, lost))
        chans.append(c)
    return dataclasses.replace(rec, channels=tuple(chans))


def test_review_without_a_tacho_logs_the_speed_confidence(tmp_path, runup_factory, capsys):
    p = tmp_path / "notacho.h5"
    # 600 -> 3000 rpm over 8 s; the mesh lines vanish into the noise after 5 s (2100 rpm)
    write_recording(p, _without_tacho(runup_factory(noise=0.05), scale_after_s=5.0))
    out = tmp_path / "nt.rrd"
    assert main(["review", str(p), "--rrd", str(out), "--track-order", "21.6",
                 "--rpm-range", "400,3200", "--frame-s", "0.25"]) == 0
    err = capsys.readouterr().err
    assert "speed: tacho-less (order 21.6" in err
    warn = [ln for ln in err.splitlines() if "dropped" in ln]
    assert len(warn) == 1 and "below 0.5" in warn[0], err
    rpm, conf = [], []
    for ent, _static, cols in S.chunks(out):
        if ent == "/rpm_confidence" and "Scalars:scalars" in cols and "time" in cols:
            conf += [v[0] for v in cols["Scalars:scalars"].to_pylist()]
        if ent == "/rpm" and "Scalars:scalars" in cols and "time" in cols:
            rpm += [v[0] for v in cols["Scalars:scalars"].to_pylist()]
    conf, rpm = np.asarray(conf), np.asarray(rpm)
    assert conf.size > 50 and np.all((conf >= 0) & (conf <= 1))
    # trusted while the line is there (t < 5 s), not after: both halves are on the timeline
    n = conf.size
    assert np.median(conf[: int(0.55 * n)]) > 0.9 and np.median(conf[int(0.7 * n):]) < 0.5
    # the trusted speed is the ramp's: 600 + 300 t rpm, within 1 % where trusted
    t = np.linspace(0.0, 8.0, rpm.size, endpoint=False)
    ok = np.interp(t, np.linspace(0.0, 8.0, n, endpoint=False), conf) > 0.9
    assert ok.sum() > 0.4 * rpm.size
    assert np.max(np.abs(rpm[ok] / (600 + 300 * t[ok]) - 1)) < 0.01
    assert any(v["origin"] == "/rpm_confidence" for v in S.views(out))


def test_review_refuses_a_tacholess_speed_it_cannot_trust(tmp_path, runup_factory, capsys):
    p = tmp_path / "weak.h5"
    write_recording(p, _without_tacho(runup_factory(noise=0.05), scale_after_s=0.0))
    out = tmp_path / "w.rrd"
    assert main(["review", str(p), "--rrd", str(out), "--track-order", "21.6",
                 "--rpm-range", "400,3200"]) == 2
    err = [ln for ln in capsys.readouterr().err.splitlines() if "error" in ln]
    assert len(err) == 1 and "order 21.6" in err[0] and "ridge SNR" in err[0], err
    assert not out.exists()
    # and a tacho-less recording without --track-order/--rpm: one line naming the way out
    assert main(["review", str(p), "--rrd", str(out)]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "no tacho channel" in err[0] and not out.exists(), err
