"""SIM.h5: the result of ``gearwhine simulate`` (format ``gearwhine.simulation``, version 1).

Layout::

    /                        attrs: format = "gearwhine.simulation", version = 1,
                                    gearset_name, metadata_json (options, assumptions)
      speed_rpm              (S,)            input (sun) speed, rpm
      mesh_frequency_hz      (S,)            Hz
      carrier_frequency_hz   (S,)            Hz
      converged, stable      (S,)            bool: spectral solver converged / Floquet-stable
      n_iter                 (S,)            int
      freq_hz                (F,)            frequency grid of the waterfalls, Hz
      waterfall/<sensor>     (S, F)          rms acceleration per frequency bin, m/s^2
      lw_db                  (S,)            sound power level, dB re 1e-12 W
      harmonic               (P+1,)          mesh harmonic orders
      lw_harmonic_db         (S, P+1)        sound power level per harmonic, dB re 1e-12 W
      dte_harmonics          (S, 2N, P+1)    complex128, two-sided DTE coefficients, m
      excitation/            H2's layout (gearwhine.io.excitation_h5)
      modal/                 H3's layout (gearwhine.io.modal_h5)
      recording/             optional; H1's recording layout (gearwhine.io.hdf5), so
                             ``load_recording("SIM.h5:recording")`` reads it

Unconverged or unstable speeds keep their row; their values are NaN (never a silent number).
"""

from __future__ import annotations

import json
from collections.abc import Mapping
from dataclasses import dataclass, field
from pathlib import Path
from types import MappingProxyType
from typing import Any

import numpy as np
from numpy.typing import NDArray

from gearwhine.errors import GearwhineInputError

__all__ = ["FORMAT_NAME", "FORMAT_VERSION", "Simulation", "write_simulation", "read_simulation"]

FORMAT_NAME = "gearwhine.simulation"
FORMAT_VERSION = 1


def _ro(a):
    a = np.array(a, copy=True)
    a.setflags(write=False)
    return a


@dataclass(frozen=True, slots=True, kw_only=True)
class Simulation:
    """A simulated speed sweep, as stored in SIM.h5.

    Attributes
    ----------
    speed_rpm, mesh_frequency_hz, carrier_frequency_hz : ndarray, shape (S,)
    freq_hz : ndarray, shape (F,)
        Frequency grid of the waterfalls (Hz).
    waterfall : mapping str -> ndarray, shape (S, F)
        Housing acceleration spectrum per sensor, rms per bin (m/s^2).
    lw_db : ndarray, shape (S,)
        Radiated sound power level, dB re 1e-12 W.
    harmonic : ndarray of int, shape (P + 1,)
    lw_harmonic_db : ndarray, shape (S, P + 1)
    dte_harmonics : ndarray, shape (S, 2N, P + 1), complex
        Two-sided DTE Fourier coefficients (m); amplitude of harmonic p > 0 = 2 |.|.
    converged, stable : ndarray of bool, shape (S,)
    n_iter : ndarray of int, shape (S,)
    excitation : Excitation or None
    modal : ModalBasis or None
    gearset_name : str
    metadata : mapping
    has_recording : bool
        Whether ``/recording`` exists (read it with ``load_recording("SIM.h5:recording")``).
    source : str
    """

    speed_rpm: NDArray[np.float64]
    mesh_frequency_hz: NDArray[np.float64]
    carrier_frequency_hz: NDArray[np.float64]
    freq_hz: NDArray[np.float64]
    waterfall: Mapping[str, NDArray[np.float64]]
    lw_db: NDArray[np.float64]
    harmonic: NDArray[np.int64]
    lw_harmonic_db: NDArray[np.float64]
    dte_harmonics: NDArray[np.complex128]
    converged: NDArray[np.bool_]
    stable: NDArray[np.bool_]
    n_iter: NDArray[np.int64]
    excitation: Any = None
    modal: Any = None
    gearset_name: str = ""
    metadata: Mapping[str, Any] = field(default_factory=dict)
    has_recording: bool = False
    source: str = "<memory>"

    def __post_init__(self) -> None:
        for name in ("speed_rpm", "mesh_frequency_hz", "carrier_frequency_hz", "freq_hz", "lw_db",
                     "harmonic", "lw_harmonic_db", "dte_harmonics", "converged", "stable",
                     "n_iter"):
            object.__setattr__(self, name, _ro(getattr(self, name)))
        s = self.speed_rpm.size
        f = self.freq_hz.size
        if self.speed_rpm.ndim != 1 or s == 0:
            raise GearwhineInputError(f"{self.source}: speed_rpm must be 1-D and non-empty")
        for name in ("mesh_frequency_hz", "carrier_frequency_hz", "lw_db", "converged",
                     "stable", "n_iter"):
            if getattr(self, name).shape != (s,):
                raise GearwhineInputError(f"{self.source}: {name} must have shape ({s},)")
        if self.dte_harmonics.ndim != 3 or self.dte_harmonics.shape[0] != s or \
                self.dte_harmonics.shape[2] != self.harmonic.size:
            raise GearwhineInputError(f"{self.source}: dte_harmonics must be ({s}, 2N, "
                                      f"{self.harmonic.size})")
        if self.lw_harmonic_db.shape != (s, self.harmonic.size):
            raise GearwhineInputError(f"{self.source}: lw_harmonic_db must be ({s}, "
                                      f"{self.harmonic.size})")
        wf = {}
        for k, v in dict(self.waterfall).items():
            a = _ro(np.asarray(v, float))
            if a.shape != (s, f):
                raise GearwhineInputError(
                    f"{self.source}: waterfall {k!r} has shape {a.shape}, expected ({s}, {f})")
            wf[str(k)] = a
        object.__setattr__(self, "waterfall", MappingProxyType(wf))
        object.__setattr__(self, "metadata", MappingProxyType(dict(self.metadata)))

    @property
    def sensors(self) -> tuple[str, ...]:
        """Names of the waterfall sensors."""
        return tuple(self.waterfall)

    @property
    def dte_amplitude_m(self) -> NDArray[np.float64]:
        """Amplitude of each DTE harmonic (m), (S, 2N, P + 1); the mean for p = 0."""
        a = 2.0 * np.abs(self.dte_harmonics)
        a[..., 0] = self.dte_harmonics[..., 0].real
        return a

    @property
    def dte_rms_m(self) -> NDArray[np.float64]:
        """RMS of the fluctuating DTE per speed and mesh (m), (S, 2N)."""
        return np.sqrt(2.0 * np.sum(np.abs(self.dte_harmonics[..., 1:]) ** 2, axis=-1))


def write_simulation(
    path: str | Path,
    sim: Simulation,
    *,
    recording: Any = None,
) -> None:
    """Write a :class:`Simulation` (and optionally its continuous recording) to SIM.h5.

    Parameters
    ----------
    path : str or Path
        Created or overwritten (written to a temporary name, then renamed).
    sim : Simulation
    recording : Recording, optional
        Written under ``/recording`` in gearwhine's HDF5 recording layout.
    """
    import h5py

    path = Path(path)
    tmp = path.with_name(path.name + ".tmp")
    try:
        with h5py.File(tmp, "w") as f:
            f.attrs["format"] = FORMAT_NAME
            f.attrs["version"] = FORMAT_VERSION
            f.attrs["gearset_name"] = sim.gearset_name
            f.attrs["metadata_json"] = json.dumps(dict(sim.metadata), default=_json_default)
            units = {"speed_rpm": "rpm", "mesh_frequency_hz": "Hz", "carrier_frequency_hz": "Hz",
                     "freq_hz": "Hz", "lw_db": "dB re 1e-12 W", "lw_harmonic_db": "dB re 1e-12 W",
                     "harmonic": "1", "dte_harmonics": "m", "converged": "1", "stable": "1",
                     "n_iter": "1"}
            for name, unit in units.items():
                ds = f.create_dataset(name, data=np.asarray(getattr(sim, name)))
                ds.attrs["unit"] = unit
            g = f.create_group("waterfall")
            for k, v in sim.waterfall.items():
                ds = g.create_dataset(k.replace("/", "%2F"), data=np.asarray(v),
                                      compression="gzip", shuffle=True)
                ds.attrs["name"] = k
                ds.attrs["unit"] = "m/s^2"
                ds.attrs["quantity"] = "acceleration rms per bin"
            if sim.excitation is not None:
                from gearwhine.io.excitation_h5 import write_excitation

                write_excitation(f, sim.excitation, group="excitation")
            if sim.modal is not None:
                _write_modal(f, sim.modal)
            if recording is not None:
                from gearwhine.io.hdf5 import write_recording_hdf5

                write_recording_hdf5(f.create_group("recording"), recording)
        tmp.replace(path)
    finally:
        if tmp.exists():
            tmp.unlink()


def _json_default(o):
    if isinstance(o, np.generic):
        return o.item()
    if isinstance(o, np.ndarray):
        return o.tolist()
    return str(o)


def _write_modal(f, modal) -> None:
    """/modal in H3's schema: write_modal_basis to a scratch file, copied into the group."""
    import tempfile

    import h5py

    from gearwhine.io.modal_h5 import write_modal_basis

    with tempfile.TemporaryDirectory() as d:
        tmp = Path(d) / "modal.h5"
        write_modal_basis(tmp, modal)
        with h5py.File(tmp, "r") as src:
            src.copy(src["/"], f, name="modal")


def _read_modal(f, where):
    import tempfile

    import h5py

    from gearwhine.io.modal_h5 import read_modal_basis

    with tempfile.TemporaryDirectory() as d:
        tmp = Path(d) / "modal.h5"
        with h5py.File(tmp, "w") as dst:
            g = f["modal"]
            for k, v in g.attrs.items():
                dst.attrs[k] = v
            for name in g:
                f.copy(g[name], dst, name=name)
        try:
            return read_modal_basis(tmp)
        except GearwhineInputError as exc:
            raise GearwhineInputError(f"{where}:/modal: {exc}") from None


def read_simulation(path: str | Path) -> Simulation:
    """Read SIM.h5 written by :func:`write_simulation`.

    Raises
    ------
    GearwhineInputError
        Not a gearwhine simulation file, or a dataset is missing (the message names it).
    OSError
        The file cannot be opened.
    """
    import h5py

    path = Path(path)
    where = str(path)
    try:
        f = h5py.File(path, "r")
    except OSError as exc:
        raise OSError(f"{where}: cannot open as HDF5 ({exc})") from None
    with f:
        if f.attrs.get("format") != FORMAT_NAME:
            raise GearwhineInputError(
                f"{where}: not a gearwhine simulation (format={f.attrs.get('format')!r})")
        version = int(f.attrs.get("version", -1))
        if version != FORMAT_VERSION:
            raise GearwhineInputError(f"{where}: simulation format version {version} is not "
                                      f"supported (expected {FORMAT_VERSION})")
        kw = {}
        for name in ("speed_rpm", "mesh_frequency_hz", "carrier_frequency_hz", "freq_hz",
                     "lw_db", "harmonic", "lw_harmonic_db", "dte_harmonics", "converged",
                     "stable", "n_iter"):
            if name not in f:
                raise GearwhineInputError(f"{where}: missing dataset {name!r}")
            kw[name] = f[name][()]
        wf = {}
        if "waterfall" in f:
            for ds in f["waterfall"].values():
                nm = ds.attrs.get("name", ds.name.rsplit("/", 1)[-1])
                wf[nm.decode() if isinstance(nm, bytes) else str(nm)] = ds[()]
        exc = None
        if "excitation" in f:
            from gearwhine.io.excitation_h5 import read_excitation

            exc = read_excitation(f, group="excitation")
        modal = _read_modal(f, where) if "modal" in f else None
        meta_txt = f.attrs.get("metadata_json", "{}")
        try:
            meta = json.loads(meta_txt)
        except (TypeError, ValueError):
            raise GearwhineInputError(f"{where}: attribute metadata_json is not JSON") from None
        name = f.attrs.get("gearset_name", "")
        return Simulation(
            waterfall=wf, excitation=exc, modal=modal,
            gearset_name=name.decode() if isinstance(name, bytes) else str(name),
            metadata=meta, has_recording="recording" in f, source=where, **kw)
