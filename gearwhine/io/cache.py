"""Content-addressed cache of expensive model results (excitation, modal basis, ...).

An entry is keyed by the SHA-256 of a canonical JSON of everything that changes the result:
the kind of result, the caller's ``key_parts`` (gear-set content, model options, torques,
...), the gearwhine version and a fingerprint of the source code of the numerics
(``gearwhine/simulate/**.py`` and this module), so that an edited model never reads an old
result. The same inputs always give the same key; any change gives another.

Where: ``$GEARWHINE_CACHE`` if set, else the user cache directory by the platformdirs
convention, implemented here without the dependency: ``$XDG_CACHE_HOME/gearwhine`` or
``~/.cache/gearwhine`` on Linux and other POSIX systems, ``~/Library/Caches/gearwhine`` on
macOS, ``%LOCALAPPDATA%\\gearwhine\\Cache`` on Windows.

Layout: ``<root>/<kind>/<key[:2]>/<key><ext>`` (the payload, written by the caller's
``encode``) and ``<key>.json`` beside it (the manifest: kind, key parts, SHA-256 and size of
the payload, gearwhine version, creation time). Writes are atomic: the payload and then the
manifest are written to temporary files in the same folder and moved into place with
``os.replace``; an entry counts only when its manifest exists and the payload's SHA-256
matches it. A run killed mid-write therefore leaves at most a temporary file (ignored, and
removed by :func:`clear`), and a corrupted payload is detected by its hash, removed and
rebuilt (with a warning).

Size: after every write the cache is pruned to ``$GEARWHINE_CACHE_MAX_MB`` megabytes (default
2000; ``0`` disables the limit), least recently used first (a hit refreshes its entry's
manifest time), never removing the entry just written. ``gearwhine cache prune [--max-mb N]``
does the same by hand. The seed set's entries are ~1-50 MB each (the FE modal basis largest).

Public API
----------
CACHE_ENV           the environment variable naming the cache folder
default_cache_dir   ``$GEARWHINE_CACHE`` or the platform's user cache folder
cache_key           the hex key of (kind, key_parts)
fingerprint         a canonical, hashable description of a value (dataclasses, arrays, ...)
get_or_compute      the one call: read a valid entry, or compute, store and return
cache_info          entries and bytes per kind
clear               remove entries (all, or one kind)
prune               remove the least recently used entries down to a size limit
max_cache_bytes     the size limit: ``$GEARWHINE_CACHE_MAX_MB`` (default 2000 MB)
CacheEvent          what :func:`get_or_compute` did (hit, miss, rebuilt, disabled)
cached_excitation   :func:`gearwhine.simulate.excitation.compute_excitation` through the cache
cached_modal_basis  :func:`gearwhine.simulate.modal.build_modal_basis` through the cache
"""

from __future__ import annotations

import dataclasses
import hashlib
import json
import math
import os
import sys
import tempfile
import time
import warnings
from collections.abc import Callable, Mapping
from pathlib import Path
from typing import Any, TypeVar

import numpy as np

from gearwhine.errors import GearwhineInputError

__all__ = [
    "CACHE_ENV",
    "CacheEvent",
    "cache_info",
    "cache_key",
    "cached_excitation",
    "cached_modal_basis",
    "clear",
    "default_cache_dir",
    "fingerprint",
    "get_or_compute",
    "max_cache_bytes",
    "prune",
]

T = TypeVar("T")

#: Environment variable naming the cache folder.
CACHE_ENV = "GEARWHINE_CACHE"
#: Environment variable of the size limit, MB (0: no limit).
CACHE_MAX_ENV = "GEARWHINE_CACHE_MAX_MB"
#: Default size limit, MB.
DEFAULT_MAX_MB = 2000.0
#: Layout version of the entries (part of every key).
LAYOUT_VERSION = 1
_TMP_MARK = ".tmp-"
_MANIFEST = ".json"


def default_cache_dir() -> Path:
    """``$GEARWHINE_CACHE``, else the user cache folder of the platform (see module doc)."""
    env = os.environ.get(CACHE_ENV, "").strip()
    if env:
        return Path(env).expanduser()
    if sys.platform == "win32":
        base = os.environ.get("LOCALAPPDATA") or str(Path.home() / "AppData" / "Local")
        return Path(base) / "gearwhine" / "Cache"
    if sys.platform == "darwin":
        return Path.home() / "Library" / "Caches" / "gearwhine"
    xdg = os.environ.get("XDG_CACHE_HOME", "").strip()
    # the XDG rule: a relative XDG_CACHE_HOME is invalid and ignored
    base = Path(xdg) if xdg and Path(xdg).is_absolute() else Path.home() / ".cache"
    return base / "gearwhine"


def _canon(value: Any) -> Any:
    """JSON-able canonical form (exact floats, arrays by content hash)."""
    if dataclasses.is_dataclass(value) and not isinstance(value, type):
        return {"__type__": type(value).__name__,
                **{f.name: _canon(getattr(value, f.name)) for f in dataclasses.fields(value)}}
    if isinstance(value, Mapping):
        return {str(k): _canon(v) for k, v in sorted(value.items(), key=lambda kv: str(kv[0]))}
    if isinstance(value, np.ndarray):
        arr = np.ascontiguousarray(value)
        if arr.dtype == object:
            return [_canon(v) for v in arr.tolist()]
        return {"__array__": arr.dtype.str, "shape": list(arr.shape),
                "sha256": hashlib.sha256(arr.tobytes()).hexdigest()}
    if isinstance(value, np.generic):
        return _canon(value.item())
    if isinstance(value, bool | int | str) or value is None:
        return value
    if isinstance(value, float):
        # hex is exact and also encodes nan / inf, which JSON cannot
        return {"__float__": value.hex()} if not math.isfinite(value) else value
    if isinstance(value, list | tuple):
        return [_canon(v) for v in value]
    if isinstance(value, set | frozenset):
        return sorted((_canon(v) for v in value), key=repr)
    if isinstance(value, Path):
        return str(value)
    if callable(value):
        name = f"{getattr(value, '__module__', '')}.{getattr(value, '__qualname__', '')}"
        code = getattr(value, "__code__", None)
        if "<lambda>" in name or "<locals>" in name or getattr(value, "__closure__", None):
            raise GearwhineInputError(
                f"cannot cache a result that depends on the anonymous function {name}")
        # a module-level function: its name and its byte code (an edited body is another key)
        body = (hashlib.sha256(code.co_code + repr(code.co_consts).encode()).hexdigest()
                if code is not None else "")
        return {"__callable__": name, "code": body}
    raise GearwhineInputError(f"cannot fingerprint a {type(value).__name__} for the cache")


def fingerprint(value: Any) -> str:
    """SHA-256 (hex) of the canonical JSON of ``value``.

    Dataclasses (e.g. a GearSet), mappings, sequences, numpy arrays (by dtype, shape and
    bytes), numbers (exact) and strings are supported; an unsupported type raises rather
    than being silently ignored.
    """
    text = json.dumps(_canon(value), sort_keys=True, separators=(",", ":"), allow_nan=False)
    return hashlib.sha256(text.encode()).hexdigest()


_CODE_FP: str | None = None


def _code_fingerprint() -> str:
    """SHA-256 over the sources of ``gearwhine/simulate`` and this module (once per process)."""
    global _CODE_FP  # a memo of immutable file contents, not a setting
    if _CODE_FP is None:
        pkg = Path(__file__).resolve().parents[1]
        h = hashlib.sha256()
        files = sorted((pkg / "simulate").rglob("*.py")) + [Path(__file__).resolve()]
        for f in files:
            h.update(str(f.relative_to(pkg)).encode())
            h.update(f.read_bytes())
        _CODE_FP = h.hexdigest()
    return _CODE_FP


def _check_kind(kind: str) -> None:
    if not kind or not all(c.isalnum() or c in "-_" for c in kind):
        raise GearwhineInputError(f"cache kind {kind!r} must be letters, digits, '-' or '_'")


def cache_key(kind: str, key_parts: Mapping[str, Any]) -> str:
    """The hex key of an entry: SHA-256 of kind, key parts, version and code fingerprint."""
    import gearwhine

    _check_kind(kind)
    return fingerprint({"kind": kind, "layout": LAYOUT_VERSION, "parts": dict(key_parts),
                        "gearwhine": gearwhine.__version__, "code": _code_fingerprint()})


@dataclasses.dataclass(frozen=True, slots=True, kw_only=True)
class CacheEvent:
    """What :func:`get_or_compute` did.

    Attributes
    ----------
    kind, key : str
    status : {"hit", "miss", "rebuilt", "disabled"}
        ``rebuilt``: an entry existed but failed its hash check (or could not be decoded) and
        was recomputed.
    path : Path or None
        The payload file (None when disabled).
    seconds : float
        Time to read (hit) or to compute and store (otherwise), s.
    """

    kind: str
    key: str
    status: str
    path: Path | None
    seconds: float


def _sha256_file(path: Path) -> str:
    h = hashlib.sha256()
    with open(path, "rb") as fh:
        for block in iter(lambda: fh.read(1 << 20), b""):
            h.update(block)
    return h.hexdigest()


def _atomic_write_text(path: Path, text: str) -> None:
    fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=f"{path.name}{_TMP_MARK}")
    try:
        with os.fdopen(fd, "w", encoding="utf-8") as fh:
            fh.write(text)
            fh.flush()
            os.fsync(fh.fileno())
        os.replace(tmp, path)
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise


def _remove_entry(payload: Path) -> None:
    payload.with_name(payload.name + _MANIFEST).unlink(missing_ok=True)
    payload.unlink(missing_ok=True)


def _valid(payload: Path, key: str) -> bool:
    manifest = payload.with_name(payload.name + _MANIFEST)
    if not (payload.is_file() and manifest.is_file()):
        return False
    try:
        meta = json.loads(manifest.read_text(encoding="utf-8"))
        return (meta.get("key") == key and meta.get("size") == payload.stat().st_size
                and meta.get("sha256") == _sha256_file(payload))
    except (OSError, ValueError, AttributeError):
        return False


def get_or_compute(
    kind: str,
    key_parts: Mapping[str, Any],
    compute: Callable[[], T],
    *,
    encode: Callable[[T, Path], None],
    decode: Callable[[Path], T],
    suffix: str = ".bin",
    enabled: bool = True,
    root: str | Path | None = None,
    on_event: Callable[[CacheEvent], None] | None = None,
) -> T:
    """Read the cached result of ``compute()`` for these inputs, or compute and store it.

    Parameters
    ----------
    kind : str
        Kind of result (folder name), e.g. ``"modal"``, ``"excitation"``, ``"transfer"``.
    key_parts : mapping
        Every input that changes the result (see :func:`fingerprint` for the accepted
        types), e.g. ``{"gearset": gs, "model": "full", "fmax_hz": 1e4}``.
    compute : callable () -> T
    encode : callable (value, path)
        Writes the value to ``path`` (a temporary file name ending in ``suffix``).
    decode : callable (path) -> T
        Reads it back; an exception here marks the entry corrupt (rebuilt).
    suffix : str
        File name ending the codec needs (``".npz"``, ``".h5"``).
    enabled : bool
        False (the CLI's ``--no-cache``): compute, read and write nothing.
    root : path, optional
        Cache folder (default :func:`default_cache_dir`).
    on_event : callable (CacheEvent), optional
        Told what happened (the CLI logs it).

    Returns
    -------
    T
        The decoded entry (a hit) or the computed value.
    """
    t0 = time.perf_counter()
    key = cache_key(kind, key_parts)

    def tell(status: str, path: Path | None) -> None:
        if on_event is not None:
            on_event(CacheEvent(kind=kind, key=key, status=status, path=path,
                                seconds=time.perf_counter() - t0))

    if not enabled:
        value = compute()
        tell("disabled", None)
        return value
    folder = (Path(root) if root is not None else default_cache_dir()) / kind / key[:2]
    payload = folder / f"{key}{suffix}"
    status = "miss"
    manifest = payload.with_name(payload.name + _MANIFEST)
    if payload.exists() and not manifest.exists():
        # the payload of a write killed before its manifest: incomplete, not corrupt
        payload.unlink(missing_ok=True)
    elif manifest.exists():
        if _valid(payload, key):
            try:
                value = decode(payload)
            except Exception as exc:  # a payload that hashes right but does not decode
                warnings.warn(f"cache entry {payload} does not decode ({exc}); rebuilding",
                              stacklevel=2)
            else:
                _replay_warnings(manifest)
                try:
                    os.utime(manifest)         # recently used: pruned last
                except OSError:
                    pass
                tell("hit", payload)
                return value
        else:
            warnings.warn(f"cache entry {payload} failed its hash check; rebuilding",
                          stacklevel=2)
        _remove_entry(payload)
        status = "rebuilt"
    value, caught = _compute_recording_warnings(compute)
    try:
        folder.mkdir(parents=True, exist_ok=True)
        fd, tmp_name = tempfile.mkstemp(dir=folder, prefix=f"{key}{_TMP_MARK}", suffix=suffix)
        os.close(fd)
        tmp = Path(tmp_name)
        try:
            encode(value, tmp)
            with open(tmp, "rb") as fh:
                os.fsync(fh.fileno())
            meta = {"kind": kind, "key": key, "size": tmp.stat().st_size,
                    "sha256": _sha256_file(tmp), "created_utc": time.strftime(
                        "%Y-%m-%dT%H:%M:%SZ", time.gmtime()),
                    "gearwhine": _version(), "parts": _describe(key_parts),
                    "warnings": caught}
            # payload first, manifest last: without its manifest a payload does not count
            os.replace(tmp, payload)
        except BaseException:
            tmp.unlink(missing_ok=True)
            raise
        _atomic_write_text(payload.with_name(payload.name + _MANIFEST),
                           json.dumps(meta, indent=1, sort_keys=True))
    except OSError as exc:
        # an unwritable cache must not cost the user the result
        warnings.warn(f"could not write the cache entry in {folder} ({exc})", stacklevel=2)
    else:
        base = Path(root) if root is not None else default_cache_dir()
        try:
            limit = max_cache_bytes()
            if limit is not None:
                prune(base, max_bytes=limit, keep=(payload,))
        except OSError as exc:
            warnings.warn(f"could not prune the cache in {base} ({exc})", stacklevel=2)
    tell(status, payload)
    return value


def max_cache_bytes() -> int | None:
    """The cache size limit in bytes from ``$GEARWHINE_CACHE_MAX_MB`` (default 2000 MB), or
    None when it is 0 (no limit).

    Raises
    ------
    GearwhineInputError
        When the variable is not a number >= 0.
    """
    text = os.environ.get(CACHE_MAX_ENV, "").strip()
    try:
        mb = float(text) if text else DEFAULT_MAX_MB
    except ValueError:
        mb = math.nan
    if not (math.isfinite(mb) and mb >= 0):
        raise GearwhineInputError(f"${CACHE_MAX_ENV}={text!r} must be a size in MB >= 0 "
                                  "(0: no limit)")
    return None if mb == 0 else int(mb * 1e6)


def prune(root: str | Path | None = None, *, max_bytes: int,
          keep: tuple[Path, ...] = ()) -> tuple[int, int]:
    """Remove the least recently used entries until the cache holds at most ``max_bytes``.

    Parameters
    ----------
    root : path, optional
        Default :func:`default_cache_dir`.
    max_bytes : int
        Size limit (payloads + manifests + gear-sector files), bytes, >= 0.
    keep : tuple of path
        Payloads never removed (the entry just written).

    Returns
    -------
    (int, int)
        Entries removed, bytes freed.
    """
    if not max_bytes >= 0:
        raise GearwhineInputError(f"max_bytes={max_bytes!r} must be >= 0")
    base = Path(root) if root is not None else default_cache_dir()
    keep_set = {Path(k).resolve() for k in keep}
    items = []                                  # (last use, bytes, payload, manifest or None)
    for _kind, payload, man in _entries(base):
        try:
            size = (payload.stat().st_size if payload.is_file() else 0) + man.stat().st_size
            items.append((man.stat().st_mtime, size, payload, man))
        except OSError:                         # removed meanwhile by another process
            continue
    for f in _sector_files(base):
        try:
            st = f.stat()
        except OSError:
            continue
        items.append((st.st_mtime, st.st_size, f, None))
    total = sum(it[1] for it in items)
    n = freed = 0
    for _t, size, payload, man in sorted(items, key=lambda it: it[0]):
        if total <= max_bytes:
            break
        if payload.resolve() in keep_set:
            continue
        if man is None:
            payload.unlink(missing_ok=True)
        else:
            _remove_entry(payload)
        total -= size
        freed += size
        n += 1
    return n, freed


def _compute_recording_warnings(compute: Callable[[], T]) -> tuple[T, list[dict[str, str]]]:
    """compute(), its warnings shown as usual and also returned (stored with the entry)."""
    with warnings.catch_warnings(record=True) as rec:
        warnings.simplefilter("always")
        value = compute()
    caught = []
    for w in rec:
        warnings.warn_explicit(w.message, w.category, w.filename, w.lineno)
        caught.append({"category": f"{w.category.__module__}:{w.category.__qualname__}",
                       "message": str(w.message)})
    return value, caught


def _replay_warnings(manifest: Path) -> None:
    """Warnings the computation gave, again on a hit (e.g. an unloaded planet)."""
    import importlib

    try:
        stored = json.loads(manifest.read_text(encoding="utf-8")).get("warnings", [])
    except (OSError, ValueError):
        return
    for w in stored:
        mod, _, name = str(w.get("category", "")).partition(":")
        try:
            cat = getattr(importlib.import_module(mod), name)
            if not (isinstance(cat, type) and issubclass(cat, Warning)):
                raise TypeError
        except (ImportError, AttributeError, TypeError, ValueError):
            cat = UserWarning
        warnings.warn(f"{w.get('message', '')} (from the cache)", cat, stacklevel=3)


def _version() -> str:
    import gearwhine

    return gearwhine.__version__


def _describe(key_parts: Mapping[str, Any]) -> dict[str, Any]:
    """Short, readable key parts for the manifest (values or their fingerprints)."""
    out: dict[str, Any] = {}
    for k, v in key_parts.items():
        if isinstance(v, bool | int | float | str) or v is None:
            out[str(k)] = v if not (isinstance(v, float) and not math.isfinite(v)) else str(v)
        else:
            out[str(k)] = f"sha256:{fingerprint(v)[:16]}"
    return out


def _is_hex(text: str) -> bool:
    return bool(text) and all(c in "0123456789abcdef" for c in text)


def _entries(root: Path):
    """(kind, payload path, manifest path) of complete entries."""
    if not root.is_dir():
        return
    for kind_dir in sorted(p for p in root.iterdir() if p.is_dir()):
        for man in sorted(kind_dir.glob(f"??/*{_MANIFEST}")):
            if _TMP_MARK in man.name or not _is_hex(man.name[:64]):
                continue
            yield kind_dir.name, man.with_name(man.name[: -len(_MANIFEST)]), man


def _sector_files(base: Path) -> list[Path]:
    """The gear-sector influence files of :mod:`gearwhine.io.sector_cache` (``sector/<key>.npz``,
    a flat layout of its own), only files named by a 64-hex key."""
    d = base / "sector"
    if not d.is_dir():
        return []
    return [f for f in sorted(d.glob("*.npz")) if f.is_file() and _is_hex(f.stem)
            and len(f.stem) == 64]


def cache_info(root: str | Path | None = None) -> dict[str, Any]:
    """Entries, bytes and leftover temporary files of the cache.

    Returns
    -------
    dict
        ``{"root": str, "kinds": {kind: {"entries": n, "bytes": b}}, "entries": n,
        "bytes": b, "temporary_files": n, "max_bytes": limit or None}``.
    """
    base = Path(root) if root is not None else default_cache_dir()
    kinds: dict[str, dict[str, int]] = {}
    for kind, payload, man in _entries(base):
        d = kinds.setdefault(kind, {"entries": 0, "bytes": 0})
        d["entries"] += 1
        d["bytes"] += (payload.stat().st_size if payload.is_file() else 0) + man.stat().st_size
    for f in _sector_files(base):  # gearwhine.io.sector_cache: flat <key>.npz files
        d = kinds.setdefault("sector", {"entries": 0, "bytes": 0})
        d["entries"] += 1
        d["bytes"] += f.stat().st_size
    n_tmp = sum(1 for p in base.rglob(f"*{_TMP_MARK}*")) if base.is_dir() else 0
    try:
        limit = max_cache_bytes()
    except GearwhineInputError:
        limit = None
    return {"root": str(base), "kinds": kinds, "max_bytes": limit,
            "entries": sum(d["entries"] for d in kinds.values()),
            "bytes": sum(d["bytes"] for d in kinds.values()), "temporary_files": n_tmp}


def clear(root: str | Path | None = None, *, kind: str | None = None) -> int:
    """Remove cache entries (and temporary files); returns the number of entries removed.

    Parameters
    ----------
    root : path, optional
        Default :func:`default_cache_dir`.
    kind : str, optional
        Only this kind.
    """
    base = Path(root) if root is not None else default_cache_dir()
    if kind is not None:
        _check_kind(kind)
    n = 0
    for k, payload, _man in list(_entries(base)):
        if kind is None or k == kind:
            _remove_entry(payload)
            n += 1
    if kind is None or kind == "sector":
        for f in _sector_files(base):
            f.unlink(missing_ok=True)
            n += 1
    # orphans: temporary files and payloads without a manifest (only files named by a key,
    # in <kind>/<2 hex>/ folders: a cache root pointed at a user folder loses nothing else)
    for sub in ([base / kind] if kind is not None else
                ([p for p in base.iterdir() if p.is_dir()] if base.is_dir() else [])):
        for d in (sub.glob("??") if sub.is_dir() else ()):
            if not (d.is_dir() and _is_hex(d.name)):
                continue
            for f in d.iterdir():
                if not (f.is_file() and _is_hex(f.name[:64]) and len(f.name) > 64):
                    continue
                manifest = f.name.endswith(_MANIFEST)
                if _TMP_MARK in f.name or (not manifest and not f.with_name(
                        f.name + _MANIFEST).exists()):
                    f.unlink(missing_ok=True)
            if not any(d.iterdir()):
                d.rmdir()
    return n


# ----------------------------------------------------------------------------- model results


def _gearset_part(gearset: Any) -> Any:
    """A gear set's key part: its full content (every table of the file, as parsed)."""
    from gearwhine.simulate.gearset import resolve_gearset

    if isinstance(gearset, str | Path):
        gearset = resolve_gearset(gearset)
    return gearset


def cached_excitation(gearset: Any, *, enabled: bool = True,
                      root: str | Path | None = None,
                      on_event: Callable[[CacheEvent], None] | None = None,
                      progress: Callable[[int, int], None] | None = None,
                      **options: Any) -> Any:
    """:func:`~gearwhine.simulate.excitation.compute_excitation` through the cache.

    ``options`` are compute_excitation's keywords (``torque_nm``, ``n_positions``,
    ``n_slices``, ``torque_step``, ``contact``, ``body_coupling``, ``body_influence``,
    ``n_harmonics_converged``, ...), passed on unchanged. Keyed by the gear set's content and
    every option given (``None`` = the set's own default, which is part of its content; a
    module-level function such as ``body_influence`` by its name and byte code). Stored in
    the HDF5 layout of :mod:`gearwhine.io.excitation_h5` (bit-exact round trip).
    """
    from gearwhine.io.excitation_h5 import read_excitation, write_excitation
    from gearwhine.simulate.excitation import compute_excitation

    gs = _gearset_part(gearset)
    parts = {"gearset": gs, **options}
    return get_or_compute(
        "excitation", parts,
        lambda: compute_excitation(gs, progress=progress, **options),
        encode=lambda v, path: write_excitation(path, v), decode=read_excitation,
        suffix=".h5", enabled=enabled, root=root, on_event=on_event)


def cached_modal_basis(gearset: Any, *, mean_stiffness_n_per_m: Any = None,
                       model: str = "full", fmax_hz: float = 10_000.0,
                       sensors: Any = (), damping: Any = None, housing: Any = None,
                       enabled: bool = True, root: str | Path | None = None,
                       on_event: Callable[[CacheEvent], None] | None = None,
                       progress: Callable[[int, int], None] | None = None) -> Any:
    """:func:`~gearwhine.simulate.modal.build_modal_basis` through the cache.

    Keyed by the gear set's content (or the lumped parameters), the mean mesh stiffnesses,
    the model, f_max, the extra observation points, the damping and the housing. Stored in
    the NPZ layout of :mod:`gearwhine.io.modal_h5` (bit-exact round trip of every array).
    """
    from gearwhine.io.modal_h5 import read_modal_basis, write_modal_basis
    from gearwhine.simulate.modal import DEFAULT_ZETA, build_modal_basis, load_modal_input

    src = load_modal_input(gearset) if isinstance(gearset, str | Path) else gearset
    zeta = DEFAULT_ZETA if damping is None else damping
    stiff = (mean_stiffness_n_per_m if mean_stiffness_n_per_m is None
             or isinstance(mean_stiffness_n_per_m, str)
             else np.asarray(mean_stiffness_n_per_m, dtype=float))
    parts = {"source": src, "mean_stiffness_n_per_m": stiff, "model": model,
             "fmax_hz": float(fmax_hz), "sensors": list(sensors), "damping": zeta,
             "housing": housing}
    return get_or_compute(
        "modal", parts,
        lambda: build_modal_basis(src, mean_stiffness_n_per_m=stiff, model=model,
                                  fmax_hz=fmax_hz, sensors=sensors, damping=zeta,
                                  housing=housing, progress=progress),
        encode=lambda v, path: write_modal_basis(path, v), decode=read_modal_basis,
        suffix=".npz", enabled=enabled, root=root, on_event=on_event)
