"""Exception types shared across gearwhine.

Every error that a user can cause with bad input is a :class:`GearwhineInputError`
(a ``ValueError``) whose message names the file, run, channel, key or value at fault.
The CLI turns it (and ``ValueError`` / ``OSError`` in general) into one line on stderr and
exit code 2.
"""

from __future__ import annotations

__all__ = ["GearwhineInputError", "MissingExtraError"]


class GearwhineInputError(ValueError):
    """Bad user input: a file, key, channel or value that cannot be used as given."""


class MissingExtraError(ImportError):
    """An optional dependency (a ``pip install gearwhine[extra]``) is not installed."""

    def __init__(self, package: str, extra: str, what: str) -> None:
        super().__init__(
            f"{what} needs the optional package {package!r}: "
            f"pip install 'gearwhine[{extra}]'"
        )
        self.package = package
        self.extra = extra
