"""On-disk cache of the gear-sector FE influence coefficients (issue 12).

:func:`gearwhine.simulate.sector.sector_influence` is pure and memoised in-process only (the
numerics import no I/O). This module is the edge that keeps its results across runs: one
``.npz`` file per :class:`~gearwhine.simulate.sector.SectorSpec`, named by its SHA-256
:meth:`~gearwhine.simulate.sector.SectorSpec.key` (inputs + model version), written atomically
(temporary file + rename), read back with ``allow_pickle=False``. A damaged or unreadable file is
recomputed and replaced, never trusted.

Location: ``sector/`` in the shared cache folder of :mod:`gearwhine.io.cache`
(``$GEARWHINE_CACHE``, else the user cache folder), so ``gearwhine cache info|clear`` see
it. Pass :func:`sector_influence_cached` (or :func:`sector_cache(folder)`) as
``body_influence`` to :func:`~gearwhine.simulate.excitation.compute_excitation`; the CLI and
the demo do.
"""

from __future__ import annotations

import os
import tempfile
from collections.abc import Callable
from pathlib import Path

import numpy as np

from gearwhine.simulate.sector import SectorInfluence, SectorSpec, sector_influence

__all__ = ["SECTOR_KIND", "default_cache_dir", "sector_cache", "sector_influence_cached"]


def default_cache_dir() -> Path:
    """``sector/`` in :func:`gearwhine.io.cache.default_cache_dir` (``$GEARWHINE_CACHE``)."""
    from gearwhine.io.cache import default_cache_dir as shared_root

    return shared_root() / SECTOR_KIND


#: Sub-folder (and ``gearwhine cache`` kind) of the sector influence files.
SECTOR_KIND = "sector"


def sector_cache(folder: str | Path | None = None
                 ) -> Callable[[SectorSpec], SectorInfluence]:
    """A ``SectorSpec -> SectorInfluence`` function backed by ``.npz`` files in ``folder``."""
    where = Path(folder) if folder is not None else None

    def get(spec: SectorSpec) -> SectorInfluence:
        d = where if where is not None else default_cache_dir()
        path = d / f"{spec.key()}.npz"
        if path.is_file():
            try:
                with np.load(path, allow_pickle=False) as z:
                    infl = SectorInfluence.from_arrays({k: z[k] for k in z.files})
            except (OSError, ValueError, KeyError):
                pass                                    # damaged: recompute and replace
            else:
                try:
                    os.utime(path)                      # recently used (gearwhine cache prune)
                except OSError:
                    pass
                return infl
        infl = sector_influence(spec)
        tmp = None
        try:
            d.mkdir(parents=True, exist_ok=True)
            fd, tmp = tempfile.mkstemp(dir=d, suffix=".npz.tmp")
            with os.fdopen(fd, "wb") as fh:
                np.savez(fh, **infl.to_arrays())
            os.replace(tmp, path)
        except OSError:                                 # read-only home: compute every run
            if tmp is not None and os.path.exists(tmp):
                os.unlink(tmp)
        return infl

    return get


def sector_influence_cached(spec: SectorSpec) -> SectorInfluence:
    """:func:`~gearwhine.simulate.sector.sector_influence` through the default cache folder."""
    return sector_cache()(spec)
