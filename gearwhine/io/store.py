"""The HDF5 campaign store: import campaigns, list runs, load runs.

Layout (``docs/formats.md``, "Campaign store")::

    /                       attrs: gearwhine_format = "campaign_store", gearwhine_format_version = 1
      campaigns/<name>      attrs: manifest_toml, manifest_sha256, description, synthetic,
                                   gearset, gearset_toml, bench_json, imported_at
      runs/<run>            a recording group in gearwhine's HDF5 layout (raw samples in the
                            source's dtype + scale_factor), plus attrs: campaign, run_json,
                            source_file, source_sha256, sidecar_sha256, entry_sha256,
                            run_sha256, imported_at

Guarantees
----------
* Atomic: an import builds a new store in a temporary file next to the old one (copying the
  kept groups) and ``os.replace``s it; any failure leaves the store exactly as it was.
  A lock file ``<store>.lock`` serialises concurrent imports.
* Idempotent: each run carries the SHA-256 of its source file (and WAV sidecar) and of its
  manifest entry; re-importing an unchanged campaign does not touch the store file at all.
* A changed source file or manifest entry is detected and reported; the stored run is only
  replaced with ``update=True``. A run name already used by another campaign is an error:
  two runs never silently overwrite each other. Runs no longer in the manifest are kept.
* Bit-exact: raw samples are stored in the source's dtype with the scale to physical units, so
  ``load_run`` gives exactly the float64 values ``load_recording`` gives on the source file.
"""

from __future__ import annotations

import errno
import hashlib
import json
import math
import os
import tempfile
import warnings
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field
from datetime import UTC, datetime
from pathlib import Path
from typing import Any

import numpy as np

from gearwhine import __version__
from gearwhine.errors import GearwhineInputError
from gearwhine.io._raw import ClippingWarning, RawRecording
from gearwhine.io.campaign import Manifest, RunSpec, load_manifest
from gearwhine.io.channelmap import apply_channel_specs, check_unit
from gearwhine.io.recording import Recording

__all__ = [
    "STORE_FORMAT",
    "STORE_VERSION",
    "ImportReport",
    "RunInfo",
    "import_campaign",
    "list_runs",
    "load_run",
    "load_run_raw",
    "run_info",
    "show_run",
    "prepare_run",
    "count_tacho_pulses",
    "is_store",
    "run_group_path",
    "check_campaign",
    "Interrupted",
    "StoreRecoveryWarning",
    "SPACE_MARGIN_BYTES",
]

STORE_FORMAT = "campaign_store"  # == gearwhine.io.hdf5.STORE_FORMAT_NAME
STORE_VERSION = 1


def run_group_path(run: str) -> str:
    """HDF5 path of a run's group."""
    return f"runs/{run}"


def _h5py():
    import h5py

    return h5py


def _s(v: Any) -> str:
    if isinstance(v, bytes):
        return v.decode("utf-8")
    return str(v)


def is_store(path: str | os.PathLike) -> bool:
    """True when ``path`` is an HDF5 campaign store."""
    from gearwhine.io.hdf5 import _open

    p = Path(path)
    if not p.is_file():
        return False
    with _open(p) as f:
        return _s(f.attrs.get("gearwhine_format", "")) == STORE_FORMAT


# --------------------------------------------------------------------------- records


@dataclass(frozen=True, slots=True, kw_only=True)
class ImportReport:
    """What an import did.

    Parameters
    ----------
    store : Path
        The store file.
    campaign : str
        Campaign name.
    added, updated, unchanged : tuple of str
        Run names by outcome (``updated`` only with ``update=True``).
    not_in_manifest : tuple of str
        Runs of this campaign in the store that the manifest no longer lists (kept).
    changes : tuple of str
        One line per detected change (changed source file, changed manifest entry).
    warnings : tuple of str
        Accepted clipped channels and similar notes.
    store_changed : bool
        False when the store file was not touched (an unchanged re-import).
    """

    store: Path
    campaign: str
    added: tuple[str, ...] = ()
    updated: tuple[str, ...] = ()
    unchanged: tuple[str, ...] = ()
    not_in_manifest: tuple[str, ...] = ()
    changes: tuple[str, ...] = ()
    warnings: tuple[str, ...] = ()
    store_changed: bool = False

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready form."""
        return {
            "store": str(self.store), "campaign": self.campaign, "added": list(self.added),
            "updated": list(self.updated), "unchanged": list(self.unchanged),
            "not_in_manifest": list(self.not_in_manifest), "changes": list(self.changes),
            "warnings": list(self.warnings), "store_changed": self.store_changed,
        }


@dataclass(frozen=True, slots=True, kw_only=True)
class RunInfo:
    """A stored run's conditions and shape (no samples)."""

    name: str
    campaign: str
    synthetic: bool
    file: str
    format: str
    output_torque_nm: float
    direction: str
    date: str
    sample_rate_hz: float
    n_samples: int
    channels: tuple[str, ...]
    tacho_channel: str
    pulses_per_rev: int
    clipped_channels: tuple[str, ...]
    source_sha256: str
    imported_at: str
    speed_range_rpm: tuple[float, float] | None = None
    notes: str = ""
    extra: Mapping[str, Any] = field(default_factory=dict)

    @property
    def duration_s(self) -> float:
        """Record length, s."""
        return self.n_samples / self.sample_rate_hz

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready form."""
        return {
            "name": self.name, "campaign": self.campaign, "synthetic": self.synthetic,
            "file": self.file, "format": self.format, "output_torque_nm": self.output_torque_nm,
            "direction": self.direction, "date": self.date,
            "sample_rate_hz": self.sample_rate_hz, "n_samples": self.n_samples,
            "duration_s": self.duration_s, "channels": list(self.channels),
            "tacho_channel": self.tacho_channel, "pulses_per_rev": self.pulses_per_rev,
            "clipped_channels": list(self.clipped_channels),
            "speed_range_rpm": list(self.speed_range_rpm) if self.speed_range_rpm else None,
            "source_sha256": self.source_sha256, "imported_at": self.imported_at,
            "notes": self.notes,
        }


# --------------------------------------------------------------------------- validation


def count_tacho_pulses(x: np.ndarray, sample_rate_hz: float = 1.0) -> int:
    """Pulses of a tacho, found by the same rule as ``orders`` uses
    (:func:`gearwhine.correlate.tacho.find_tacho_edges`: percentile levels, or narrow-pulse
    levels when the pulses are rare excursions).

    Parameters
    ----------
    x : ndarray, shape (n,)
        Tacho samples (any unit).
    sample_rate_hz : float
        Only scales the edge times (the count does not depend on it).

    Returns
    -------
    int
        Number of rising edges; 0 for a flat signal.
    """
    from gearwhine.correlate.tacho import count_pulses

    x = np.asarray(x, dtype=np.float64)
    if x.size < 2:
        return 0
    return count_pulses(x, sample_rate_hz)


#: The tacho's speed (5th-95th percentile over time of its pulse intervals) may lie this far
#: (relative) outside the manifest's ``speed_range_rpm``: the nominal range of a run-up is
#: approximate, a wrong range or pulses_per_rev (a factor of 2 or more) is not.
SPEED_RANGE_TOLERANCE = 0.15


def _check_speed_range(run: RunSpec, manifest: Manifest, edges: np.ndarray, where: str) -> None:
    """Refuse a run whose tacho speed contradicts its ``speed_range_rpm`` (input shaft)."""
    if run.speed_range_rpm is None or run.tacho.shaft != manifest.bench.input_shaft:
        return
    dt = np.diff(np.asarray(edges, dtype=np.float64))
    dt = dt[dt > 0]
    if dt.size < 2:
        return
    rpm = 60.0 / (dt * run.tacho.pulses_per_rev)
    # percentiles over time (each interval weighted by its duration), not over pulses: a
    # run-up has more pulses at its top speed
    order = np.argsort(rpm)
    cum = np.cumsum(dt[order]) / np.sum(dt)
    p5, p95 = (float(rpm[order][min(int(np.searchsorted(cum, q)), rpm.size - 1)])
               for q in (0.05, 0.95))
    lo, hi = sorted(float(v) for v in run.speed_range_rpm)
    tol = SPEED_RANGE_TOLERANCE
    if p5 < lo * (1 - tol) or p95 > hi * (1 + tol):
        raise GearwhineInputError(
            f"{where}speed_range_rpm={list(run.speed_range_rpm)} but the tacho "
            f"{run.tacho.channel!r} ({run.tacho.pulses_per_rev} ppr) reads {p5:.0f}-{p95:.0f} "
            "rpm (5th-95th percentile over time): check speed_range_rpm and pulses_per_rev")


def _sha256_file(path: Path) -> str:
    h = hashlib.sha256()
    with open(path, "rb") as f:
        for block in iter(lambda: f.read(1 << 20), b""):
            h.update(block)
    return h.hexdigest()


def _canonical(obj: Any) -> str:
    from gearwhine.io._util import _default

    return json.dumps(obj, sort_keys=True, separators=(",", ":"), default=_default)


def _sidecar(run: RunSpec) -> Path | None:
    from gearwhine.io.load import detect_format

    if detect_format(run.path, run.format) == "wav":
        from gearwhine.io.wav import sidecar_path

        side = run.options.get("sidecar")
        sp = Path(side) if isinstance(side, str) else sidecar_path(run.path)
        if side is not False and sp.is_file():
            return sp
    return None


def _linked_sha256(run: RunSpec) -> str:
    """SHA-256 over the files an HDF5 source reads through external links, virtual datasets
    and external storage ("" when there are none or the source is not HDF5): a change in a
    linked file is a change of the run."""
    from gearwhine.io.load import detect_format

    if detect_format(run.path, run.format) != "hdf5":
        return ""
    from gearwhine.io.hdf5 import linked_files

    files = linked_files(run.path)
    if not files:
        return ""
    h = hashlib.sha256()
    for f in files:
        h.update(f"{f}:{_sha256_file(f)}\n".encode())
    return h.hexdigest()


def _hashes(run: RunSpec, manifest: Manifest) -> dict[str, str]:
    src = _sha256_file(run.path)
    sp = _sidecar(run)
    side = _sha256_file(sp) if sp is not None else ""
    linked = _linked_sha256(run)
    entry = hashlib.sha256(_canonical({
        "run": run.to_dict(), "campaign": manifest.campaign.name,
        "bench": manifest.bench.name, "synthetic": manifest.campaign.synthetic,
    }).encode()).hexdigest()
    # Runs without linked files keep the hash they always had (stores stay compatible).
    key = f"{src}:{side}:{entry}" + (f":{linked}" if linked else "")
    total = hashlib.sha256(key.encode()).hexdigest()
    out = {"source_sha256": src, "sidecar_sha256": side, "entry_sha256": entry,
           "run_sha256": total}
    if linked:
        out["linked_sha256"] = linked
    return out


def prepare_run(run: RunSpec, manifest: Manifest) -> tuple[RawRecording, tuple[str, ...]]:
    """Load and validate one run of a manifest, ready for the store.

    Returns
    -------
    raw : RawRecording
        Mapped, calibrated raw channels with clipping flags set and run metadata attached.
    notes : tuple of str
        Warnings (accepted clipped channels).

    Raises
    ------
    GearwhineInputError
        Unreadable / truncated / corrupt file, sample-rate mismatch, a mapped or tacho channel
        missing, a unit that does not suit its quantity, NaN/inf samples, a clipped channel not
        marked ``accept_clipped``, a tacho with no pulses. The message names the manifest, the
        run, the file and the channel.
    """
    from gearwhine.io.load import detect_format, load_raw

    where = f"{manifest.path}: run {run.name!r}: "
    options = dict(run.options)
    if (detect_format(run.path, run.format) == "csv" and run.sample_rate_hz is not None
            and "sample_rate_hz" not in options):
        # A CSV without a time column takes the run's rate; with one, the rate is checked.
        options["sample_rate_hz"] = run.sample_rate_hz
    try:
        raw = load_raw(run.path, format=run.format, **options)
    except GearwhineInputError as exc:
        raise GearwhineInputError(f"{where}{exc}") from None
    except TypeError as exc:
        raise GearwhineInputError(f"{where}bad reader option in 'options' ({exc})") from None
    raw = apply_channel_specs(raw, run.channels, f"{where}{run.file}: ")
    if run.sample_rate_hz is not None and not math.isclose(raw.sample_rate_hz, run.sample_rate_hz,
                                                           rel_tol=1e-9):
        raise GearwhineInputError(
            f"{where}{run.file}: sample-rate mismatch: the file is sampled at "
            f"{raw.sample_rate_hz:.9g} Hz, the manifest says sample_rate_hz={run.sample_rate_hz}"
        )
    if run.tacho.channel not in raw.channel_names:
        raise GearwhineInputError(
            f"{where}{run.file}: tacho channel {run.tacho.channel!r} is not in the recording "
            f"(channels: {list(raw.channel_names)})"
        )
    chans = []
    for c in raw.channels:
        if c.name == run.tacho.channel:
            c = c.replace(quantity="tacho", pulses_per_rev=run.tacho.pulses_per_rev)
        check_unit(c.quantity, c.unit, f"{where}{run.file}: channel {c.name!r}: ")
        chans.append(c)
    raw = raw.replace(channels=tuple(chans))
    try:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", ClippingWarning)
            rec = raw.to_recording(warn=False)
    except GearwhineInputError as exc:
        raise GearwhineInputError(f"{where}{exc}") from None
    accept = {s.name: s.accept_clipped for s in run.channels}
    notes = []
    for c in rec.channels:
        if c.clipped:
            if not accept.get(c.name, False):
                raise GearwhineInputError(
                    f"{where}{run.file}: channel {c.name!r} is clipped (samples at the "
                    "acquisition limits); set accept_clipped = true in its channel entry to "
                    "import it flagged"
                )
            notes.append(f"run {run.name!r}: channel {c.name!r} is clipped (accepted, flagged)")
    from gearwhine.correlate.tacho import find_tacho_edges

    tacho = rec.channel(run.tacho.channel)
    try:  # the rule `orders` applies: a tacho import accepts is one `orders` can use
        edges = find_tacho_edges(tacho.data, rec.sample_rate_hz,
                                 name=f"tacho channel {tacho.name!r}")[0]
    except GearwhineInputError as exc:
        raise GearwhineInputError(f"{where}{run.file}: {exc}") from None
    _check_speed_range(run, manifest, edges, where)
    clipped = {c.name: c.clipped for c in rec.channels}
    raw = raw.replace(channels=tuple(c.replace(clipped=clipped[c.name]) for c in raw.channels))
    meta = dict(raw.metadata)
    meta.update({
        "campaign": manifest.campaign.name, "run": run.name,
        "synthetic": manifest.campaign.synthetic, "bench": manifest.bench.name,
        "input_shaft": manifest.bench.input_shaft, "output_shaft": manifest.bench.output_shaft,
        "fixed_member": manifest.bench.fixed_member,
        "output_torque_nm": run.output_torque_nm, "direction": run.direction,
        "date": run.date.isoformat(), "tacho_channel": run.tacho.channel,
        "tacho_pulses_per_rev": run.tacho.pulses_per_rev, "tacho_shaft": run.tacho.shaft,
        "source_file": run.file, "format": detect_format(run.path, run.format),
    })
    if run.speed_range_rpm is not None:
        meta["speed_range_rpm"] = list(run.speed_range_rpm)
    if manifest.campaign.gearset:
        meta["gearset"] = manifest.campaign.gearset
    start = raw.start_time
    if start is None and isinstance(run.date, datetime):
        start = run.date
    return raw.replace(metadata=meta, start_time=start, source=f"{run.path}"), tuple(notes)


# --------------------------------------------------------------------------- import


def _pid_alive(pid: int) -> bool:
    """True when a process ``pid`` exists (on this machine)."""
    if pid <= 0:
        return False
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except PermissionError:
        return True
    return True


class _Lock:
    """An exclusive advisory lock on ``<store>.lock`` (POSIX ``flock``).

    The holder writes its PID into the file. The kernel releases a ``flock`` when its holder
    dies, so a lock file left by a killed import (``kill -9``) is taken over by the next one;
    ``stale`` then says which process left it.
    """

    def __init__(self, store: Path) -> None:
        self.path = store.with_name(store.name + ".lock")
        self.fd: int | None = None
        self.stale: str | None = None

    def __enter__(self) -> _Lock:
        try:
            import fcntl
        except ImportError:  # not POSIX: no advisory lock, imports are still atomic
            return self
        self.fd = os.open(self.path, os.O_CREAT | os.O_RDWR, 0o644)
        try:
            fcntl.flock(self.fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except BlockingIOError:
            os.close(self.fd)
            self.fd = None
            raise GearwhineInputError(
                f"{self.path}: another import into this store is running"
            ) from None
        # The holder removes the lock file when it is done (no 0-byte file left beside the
        # store). A process that opened the file just before that removal may then hold a
        # lock on an unlinked inode: check the path still names the locked file.
        try:
            same = os.path.samestat(os.fstat(self.fd), os.stat(self.path))
        except FileNotFoundError:
            same = False
        if not same:
            os.close(self.fd)
            self.fd = None
            raise GearwhineInputError(
                f"{self.path}: another import into this store has just finished; try again"
            )
        try:
            old = os.pread(self.fd, 64, 0).decode("ascii", "replace").strip()
            if old:
                pid = int(old.split()[0]) if old.split()[0].isdigit() else -1
                state = "no longer running" if not _pid_alive(pid) else "lock released"
                self.stale = (f"removed a stale lock {self.path.name} left by process {old} "
                              f"({state}; a killed import)")
            os.ftruncate(self.fd, 0)
            os.pwrite(self.fd, f"{os.getpid()}\n".encode(), 0)
        except OSError:
            pass
        return self

    def __exit__(self, *exc: object) -> None:
        import fcntl

        if self.fd is not None:
            try:
                os.unlink(self.path)  # while still locked, so no other process holds it
            except FileNotFoundError:
                pass
            fcntl.flock(self.fd, fcntl.LOCK_UN)
            os.close(self.fd)


_TMP_SUFFIX = ".importing"


def _remove_stale_temps(store: Path) -> list[str]:
    """Delete temporary files of imports that were killed before they could clean up.

    Called with the store's lock held: only the lock holder writes a temporary file, so any
    other ``.<store>.<pid>.*.importing`` is stale unless its PID is still alive (it is then
    left alone). Returns one note per removed file.
    """
    notes = []
    for t in sorted(store.parent.glob(f".{store.name}.*{_TMP_SUFFIX}")):
        parts = t.name[len(store.name) + 2:].split(".")
        pid = int(parts[0]) if parts and parts[0].isdigit() else -1
        if pid == os.getpid() or (pid > 0 and _pid_alive(pid)):
            continue
        try:
            size = t.stat().st_size
            t.unlink()
        except FileNotFoundError:
            continue
        who = f"process {pid}" if pid > 0 else "an earlier import"
        notes.append(f"removed {t.name} ({size} bytes), left by {who} that was killed "
                     "mid-import")
    return notes


#: Margin added to the free-space estimate of an import (HDF5 metadata, attributes), bytes.
SPACE_MARGIN_BYTES = 1 << 20


def _check_writable(store: Path) -> None:
    """Refuse a read-only store or store folder before anything is written."""
    if store.exists():
        mode = store.stat().st_mode
        if not mode & 0o222 or not os.access(store, os.W_OK):
            raise GearwhineInputError(
                f"{store}: the store is read-only (mode {mode & 0o777:04o}); it is not "
                "replaced. Make it writable (chmod u+w) or choose another --store"
            )
    if not os.access(store.parent, os.W_OK):
        raise GearwhineInputError(f"{store.parent}: folder is not writable; the store cannot "
                                  "be written there")


def _check_free_space(store: Path, plan) -> None:
    """Refuse an import whose estimated size exceeds the free space of the store's folder.

    The new store is built beside the old one before it replaces it, so the estimate is the
    old store's size plus the new runs' source files (raw samples are stored in the source's
    dtype, uncompressed: about the source size) plus :data:`SPACE_MARGIN_BYTES`.
    """
    import shutil

    need = (store.stat().st_size if store.exists() else 0) + SPACE_MARGIN_BYTES
    for run, _h, _a in plan:
        need += run.path.stat().st_size
    free = shutil.disk_usage(store.parent).free
    if need > free:
        raise GearwhineInputError(
            f"{store}: not enough free space in {store.parent}: the import needs about "
            f"{need / 1e6:.1f} MB, {free / 1e6:.1f} MB are free; store unchanged"
        )


def _stored_runs(path: Path) -> tuple[dict[str, dict[str, str]], dict[str, str]]:
    """(run name -> hash/campaign attributes, campaign name -> manifest sha256) of a store."""
    if not path.exists():
        return {}, {}
    from gearwhine.io.hdf5 import _open

    with _open(path) as f:
        if _s(f.attrs.get("gearwhine_format", "")) != STORE_FORMAT:
            raise GearwhineInputError(
                f"{path}: exists and is not a gearwhine campaign store; choose another --store"
            )
        if int(f.attrs.get("gearwhine_format_version", -1)) != STORE_VERSION:
            raise GearwhineInputError(
                f"{path}: store format version {f.attrs.get('gearwhine_format_version')} is not "
                f"supported ({STORE_VERSION})"
            )
        out = {}
        for name, g in f.get("runs", {}).items():
            out[name] = {k: _s(g.attrs.get(k, "")) for k in (
                "campaign", "source_file", "source_sha256", "sidecar_sha256", "entry_sha256",
                "run_sha256", "linked_sha256")}
        manifest_sha = {n: _s(g.attrs.get("manifest_sha256", ""))
                        for n, g in f.get("campaigns", {}).items()}
    return out, manifest_sha


def _gearset_text(manifest: Manifest) -> str:
    """The campaign's gear-set TOML text, validated with :func:`load_gearset` ("" if none).

    A bundled set (``bundled:NAME``) is stored by its text too, so a store is self-contained.
    """
    c = manifest.campaign
    if c.gearset is None:
        return ""
    from gearwhine.simulate.gearset import bundled_gearset_path, load_gearset

    where = f"{manifest.path}: [campaign] gearset={c.gearset!r}: "
    try:
        path = (bundled_gearset_path(c.gearset.removeprefix("bundled:"))
                if c.gearset.startswith("bundled:") else c.gearset_path)
        load_gearset(path)
    except GearwhineInputError as exc:
        raise GearwhineInputError(f"{where}{exc}") from None
    return Path(path).read_text(encoding="utf-8")


def _campaign_attrs(manifest: Manifest, now: str) -> dict[str, Any]:
    c, b = manifest.campaign, manifest.bench
    gearset_toml = _gearset_text(manifest)
    return {
        "name": c.name, "description": c.description, "synthetic": np.uint8(c.synthetic),
        "notes": c.notes, "gearset": c.gearset or "", "gearset_toml": gearset_toml,
        "bench_json": _canonical({"name": b.name, "input_shaft": b.input_shaft,
                                  "output_shaft": b.output_shaft,
                                  "fixed_member": b.fixed_member, "location": b.location,
                                  "notes": b.notes}),
        "manifest_toml": manifest.text,
        "manifest_sha256": hashlib.sha256(manifest.text.encode()).hexdigest(),
        "imported_at": now,
    }


def import_campaign(
    campaign_dir: str | os.PathLike,
    store_path: str | os.PathLike,
    *,
    progress: Callable[[int, int], None] | None = None,
    update: bool = False,
    compression: str | None = None,
    allow_outside: bool = False,
) -> ImportReport:
    """Validate every run of a campaign and import it into an HDF5 store, atomically.

    Parameters
    ----------
    campaign_dir : path
        The campaign directory (or its ``campaign.toml``).
    store_path : path
        The store file; created when absent.
    progress : callable (done, total), optional
        Called after each run.
    update : bool
        Replace stored runs whose source file or manifest entry changed (default: refuse, with
        an error naming the run and what changed).
    compression : {None, "lzf", "gzip"}
        Dataset compression for new runs.
    allow_outside : bool
        Accept manifest paths outside the campaign folder (see
        :func:`gearwhine.io.campaign.confined_path`).

    Returns
    -------
    ImportReport

    Notes
    -----
    Faults: SIGTERM and SIGINT during an import remove its temporary file (the store is left
    as it was); a temporary file or lock left by a killed import (``kill -9``) is removed by
    the next import, with a note in ``warnings``; free space is checked before writing and a
    write error (full disk) is one :class:`GearwhineInputError` with the store unchanged; a
    read-only store is refused, never replaced.

    Raises
    ------
    GearwhineInputError
        Any invalid manifest or run (see :func:`prepare_run`), a changed run without
        ``update``, a run name used by another campaign. The store is left exactly as it was.
    """
    manifest = load_manifest(campaign_dir, allow_outside=allow_outside)
    _gearset_text(manifest)  # a broken gear-set reference fails before anything is read
    store = Path(store_path).resolve()
    if not store.parent.is_dir():
        raise FileNotFoundError(2, "Store directory does not exist", str(store.parent))
    if store.is_dir():
        raise GearwhineInputError(f"{store}: is a directory; --store names the store file")
    cname = manifest.campaign.name
    with _Lock(store) as lock, _terminate_as_interrupt():
        fault_notes = ([lock.stale] if lock.stale else []) + _remove_stale_temps(store)
        for n in fault_notes:
            warnings.warn(n, StoreRecoveryWarning, stacklevel=2)
        stored, stored_manifests = _stored_runs(store)
        total = len(manifest.runs)
        plan: list[tuple[RunSpec, dict[str, str], str]] = []  # (run, hashes, "add"|"update")
        unchanged, changes = [], []
        for run in manifest.runs:
            h = _hashes(run, manifest)
            old = stored.get(run.name)
            if old is None:
                plan.append((run, h, "add"))
            elif old["campaign"] != cname:
                raise GearwhineInputError(
                    f"{manifest.path}: run {run.name!r}: the store already holds a run of that "
                    f"name from campaign {old['campaign']!r}; run names are unique in a store"
                )
            elif old["run_sha256"] == h["run_sha256"]:
                unchanged.append(run.name)
            else:
                what = []
                if old["source_sha256"] != h["source_sha256"]:
                    what.append(f"source file {run.file!r} changed (sha256 "
                                f"{old['source_sha256'][:12]} -> {h['source_sha256'][:12]})")
                if old["sidecar_sha256"] != h["sidecar_sha256"]:
                    what.append("its WAV sidecar changed")
                if old["linked_sha256"] != h.get("linked_sha256", ""):
                    what.append("a file it reads through an HDF5 external link or virtual "
                                "dataset changed")
                if old["entry_sha256"] != h["entry_sha256"]:
                    what.append("its manifest entry changed")
                line = f"run {run.name!r}: " + "; ".join(what or ["content changed"])
                if not update:
                    raise GearwhineInputError(
                        f"{manifest.path}: {line} since it was imported into {store}; "
                        "re-import with --update to replace the stored run"
                    )
                changes.append(line)
                plan.append((run, h, "update"))
        in_manifest = {r.name for r in manifest.runs}
        not_in_manifest = tuple(sorted(n for n, a in stored.items()
                                       if a["campaign"] == cname and n not in in_manifest))
        manifest_sha = hashlib.sha256(manifest.text.encode()).hexdigest()
        manifest_changed = stored_manifests.get(cname) != manifest_sha
        if not plan and not manifest_changed:
            if progress is not None:
                progress(total, total)
            return ImportReport(store=store, campaign=cname, unchanged=tuple(unchanged),
                                not_in_manifest=not_in_manifest, store_changed=False,
                                warnings=tuple(fault_notes))
        _check_writable(store)
        _check_free_space(store, plan)
        notes: list[str] = []
        now = datetime.now(UTC).isoformat(timespec="seconds")
        replaced = {run.name for run, _, _ in plan}
        _rebuild(store, manifest, plan, replaced, now, notes, compression, progress,
                 done0=total - len(plan), total=total)
    for n in notes:
        warnings.warn(n, ClippingWarning, stacklevel=2)
    return ImportReport(
        store=store, campaign=cname,
        added=tuple(r.name for r, _, a in plan if a == "add"),
        updated=tuple(r.name for r, _, a in plan if a == "update"),
        unchanged=tuple(unchanged), not_in_manifest=not_in_manifest,
        changes=tuple(changes) + (("campaign manifest text changed",)
                                  if manifest_changed and cname in stored_manifests else ()),
        warnings=tuple(fault_notes) + tuple(notes), store_changed=True,
    )


def _rebuild(store: Path, manifest: Manifest, plan, replaced: set[str], now: str,
             notes: list[str], compression, progress, *, done0: int, total: int) -> None:
    """Write the new store to a temporary file next to ``store`` and rename it into place."""
    h5py = _h5py()
    from gearwhine.io.hdf5 import write_raw_hdf5

    cname = manifest.campaign.name
    fd, tmp_name = tempfile.mkstemp(prefix=f".{store.name}.{os.getpid()}.",
                                    suffix=_TMP_SUFFIX, dir=store.parent)
    os.close(fd)
    tmp = Path(tmp_name)
    out = None
    guard = _GuardedFile(tmp)
    try:
        # HDF5 writes through ``guard``: a failing write (full disk) is recorded there and
        # HDF5 sees success, so it never tears down a half-flushed file (which ends in h5py
        # tracebacks and a segfault); the recorded error is raised once HDF5 has let go.
        out = h5py.File(guard, "w")
        try:
            _fill_store(out, store, manifest, plan, replaced, now, notes, compression,
                        progress, done0, total, cname, write_raw_hdf5, guard)
        except OSError as exc:
            if exc.filename is not None and Path(exc.filename) != tmp:
                raise  # reading a source failed: not a write error
            raise _WriteError(exc) from None
        try:
            out.close()
        except (OSError, RuntimeError) as exc:
            raise _WriteError(exc) from None
        out = None
        guard.sync()
        guard.close()
        if guard.error is not None:
            raise _WriteError(guard.error)
        from gearwhine.io._util import default_file_mode

        default_file_mode(tmp, store)
        os.replace(tmp, store)
    except _WriteError as exc:
        _discard(out, tmp, guard)
        err = exc.args[0]
        why = os.strerror(err.errno) if getattr(err, "errno", None) else str(err).split("(")[0]
        raise GearwhineInputError(
            f"{store}: writing the new store failed ({why.strip() or type(err).__name__}; disk "
            f"full?); store unchanged, temporary file removed"
        ) from None
    except BaseException:
        _discard(out, tmp, guard)
        raise


class _WriteError(Exception):
    """An OSError while writing the temporary store (full disk, I/O error)."""


class StoreRecoveryWarning(UserWarning):
    """An import removed a stale temporary file or lock left by a killed import."""


class _GuardedFile:
    """The temporary store as a file object for h5py's ``fileobj`` driver.

    Writes are complete or recorded as failed: after the first ``OSError`` (ENOSPC, EFBIG,
    EIO) every later write is dropped and reported as done, so HDF5 can finish and close
    without errors; :attr:`error` holds the first failure for the caller to raise.
    """

    def __init__(self, path: Path) -> None:
        self.f = open(path, "r+b", buffering=0)
        self.error: OSError | None = None

    def readable(self) -> bool:
        return True

    def writable(self) -> bool:
        return True

    def seekable(self) -> bool:
        return True

    def seek(self, pos: int, whence: int = 0) -> int:
        return self.f.seek(pos, whence)

    def tell(self) -> int:
        return self.f.tell()

    def read(self, n: int = -1) -> bytes:
        return self.f.read(n)

    def readinto(self, b) -> int:
        return self.f.readinto(b)

    def write(self, b) -> int:
        mv = memoryview(b).cast("B")
        if self.error is None:
            done = 0
            try:
                while done < len(mv):
                    k = self.f.write(mv[done:])
                    if not k:
                        raise OSError(errno.ENOSPC, os.strerror(errno.ENOSPC))
                    done += k
            except OSError as exc:
                self.error = exc
        return len(mv)

    def truncate(self, size: int | None = None) -> int:
        if self.error is None:
            try:
                return self.f.truncate(size)
            except OSError as exc:
                self.error = exc
        return self.tell() if size is None else size

    def flush(self) -> None:
        pass  # unbuffered

    def sync(self) -> None:
        """fsync, so a full disk that only shows on write-back is caught before the rename."""
        if self.error is None:
            try:
                os.fsync(self.f.fileno())
            except OSError as exc:
                self.error = exc

    def close(self) -> None:
        if not self.f.closed:
            self.f.close()


def _discard(out: Any, tmp: Path, guard: _GuardedFile | None = None) -> None:
    """Close (best effort, errors swallowed: the disk may be full) and delete a temp store."""
    if out is not None:
        try:
            out.close()
        except Exception:
            pass
    if guard is not None:
        guard.close()
    tmp.unlink(missing_ok=True)


class _terminate_as_interrupt:
    """While active (main thread only), SIGTERM raises :class:`Interrupted`, so the import's
    clean-up runs as it does for Ctrl-C (SIGINT raises ``KeyboardInterrupt`` already)."""

    def __enter__(self):
        import signal
        import threading

        self.old = None
        if threading.current_thread() is threading.main_thread():
            def handler(signum, frame):
                raise Interrupted(signum)

            self.old = signal.signal(signal.SIGTERM, handler)
        return self

    def __exit__(self, *exc: object) -> None:
        import signal

        if self.old is not None:
            signal.signal(signal.SIGTERM, self.old)


class Interrupted(KeyboardInterrupt):
    """An import stopped by a signal (``signum``); its temporary file has been removed."""

    def __init__(self, signum: int) -> None:
        super().__init__(f"stopped by signal {signum}")
        self.signum = signum


def _fill_store(out, store, manifest, plan, replaced, now, notes, compression, progress,
                done0, total, cname, write_raw_hdf5, guard=None) -> None:
    h5py = _h5py()
    out.attrs["gearwhine_format"] = STORE_FORMAT
    out.attrs["gearwhine_format_version"] = np.int64(STORE_VERSION)
    runs = out.create_group("runs")
    camps = out.create_group("campaigns")
    if store.exists():
        with h5py.File(store, "r") as old:
            for k, v in old.attrs.items():
                if k not in out.attrs:
                    out.attrs[k] = v
            for name in old.get("campaigns", {}):
                if name != cname:
                    old.copy(old["campaigns"][name], camps, name=name)
            for name in old.get("runs", {}):
                if name not in replaced:
                    old.copy(old["runs"][name], runs, name=name)
            for name in old:  # e.g. analysis/ (gearwhine campaign analyse): kept
                if name not in ("runs", "campaigns"):
                    old.copy(old[name], out, name=name)
    else:
        out.attrs["created_at"] = now
    cg = camps.create_group(cname)
    for k, v in _campaign_attrs(manifest, now).items():
        cg.attrs[k] = v
    for i, (run, hashes, _action) in enumerate(plan):
        raw, run_notes = prepare_run(run, manifest)
        notes.extend(run_notes)
        attrs = {
            "campaign": cname, "run_json": _canonical(run.to_dict()),
            "source_file": run.file, "imported_at": now,
            "gearwhine_version": __version__, **hashes,
        }
        write_raw_hdf5(runs.create_group(run.name), raw, compression=compression,
                       extra_attrs=attrs)
        out.flush()
        if guard is not None and guard.error is not None:
            raise _WriteError(guard.error)  # stop at the first failed write
        if progress is not None:
            progress(done0 + i + 1, total)


def check_campaign(campaign_dir: str | os.PathLike, *, allow_outside: bool = False
                   ) -> tuple[Manifest, list[tuple[RunSpec, RawRecording, tuple[str, ...]]]]:
    """Validate a campaign exactly as :func:`import_campaign` does, without a store.

    The manifest (with the same path confinement), the gear-set reference (read and
    validated) and every run (:func:`prepare_run`). Returns the manifest and, per run, the
    prepared raw recording and its notes.
    """
    manifest = load_manifest(campaign_dir, allow_outside=allow_outside)
    _gearset_text(manifest)
    return manifest, [(run, *prepare_run(run, manifest)) for run in manifest.runs]


# --------------------------------------------------------------------------- reading


def _open_store(path: str | os.PathLike):
    from gearwhine.io.hdf5 import _open

    p = Path(path)
    if not p.exists():
        raise FileNotFoundError(2, "No such store", str(p))
    f = _open(p)
    if _s(f.attrs.get("gearwhine_format", "")) != STORE_FORMAT:
        f.close()
        raise GearwhineInputError(f"{p}: not a gearwhine campaign store")
    return f


def _run_group(f: Any, path: Path, run: str) -> Any:
    key = run_group_path(run)
    if "/" in run or key not in f:
        runs = sorted(f["runs"]) if "runs" in f else []
        raise GearwhineInputError(f"{path}: no run {run!r} in this store; runs are {runs}")
    return f[key]


def _info(name: str, g: Any, f: Any) -> RunInfo:
    from gearwhine.io._util import loads_metadata

    meta = loads_metadata(g.attrs.get("metadata_json"))
    run = json.loads(_s(g.attrs.get("run_json", "{}")))
    camp = _s(g.attrs.get("campaign", ""))
    chans = [_s(x) for x in g.attrs["channel_names"]]
    clipped = []
    from gearwhine.io.hdf5 import _encode_name

    for c in chans:
        ds = g["channels"][_encode_name(c)]
        if bool(ds.attrs.get("clipped", 0)):
            clipped.append(c)
    sr = run.get("speed_range_rpm")
    return RunInfo(
        name=name, campaign=camp, synthetic=bool(meta.get("synthetic", False)),
        file=_s(g.attrs.get("source_file", "")), format=str(meta.get("format", "")),
        output_torque_nm=float(meta.get("output_torque_nm", float("nan"))),
        direction=str(meta.get("direction", "")), date=str(meta.get("date", "")),
        sample_rate_hz=float(g.attrs["sample_rate_hz"]), n_samples=int(g.attrs["n_samples"]),
        channels=tuple(chans), tacho_channel=str(meta.get("tacho_channel", "")),
        pulses_per_rev=int(meta.get("tacho_pulses_per_rev", 0)),
        clipped_channels=tuple(clipped), source_sha256=_s(g.attrs.get("source_sha256", "")),
        imported_at=_s(g.attrs.get("imported_at", "")),
        speed_range_rpm=(float(sr[0]), float(sr[1])) if sr else None,
        notes=str(run.get("notes", "")),
    )


def list_runs(store: str | os.PathLike) -> tuple[RunInfo, ...]:
    """Every run in a store, sorted by campaign then run name."""
    with _open_store(store) as f:
        infos = [_info(name, g, f) for name, g in f.get("runs", {}).items()]
    return tuple(sorted(infos, key=lambda r: (r.campaign, r.name)))


def run_info(store: str | os.PathLike, run: str) -> RunInfo:
    """One run's :class:`RunInfo`."""
    p = Path(store)
    with _open_store(p) as f:
        return _info(run, _run_group(f, p, run), f)


def load_run_raw(store: str | os.PathLike, run: str, *,
                 channels: Sequence[str] | None = None) -> RawRecording:
    """A stored run as raw channels (stored dtype and scale)."""
    from gearwhine.io.hdf5 import read_raw_hdf5

    p = Path(store)
    with _open_store(p) as f:
        return read_raw_hdf5(_run_group(f, p, run), source=f"{p}:{run}", channels=channels)


def load_run(store: str | os.PathLike, run: str, *,
             channels: Sequence[str] | None = None) -> Recording:
    """A stored run as a :class:`Recording` (the same as ``load_recording("STORE.h5:RUN")``).

    Its ``metadata`` holds the run conditions: ``campaign``, ``run``, ``synthetic``,
    ``output_torque_nm``, ``direction``, ``date``, ``tacho_channel``,
    ``tacho_pulses_per_rev``, ``tacho_shaft``, ``bench``, ``source_file``, ``gearset``.
    """
    return load_run_raw(store, run, channels=channels).to_recording(warn=False)


def show_run(store: str | os.PathLike, run: str) -> dict[str, Any]:
    """A run's conditions and, per channel, unit, quantity, sensor, stored dtype, peak and rms."""
    info = run_info(store, run)
    raw = load_run_raw(store, run)
    rec = raw.to_recording(warn=False)
    chans = []
    for c, r in zip(rec.channels, raw.channels, strict=True):
        d = c.data
        chans.append({
            "name": c.name, "unit": c.unit, "quantity": c.quantity,
            "stored_dtype": r.raw.dtype.name, "scale_factor": r.scale,
            "clipped": c.clipped, "pulses_per_rev": c.pulses_per_rev,
            "sensor": c.sensor.to_dict(),
            "peak": float(np.max(np.abs(d))) if d.size else 0.0,
            "rms": float(np.sqrt(np.mean(d * d))) if d.size else 0.0,
        })
    out = info.to_dict()
    out["channel_details"] = chans
    out["metadata"] = dict(rec.metadata)
    return out
