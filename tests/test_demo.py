"""``gearwhine demo --quick``: the main job end to end on a reduced configuration.

The reduced configuration keeps every stage (campaign import, excitation, full modal basis,
spectral run-up, modulation, sound power, analysis of the virtual-bench run, scores, report,
Rerun file) and cuts the sweep to 27 speeds and one run. Most of its time is the FE modal
basis, hence the ``slow`` marker; a second run reads that basis from the cache.
"""

from __future__ import annotations

import base64
import re
import shutil
import subprocess

import numpy as np
import pandas as pd
import pytest

from gearwhine.cli import main


@pytest.mark.slow
def test_demo_quick_end_to_end(tmp_path, capsys):
    out = tmp_path / "demo"
    assert main(["demo", "--out", str(out), "--quick"]) == 0
    err = capsys.readouterr().err
    assert "demo: headline runup-100Nm" in err and f"rerun {out / 'review.rrd'}" in err

    # the report: offline, with the overlay figure and the score tables
    html = (out / "report.html").read_text(encoding="utf-8")
    imgs = re.findall(r'<img alt="([^"]*)" src="data:image/png;base64,([A-Za-z0-9+/=]+)"', html)
    assert any(alt.startswith("Waterfalls of runup-100Nm") for alt, _ in imgs)
    assert all(base64.b64decode(b).startswith(b"\x89PNG") for _, b in imgs)
    assert "Synthetic data." in html and "summary (per run and sensor)" in html
    assert not re.search(r'(src|href)="(https?:)?//', html)
    # --quick is marked reduced; the level reference is in the table headers; no pandas index
    assert "[reduced] gearwhine demo" in html and "REDUCED CONFIGURATION" in html
    assert "meas_level_db [dB re 1e-6 m/s^2]" in html or "meas_mean_db [dB re 1e-6 m/s^2]" in html
    assert '<th></th>' not in html and "<th>run</th>" in html

    # the figures as PNG files
    for name in ("order_cuts.png", "sidebands.png", "campbell.png", "acoustic_power.png",
                 "waterfall_runup-100Nm_acc_000deg.png"):
        assert (out / name).read_bytes().startswith(b"\x89PNG"), name

    # scores.csv: every sensor of the run, the four tables, finite headline values
    scores = pd.read_csv(out / "scores.csv")
    assert set(scores["sensor"]) == {"acc_000deg", "acc_100deg"}
    assert {"order_cuts", "waterfall", "sideband_summary"} <= set(scores["table"])
    corr = scores[(scores["table"] == "waterfall") & (scores["metric"] == "correlation")]
    assert corr["value"].between(-1, 1).all() and len(corr) == 2
    # one level convention: absolute sideband levels in dB re 1e-6 m/s^2 (a housing
    # acceleration of 1e-4..10 m/s^2 rms is 40..140 dB re 1e-6 m/s^2, never negative)
    lev = scores[scores["metric"] == "meas_mean_db"]
    assert (lev["unit"] == "dB re 1e-6 m/s^2").all() and lev["value"].between(20, 160).all()
    assert set(scores.loc[scores["metric"] == "mean_db_error", "unit"]) == {"dB"}
    # the default fixed-frame transfer on the bundled (axisymmetric) housing: the simulated
    # sideband families hold exactly the lines theory keeps for identical, equally spaced
    # planets, n = 0, +-3, +-6 (carrier orders = 0 mod 3); the others are absent
    sb = scores[(scores["table"] == "sidebands") & (scores["metric"] == "sim_present")]
    kept = sb["item"].astype(float).astype(int) % 3 == 0
    assert len(sb) == 2 * 2 * 13 and kept.sum() == 2 * 2 * 5  # 2 sensors x H1, H2 x offsets
    assert (sb.loc[kept, "value"] == 1.0).all() and (sb.loc[~kept, "value"] == 0.0).all()
    html_text = (out / "report.html").read_text(encoding="utf-8")
    assert "fixed-frame transfer (--modulation transfer)" in html_text
    assert "predate" not in html_text  # the bench has the simulation's physics (BENCH_NOTE)

    # simulation and virtual bench agree, within what the bench's as-built differences make.
    # The bench computes the same physics independently (time integration, moving loads
    # through the housing modes); what differs is its structure (modes 1-2 % lower, damping
    # x1.25: a resonance crossing 1.9 dB lower and 1-2 % earlier in speed), its pin-position
    # errors (load sharing 0.32 / 0.43 / 0.25), run-out, speed ripple and noise. Measured
    # (2026-12-16, 15 kHz bases): order cuts H1, H3, H4 -0.2 to -1.3 dB, correlation
    # 0.85-1.00. A bench with another housing path (its former planet-to-sensor weights)
    # scored -22 to -35 dB with negative correlations: 6 dB and 0.8 tell the two apart with
    # margin
    oc = scores[scores["table"] == "order_cuts"].pivot_table(
        index=["sensor", "item"], columns="metric", values="value")
    assert len(oc) == 2 * 4
    sbt = scores[scores["table"] == "sidebands"].pivot_table(
        index=["sensor", "item"], columns="metric", values="value")
    for (sensor, item), err in oc["mean_db_error"].items():
        if not item.startswith("H2 "):
            assert abs(err) < 6.0, (sensor, item, err)
            assert oc.loc[(sensor, item), "correlation"] > 0.8, (sensor, item)
            continue
        # H2: the bench's pin errors put its n = +-1 carrier-order sidebands ~10 dB above its
        # mesh line (81 against 71 dB, measured); they fall inside the 50 Hz order-cut band
        # (+-1, +-2 carrier orders are 10-20 Hz away at 3000 rpm), and the perfect design set
        # cancels them. The cut's deficit may be as large as that excess of the bench's band
        # over its mesh line, not more (+6 dB as for the other harmonics), and their own
        # speed dependence lowers the cut's correlation (0.74-0.77 measured); the mesh line
        # itself (n = 0) is held to 4 dB and a correlation of 0.9 below with the kept
        # sidebands, which resolve it from its neighbours
        fam = sbt.loc[sensor]
        fam = fam[(fam["harmonic"] == 2.0) & (fam["offset"].abs() <= 2)]
        p = 10.0 ** (fam["meas_mean_db"] / 10.0)
        excess = 10.0 * np.log10(p.sum() / p[fam["offset"] == 0].sum())
        assert excess > 3.0 and -(excess + 6.0) < err < 6.0, (sensor, err, excess)
    # the planet-pass lines the kinematics keep (n = 0, +-3, +-6 around H1 and H2) on both
    # sides: within 4 dB (measured -0.8 to -2.2 dB: the as-built damping and unequal load
    # sharing; the bench of main before issues 10 and 12 against today's simulation, a
    # physics mismatch of its own, gave -3.1 to -4.8 dB and fails) and with the same speed
    # dependence (measured correlations 0.96-1.00)
    kept_sb = sbt[sbt["theory_factor"] == 1.0]
    assert len(kept_sb) == 2 * 2 * 5
    assert (kept_sb["mean_db_error"].abs() < 4.0).all(), kept_sb["mean_db_error"]
    assert (kept_sb["correlation"] > 0.9).all(), kept_sb["correlation"]
    # on the bench the kinematics put the strongest lines of H1's family at n = 0, +-3, +-6
    # (carrier orders 102, 105, 108, 111, 114); its sub-micron pin errors add the others
    # below them (measured: 7.3 dB below the weakest kept line)
    for sensor in ("acc_000deg", "acc_100deg"):
        h1 = sbt.loc[sensor]
        h1 = h1[h1["harmonic"] == 1.0]
        top5 = h1["meas_mean_db"].nlargest(5).index.astype(float).astype(int)
        assert sorted(top5) == [102, 105, 108, 111, 114], (sensor, list(top5))

    # the simulation file reads back, the Rerun file verifies
    from gearwhine.io.simulation_h5 import read_simulation

    sim = read_simulation(out / "sim_100Nm.h5")
    assert set(sim.waterfall) == {"acc_000deg", "acc_100deg"} and sim.speed_rpm.size == 27
    import rerun.chunk as rc

    summary = rc.RrdReader(out / "review.rrd").store().summary()
    assert "/spectrum/simulated" in summary and "/scores/summary" in summary
    # a second run reads the modal basis from the cache (the session's, tests/conftest.py)
    assert main(["demo", "--out", str(tmp_path / "warm"), "--quick"]) == 0
    err = capsys.readouterr().err
    assert "modes below 15000 Hz from the cache" in err, err
    cli = shutil.which("rerun")
    if cli:
        v = subprocess.run([cli, "rrd", "verify", str(out / "review.rrd")], capture_output=True,
                           text=True, timeout=120)
        assert v.returncode == 0, v.stderr


def test_demo_bad_input_exits_2(tmp_path, capsys):
    assert main(["demo", "--out", str(tmp_path), "--campaign", str(tmp_path / "nope")]) == 2
    assert "campaign" in capsys.readouterr().err.splitlines()[-1]
    assert main(["demo", "--out", str(tmp_path), "--speeds-rpm", "3000:100:0"]) == 2
    assert "--speeds-rpm" in capsys.readouterr().err.splitlines()[-1]
    assert main(["demo", "--out", str(tmp_path), "--runs", "runup-999Nm"]) == 2
    assert "runup-999Nm" in capsys.readouterr().err.splitlines()[-1]
    assert main(["demo", "--out", str(tmp_path), "--modal", str(tmp_path / "m.h5")]) == 2
    assert "m.h5: no such file" in capsys.readouterr().err.splitlines()[-1]
    # an output folder under a file: one line naming it (was the raw "[Errno 20]" text)
    (tmp_path / "afile").write_text("x")
    assert main(["demo", "--out", str(tmp_path / "afile" / "d")]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "afile is a file, not a folder" in err[0], err


def test_find_campaign_points_at_the_source_tree():
    from gearwhine.review.demo import CAMPAIGN_NAME, find_campaign

    folder = find_campaign()
    assert folder.name == CAMPAIGN_NAME and (folder / "campaign.toml").is_file()


@pytest.mark.slow
def test_prefetched_excitation_is_the_one_computed_in_process(tmp_path, monkeypatch):
    # the demo computes the other torques' excitations in a worker process while the main one
    # does the headline run; they reach it through the cache. A short configuration (H1..H3
    # at 2500 rpm below 2 kHz) keeps it cheap; the worker's entry must be a hit and equal, bit
    # for bit, to the excitation computed here (same code, single-threaded BLAS in CI)
    from numpy.testing import assert_array_equal

    from gearwhine.io.cache import cached_excitation
    from gearwhine.io.sector_cache import sector_influence_cached
    from gearwhine.review.demo import _prefetch_excitations
    from gearwhine.simulate.excitation import compute_excitation
    from gearwhine.simulate.gearset import load_gearset
    from gearwhine.simulate.runup import converged_sampling

    monkeypatch.setenv("GEARWHINE_CACHE", str(tmp_path))
    speeds = np.array([2500.0, 3000.0])
    pool, pending = _prefetch_excitations("neufond2019", [50.0], speeds, 2000.0,
                                          use_cache=True)
    if pool is None:
        pytest.skip("one CPU: the demo runs every excitation in turn")
    try:
        assert pending[50.0].result(timeout=300) > 0
    finally:
        pool.shutdown()
    gs = load_gearset("neufond2019")
    positions, n_conv, _ = converged_sampling(gs, speeds, 2000.0)
    kw = dict(torque_nm=50.0, n_positions=positions, n_harmonics_converged=n_conv,
              body_influence=sector_influence_cached)
    events: list = []
    got = cached_excitation(gs, on_event=events.append, **kw)
    assert [e.status for e in events] == ["hit"]
    ref = compute_excitation(gs, **kw)
    for name in ("ste_m", "k_mesh_n_per_m", "load_n"):
        assert_array_equal(getattr(got, name), getattr(ref, name), err_msg=name)
    # without the cache (--no-cache) nothing runs aside: every excitation in turn
    assert _prefetch_excitations("neufond2019", [50.0], speeds, 2000.0,
                                 use_cache=False) == (None, {})
