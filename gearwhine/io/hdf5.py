"""Recordings in HDF5: gearwhine's own layout, and a generic mode for any HDF5 file.

gearwhine layout (format version 1; ``docs/formats.md`` has the full description)
------------------------------------------------------------------------------------
A recording lives in one HDF5 group (the file's root, ``/recording`` of a SIM.h5, or a run of
a campaign store)::

    <group>                     attrs: gearwhine_format = "recording"
                                       gearwhine_format_version = 1
                                       sample_rate_hz (float64), n_samples (int64)
                                       channel_names (array of UTF-8 strings, in order)
                                       start_time (ISO 8601, optional), source, metadata_json
      channels/<name>           one chunked 1-D dataset per channel, little-endian,
                                dtype float64 (or the source's raw int/float dtype)
                                attrs: name, unit, quantity, sample_rate_hz,
                                       scale_factor, add_offset (physical = stored*scale+offset),
                                       clipped, pulses_per_rev, sensor_<field>, metadata_json

Channel names containing ``/`` or ``%`` are percent-encoded in the dataset name; the ``name``
attribute holds the real name.

Speed: by default datasets are chunked (2**18 samples) and uncompressed, and a load reads each
chunk straight from the file into its place in the output array (chunk addresses from
``H5Dget_chunk_info``; one copy from the page cache). ``compression="lzf"`` (with the shuffle
filter) or ``"gzip"`` trades speed for size; such files are read through HDF5.
"""

from __future__ import annotations

import math
import os
import tempfile
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

import numpy as np

from gearwhine.errors import GearwhineInputError
from gearwhine.io._raw import (
    RawChannel,
    RawRecording,
    raw_from_recording,
)
from gearwhine.io._util import (
    SENSOR_FIELDS,
    default_file_mode,
    dumps_metadata,
    loads_metadata,
    parse_datetime,
    sensor_from_mapping,
    split_member,
)
from gearwhine.io.recording import Recording

__all__ = [
    "FORMAT_NAME",
    "FORMAT_VERSION",
    "CHUNK_SAMPLES",
    "write_recording_hdf5",
    "read_recording_hdf5",
    "read_raw_hdf5",
    "write_raw_hdf5",
    "read_generic_hdf5",
    "is_recording_group",
    "linked_files",
]

FORMAT_NAME = "recording"
FORMAT_VERSION = 1
#: ``gearwhine_format`` of a campaign store's root (see :mod:`gearwhine.io.store`).
STORE_FORMAT_NAME = "campaign_store"
#: Samples per HDF5 chunk (2 MiB of float64): large enough for fast sequential reads,
#: small enough that partial reads stay cheap.
CHUNK_SAMPLES = 1 << 18

_COMPRESSIONS = (None, "lzf", "gzip")


def _h5py():
    import h5py

    return h5py


def _encode_name(name: str) -> str:
    """Dataset name of a channel: ``%`` and ``/`` percent-encoded (and ``.``/``..``, which
    HDF5 reserves)."""
    enc = name.replace("%", "%25").replace("/", "%2F")
    if enc in (".", ".."):
        enc = enc.replace(".", "%2E")
    return enc


def _attr_str(v: Any) -> str:
    if isinstance(v, bytes):
        return v.decode("utf-8")
    if isinstance(v, np.ndarray) and v.shape == ():
        return _attr_str(v[()])
    return str(v)


def _attr(attrs: Any, key: str, where: str, kind: str, default: Any = None) -> Any:
    """An attribute checked for type and shape: ``kind`` is ``float``, ``int``, ``str``,
    ``bool``, ``strs`` (1-D array of strings) or ``pair`` (two floats). A missing key gives
    ``default`` (an error when ``default`` is None and ``kind`` is not optional)."""
    if key not in attrs:
        if default is _REQUIRED:
            raise GearwhineInputError(f"{where}attribute {key!r} missing")
        return default
    try:
        v = attrs[key]
    except (OSError, RuntimeError, KeyError, TypeError, ValueError) as exc:
        raise GearwhineInputError(f"{where}attribute {key!r} cannot be read ({exc})") from None
    arr = np.asarray(v) if not isinstance(v, (str, bytes)) else None
    try:
        if kind in ("float", "int", "bool"):
            if arr is None or arr.size != 1 or arr.ndim > 1 or arr.dtype.kind not in "biuf":
                raise TypeError
            x = arr.reshape(())[()]
            if kind == "float":
                x = float(x)
                if not math.isfinite(x):
                    raise TypeError
                return x
            if kind == "int":
                if arr.dtype.kind == "f" and float(x) != int(x):
                    raise TypeError
                return int(x)
            return bool(x)
        if kind == "str":
            if arr is not None:
                if arr.shape != () or arr.dtype.kind not in "OSU":
                    raise TypeError
                v = arr[()]
            if isinstance(v, bytes):
                v = v.decode("utf-8")
            if not isinstance(v, str):
                raise TypeError
            return v
        if kind == "strs":
            if arr is None or arr.ndim != 1 or arr.dtype.kind not in "OSU":
                raise TypeError
            out = [x.decode("utf-8") if isinstance(x, bytes) else x for x in arr.tolist()]
            if not all(isinstance(x, str) for x in out):
                raise TypeError
            return out
        if kind == "pair":
            if arr is None or arr.shape != (2,) or arr.dtype.kind not in "iuf":
                raise TypeError
            return (float(arr[0]), float(arr[1]))
    except UnicodeDecodeError as exc:
        raise GearwhineInputError(
            f"{where}attribute {key!r} is not UTF-8 text (byte {exc.start})") from None
    except (TypeError, ValueError, OverflowError):
        shape = "" if arr is None or arr.shape == () else f" (shape {arr.shape})"
        if arr is not None:
            v = arr.tolist()
            if isinstance(v, bytes):
                v = v.decode("utf-8", "replace")
        want = {"float": "a finite number", "int": "an integer", "bool": "a boolean",
                "str": "a string", "strs": "a 1-D array of strings",
                "pair": "two numbers [low, high]"}[kind]
        raise GearwhineInputError(f"{where}attribute {key}={v!r}{shape} must be {want}") \
            from None
    raise AssertionError(kind)  # pragma: no cover


_REQUIRED = object()


def is_recording_group(group: Any) -> bool:
    """True when an h5py group holds a recording in gearwhine's layout."""
    try:
        fmt = group.attrs.get("gearwhine_format")
        return fmt is not None and _attr_str(fmt) == FORMAT_NAME
    except (UnicodeDecodeError, TypeError, ValueError, OSError, RuntimeError):
        return False


# ----------------------------------------------------------------------------- writing


def write_raw_hdf5(
    group: Any,
    raw: RawRecording,
    *,
    compression: str | None = None,
    extra_attrs: Mapping[str, Any] | None = None,
) -> None:
    """Write raw channels (their own dtype + scale) into an empty h5py group."""
    h5py = _h5py()
    if compression not in _COMPRESSIONS:
        raise GearwhineInputError(f"{compression=} must be one of {_COMPRESSIONS}")
    if "channels" in group:
        raise GearwhineInputError(
            f"HDF5 group {group.name!r} already holds a recording; write to an empty group"
        )
    str_dt = h5py.string_dtype("utf-8")
    a = group.attrs
    a["gearwhine_format"] = FORMAT_NAME
    a["gearwhine_format_version"] = np.int64(FORMAT_VERSION)
    a["sample_rate_hz"] = np.float64(raw.sample_rate_hz)
    a["n_samples"] = np.int64(raw.n_samples)
    a.create("channel_names", data=np.array(raw.channel_names, dtype=object), dtype=str_dt)
    a["start_time"] = raw.start_time.isoformat() if raw.start_time else ""
    a["source"] = raw.source or ""
    a["metadata_json"] = dumps_metadata(raw.metadata)
    for k, v in (extra_attrs or {}).items():
        a[k] = v
    chans = group.create_group("channels")
    n = raw.n_samples
    for c in raw.channels:
        dt = c.raw.dtype.newbyteorder("<")
        kw: dict[str, Any] = {}
        if compression is not None and n > 0:
            kw = {"compression": compression, "shuffle": True}
        ds = chans.create_dataset(
            _encode_name(c.name), shape=(n,), dtype=dt,
            chunks=(max(1, min(n, CHUNK_SAMPLES)),), maxshape=(None,) if n == 0 else None,
            track_times=False, **kw,
        )
        if n:
            ds.write_direct(np.ascontiguousarray(c.raw))
        da = ds.attrs
        da["name"] = c.name
        da["unit"] = c.unit
        da["quantity"] = c.quantity
        da["sample_rate_hz"] = np.float64(raw.sample_rate_hz)
        da["scale_factor"] = np.float64(c.scale)
        da["add_offset"] = np.float64(c.offset)
        if c.clipped is not None:
            da["clipped"] = np.uint8(bool(c.clipped))
        if c.pulses_per_rev is not None:
            da["pulses_per_rev"] = np.int64(c.pulses_per_rev)
        if c.full_scale is not None:
            da["full_scale"] = np.asarray(c.full_scale, dtype=np.float64)
        sd = c.sensor.to_dict()
        for key in SENSOR_FIELDS:
            if key in sd:
                da[f"sensor_{key}"] = sd[key]
        da["metadata_json"] = dumps_metadata(c.metadata)


def _atomic_file(path: Path, fill) -> None:
    """Create ``path`` via a temporary file next to it and ``os.replace`` (all or nothing)."""
    h5py = _h5py()
    path = Path(path)
    fd, tmp = tempfile.mkstemp(prefix=f".{path.name}.", suffix=".tmp", dir=path.parent or ".")
    os.close(fd)
    try:
        with h5py.File(tmp, "w") as f:
            fill(f)
        default_file_mode(tmp, path)
        os.replace(tmp, path)
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise


def write_recording_hdf5(
    target: str | os.PathLike | Any,
    recording: Recording | RawRecording,
    *,
    compression: str | None = None,
) -> None:
    """Write a recording in gearwhine's HDF5 layout.

    Parameters
    ----------
    target : path or h5py.Group
        A file path (created or replaced atomically; the recording is the file's root group),
        or an open, empty h5py group (e.g. ``sim_file.create_group("recording")``).
    recording : Recording
        What to write; float64 samples are stored as float64, bit for bit.
    compression : {None, "lzf", "gzip"}
        Dataset compression (with the shuffle filter). ``None`` (default) is the fastest to read.
    """
    raw = recording if isinstance(recording, RawRecording) else raw_from_recording(recording)
    h5py = _h5py()
    if isinstance(target, h5py.Group):
        write_raw_hdf5(target, raw, compression=compression)
        return
    _atomic_file(Path(target), lambda f: write_raw_hdf5(f, raw, compression=compression))


# ----------------------------------------------------------------------------- reading


def _read_chunks_direct(ds: Any, fh: Any, out: np.ndarray, where: str) -> bool:
    """Read an unfiltered, chunked dataset straight from the file into ``out``.

    Each chunk's file address comes from HDF5 (``H5Dget_chunk_info``); its bytes are
    ``readinto`` their place in ``out`` (one copy from the OS page cache, no HDF5 buffers).
    Returns False, having read nothing usable, when the dataset does not qualify (filters,
    non-native byte order, unallocated chunks, an old HDF5 library); the caller then reads it
    through HDF5.
    """
    import sys

    try:
        # A dataset reached through an external link lives in another file: its chunk
        # addresses are offsets in that file, not in ``fh``'s.
        if (fh is None or ds.chunks is None or sys.byteorder != "little"
                or os.path.realpath(ds.file.filename) != os.path.realpath(fh.name)
                or ds.is_virtual or ds.external
                or ds.dtype.newbyteorder("=") != ds.dtype
                or ds.id.get_create_plist().get_nfilters() != 0):
            return False
        n = ds.shape[0]
        csz = ds.chunks[0]
        n_chunks = ds.id.get_num_chunks()
        if n_chunks != -(-n // csz):
            return False
        item = out.dtype.itemsize
        view = memoryview(out).cast("B")
        for i in range(n_chunks):
            info = ds.id.get_chunk_info(i)
            start = info.chunk_offset[0]
            m = min(csz, n - start)
            if info.byte_offset is None or info.size < m * item:
                return False
            fh.seek(info.byte_offset)  # an absolute file offset (includes any user block)
            if fh.readinto(view[start * item:(start + m) * item]) != m * item:
                raise GearwhineInputError(
                    f"{where}dataset {ds.name!r}: truncated file (chunk {i} ends past the end)"
                )
    except (AttributeError, TypeError, RuntimeError):
        return False
    return True


def _read_dataset(ds: Any, where: str, fh: Any = None) -> np.ndarray:
    n = ds.shape[0] if ds.shape else 0
    out = np.empty(n, dtype=ds.dtype.newbyteorder("="))
    try:
        if n and not _read_chunks_direct(ds, fh, out, where):
            ds.read_direct(out)
    except OSError as exc:
        raise GearwhineInputError(f"{where}cannot read dataset {ds.name!r} ({exc})") from None
    return out


def read_raw_hdf5(group: Any, *, source: str | None = None,
                  channels: Sequence[str] | None = None, direct: bool = True) -> RawRecording:
    """Read a recording group of gearwhine's layout as raw channels.

    With ``direct`` (default) and a file on disk opened with the default driver, unfiltered
    chunks are read straight from the file (see :func:`_read_chunks_direct`).
    """
    where = f"{source or group.file.filename}: "
    if not is_recording_group(group):
        raise GearwhineInputError(
            f"{where}group {group.name!r} is not a gearwhine recording "
            "(no gearwhine_format='recording' attribute); for other HDF5 files pass "
            "datasets=[...] and sample_rate_hz=..."
        )
    a = group.attrs
    version = _attr(a, "gearwhine_format_version", where, "int", -1)
    if version != FORMAT_VERSION:
        raise GearwhineInputError(
            f"{where}gearwhine_format_version={version} is not supported (this reader: "
            f"{FORMAT_VERSION})"
        )
    fs = _attr(a, "sample_rate_hz", where, "float", _REQUIRED)
    if fs <= 0:
        raise GearwhineInputError(f"{where}attribute sample_rate_hz={fs!r} must be > 0")
    names = _attr(a, "channel_names", where, "strs", _REQUIRED)
    n = _attr(a, "n_samples", where, "int", _REQUIRED)
    if n < 0:
        raise GearwhineInputError(f"{where}attribute n_samples={n} must be >= 0")
    dup = sorted({x for x in names if names.count(x) > 1})
    if dup:
        raise GearwhineInputError(f"{where}attribute channel_names lists {dup[0]!r} twice")
    if "channels" not in group:
        raise GearwhineInputError(f"{where}group {group.name!r} has no 'channels' group")
    if channels is not None:
        missing = [c for c in channels if c not in names]
        if missing:
            raise GearwhineInputError(f"{where}no channel {missing[0]!r}; channels are {names}")
        names = [c for c in names if c in set(channels)]
    cg = group["channels"]
    fh = None
    # Only for files opened read-only: a file open for writing may hold unflushed data.
    if (direct and group.file.mode == "r" and group.file.driver == "sec2"
            and Path(group.file.filename).is_file()):
        fh = open(group.file.filename, "rb")
    try:
        return _read_channels(group, cg, names, n, fs, where, source, fh)
    except (RuntimeError, KeyError, OSError) as exc:
        raise _structure_error(exc, where) from None
    finally:
        if fh is not None:
            fh.close()


def _read_channels(group, cg, names, n, fs, where, source, fh) -> RawRecording:
    a = group.attrs
    out = []
    for name in names:
        key = _encode_name(name)
        cw = f"{where}channel {name!r}: "
        link = cg.get(key, getlink=True)
        if isinstance(link, _h5py().ExternalLink):
            target = _external_target(group.file.filename, link.filename)
            if target is None or key not in cg:
                raise GearwhineInputError(
                    f"{cw}external link to {link.filename}:{link.path} cannot be resolved "
                    "(target file or dataset missing)"
                )
        if link is None or key not in cg:
            raise GearwhineInputError(f"{cw}dataset missing")
        ds = cg[key]
        if not isinstance(ds, _h5py().Dataset):
            raise GearwhineInputError(f"{cw}{key!r} is not a dataset")
        if ds.is_virtual:
            _check_virtual_sources(ds, group.file.filename, cw)
        if ds.ndim != 1 or ds.shape[0] != n:
            raise GearwhineInputError(
                f"{cw}dataset shape {ds.shape} != ({n},)"
            )
        da = ds.attrs
        rate = _attr(da, "sample_rate_hz", cw, "float", None)
        if rate is not None and rate != fs:
            raise GearwhineInputError(
                f"{cw}sample_rate_hz={rate} differs from the recording's {fs}"
            )
        try:
            sensor = sensor_from_mapping(
                {k: da[f"sensor_{k}"] for k in SENSOR_FIELDS if f"sensor_{k}" in da}
            )
        except GearwhineInputError as exc:
            raise GearwhineInputError(f"{cw}attribute {exc}") from None
        raw = _read_dataset(ds, where, fh)
        out.append(
            RawChannel(
                name=name,
                raw=raw,
                unit=_attr(da, "unit", cw, "str", "1"),
                quantity=_attr(da, "quantity", cw, "str", "other"),
                scale=_attr(da, "scale_factor", cw, "float", 1.0),
                offset=_attr(da, "add_offset", cw, "float", 0.0),
                sensor=sensor,
                pulses_per_rev=_attr(da, "pulses_per_rev", cw, "int", None),
                full_scale=_attr(da, "full_scale", cw, "pair", None),
                clipped=_attr(da, "clipped", cw, "bool", None),
                metadata=loads_metadata(_attr(da, "metadata_json", cw, "str", None), cw),
            )
        )
    if not out:
        raise GearwhineInputError(f"{where}recording has no channels")
    return RawRecording(
        sample_rate_hz=fs,
        channels=tuple(out),
        start_time=parse_datetime(_attr(a, "start_time", where, "str", None), where),
        source=source or group.file.filename,
        metadata=loads_metadata(_attr(a, "metadata_json", where, "str", None), where),
    )


def _external_target(parent: str, filename: str) -> Path | None:
    """The file an external link (or a virtual source) names, as HDF5 resolves it: the
    name as given (absolute, or relative to the working directory), else relative to the
    directory of the file holding the link. ``None`` when neither exists."""
    p = Path(filename)
    if p.is_absolute():
        return p if p.is_file() else None
    for cand in (Path(parent).parent / p, p):
        if cand.is_file():
            return cand.resolve()
    return None


def _check_virtual_sources(ds: Any, parent: str, where: str) -> None:
    """Every source file of a virtual dataset must exist: HDF5 fills a missing one with the
    fill value (zeros), which would be a silently wrong sample."""
    for src in ds.virtual_sources():
        if src.file_name == ".":
            continue
        if _external_target(parent, src.file_name) is None:
            raise GearwhineInputError(
                f"{where}virtual dataset {ds.name!r}: source file {src.file_name!r} "
                f"({src.dset_name}) is missing"
            )


def linked_files(path: str | os.PathLike) -> list[Path]:
    """Files whose bytes an HDF5 file's datasets read: external-link targets, virtual-dataset
    sources and external raw storage (sorted, resolved; the file itself excluded).

    Used by the campaign store so a change in a linked file is detected like a change in
    the file itself.
    """
    h5py = _h5py()
    path = Path(path)
    found: set[Path] = set()
    seen: set[str] = set()

    def walk(g: Any, fname: str) -> None:
        for key in list(g):
            link = g.get(key, getlink=True)
            if isinstance(link, h5py.ExternalLink):
                t = _external_target(fname, link.filename)
                if t is None:
                    raise GearwhineInputError(
                        f"{path}: {g.name.rstrip('/')}/{key}: external link to "
                        f"{link.filename}:{link.path} cannot be resolved"
                    )
                found.add(t)
            try:
                obj = g[key]
            except (KeyError, OSError, RuntimeError):
                continue
            if isinstance(obj, h5py.Group):
                ident = f"{obj.file.filename}:{obj.name}"
                if ident not in seen:
                    seen.add(ident)
                    walk(obj, obj.file.filename)
            elif isinstance(obj, h5py.Dataset):
                if obj.is_virtual:
                    for src in obj.virtual_sources():
                        if src.file_name != ".":
                            t = _external_target(obj.file.filename, src.file_name)
                            if t is not None:
                                found.add(t)
                for ext in obj.external or ():
                    name = ext[0].decode() if isinstance(ext[0], bytes) else str(ext[0])
                    t = _external_target(obj.file.filename, name)
                    if t is not None:
                        found.add(t)

    with _open(path) as f:
        try:
            walk(f, f.filename)
        except RuntimeError as exc:
            raise GearwhineInputError(f"{path}: corrupt HDF5 structure ({exc})") from None
    me = path.resolve()
    return sorted(p for p in found if p != me)


def _open(path: Path):
    h5py = _h5py()
    try:
        return h5py.File(path, "r")
    except FileNotFoundError:
        raise
    except OSError as exc:
        raise GearwhineInputError(
            f"{path}: not a readable HDF5 file (truncated or corrupt?): {exc}"
        ) from None


def read_recording_hdf5(
    source: str | os.PathLike | Any,
    *,
    group: str | None = None,
    channels: Sequence[str] | None = None,
) -> Recording:
    """Read a recording in gearwhine's layout.

    Parameters
    ----------
    source : path or h5py.Group
        ``FILE.h5``, ``FILE.h5:GROUP`` or an open group.
    group : str, optional
        Group path inside the file (default: the file's root).
    channels : sequence of str, optional
        Read only these channels.
    """
    return _read_raw_any(source, group=group, channels=channels).to_recording()


def _read_raw_any(source, *, group=None, channels=None) -> RawRecording:
    h5py = _h5py()
    if isinstance(source, h5py.Group):
        return read_raw_hdf5(source, channels=channels)
    path, member = split_member(source)
    member = group if group is not None else member
    with _open(path) as f:
        try:
            g = _member(f, path, member)
            label = f"{path}:{member.strip('/')}" if member and member.strip("/") else str(path)
            return read_raw_hdf5(g, source=label, channels=channels)
        except (RuntimeError, KeyError, OSError) as exc:
            raise _structure_error(exc, f"{path}: ") from None


def _member(f: Any, path: Path, member: str | None) -> Any:
    if not member or member == "/":
        return f
    if member not in f:
        raise GearwhineInputError(f"{path}: no group {member!r} in this HDF5 file")
    g = f[member]
    if not isinstance(g, _h5py().Group):
        raise GearwhineInputError(f"{path}: {member!r} is a dataset, not a recording group")
    return g


def read_generic_hdf5(
    path: str | os.PathLike,
    *,
    datasets: Sequence[str] | Mapping[str, str],
    sample_rate_hz: float | None = None,
    units: Mapping[str, str] | None = None,
    quantities: Mapping[str, str] | None = None,
) -> RawRecording:
    """Read any HDF5 file whose 1-D datasets the user names.

    Parameters
    ----------
    path : path
        The HDF5 file.
    datasets : sequence of str or mapping name -> dataset path
        Dataset paths (channel names are the last path component) or an explicit mapping.
    sample_rate_hz : float, optional
        The common rate; if omitted, each dataset's ``sample_rate_hz`` / ``sample_rate`` /
        ``fs`` attribute is used (they must agree).
    units, quantities : mapping channel -> str, optional
        Units and quantities per channel; else a dataset's ``unit`` / ``units`` attribute, or
        ``"1"`` and ``"other"``.
    """
    path = Path(path)
    if isinstance(datasets, Mapping):
        items = list(datasets.items())
    else:
        items = [(str(d).rstrip("/").rsplit("/", 1)[-1], str(d)) for d in datasets]
    if not items:
        raise GearwhineInputError(f"{path}: datasets=[] names no channel")
    units = dict(units or {})
    quantities = dict(quantities or {})
    h5py = _h5py()
    out = []
    rates: dict[str, float] = {}
    with _open(path) as f:
        for name, dpath in items:
            if dpath not in f or not isinstance(f[dpath], h5py.Dataset):
                raise GearwhineInputError(f"{path}: no dataset {dpath!r} (channel {name!r})")
            ds = f[dpath]
            if ds.ndim != 1:
                raise GearwhineInputError(
                    f"{path}: dataset {dpath!r} has shape {ds.shape}; a channel is 1-D"
                )
            dw = f"{path}: dataset {dpath!r}: "
            for key in ("sample_rate_hz", "sample_rate", "fs"):
                if key in ds.attrs:
                    rates[name] = _attr(ds.attrs, key, dw, "float")
                    break
            unit = units.get(name) or _attr(
                ds.attrs, "unit" if "unit" in ds.attrs else "units", dw, "str", "1")
            out.append(
                RawChannel(name=name, raw=_read_dataset(ds, f"{path}: "), unit=unit,
                           quantity=quantities.get(name, "other"))
            )
    if sample_rate_hz is None:
        if len(rates) != len(items):
            missing = [n for n, _ in items if n not in rates]
            raise GearwhineInputError(
                f"{path}: dataset for channel {missing[0]!r} has no sample-rate attribute; "
                "pass sample_rate_hz=..."
            )
        distinct = sorted(set(rates.values()))
        if len(distinct) > 1:
            raise GearwhineInputError(f"{path}: sample-rate mismatch between datasets {rates}")
        sample_rate_hz = distinct[0]
    else:
        for name, r in rates.items():
            if r != float(sample_rate_hz):
                raise GearwhineInputError(
                    f"{path}: channel {name!r}: sample-rate mismatch, dataset says {r} Hz, "
                    f"sample_rate_hz={sample_rate_hz}"
                )
    return RawRecording(sample_rate_hz=float(sample_rate_hz), channels=tuple(out),
                        source=str(path))


def _structure_error(exc: Exception, where: str) -> Exception:
    """h5py's error for a corrupt object header / heap or an unresolvable link as one named
    line; an OSError about a file of its own (missing, no permission) is passed on as is."""
    if isinstance(exc, OSError) and getattr(exc, "filename", None):
        return exc
    return GearwhineInputError(
        f"{where}corrupt or unreadable HDF5 structure ({type(exc).__name__}: {exc})")
