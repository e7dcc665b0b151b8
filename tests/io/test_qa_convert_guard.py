"""``gearwhine convert`` never destroys data: not the input file, not a campaign store."""

from __future__ import annotations

import hashlib

from _io_helpers import write_small_campaign

from gearwhine.cli import main
from gearwhine.io import load_recording
from gearwhine.io.store import list_runs


def _err_line(capsys) -> str:
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1, err  # one line, no traceback
    return err[0]


def _digest(path) -> str:
    return hashlib.sha256(path.read_bytes()).hexdigest()


def test_convert_refuses_to_overwrite_its_input_or_a_store(tmp_path, capsys) -> None:
    root = write_small_campaign(tmp_path / "c")
    store = tmp_path / "s.h5"
    assert main(["campaign", "import", str(root), "--store", str(store)]) == 0
    (run,) = (r.name for r in list_runs(store))
    capsys.readouterr()
    before = _digest(store)

    # STORE.h5:RUN -> STORE.h5 used to replace the whole store by one recording
    assert main(["convert", f"{store}:{run}", str(store)]) == 2
    assert "is the input file" in _err_line(capsys)
    assert _digest(store) == before and [r.name for r in list_runs(store)] == [run]

    # another campaign store as the output is refused too
    other = tmp_path / "other.h5"
    other.write_bytes(store.read_bytes())
    assert main(["convert", f"{store}:{run}", str(other)]) == 2
    assert "other.h5: is a campaign store" in _err_line(capsys)
    assert _digest(other) == before

    # a plain recording converted onto itself is refused; onto another file it still works
    csv = tmp_path / "r.csv"
    assert main(["convert", f"{store}:{run}", str(csv)]) == 0
    capsys.readouterr()
    csv_before = _digest(csv)
    assert main(["convert", str(csv), str(csv)]) == 2
    assert "r.csv: is the input file" in _err_line(capsys)
    assert _digest(csv) == csv_before
    mcap = tmp_path / "r.mcap"
    mcap.write_bytes(b"not yet a recording")  # an existing non-HDF5 file may be overwritten
    assert main(["convert", str(csv), str(mcap)]) == 0
    assert load_recording(mcap).n_samples == load_recording(csv).n_samples


def test_convert_to_a_missing_folder_names_out(tmp_path, capsys) -> None:
    # the message named the writer's temporary file ('.../nodir/.c.h5.2kjl9h27.tmp')
    root = write_small_campaign(tmp_path / "c")
    src = root / "run1.wav"
    assert main(["convert", str(src), str(tmp_path / "nodir" / "c.h5")]) == 2
    err = _err_line(capsys)
    assert f"OUT {tmp_path}/nodir/c.h5: folder {tmp_path}/nodir does not exist" in err
    assert ".tmp" not in err
