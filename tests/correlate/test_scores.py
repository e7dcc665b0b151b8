"""Scores: common grid, order-cut errors, resonance matching, waterfall similarity,
sideband-family agreement."""

from __future__ import annotations

import numpy as np
import pandas as pd
import pytest
from numpy.testing import assert_allclose

import gearwhine.correlate as gc
from gearwhine.errors import GearwhineInputError

from .synth import linear_runup, resonance_gain

FS = 8192.0


def _runup(fn=600.0, gain=1.0, seed=0, noise=1e-3):
    t, rpm, revs = linear_runup(FS, 10.0, 600.0, 3000.0)
    o = 12.0
    x = gain * resonance_gain(o * rpm / 60, fn, 0.04) * np.sin(2 * np.pi * o * revs)
    x += 0.3 * gain * np.sin(2 * np.pi * 24.0 * revs)
    x += noise * np.random.default_rng(seed).standard_normal(t.size)
    return x, rpm


def test_common_grid_conserves_line_levels():
    # a line spectrum (simulation) and an STFT (bench) of the same sine read the same level
    t = np.arange(int(4 * FS)) / FS
    rpm = 1200.0 + 300.0 * t
    x = 2.0 * np.sin(2 * np.pi * 437.0 * t)  # off-bin for 4 Hz bins
    stft = gc.rpm_frequency_map(x, FS, rpm, freq_resolution_hz=4.0, rpm_step=50.0,
                                max_freq_hz=2000.0)
    speeds = np.arange(1300.0, 2400.0, 25.0)
    lines = gc.waterfall_from_lines(speeds, np.array([437.0, 800.0]),
                                    np.column_stack([np.full(speeds.size, 2 / np.sqrt(2)),
                                                     np.zeros(speeds.size)]),
                                    freq_resolution_hz=1.0)
    grid = gc.common_grid(stft, lines, rpm_step=50.0, axis_step=20.0)
    a = gc.to_common_grid(stft, grid)
    b = gc.to_common_grid(lines, grid)
    k = int(np.argmin(np.abs(grid.axis - 437.0)))
    assert grid.rpm.min() >= 1300.0 and grid.rpm.max() <= 2400.0
    # energy moved, not sampled: the cell holding the line reads its mean square A^2/2
    # (stft: 0.3 % is the Hann leakage outside a 20 Hz cell)
    assert_allclose(a.power[:, k], 2.0, rtol=3e-3)
    assert_allclose(b.power[:, k], 2.0, rtol=1e-12)
    with pytest.raises(GearwhineInputError, match="cannot compare"):
        gc.common_grid(stft, gc.order_map(x, FS, rpm, order_resolution=0.5, max_order=20))


def test_order_cut_scores_for_known_offset():
    x, rpm = _runup()
    m = gc.order_map(x, FS, rpm, order_resolution=0.1, max_order=40.0, rpm_step=20.0)
    m2 = gc.order_map(2 * x, FS, rpm, order_resolution=0.1, max_order=40.0, rpm_step=20.0)
    meas = gc.order_cuts(m, [12.0, 24.0])
    sim = gc.order_cuts(m2, [12.0, 24.0])
    floor = gc.noise_floor_cuts(m, meas)
    df = gc.order_cut_scores(sim, meas, noise_floor=floor)
    assert isinstance(df, pd.DataFrame)
    assert list(df["label"]) == ["12", "24"]
    # twice the signal: +6.02 dB everywhere, correlation 1
    assert_allclose(df["mean_db_error"], 20 * np.log10(2), atol=1e-6)
    assert_allclose(df["rms_db_error"], 20 * np.log10(2), atol=1e-6)
    assert_allclose(df["p95_abs_db_error"], 20 * np.log10(2), atol=1e-6)
    assert_allclose(df["correlation"], 1.0, atol=1e-9)
    # a floor above the measurement removes every point
    loud = gc.OrderCuts(orders=floor.orders, rpm=floor.rpm, time_s=floor.time_s,
                        amplitude=floor.amplitude * 1e6, bandwidth_orders=floor.bandwidth_orders,
                        method="floor")
    assert (gc.order_cut_scores(sim, meas, noise_floor=loud)["n_points"] == 0).all()


def test_resonance_scores_recover_the_shift():
    xm, rpm = _runup(fn=400.0)
    xs, _ = _runup(fn=440.0, seed=1)
    mm = gc.order_map(xm, FS, rpm, order_resolution=0.1, max_order=40.0, rpm_step=20.0)
    ms = gc.order_map(xs, FS, rpm, order_resolution=0.1, max_order=40.0, rpm_step=20.0)
    meas, sim = gc.order_cuts(mm, [12.0]), gc.order_cuts(ms, [12.0])
    # a 10 % frequency shift is 200 rpm here, at the default window's edge: widen it
    df = gc.resonance_scores(sim, meas, noise_floor=gc.noise_floor_cuts(mm, meas),
                             max_rpm_error=300.0)
    row = df.dropna(subset=["meas_rpm", "sim_rpm"]).iloc[0]
    # order 12 crosses fn at rpm = 60 fn / 12 (2000 and 2200 rpm); rpm bins of 20 and a
    # 10-rev frame smearing the peak: within 25 rpm, 5 Hz
    assert_allclose(row["meas_rpm"], 60 * 400.0 / 12, atol=25.0)
    assert_allclose(row["sim_rpm"], 60 * 440.0 / 12, atol=25.0)
    assert_allclose(row["freq_error_hz"], 40.0, atol=5.0)
    assert_allclose(row["freq_error_pct"], 10.0, atol=1.0)


def test_waterfall_similarity_identity_level_and_shift():
    t, rpm, revs = linear_runup(FS, 8.0, 900.0, 2700.0)
    rng = np.random.default_rng(3)
    noise = 1e-3 * rng.standard_normal(t.size)

    def sig(f_mode):  # a structural resonance "hump" at f_mode over a noise floor
        x = noise
        from scipy import signal as s

        b, a = s.iirpeak(f_mode, 8.0, fs=FS)
        return x + s.lfilter(b, a, 0.5 * rng.standard_normal(t.size))

    kw = dict(freq_resolution_hz=8.0, max_freq_hz=1500.0, rpm_step=100.0)
    a = gc.rpm_frequency_map(sig(800.0), FS, rpm, **kw)
    b = gc.rpm_frequency_map(sig(880.0), FS, rpm, **kw)
    grid = gc.common_grid(a, b, axis_step=8.0)
    ga, gb = gc.to_common_grid(a, grid), gc.to_common_grid(b, grid)
    same = gc.waterfall_similarity(ga, ga)
    assert_allclose(same.correlation, 1.0, atol=1e-12)
    assert_allclose(same.mean_error_db, 0.0, atol=1e-12)
    up = gc.PowerMap(rpm=ga.rpm, axis=ga.axis, axis_kind="freq", power=ga.power * 10 ** 0.3,
                     resolution=ga.resolution)
    s3 = gc.waterfall_similarity(up, ga)
    assert_allclose(s3.mean_error_db, 3.0, atol=1e-9)
    assert_allclose(np.nanmax(s3.level_error_db), 3.0, atol=1e-9)
    # the mode sits 80 Hz higher in the "sim" b: it must move down by 80 Hz to match a
    sh = gc.waterfall_similarity(gb, ga, max_shift=200.0)
    assert_allclose(sh.shift, -80.0, atol=8.0)  # one cell
    assert sh.shift_correlation >= sh.correlation
    assert list(sh.to_frame().columns) == ["n_cells", "correlation", "mean_db_error",
                                           "rms_db_error", "shift_hz", "shift_correlation"]


def test_sideband_scores_identity_and_offset():
    kin = gc.PlanetaryKinematics(z_sun=27, z_ring=108, n_planets=3)
    speeds = np.linspace(600.0, 3000.0, 25)
    rpm_c = kin.convert_rpm(speeds, "sun", "carrier")
    q = np.arange(100, 117)
    amp = np.where(q % 3 == 0, 1.0 / (1 + np.abs(q - 108)), 1e-4)
    A = np.broadcast_to(amp, (speeds.size, q.size))
    f = q[None, :] * rpm_c[:, None] / 60
    om = gc.order_map_from_lines(rpm_c, f, A, order_resolution=0.25, max_order=130.0)
    om2 = gc.order_map_from_lines(rpm_c, f, 2 * A, order_resolution=0.25, max_order=130.0)
    meas = gc.sideband_family(om, kin, reference="carrier", n_max=6)
    sim = gc.sideband_family(om2, kin, reference="carrier", n_max=6)
    lines = gc.sideband_scores(sim, meas)
    assert_allclose(lines["mean_db_error"], 20 * np.log10(2), atol=1e-9)
    summ = gc.sideband_summary(sim, meas)
    assert_allclose(summ["ser_db_error"], 0.0, atol=1e-9)
    assert_allclose(summ["shape_correlation"], 1.0, atol=1e-9)
    # the strongest lines are exactly the ones theory lets survive
    assert summ["meas_top_survive"].iloc[0] == 1.0 and summ["top_overlap"].iloc[0] == 1.0


def test_resonance_scores_do_not_pair_unrelated_peaks_by_default():
    # measured resonance crossed at 60 * 300 / 12 = 1500 rpm, simulated at 60 * 520 / 12 =
    # 2600 rpm: a 73 % frequency error is a different mode, not a shifted one
    xm, rpm = _runup(fn=300.0)
    xs, _ = _runup(fn=520.0, seed=1)
    kw = dict(order_resolution=0.1, max_order=40.0, rpm_step=20.0)
    mm, ms = gc.order_map(xm, FS, rpm, **kw), gc.order_map(xs, FS, rpm, **kw)
    meas, sim = gc.order_cuts(mm, [12.0]), gc.order_cuts(ms, [12.0])
    floor = gc.noise_floor_cuts(mm, meas)
    df = gc.resonance_scores(sim, meas, noise_floor=floor)
    # the default 200 rpm window: the measured peak stays unmatched, the simulated one is
    # reported on its own row
    assert df["meas_rpm"].notna().sum() == 1 and df["sim_rpm"].notna().sum() == 1
    assert df.dropna(subset=["meas_rpm", "sim_rpm"]).empty
    assert_allclose(df["meas_rpm"].dropna().iloc[0], 1500.0, atol=25.0)  # bins, frame smear
    # without a window the nearest-peak rule pairs them (what the default prevents)
    anyw = gc.resonance_scores(sim, meas, noise_floor=floor, max_rpm_error=None)
    paired = anyw.dropna(subset=["meas_rpm", "sim_rpm"])
    assert len(paired) == 1
    assert_allclose(paired["rpm_error"].iloc[0], 1100.0, atol=50.0)


def _families(sim_scale, cancelled_sim):
    kin = gc.PlanetaryKinematics(z_sun=27, z_ring=108, n_planets=3)
    speeds = np.linspace(600.0, 3000.0, 25)
    rpm_c = kin.convert_rpm(speeds, "sun", "carrier")
    q = np.arange(100, 117)
    strong = q % 3 == 0
    amp = np.where(strong, 1.0 / (1 + np.abs(q - 108)), 1e-4)
    f = q[None, :] * rpm_c[:, None] / 60
    kw = dict(order_resolution=0.25, max_order=130.0)
    meas_a = np.broadcast_to(amp, (speeds.size, q.size))
    sim_a = np.broadcast_to(np.where(strong, sim_scale * amp, cancelled_sim), meas_a.shape)
    om = gc.order_map_from_lines(rpm_c, f, meas_a, **kw)
    om2 = gc.order_map_from_lines(rpm_c, f, sim_a, **kw)
    return (gc.sideband_family(om2, kin, reference="carrier", n_max=6),
            gc.sideband_family(om, kin, reference="carrier", n_max=6))


def test_sideband_scores_read_cancelled_lines_at_the_measured_floor():
    # the simulation cancels every line the bench shows at 1e-4 (its noise) exactly: zero
    sim, meas = _families(2.0, 0.0)
    assert np.all(sim.amplitude[:, np.asarray(sim.theory.offsets) % 3 != 0] == 0.0)
    lines = gc.sideband_scores(sim, meas)
    gone = ~lines["sim_present"].to_numpy()
    strong = lines["offset"].to_numpy() % 3 == 0
    # exactly the cancelled lines are flagged absent; the others keep their 6.02 dB error
    np.testing.assert_array_equal(gone, ~strong)
    assert_allclose(lines.loc[~gone, "mean_db_error"], 20 * np.log10(2), atol=1e-9)
    # every number is finite except the correlation of the absent lines (not -6000 dB):
    # read at the default floor (the weakest measured line, 1e-4 = -80 dB), they cost
    # floor - measured = 0 dB here
    num = lines[["sim_mean_db", "mean_db_error", "rms_db_error"]].to_numpy()
    assert np.all(np.isfinite(num))
    assert_allclose(lines.loc[gone, "sim_mean_db"], -80.0, atol=1e-9)
    assert_allclose(lines.loc[gone, "mean_db_error"], 0.0, atol=1e-9)
    assert lines.loc[gone, "correlation"].isna().all()
    # an explicit, lower floor (1e-5 rms): a missing line costs floor - measured = -20 dB
    # (a 120 dB dynamic range, so the -80 dB default clip below the strongest line, 1.0,
    # does not hide it)
    low = gc.sideband_scores(sim, meas, noise_floor=1e-5, dynamic_range_db=120.0)
    assert_allclose(low.loc[gone, "mean_db_error"], -20.0, atol=1e-9)
    assert_allclose(low.loc[~gone, "mean_db_error"], 20 * np.log10(2), atol=1e-9)
    # a weak but present simulated line (below the floor) is also read at the floor
    weak_sim, _ = _families(2.0, 1e-6)
    weak = gc.sideband_scores(weak_sim, meas, noise_floor=1e-5, dynamic_range_db=120.0)
    np.testing.assert_array_equal(~weak["sim_present"].to_numpy(), ~strong)
    assert_allclose(weak.loc[gone, "mean_db_error"], -20.0, atol=1e-9)
    with pytest.raises(GearwhineInputError, match="noise_floor"):
        gc.sideband_scores(sim, meas, noise_floor=np.ones(3))
