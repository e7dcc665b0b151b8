"""``review`` of a recording that names no gear set says which one it assumes (the order cuts
are labelled with its mesh orders: 21.6 of the seed set on a 23-tooth spur rig, silently)."""

from __future__ import annotations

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
