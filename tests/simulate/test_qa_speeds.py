"""``--speeds-rpm`` with a non-finite START, STOP or STEP: one line naming them, exit 2 (a NaN
START was reported as "asks for nan speeds; the limit is 100000", an infinite STEP silently
ran one speed)."""

from __future__ import annotations

import pytest

from gearwhine.cli import main


@pytest.mark.parametrize("speeds", ["nan:3000:10", "300:inf:10", "300:3000:inf"])
def test_non_finite_speed_grid_is_one_line_exit_2(speeds, tmp_path, capsys) -> None:
    out = tmp_path / "S.h5"
    rc = main(["simulate", "neufond2019", "--torque-nm", "100", "--out", str(out),
               "--model", "lumped", f"--speeds-rpm={speeds}"])
    err = capsys.readouterr().err
    assert rc == 2 and err.count("\n") == 1, err
    assert f"--speeds-rpm {speeds!r}" in err and "must be finite" in err
    assert not out.exists()
