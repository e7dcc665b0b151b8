"""HDF5 storage of a mesh :class:`~gearwhine.simulate.excitation.Excitation`.

Layout (a file root or any group, e.g. ``/excitation`` inside SIM.h5)::

    <group>/               attrs: format = "gearwhine.excitation", version = 1,
                                  torque_nm, n_planets, total_force_n, torque_step,
                                  gearset_name, diagnostics (JSON text)
        ste_m                      (2N, n_pos)   float64, attrs unit = "m"
        k_mesh_n_per_m             (2N, n_pos)   "N/m"
        load_n                     (2N, n_pos)   "N"
        mean_stiffness_n_per_m     (2N,)         "N/m"
        mesh_phase                 (n_pos,)      "1" (fraction of a mesh period)
        load_sharing               (N,)          "1"
        tangent_stiffness_n_per_m  (2N, n_pos)   optional
        load_distribution_n        (2N, n_pos, n_pairs, n_slices)  optional
        contact_roll_m             (2N, n_pos, n_pairs, n_slices)  optional
        slice_z_m                  (n_slices,)   optional

Mesh index j: 0..N-1 sun-planet n, N..2N-1 ring-planet n.
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np

from gearwhine.errors import GearwhineInputError
from gearwhine.simulate.excitation import Excitation

__all__ = ["write_excitation", "read_excitation", "FORMAT_NAME"]

FORMAT_NAME = "gearwhine.excitation"
_VERSION = 1
_ARRAYS = {
    "ste_m": "m", "k_mesh_n_per_m": "N/m", "load_n": "N", "mean_stiffness_n_per_m": "N/m",
    "mesh_phase": "1", "load_sharing": "1",
}
_OPTIONAL = {
    "tangent_stiffness_n_per_m": "N/m", "load_distribution_n": "N", "contact_roll_m": "m",
    "slice_z_m": "m",
}


def _write_group(g, exc: Excitation) -> None:
    g.attrs["format"] = FORMAT_NAME
    g.attrs["version"] = _VERSION
    g.attrs["torque_nm"] = exc.torque_nm
    g.attrs["n_planets"] = exc.n_planets
    g.attrs["total_force_n"] = exc.total_force_n
    g.attrs["torque_step"] = exc.torque_step
    g.attrs["gearset_name"] = exc.gearset_name
    g.attrs["diagnostics"] = json.dumps(dict(exc.diagnostics))
    for name, unit in {**_ARRAYS, **_OPTIONAL}.items():
        v = getattr(exc, name)
        if v is None:
            continue
        if name in g:
            del g[name]
        big = np.ndim(v) > 2
        ds = g.create_dataset(name, data=np.asarray(v),
                              compression="gzip" if big else None)
        ds.attrs["unit"] = unit


def write_excitation(target, exc: Excitation, *, group: str | None = None) -> None:
    """Write ``exc`` to an HDF5 file path (created / overwritten) or an open h5py Group.

    Parameters
    ----------
    target : str, Path or h5py.Group
    exc : Excitation
    group : str, optional
        Sub-group name to create inside ``target`` (default: write at ``target`` itself).
    """
    import h5py

    if isinstance(target, h5py.Group):
        g = target.require_group(group) if group else target
        _write_group(g, exc)
        return
    path = Path(target)
    with h5py.File(path, "w") as f:
        g = f.require_group(group) if group else f
        _write_group(g, exc)


def _read_group(g, where: str) -> Excitation:
    if g.attrs.get("format") != FORMAT_NAME:
        raise GearwhineInputError(f"{where}: not a gearwhine excitation (attribute format="
                                  f"{g.attrs.get('format')!r})")
    kw = {}
    for name in _ARRAYS:
        if name not in g:
            raise GearwhineInputError(f"{where}: missing dataset {name!r}")
        kw[name] = g[name][()]
    for name in _OPTIONAL:
        if name in g:
            kw[name] = g[name][()]
    diag = g.attrs.get("diagnostics", "{}")
    try:
        diagnostics = json.loads(diag)
    except (TypeError, ValueError):
        diagnostics = {}
    name = g.attrs.get("gearset_name", "")
    return Excitation(
        torque_nm=float(g.attrs["torque_nm"]), n_planets=int(g.attrs["n_planets"]),
        total_force_n=float(g.attrs.get("total_force_n", np.nan)),
        torque_step=float(g.attrs.get("torque_step", np.nan)),
        gearset_name=name.decode() if isinstance(name, bytes) else str(name),
        diagnostics=diagnostics, **kw,
    )


def read_excitation(source, *, group: str | None = None) -> Excitation:
    """Read an :class:`Excitation` from an HDF5 path (``"EXC.h5"`` or ``"SIM.h5:excitation"``)
    or an open h5py Group.

    Raises
    ------
    GearwhineInputError
        Not an excitation group / missing datasets / bad shapes (the message names them).
    """
    import h5py

    if isinstance(source, h5py.Group):
        g = source[group] if group else source
        return _read_group(g, f"{source.file.filename}:{g.name}")
    s = str(source)
    path, _, sub = s.partition(":") if not Path(s).exists() else (s, "", "")
    sub = group or sub or None
    with h5py.File(path, "r") as f:
        if sub and sub not in f:
            raise GearwhineInputError(f"{path}: no group {sub!r}")
        g = f[sub] if sub else f
        return _read_group(g, f"{path}:{g.name}")
