"""Recordings in MCAP: gearwhine's own layout, readable by any MCAP tool.

Layout (format version 1; ``docs/formats.md`` has the full description)
-----------------------------------------------------------------------
* One MCAP metadata record ``gearwhine.recording`` with ``gearwhine_format = "recording"``,
  ``gearwhine_format_version``, ``sample_rate_hz``, ``n_samples``, ``channel_names`` (JSON list),
  ``start_time`` (ISO 8601 or ""), ``source``, ``metadata_json``.
* One MCAP channel per recording channel, topic ``/gearwhine/samples/<name>``, message encoding
  ``gearwhine.sample_block.v1``, no schema (schema id 0); channel metadata ``name``, ``unit``,
  ``quantity``, ``sample_rate_hz``, ``dtype``, ``scale_factor``, ``add_offset``, ``n_samples``,
  ``index``, ``sensor_json``, ``metadata_json`` and, when known, ``clipped``,
  ``pulses_per_rev``, ``full_scale``.
* Each message is one block of consecutive samples: a 24-byte little-endian header
  ``<4sHBBQII``: magic ``b"GWSB"``, header version 1, dtype code, 0, index of the first sample,
  number of samples, 0; then the samples, little-endian. ``log_time`` = start time (ns since the
  Unix epoch, or 0) + first sample / rate.
* Optionally a JSON topic ``/gearwhine/rpm`` (schema ``gearwhine.Rpm``, ``jsonschema``) with
  ``{"time_s": ..., "rpm": ...}`` messages, for viewers that plot JSON fields.

Floating-point values in metadata are written with ``repr`` (17 significant digits) so they
round-trip exactly. Chunks are uncompressed by default (fastest to read); ``compression="lz4"``
or ``"zstd"`` shrinks files.
"""

from __future__ import annotations

import json
import os
import struct
from collections.abc import Sequence
from datetime import UTC, datetime
from pathlib import Path
from typing import Any

import numpy as np

from gearwhine.errors import GearwhineInputError
from gearwhine.io._raw import RawChannel, RawRecording
from gearwhine.io._util import (
    dumps_metadata,
    loads_metadata,
    parse_datetime,
    sensor_from_mapping,
)

__all__ = [
    "FORMAT_VERSION",
    "MESSAGE_ENCODING",
    "BLOCK_SAMPLES",
    "HEADER",
    "write_mcap",
    "read_mcap",
    "read_mcap_rpm",
]

FORMAT_VERSION = 1
MESSAGE_ENCODING = "gearwhine.sample_block.v1"
TOPIC_PREFIX = "/gearwhine/samples/"
RPM_TOPIC = "/gearwhine/rpm"
#: Samples per message: 64 Ki samples (512 KiB of float64) keeps per-message overhead small.
BLOCK_SAMPLES = 1 << 16
HEADER = struct.Struct("<4sHBBQII")
_MAGIC = b"GWSB"
_DTYPES = {1: "u1", 2: "i1", 3: "<i2", 4: "<i4", 5: "<i8", 6: "<f4", 7: "<f8"}
_CODES = {np.dtype(v).newbyteorder("=").name: k for k, v in _DTYPES.items()}


def _ns(start: datetime | None) -> int:
    if start is None:
        return 0
    if start.tzinfo is None:
        start = start.replace(tzinfo=UTC)
    return int(round(start.timestamp() * 1e9))


def write_mcap(
    path: str | os.PathLike,
    recording: RawRecording,
    *,
    compression: str | None = None,
    rpm: tuple[np.ndarray, np.ndarray] | None = None,
    block_samples: int = BLOCK_SAMPLES,
) -> None:
    """Write a recording in gearwhine's MCAP layout (atomically: temp file + rename).

    Parameters
    ----------
    path : path
        Output ``.mcap`` file.
    recording : RawRecording or Recording
        Samples are written in their own dtype with their scale (bit-exact).
    compression : {None, "lz4", "zstd"}
        Chunk compression; ``None`` is fastest to read.
    rpm : (time_s, rpm) arrays, optional
        Written as the JSON topic ``/gearwhine/rpm`` (one message per point).
    block_samples : int
        Samples per message.
    """
    from mcap.writer import CompressionType, Writer

    from gearwhine.io.recording import Recording

    if isinstance(recording, Recording):
        from gearwhine.io._raw import raw_from_recording

        recording = raw_from_recording(recording)
    comp = {None: CompressionType.NONE, "lz4": CompressionType.LZ4,
            "zstd": CompressionType.ZSTD}.get(compression)
    if comp is None:
        raise GearwhineInputError(f"{compression=} must be None, 'lz4' or 'zstd'")
    if block_samples < 1:
        raise GearwhineInputError(f"{block_samples=} must be >= 1")
    p = Path(path)
    fs = recording.sample_rate_hz
    t0 = _ns(recording.start_time)
    n = recording.n_samples
    tmp = p.with_name(f".{p.name}.tmp")
    try:
        with open(tmp, "wb") as f:
            w = Writer(f, compression=comp, chunk_size=4 << 20)
            w.start(profile="", library="gearwhine")
            w.add_metadata("gearwhine.recording", {
                "gearwhine_format": "recording",
                "gearwhine_format_version": str(FORMAT_VERSION),
                "sample_rate_hz": repr(fs),
                "n_samples": str(n),
                "channel_names": json.dumps(list(recording.channel_names)),
                "start_time": recording.start_time.isoformat() if recording.start_time else "",
                "source": recording.source or "",
                "metadata_json": dumps_metadata(recording.metadata),
            })
            ids = []
            for k, c in enumerate(recording.channels):
                meta = {
                    "name": c.name, "unit": c.unit, "quantity": c.quantity,
                    "sample_rate_hz": repr(fs), "dtype": c.raw.dtype.newbyteorder("=").name,
                    "scale_factor": repr(c.scale), "add_offset": repr(c.offset),
                    "n_samples": str(n), "index": str(k),
                    "sensor_json": json.dumps(c.sensor.to_dict(), sort_keys=True),
                    "metadata_json": dumps_metadata(c.metadata),
                }
                if c.clipped is not None:
                    meta["clipped"] = "true" if c.clipped else "false"
                if c.pulses_per_rev is not None:
                    meta["pulses_per_rev"] = str(c.pulses_per_rev)
                if c.full_scale is not None:
                    meta["full_scale"] = json.dumps([c.full_scale[0], c.full_scale[1]])
                ids.append(w.register_channel(TOPIC_PREFIX + c.name, MESSAGE_ENCODING, 0, meta))
            seq = 0
            for start in range(0, n, block_samples):
                stop = min(n, start + block_samples)
                ts = t0 + int(round(start * 1e9 / fs))
                for cid, c in zip(ids, recording.channels, strict=True):
                    block = c.raw[start:stop]
                    code = _CODES[block.dtype.newbyteorder("=").name]
                    payload = HEADER.pack(_MAGIC, 1, code, 0, start, stop - start, 0) + \
                        block.astype(block.dtype.newbyteorder("<"), copy=False).tobytes()
                    w.add_message(cid, log_time=ts, data=payload, publish_time=ts, sequence=seq)
                    seq += 1
            if rpm is not None:
                t_s, values = (np.asarray(a, dtype=np.float64) for a in rpm)
                if t_s.shape != values.shape or t_s.ndim != 1:
                    raise GearwhineInputError("rpm=(time_s, rpm) must be two 1-D arrays of one "
                                              "length")
                sid = w.register_schema("gearwhine.Rpm", "jsonschema", json.dumps({
                    "type": "object", "properties": {"time_s": {"type": "number"},
                                                     "rpm": {"type": "number"}}}).encode())
                rid = w.register_channel(RPM_TOPIC, "json", sid, {"unit": "rpm"})
                for ti, ri in zip(t_s, values, strict=True):
                    ts = t0 + int(round(float(ti) * 1e9))
                    w.add_message(rid, log_time=ts, publish_time=ts, data=json.dumps(
                        {"time_s": float(ti), "rpm": float(ri)}).encode())
            w.finish()
        os.replace(tmp, p)
    except BaseException:
        tmp.unlink(missing_ok=True)
        raise


def _reader_errors() -> tuple[type[BaseException], ...]:
    from mcap.exceptions import McapError

    return (McapError, struct.error, EOFError, ValueError, KeyError, IndexError)


def read_mcap(path: str | os.PathLike, *, channels: Sequence[str] | None = None) -> RawRecording:
    """Read a recording in gearwhine's MCAP layout.

    Raises
    ------
    GearwhineInputError
        A file that is not MCAP, truncated, corrupt, not in gearwhine's layout, or whose sample
        blocks do not cover every channel exactly once.
    """
    from mcap.reader import make_reader

    p = Path(path)
    errors = _reader_errors()
    try:
        with open(p, "rb") as f:
            reader = make_reader(f)
            rec_meta = None
            for m in reader.iter_metadata():
                if m.name == "gearwhine.recording":
                    rec_meta = dict(m.metadata)
            if rec_meta is None:
                raise GearwhineInputError(
                    f"{p}: no 'gearwhine.recording' metadata record: not a gearwhine MCAP file"
                )
            version = int(rec_meta.get("gearwhine_format_version", "-1"))
            if version != FORMAT_VERSION:
                raise GearwhineInputError(
                    f"{p}: gearwhine_format_version={version} is not supported"
                )
            fs = float(rec_meta["sample_rate_hz"])
            n = int(rec_meta["n_samples"])
            names = json.loads(rec_meta["channel_names"])
            summary = reader.get_summary()
            if summary is None:
                raise GearwhineInputError(f"{p}: truncated MCAP file (no summary section)")
            by_topic = {ch.topic: ch for ch in summary.channels.values()}
            if channels is not None:
                missing = [c for c in channels if c not in names]
                if missing:
                    raise GearwhineInputError(f"{p}: no channel {missing[0]!r}; channels are "
                                              f"{names}")
                names = [c for c in names if c in set(channels)]
            outs: dict[int, np.ndarray] = {}
            filled: dict[int, list[tuple[int, int]]] = {}
            chan_meta: dict[str, tuple[int, dict[str, str]]] = {}
            for name in names:
                ch = by_topic.get(TOPIC_PREFIX + name)
                if ch is None:
                    raise GearwhineInputError(f"{p}: channel {name!r}: topic missing")
                md = dict(ch.metadata)
                dt = np.dtype(md["dtype"])
                outs[ch.id] = np.empty(n, dtype=dt)
                filled[ch.id] = []
                chan_meta[name] = (ch.id, md)
            if not _fast_fill(f, summary, outs, filled, n, p):
                filled = {k: [] for k in filled}
                _slow_fill(reader, names, outs, filled, n, p)
    except GearwhineInputError:
        raise
    except errors as exc:
        raise GearwhineInputError(
            f"{p}: not a readable MCAP file (truncated or corrupt?): {type(exc).__name__}: {exc}"
        ) from None
    return _assemble(p, names, chan_meta, outs, filled, n, fs, rec_meta)


_OP_MESSAGE, _OP_CHUNK = 0x05, 0x06
_CHUNK_HEAD = struct.Struct("<BQQQQII")  # opcode, length, start, end, usize, crc, len(compr.)
_RECORD_HEAD = struct.Struct("<BQ")
_MESSAGE_HEAD = struct.Struct("<HIQQ")  # channel id, sequence, log time, publish time


def _fast_fill(f, summary, outs, filled, n, p) -> bool:
    """Read sample blocks of uncompressed chunks straight into the output arrays.

    Walks the records of each chunk listed in the summary's chunk index and ``readinto``s each
    block's samples directly into its place in the output (one copy, from the OS page cache).
    Returns False (nothing trusted) when the file has compressed or no chunks, or on a
    big-endian machine; the caller then uses the MCAP library's reader.
    """
    import sys

    chunks = sorted(summary.chunk_indexes, key=lambda c: c.chunk_start_offset)
    if sys.byteorder != "little" or not chunks or any(c.compression for c in chunks):
        return False
    for ci in chunks:
        f.seek(ci.chunk_start_offset)
        op, _length, _t0, _t1, _usize, _crc, clen = _CHUNK_HEAD.unpack(f.read(_CHUNK_HEAD.size))
        if op != _OP_CHUNK:
            raise GearwhineInputError(f"{p}: corrupt chunk index (no chunk at offset "
                                      f"{ci.chunk_start_offset})")
        f.seek(clen, 1)
        (rlen,) = struct.unpack("<Q", f.read(8))
        pos = f.tell()
        end = pos + rlen
        while pos < end:
            f.seek(pos)
            head = f.read(_RECORD_HEAD.size)
            if len(head) < _RECORD_HEAD.size:
                raise GearwhineInputError(f"{p}: truncated chunk at offset {pos}")
            op, ln = _RECORD_HEAD.unpack(head)
            if op == _OP_MESSAGE:
                mh = f.read(_MESSAGE_HEAD.size + HEADER.size)
                if len(mh) < _MESSAGE_HEAD.size + HEADER.size:
                    raise GearwhineInputError(f"{p}: truncated message at offset {pos}")
                cid = _MESSAGE_HEAD.unpack_from(mh, 0)[0]
                out = outs.get(cid)
                if out is not None:
                    magic, _v, code, _r, first, count, _r2 = HEADER.unpack_from(
                        mh, _MESSAGE_HEAD.size)
                    dt = np.dtype(_DTYPES.get(code, "V1"))
                    nbytes = count * dt.itemsize
                    if (magic != _MAGIC or dt.newbyteorder("=") != out.dtype
                            or first + count > n
                            or ln != _MESSAGE_HEAD.size + HEADER.size + nbytes):
                        raise GearwhineInputError(
                            f"{p}: channel id {cid}: corrupt sample block at offset {pos}"
                        )
                    got = f.readinto(memoryview(out[first:first + count]).cast("B"))
                    if got != nbytes:
                        raise GearwhineInputError(f"{p}: truncated sample block at offset {pos}")
                    filled[cid].append((first, count))
            pos += _RECORD_HEAD.size + ln
    return True


def _slow_fill(reader, names, outs, filled, n, p) -> None:
    """Fill the outputs through the MCAP library (compressed or unchunked files)."""
    topics = [TOPIC_PREFIX + nm for nm in names]
    for _schema, ch, msg in reader.iter_messages(topics=topics, log_time_order=False):
        out = outs.get(ch.id)
        if out is None:
            continue
        data = msg.data
        magic, _ver, code, _r, first, count, _r2 = HEADER.unpack_from(data, 0)
        dt = np.dtype(_DTYPES.get(code, "V1"))
        if magic != _MAGIC or dt.newbyteorder("=") != out.dtype:
            raise GearwhineInputError(f"{p}: channel {ch.topic!r}: corrupt sample block")
        if first + count > n or len(data) != HEADER.size + count * dt.itemsize:
            raise GearwhineInputError(
                f"{p}: channel {ch.metadata.get('name')!r}: corrupt sample block at "
                f"sample {first}"
            )
        out[first:first + count] = np.frombuffer(data, dtype=dt, count=count,
                                                 offset=HEADER.size)
        filled[ch.id].append((first, count))


def _assemble(p, names, chan_meta, outs, filled, n, fs, rec_meta) -> RawRecording:
    chans = []
    for name in names:
        cid, md = chan_meta[name]
        # The blocks must tile 0..n exactly: no gap, no overlap, no duplicate.
        pos = 0
        for first, count in sorted(filled[cid]):
            if first != pos:
                break
            pos += count
        if pos != n or sum(c for _, c in filled[cid]) != n:
            have = sum(c for _, c in filled[cid])
            raise GearwhineInputError(
                f"{p}: channel {name!r}: sample blocks hold {have} of {n} samples "
                f"{'with gaps or overlaps ' if have == n else ''}(truncated or corrupt file)"
            )
        if float(md.get("sample_rate_hz", fs)) != fs:
            raise GearwhineInputError(
                f"{p}: channel {name!r}: sample-rate mismatch ({md['sample_rate_hz']} Hz vs {fs})"
            )
        full = json.loads(md["full_scale"]) if "full_scale" in md else None
        chans.append(RawChannel(
            name=name, raw=outs[cid], unit=md.get("unit", "1"),
            quantity=md.get("quantity", "other"),
            scale=float(md.get("scale_factor", "1.0")), offset=float(md.get("add_offset", "0.0")),
            sensor=sensor_from_mapping(json.loads(md.get("sensor_json", "{}"))),
            pulses_per_rev=int(md["pulses_per_rev"]) if "pulses_per_rev" in md else None,
            full_scale=(float(full[0]), float(full[1])) if full else None,
            clipped=(md["clipped"] == "true") if "clipped" in md else None,
            metadata=loads_metadata(md.get("metadata_json"), f"{p}: channel {name!r}: "),
        ))
    if not chans:
        raise GearwhineInputError(f"{p}: recording has no channels")
    return RawRecording(
        sample_rate_hz=fs, channels=tuple(chans),
        start_time=parse_datetime(rec_meta.get("start_time")), source=str(p),
        metadata=loads_metadata(rec_meta.get("metadata_json"), f"{p}: "),
    )


def read_mcap_rpm(path: str | os.PathLike) -> tuple[np.ndarray, np.ndarray]:
    """The optional JSON rpm topic as ``(time_s, rpm)`` arrays (empty when absent)."""
    from mcap.reader import make_reader

    t: list[float] = []
    r: list[float] = []
    p = Path(path)
    try:
        with open(p, "rb") as f:
            for _s, _c, msg in make_reader(f).iter_messages(topics=[RPM_TOPIC]):
                d: dict[str, Any] = json.loads(msg.data)
                t.append(float(d["time_s"]))
                r.append(float(d["rpm"]))
    except _reader_errors() as exc:
        raise GearwhineInputError(f"{p}: cannot read the rpm topic ({exc})") from None
    return np.asarray(t), np.asarray(r)
