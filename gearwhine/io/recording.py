"""The in-memory bench recording: channels sampled at one rate.

A :class:`Recording` is what every reader returns and every writer takes. Readers never
resample and never drop channels silently; samples are float64 in the channel's physical
unit (after sensitivity), stored read-only.

Records
-------
Channel    one sampled signal, with unit, quantity and sensor metadata
Sensor     where and how a transducer is mounted (angle, axial position, direction, sensitivity)
Recording  channels at one sample rate, a start time and free metadata
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Mapping
from dataclasses import dataclass, field
from datetime import datetime
from types import MappingProxyType
from typing import Any, Literal

import numpy as np
from numpy.typing import NDArray

from gearwhine.errors import GearwhineInputError

__all__ = ["QUANTITIES", "Quantity", "Sensor", "Channel", "Recording", "check_channel_set"]

Quantity = Literal[
    "acceleration", "velocity", "displacement", "tacho", "rpm", "torque",
    "sound_pressure", "voltage", "other",
]
QUANTITIES: tuple[str, ...] = (
    "acceleration", "velocity", "displacement", "tacho", "rpm", "torque",
    "sound_pressure", "voltage", "other",
)


def _frozen_mapping(value: Mapping[str, Any] | None) -> Mapping[str, Any]:
    return MappingProxyType(dict(value or {}))


@dataclass(frozen=True, slots=True, kw_only=True)
class Sensor:
    """Mounting of one transducer. Every field is optional (``None`` = not known).

    Parameters
    ----------
    angle_deg : float, optional
        Angular position on the housing, degrees, measured in the gear-set frame
        (0 deg = the reference planet's position at t = 0, positive with carrier rotation).
    axial_position_m : float, optional
        Axial position along the gear axis from the housing's input face, m.
    direction : str, optional
        ``"radial"``, ``"tangential"``, ``"axial"``, or a free label (``"x"``, ``"+z"``).
    sensitivity : float, optional
        Sensitivity used to convert raw values to the physical unit, in raw units per physical
        unit (e.g. V per m/s^2). Informational once data is in physical units.
    sensitivity_unit : str, optional
        Unit of ``sensitivity`` (e.g. ``"mV/(m/s^2)"``).
    serial : str, optional
        Transducer serial number or label.
    """

    angle_deg: float | None = None
    axial_position_m: float | None = None
    direction: str | None = None
    sensitivity: float | None = None
    sensitivity_unit: str | None = None
    serial: str | None = None

    def __post_init__(self) -> None:
        for name in ("angle_deg", "axial_position_m", "sensitivity"):
            v = getattr(self, name)
            if v is not None and not math.isfinite(float(v)):
                raise GearwhineInputError(f"sensor {name}={v!r} must be finite")
        if self.sensitivity is not None and float(self.sensitivity) == 0.0:
            raise GearwhineInputError("sensor sensitivity=0 cannot convert raw values")

    def to_dict(self) -> dict[str, Any]:
        """Fields that are known, as a plain dict."""
        return {k: v for k, v in dataclasses.asdict(self).items() if v is not None}


@dataclass(frozen=True, slots=True, kw_only=True)
class Channel:
    """One sampled signal.

    Parameters
    ----------
    name : str
        Unique name within its recording.
    unit : str
        Physical unit of ``data`` (``"m/s^2"``, ``"V"``, ``"rpm"``, ``"N*m"``, ``"Pa"``).
    quantity : str
        One of :data:`QUANTITIES`.
    data : ndarray, shape (n_samples,)
        Samples in ``unit``; stored as a read-only float64 array.
    sensor : Sensor
        Mounting metadata where known.
    pulses_per_rev : int, optional
        For tacho channels: pulses per revolution of the shaft it sits on.
    clipped : bool
        True when the reader detected saturation (runs of samples at the channel's extremes).
    metadata : mapping
        Free metadata (read-only mapping).
    """

    name: str
    unit: str
    quantity: str
    data: NDArray[np.float64]
    sensor: Sensor = field(default_factory=Sensor)
    pulses_per_rev: int | None = None
    clipped: bool = False
    metadata: Mapping[str, Any] = field(default_factory=dict)

    def __post_init__(self) -> None:
        if not isinstance(self.name, str) or not self.name:
            raise GearwhineInputError(f"channel name={self.name!r} must be a non-empty string")
        if self.quantity not in QUANTITIES:
            raise GearwhineInputError(
                f"channel {self.name!r}: quantity={self.quantity!r} is not one of {QUANTITIES}"
            )
        arr = np.asarray(self.data)
        if arr.ndim != 1:
            raise GearwhineInputError(
                f"channel {self.name!r}: data must be 1-D, got shape {arr.shape}"
            )
        # A read-only view: zero-copy (readers hand over arrays they own), and the caller's
        # own array is left writeable. Non-float64 input is converted once.
        arr = np.asarray(arr, dtype=np.float64).view()
        arr.flags.writeable = False
        object.__setattr__(self, "data", arr)
        if self.pulses_per_rev is not None and int(self.pulses_per_rev) < 1:
            raise GearwhineInputError(
                f"channel {self.name!r}: pulses_per_rev={self.pulses_per_rev} must be >= 1"
            )
        object.__setattr__(self, "metadata", _frozen_mapping(self.metadata))

    @property
    def n_samples(self) -> int:
        """Number of samples."""
        return int(self.data.shape[0])


def check_channel_set(sample_rate_hz: float, channels, where: str = "") -> tuple[float, tuple]:
    """Validate a rate and a set of channels; returns ``(rate as float, channels as tuple)``.

    Shared by :class:`Recording` and the readers' raw records: the rate must be finite and > 0,
    there must be at least one channel, names unique, all channels of one length. ``where`` is
    a message prefix naming the source (``"file.wav: "``). Channels need ``name`` and
    ``n_samples``.
    """
    fs = float(sample_rate_hz)
    if not math.isfinite(fs) or fs <= 0:
        raise GearwhineInputError(
            f"{where}sample_rate_hz={sample_rate_hz!r} must be finite and > 0"
        )
    chans = tuple(channels)
    if not chans:
        raise GearwhineInputError(f"{where}a recording needs at least one channel")
    names = [c.name for c in chans]
    dup = sorted({n for n in names if names.count(n) > 1})
    if dup:
        raise GearwhineInputError(f"{where}duplicate channel names {dup}")
    lengths = {c.n_samples for c in chans}
    if len(lengths) != 1:
        detail = ", ".join(f"{c.name}={c.n_samples}" for c in chans)
        raise GearwhineInputError(
            f"{where}channels differ in length ({detail}); "
            "a Recording holds channels at one rate and length"
        )
    return fs, chans


@dataclass(frozen=True, slots=True, kw_only=True)
class Recording:
    """Channels sampled at one rate.

    Parameters
    ----------
    sample_rate_hz : float
        Common sample rate of every channel, Hz (> 0).
    channels : tuple of Channel
        Channels, unique names, all of the same length.
    start_time : datetime, optional
        Wall-clock time of the first sample.
    source : str, optional
        Where the recording was read from (path, ``STORE.h5:RUN``), for messages.
    metadata : mapping
        Free metadata (read-only mapping), e.g. run conditions.

    Examples
    --------
    >>> import numpy as np
    >>> from gearwhine.io import Channel, Recording
    >>> ch = Channel(name="acc", unit="m/s^2", quantity="acceleration", data=np.zeros(8))
    >>> rec = Recording(sample_rate_hz=1000.0, channels=(ch,))
    >>> rec.channel("acc").n_samples, rec.duration_s
    (8, 0.008)
    """

    sample_rate_hz: float
    channels: tuple[Channel, ...]
    start_time: datetime | None = None
    source: str | None = None
    metadata: Mapping[str, Any] = field(default_factory=dict)

    def __post_init__(self) -> None:
        fs, chans = check_channel_set(self.sample_rate_hz, self.channels, self._where())
        object.__setattr__(self, "sample_rate_hz", fs)
        object.__setattr__(self, "channels", chans)
        object.__setattr__(self, "metadata", _frozen_mapping(self.metadata))

    def _where(self) -> str:
        return f"{self.source}: " if self.source else ""

    @property
    def channel_names(self) -> tuple[str, ...]:
        """Names of the channels, in order."""
        return tuple(c.name for c in self.channels)

    @property
    def n_samples(self) -> int:
        """Samples per channel."""
        return self.channels[0].n_samples

    @property
    def duration_s(self) -> float:
        """Length of the record, s (``n_samples / sample_rate_hz``)."""
        return self.n_samples / self.sample_rate_hz

    @property
    def time_s(self) -> NDArray[np.float64]:
        """Sample times from the first sample, s, shape (n_samples,)."""
        return np.arange(self.n_samples) / self.sample_rate_hz

    def channel(self, name: str) -> Channel:
        """The channel called ``name``; ``KeyError``-free: raises a clear input error."""
        for c in self.channels:
            if c.name == name:
                return c
        raise GearwhineInputError(
            f"{self._where()}no channel {name!r}; channels are {list(self.channel_names)}"
        )

    def channels_of(self, quantity: str) -> tuple[Channel, ...]:
        """All channels of one quantity (e.g. ``"acceleration"``)."""
        return tuple(c for c in self.channels if c.quantity == quantity)

    def replace(self, **changes: Any) -> Recording:
        """A copy with fields changed (``dataclasses.replace``)."""
        return dataclasses.replace(self, **changes)
