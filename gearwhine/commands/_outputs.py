"""Output locations checked before a command computes anything.

A command that writes several outputs (``simulate --out --recording --plot``) used to write the
first and then fail on the next (a plot folder under a file, a missing folder): exit 2 with a
result on disk. :func:`check_outputs` refuses such a location first, in one line naming the
option and the path.
"""

from __future__ import annotations

from pathlib import Path

from gearwhine.errors import GearwhineInputError

__all__ = ["check_outputs", "check_output_options"]


def _blocking_file(path: Path) -> Path | None:
    """The first existing ancestor of ``path`` (or ``path`` itself) that is not a folder."""
    p = path.absolute()
    for a in [p, *p.parents]:
        if a.exists():
            return None if a.is_dir() else a
    return None


def check_outputs(*, files=(), folders=()) -> None:
    """Refuse output files whose folder does not exist and folders that cannot be created.

    Parameters
    ----------
    files : iterable of (option, path or None)
        Output files; their folder must exist (it is not created).
    folders : iterable of (option, path or None)
        Output folders, created later with their parents: no existing file may stand on the
        path.
    """
    for option, value in files:
        if value is None:
            continue
        parent = Path(value).absolute().parent
        if not parent.is_dir():
            what = "is a file, not a folder" if parent.exists() else "does not exist"
            raise GearwhineInputError(f"{option} {value}: folder {parent} {what}")
    for option, value in folders:
        if value is None:
            continue
        block = _blocking_file(Path(value))
        if block is not None:
            raise GearwhineInputError(f"{option} {value}: {block} is a file, not a folder")


def check_output_options(args, files=("csv", "png"), folders=("out",)) -> None:
    """:func:`check_outputs` for the ``--csv``/``--png`` files (their folders are created) and
    ``--out`` folders of an analysis command, before it loads anything."""
    for k in files:
        v = getattr(args, k, None)
        block = _blocking_file(Path(v).parent) if v else None
        if block is not None:
            raise GearwhineInputError(f"--{k} {v}: {block} is a file, not a folder")
    check_outputs(folders=[(f"--{k}", getattr(args, k, None)) for k in folders])
