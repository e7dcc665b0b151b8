"""``campaign analyse --sim`` with a simulation whose housing is at rounding level says so on
stderr before any work (as ``compare`` does), once per such file; a physical one is quiet."""

from __future__ import annotations

import json
from pathlib import Path

from gearwhine.cli import main
from tests.io._io_helpers import write_small_campaign


def _sim(path: Path, level: float) -> Path:
    import h5py

    with h5py.File(path, "w") as f:
        f.attrs["format"] = "gearwhine-simulation"
        f.attrs["metadata_json"] = json.dumps({"model": "lumped",
                                               "housing_relative_level": level})
    return path


def test_analyse_warns_of_a_rounding_level_simulation(tmp_path, capsys) -> None:
    store = tmp_path / "s.h5"
    assert main(["campaign", "import", str(write_small_campaign(tmp_path / "c")),
                 "--store", str(store)]) == 0
    capsys.readouterr()
    quiet, fine = _sim(tmp_path / "quiet.h5", 2e-11), _sim(tmp_path / "fine.h5", 3e-4)
    # --runs names no run: the command stops at once (exit 2), after the --sim check
    rc = main(["campaign", "analyse", str(store), "--sim", str(quiet), "--sim", str(fine),
               "--runs", "absent", "--workers", "1"])
    err = capsys.readouterr().err.strip().splitlines()
    assert rc == 2
    warn = [ln for ln in err if "warning" in ln]
    assert len(warn) == 1 and f"--sim {quiet}" in warn[0] and "rounding level (2.0e-11" in warn[0]
