"""Output locations are checked before the computation: ``simulate --out S.h5 --plot F/p``
with F a file used to write S.h5, then fail (exit 2 with a result on disk)."""

from __future__ import annotations

import pytest

from gearwhine.cli import main

LUMPED = ["--model", "lumped"]


@pytest.mark.parametrize("argv, needle", [
    (["simulate", "neufond2019", "--speeds-rpm", "1000", "--torque-nm", "100", *LUMPED,
      "--out", "{t}/S.h5", "--plot", "{t}/afile/p"], "--plot {t}/afile/p: {t}/afile is a file"),
    (["simulate", "neufond2019", "--speeds-rpm", "1000", "--torque-nm", "100", *LUMPED,
      "--out", "{t}/S.h5", "--recording", "{t}/nodir/r.h5"],
     "--recording {t}/nodir/r.h5: folder {t}/nodir does not exist"),
    (["excitation", "neufond2019", "--torque-nm", "100", "--out", "{t}/S.h5",
      "--plot", "{t}/afile/p"], "{t}/afile is a file, not a folder"),
    (["modes", "neufond2019", *LUMPED, "--out", "{t}/S.h5", "--plot", "{t}/afile/p/q"],
     "{t}/afile is a file, not a folder"),
    (["modes", "neufond2019", *LUMPED, "--out", "{t}/nodir/S.h5"], "{t}/nodir does not exist"),
])
def test_bad_output_location_fails_before_anything_is_written(tmp_path, capsys, argv, needle):
    (tmp_path / "afile").write_text("not a folder")
    argv = [a.format(t=tmp_path) for a in argv]
    assert main(argv) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and needle.format(t=tmp_path) in err[0], err
    assert sorted(p.name for p in tmp_path.iterdir()) == ["afile"]  # nothing written
