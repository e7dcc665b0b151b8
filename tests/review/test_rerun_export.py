"""The Rerun review recording, headless: strict mode, read back, ``rerun rrd verify``."""

from __future__ import annotations

import shutil
import subprocess

import numpy as np
import pandas as pd
import pytest
from numpy.testing import assert_allclose

from gearwhine.errors import GearwhineInputError
from gearwhine.review import rerun_export as X


@pytest.fixture
def strict_rerun():
    import rerun as rr

    # RERUN_STRICT=1 in-process: any misuse of the logging API raises instead of warning
    rr.set_strict_mode(True)
    yield rr
    rr.set_strict_mode(False)


def _summary(path):
    import rerun.chunk as rc

    reader = rc.RrdReader(path)
    assert len(reader.recordings()) == 1 and len(reader.blueprints()) == 1
    return reader.store().summary().splitlines()


def test_minmax_envelope_keeps_peaks():
    fs = 1000.0
    x = np.zeros(1000)
    x[123] = 5.0
    x[877] = -3.0
    t, lo, hi = X.minmax_envelope(x, fs, n_points=10)
    assert t.size == 10
    # each block of 100 samples: the impulse survives decimation exactly
    assert hi[1] == 5.0 and lo[8] == -3.0 and hi.sum() == 5.0 and lo.sum() == -3.0
    assert_allclose(t[0], 49.5 / fs, rtol=1e-12)


def test_time_at_rpm_run_up_and_run_down():
    t = np.linspace(0.0, 10.0, 101)
    up = 300.0 + 270.0 * t
    assert_allclose(X.time_at_rpm(t, up, [300.0, 1650.0, 3000.0]), [0.0, 5.0, 10.0],
                    rtol=0, atol=1e-12)
    assert np.isnan(X.time_at_rpm(t, up, [3100.0])).all()
    down = up[::-1]
    assert_allclose(X.time_at_rpm(t, down, [3000.0, 1650.0, 300.0]), [0.0, 5.0, 10.0],
                    rtol=0, atol=1e-12)
    # jitter backwards does not move the cursor back in time: the running maximum is used
    jit = up.copy()
    jit[50] = jit[48]
    assert X.time_at_rpm(t, jit, [1650.0])[0] >= 4.9


def test_export_layout_timelines_and_verify(tmp_path, strict_rerun):
    fs = 500.0
    t = np.arange(0.0, 10.0, 1.0 / fs)
    rpm = 300.0 + 270.0 * t
    rows = np.linspace(300.0, 3000.0, 28)
    f = np.linspace(0.0, 1000.0, 64)
    r, fq = np.meshgrid(rows, f, indexing="ij")
    meas = 1e-4 + np.exp(-(((fq - 21.6 * r / 60.0) / 20.0) ** 2))
    env = X.minmax_envelope(np.sin(t), fs, n_points=200)
    scores = pd.DataFrame({"mean_db": [0.5]}, index=pd.Index(["21.6"], name="order"))
    out = X.export_review_rrd(
        tmp_path / "review.rrd", time_s=t, rpm=rpm, envelopes={"acc_0": env},
        speed_rpm=rows, freq_hz=f, measured=meas, simulated=2 * meas,
        cuts_rpm_measured=rows, cuts_measured={"H1": meas.max(axis=1)},
        cuts_rpm_simulated=rows, cuts_simulated={"H1": 2 * meas.max(axis=1)},
        scores={"order cuts": scores}, info_markdown="# run\nsynthetic",
        series={"Lw [dB]": (rows, 60.0 + 0.001 * rows)},
    )
    lines = _summary(out)
    ents = {ln.split()[0] for ln in lines}
    for e in ("/rpm", "/accel/acc_0/upper", "/accel/acc_0/lower", "/spectrum/measured",
              "/spectrum/simulated", "/waterfall/measured", "/waterfall/simulated",
              "/waterfall/difference", "/waterfall/measured/cursor", "/waterfall_db/measured",
              "/orders/H1/measured", "/orders/H1/simulated", "/scores/order_cuts", "/info",
              "/series/Lw__dB"):
        assert e in ents, e
    # both timelines index the rpm trace and the spectra; one spectrum per waterfall row
    rpm_line = next(ln for ln in lines if ln.startswith("/rpm ") and "static=False" in ln)
    assert f"rows={t.size}" in rpm_line and "'rpm'" in rpm_line and "'time'" in rpm_line
    n_spec = sum(int(ln.split("rows=")[1].split()[0]) for ln in lines
                 if ln.startswith("/spectrum/measured "))
    assert n_spec == rows.size
    # no wall-clock timeline: the file depends on the data only
    assert not any("log_time" in ln for ln in lines)
    rerun_cli = shutil.which("rerun")
    if rerun_cli is None:
        pytest.skip("rerun CLI not on PATH")
    res = subprocess.run([rerun_cli, "rrd", "verify", str(out)], capture_output=True, text=True,
                         timeout=120)
    assert res.returncode == 0, res.stderr


def test_export_measured_only_and_spectrum_values(tmp_path, strict_rerun):
    import rerun.chunk as rc

    t = np.linspace(0.0, 1.0, 11)
    rows = np.array([1000.0, 2000.0])
    f = np.array([100.0, 200.0, 300.0])
    meas = np.array([[1.0, 1e-3, 1e-3], [1e-3, 1.0, 1e-3]])
    out = X.export_review_rrd(tmp_path / "m.rrd", time_s=t, rpm=1000 + 1000 * t,
                              speed_rpm=rows, freq_hz=f, measured=meas)
    store = rc.RrdReader(out).store()
    ents = {ln.split()[0] for ln in store.summary().splitlines()}
    assert "/spectrum/measured" in ents and "/spectrum/simulated" not in ents
    chunks = [c for c in store.stream().to_chunks() if "/spectrum/measured" in repr(c)]
    batch = chunks[0].to_record_batch()
    cols = {name: batch.column(i) for i, name in enumerate(batch.schema.names)}
    val_col = next(v for k, v in cols.items() if k.endswith("BarChart:values"))
    spectra = {int(r): np.asarray(v[0]["buffer"], dtype=float)
               for r, v in zip(cols["rpm"].to_pylist(), val_col.to_pylist(), strict=True)}
    # spectrum rows in dB re 1e-6: 120 dB at each row's peak, the 1e-3 floor (60 dB) sits at
    # the bottom of the 60 dB scale; float32 storage, hence 1e-4 dB
    assert_allclose(spectra[1000], [120.0, 60.0, 60.0], rtol=0, atol=1e-4)
    assert_allclose(spectra[2000], [60.0, 120.0, 60.0], rtol=0, atol=1e-4)


def test_export_bad_input(tmp_path):
    with pytest.raises(GearwhineInputError, match="rpm"):
        X.export_review_rrd(tmp_path / "x.rrd", time_s=[0.0, 1.0], rpm=[1.0])
    with pytest.raises(GearwhineInputError, match="speed_rpm and freq_hz"):
        X.export_review_rrd(tmp_path / "x.rrd", time_s=[0.0, 1.0], rpm=[1.0, 2.0],
                            measured=np.ones((2, 2)))
