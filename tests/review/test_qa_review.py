"""``review`` of a recording that names no gear set says which one it assumes (the order cuts
are labelled with its mesh orders: 21.6 of the seed set on a 23-tooth spur rig, silently)."""

from __future__ import annotations

from pathlib import Path

import pytest

from gearwhine.cli import main
from tests.correlate.synth import make_recording


@pytest.mark.parametrize("extra, warned", [([], True), (["--gearset", "neufond2019"], False)])
def test_review_names_the_assumed_gear_set(tmp_path, capsys, extra, warned):
    rec = tmp_path / "r.h5"
    make_recording(rec, fs=4096.0, duration_s=3.0)
    assert main(["review", str(rec), "--rrd", str(tmp_path / "r.rrd"), *extra]) == 0
    warn = [ln for ln in capsys.readouterr().err.splitlines() if "warning" in ln]
    if warned:
        assert len(warn) == 1 and "bundled neufond2019 is assumed (mesh order 21.6" in warn[0]
    else:
        assert warn == []



def test_review_refuses_a_simulation_in_another_unit(tmp_path, capsys):
    # a bench channel in g against SIM.h5's m/s^2 was scored as if the numbers were the same
    # unit (19.8 dB off); now one line, exit 2, no .rrd
    sim = tmp_path / "S.h5"
    assert main(["simulate", "neufond2019", "--speeds-rpm", "600:3000:600", "--torque-nm", "100",
                 "--model", "lumped", "--positions", "16", "--out", str(sim)]) == 0
    rec = tmp_path / "g.h5"
    make_recording(rec, fs=4096.0, duration_s=3.0, unit="g")
    capsys.readouterr()
    rrd = tmp_path / "r.rrd"
    assert main(["review", str(rec), "--sim", str(sim), "--rrd", str(rrd),
                 "--gearset", "neufond2019"]) == 2
    err = [ln for ln in capsys.readouterr().err.strip().splitlines() if "error" in ln]
    assert len(err) == 1 and "is in g, simulated 'housing' in m/s^2" in err[0], err
    assert not rrd.exists()


@pytest.mark.parametrize("unit, ref", [("V", 1.0), ("m/s^2", 1e-6)])
def test_review_levels_refer_to_1e6_only_for_m_s2(tmp_path, monkeypatch, unit, ref):
    # a channel in V (or a MAT file's "1") was shown "dB re 1e-6 V": levels 120 dB too high
    # against docs/correlate.md's rule (1e-6 m/s^2 for acceleration in m/s^2, else 1 unit)
    import gearwhine.review.rerun_export as rx

    seen = {}
    real = rx.export_review_rrd

    def spy(path, **kw):
        seen.update(db_ref=kw.get("db_ref", rx.ACCELERATION_DB_REF), unit=kw.get("unit"))
        return real(path, **kw)

    monkeypatch.setattr(rx, "export_review_rrd", spy)
    rec = tmp_path / "r.h5"
    make_recording(rec, fs=4096.0, duration_s=3.0, unit=unit)
    assert main(["review", str(rec), "--rrd", str(tmp_path / "r.rrd"),
                 "--gearset", "neufond2019"]) == 0
    assert seen == {"db_ref": ref, "unit": unit}


_REAL = next((p for p in (Path(__file__).resolve().parents[2].parent / "shared" / "real-data",
                          Path(__file__).resolve().parents[2].parents[1] / "shared" / "real-data")
              if p.is_dir()), None)


@pytest.mark.skipif(_REAL is None, reason="real recordings absent (shared/real-data)")
def test_review_takes_the_only_signal_of_a_mat_file(tmp_path, capsys):
    # orders/spectrum take Data1, the file's only channel; review refused it without --channel
    rrd = tmp_path / "r.rrd"
    assert main(["review", str(_REAL / "gear0_2000rpm_chan01.mat"), "--rpm", "2000",
                 "--rrd", str(rrd)]) == 0, capsys.readouterr().err
    assert rrd.stat().st_size > 0
