"""Raw samples as a reader found them, before conversion to physical float64.

Every reader produces a :class:`RawRecording`: each channel keeps its samples in the file's own
dtype (``int16`` for a 16-bit WAV, ``float32`` for a float TDMS channel) with a linear scale
``physical = raw * scale + offset``. The campaign store keeps exactly these raw samples and this
scale, so samples round-trip bit-exactly and a load from the store gives the very same float64
values as a load from the source file (same dtype, same two floating-point operations).

:meth:`RawRecording.to_recording` converts to a :class:`~gearwhine.io.recording.Recording`,
rejecting non-finite samples and flagging clipped channels (``Channel.clipped`` and a
:class:`ClippingWarning`).
"""

from __future__ import annotations

import dataclasses
import math
import warnings
from collections.abc import Mapping
from dataclasses import dataclass, field
from datetime import datetime
from types import MappingProxyType
from typing import Any

import numpy as np
from numpy.typing import NDArray

from gearwhine.errors import GearwhineInputError
from gearwhine.io.recording import QUANTITIES, Channel, Recording, Sensor, check_channel_set

__all__ = [
    "RAW_DTYPES",
    "CLIP_RUN",
    "CLIP_CHECKED",
    "MIN_LEVELS",
    "ClippingWarning",
    "RawChannel",
    "RawRecording",
    "detect_clipping",
    "physical_from_raw",
    "raw_from_recording",
]

#: Sample dtypes a raw channel may hold (little- or native-endian; stored little-endian).
RAW_DTYPES: tuple[str, ...] = (
    "uint8", "int8", "int16", "int32", "int64", "float32", "float64",
)

#: A run of at least this many consecutive samples at a channel's extreme value is clipping.
#: Three equal extremes in a row do not happen in a band-limited vibration signal sampled
#: above Nyquist unless the acquisition chain saturated (a sine peak repeats at most twice).
CLIP_RUN = 3
#: Fewer distinct values than this and a float channel is treated as coarsely quantised: runs at
#: its extremes are then quantisation, not saturation (a 16-bit ADC at a tenth of its range
#: still gives thousands of levels).
MIN_LEVELS = 1024
#: Quantities whose float samples are checked for flat tops: oscillating signals. Slow channels
#: (torque, rpm, tacho) sit on one value legitimately.
CLIP_CHECKED = ("acceleration", "velocity", "displacement", "sound_pressure", "voltage", "other")


class ClippingWarning(UserWarning):
    """A channel reached its acquisition limits: its peaks are not trustworthy."""


def _readonly(a: np.ndarray) -> np.ndarray:
    v = a.view()
    v.flags.writeable = False
    return v


def physical_from_raw(raw: np.ndarray, scale: float, offset: float) -> NDArray[np.float64]:
    """``raw * scale + offset`` as float64, in this exact order of operations.

    Both the readers and the store use this function, so a value is reproduced bit for bit
    from the same raw samples and scale. A float64 array with ``scale == 1`` and
    ``offset == 0`` is returned as is (no copy).
    """
    if raw.dtype == np.float64 and raw.dtype.isnative and scale == 1.0 and offset == 0.0:
        return raw
    out = raw.astype(np.float64)
    if scale != 1.0:
        out *= scale
    if offset != 0.0:
        out += offset
    return out


def _sum_finite(data: np.ndarray) -> bool:
    with np.errstate(over="ignore", invalid="ignore"):
        return bool(np.isfinite(data.sum()))


def _longest_run(mask: np.ndarray) -> int:
    """Length of the longest run of True in a boolean array."""
    count = int(np.count_nonzero(mask))
    if count < 2:
        return count
    padded = np.concatenate(([False], mask, [False])).astype(np.int8)
    d = np.diff(padded)
    starts = np.flatnonzero(d == 1)
    ends = np.flatnonzero(d == -1)
    return int((ends - starts).max())


def detect_clipping(raw: np.ndarray, full_scale: tuple[float, float] | None = None) -> bool:
    """True when ``raw`` looks saturated.

    Parameters
    ----------
    raw : ndarray, shape (n,)
        Samples as stored (any real dtype).
    full_scale : (lo, hi), optional
        The acquisition range in raw units (for integer sources, the dtype's range). Two or more
        consecutive samples at either limit are clipping: an ADC only sits on its code limits
        when the input exceeded them.

    Notes
    -----
    Without a known range, a run of :data:`CLIP_RUN` or more consecutive samples equal to the
    channel's maximum (or its minimum) is clipping, unless the channel takes fewer than
    :data:`MIN_LEVELS` distinct values (coarsely quantised data repeats its extremes without
    saturating); a constant channel is not.
    """
    if raw.size < 2:
        return False
    lo = raw.min()
    hi = raw.max()
    if lo == hi:
        return False
    if full_scale is not None:
        flo, fhi = full_scale
        if (hi >= fhi and _longest_run(raw >= fhi) >= 2) or (
            lo <= flo and _longest_run(raw <= flo) >= 2
        ):
            return True
        if np.issubdtype(raw.dtype, np.integer):
            # Integer codes repeat legitimately at a slow peak; only the code limits count.
            return False
    if _longest_run(raw == hi) < CLIP_RUN and _longest_run(raw == lo) < CLIP_RUN:
        return False
    return np.unique(raw).size >= MIN_LEVELS


@dataclass(frozen=True, slots=True, kw_only=True)
class RawChannel:
    """One channel's samples in the file's dtype, with the scale to physical units.

    Parameters
    ----------
    name, unit, quantity, sensor, pulses_per_rev, metadata
        As for :class:`~gearwhine.io.recording.Channel`.
    raw : ndarray, shape (n_samples,)
        Samples in one of :data:`RAW_DTYPES` (read-only).
    scale, offset : float
        ``physical = raw * scale + offset`` (float64 arithmetic, in that order).
    full_scale : (float, float), optional
        Acquisition limits in raw units, used for clipping detection.
    """

    name: str
    raw: np.ndarray
    unit: str = "1"
    quantity: str = "other"
    scale: float = 1.0
    offset: float = 0.0
    sensor: Sensor = field(default_factory=Sensor)
    pulses_per_rev: int | None = None
    full_scale: tuple[float, float] | None = None
    clipped: bool | None = None
    metadata: Mapping[str, Any] = field(default_factory=dict)

    def __post_init__(self) -> None:
        arr = np.asarray(self.raw)
        if arr.ndim != 1:
            raise GearwhineInputError(
                f"channel {self.name!r}: samples must be 1-D, got {arr.shape}"
            )
        if arr.dtype.newbyteorder("=").name not in RAW_DTYPES:
            raise GearwhineInputError(
                f"channel {self.name!r}: sample dtype {arr.dtype} is not one of {RAW_DTYPES}"
            )
        if not arr.dtype.isnative:
            arr = arr.astype(arr.dtype.newbyteorder("="))
        object.__setattr__(self, "raw", _readonly(arr))
        for key in ("scale", "offset"):
            v = float(getattr(self, key))
            if not math.isfinite(v):
                raise GearwhineInputError(f"channel {self.name!r}: {key}={v!r} must be finite")
            object.__setattr__(self, key, v)
        if self.scale == 0.0:
            raise GearwhineInputError(f"channel {self.name!r}: scale=0 loses every sample")
        if self.quantity not in QUANTITIES:
            raise GearwhineInputError(
                f"channel {self.name!r}: quantity={self.quantity!r} is not one of {QUANTITIES}"
            )
        object.__setattr__(self, "metadata", MappingProxyType(dict(self.metadata)))

    @property
    def n_samples(self) -> int:
        """Number of samples."""
        return int(self.raw.shape[0])

    def physical(self) -> NDArray[np.float64]:
        """Samples in the physical unit, float64, shape (n_samples,)."""
        return physical_from_raw(self.raw, self.scale, self.offset)

    def replace(self, **changes: Any) -> RawChannel:
        """A copy with fields changed."""
        return dataclasses.replace(self, **changes)


@dataclass(frozen=True, slots=True, kw_only=True)
class RawRecording:
    """Raw channels at one sample rate (what readers return before conversion)."""

    sample_rate_hz: float
    channels: tuple[RawChannel, ...]
    start_time: datetime | None = None
    source: str | None = None
    metadata: Mapping[str, Any] = field(default_factory=dict)

    def __post_init__(self) -> None:
        where = f"{self.source}: " if self.source else ""
        fs, chans = check_channel_set(self.sample_rate_hz, self.channels, where)
        object.__setattr__(self, "sample_rate_hz", fs)
        object.__setattr__(self, "channels", chans)
        object.__setattr__(self, "metadata", MappingProxyType(dict(self.metadata)))

    @property
    def channel_names(self) -> tuple[str, ...]:
        """Names, in order."""
        return tuple(c.name for c in self.channels)

    @property
    def n_samples(self) -> int:
        """Samples per channel."""
        return self.channels[0].n_samples

    def replace(self, **changes: Any) -> RawRecording:
        """A copy with fields changed."""
        return dataclasses.replace(self, **changes)

    def to_recording(self, *, warn: bool = True) -> Recording:
        """Convert to a :class:`Recording` of float64 physical samples.

        Raises
        ------
        GearwhineInputError
            When a channel holds NaN or infinite samples (the message names the file, the
            channel and the first bad sample index).

        Warns
        -----
        ClippingWarning
            For each channel detected as clipped (its ``Channel.clipped`` is set).
        """
        where = f"{self.source}: " if self.source else ""
        out = []
        for c in self.channels:
            data = c.physical()
            # A sum is finite only if every term is (NaN and inf propagate): one cheap pass,
            # then the full check only when the sum is not finite (or overflowed).
            if data.dtype.kind == "f" and data.size and not _sum_finite(data):
                finite = np.isfinite(data)
                if not finite.all():
                    i = int(np.argmin(finite))
                    raise GearwhineInputError(
                        f"{where}channel {c.name!r}: non-finite sample {float(data[i])!r} at "
                        f"index {i} ({int((~finite).sum())} of {data.size} samples)"
                    )
            clipped = c.clipped
            if clipped is None:
                if c.quantity in CLIP_CHECKED:
                    clipped = detect_clipping(c.raw, c.full_scale)
                elif c.full_scale is not None and c.quantity not in ("tacho", "rpm"):
                    # A slow channel (torque) is clipped only when it sits on the ADC limits.
                    clipped = detect_clipping(c.raw, c.full_scale) and bool(
                        (c.raw >= c.full_scale[1]).any() or (c.raw <= c.full_scale[0]).any())
                else:
                    clipped = False
            if clipped and warn:
                warnings.warn(
                    f"{where}channel {c.name!r} is clipped (samples at the acquisition limits)",
                    ClippingWarning,
                    stacklevel=3,
                )
            out.append(
                Channel(
                    name=c.name, unit=c.unit, quantity=c.quantity, data=data, sensor=c.sensor,
                    pulses_per_rev=c.pulses_per_rev, clipped=bool(clipped), metadata=c.metadata,
                )
            )
        return Recording(
            sample_rate_hz=self.sample_rate_hz, channels=tuple(out), start_time=self.start_time,
            source=self.source, metadata=self.metadata,
        )


def raw_from_recording(rec: Recording) -> RawRecording:
    """A :class:`Recording` as raw float64 channels with unit scale (no copy)."""
    return RawRecording(
        sample_rate_hz=rec.sample_rate_hz,
        channels=tuple(
            RawChannel(
                name=c.name, raw=c.data, unit=c.unit, quantity=c.quantity, sensor=c.sensor,
                pulses_per_rev=c.pulses_per_rev, clipped=c.clipped, metadata=c.metadata,
            )
            for c in rec.channels
        ),
        start_time=rec.start_time, source=rec.source, metadata=rec.metadata,
    )
