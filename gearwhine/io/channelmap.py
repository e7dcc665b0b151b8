"""Channel mapping: how a file's channel becomes a named, calibrated gearwhine channel.

The same table is used by a WAV sidecar (``<file>.wav.toml``, ``[channels.ch1]``) and by a run of
a campaign manifest (``[runs.channels.ch1]``)::

    [channels.ch1]                 # the channel's name in the file
    name = "acc_radial"            # gearwhine name (default: the file's name)
    quantity = "acceleration"      # one of gearwhine.io.QUANTITIES
    unit = "m/s^2"                 # physical unit, must suit the quantity (see UNITS)
    sensitivity = 0.0102           # raw units per physical unit (here V per m/s^2)
    sensitivity_unit = "V/(m/s^2)"
    angle_deg = 0.0                # housing angle, deg (gear-set frame)
    axial_position_m = 0.02
    direction = "radial"
    serial = "A1234"
    pulses_per_rev = 1             # tacho channels only
    accept_clipped = false         # campaign import refuses clipped channels unless true

Conversion: ``physical = raw_value / sensitivity``; a reader's own scale (e.g. integer full
scale) is applied first. Unknown keys are errors naming the key.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any

from gearwhine.errors import GearwhineInputError
from gearwhine.io._raw import RawRecording
from gearwhine.io.recording import QUANTITIES, Sensor

__all__ = ["UNITS", "ChannelSpec", "parse_channel_specs", "apply_channel_specs", "check_unit",
           "check_sensitivity_unit"]

#: Physical units accepted for each quantity. Samples are stored in these units (SI, plus rpm
#: and g for the quantities where benches use them); a unit outside this table is an error.
UNITS: dict[str, tuple[str, ...]] = {
    "acceleration": ("m/s^2", "g"),
    "velocity": ("m/s", "mm/s"),
    "displacement": ("m", "mm", "um"),
    "tacho": ("V", "1", "pulse"),
    "rpm": ("rpm",),
    "torque": ("N*m", "N.m", "Nm"),
    "sound_pressure": ("Pa",),
    "voltage": ("V", "mV"),
}

_KEYS = (
    "name", "quantity", "unit", "sensitivity", "sensitivity_unit", "angle_deg",
    "axial_position_m", "direction", "serial", "pulses_per_rev", "accept_clipped",
)


def check_unit(quantity: str, unit: str, where: str) -> None:
    """Raise when ``unit`` is not a unit of ``quantity`` (``"other"`` takes any unit)."""
    allowed = UNITS.get(quantity)
    if allowed is not None and unit not in allowed:
        raise GearwhineInputError(
            f"{where}unit={unit!r} is not a unit of {quantity} (use one of {list(allowed)})"
        )


def check_sensitivity_unit(unit: str | None, sensitivity_unit: str | None, where: str) -> None:
    """Raise when ``sensitivity_unit`` is "raw per X" with X a known unit other than ``unit``.

    ``sensitivity`` divides the raw values into ``unit``: a sensitivity per g applied to a
    channel declared in m/s^2 (or the reverse) would be silently 9.81 times off. A
    ``sensitivity_unit`` whose denominator is not a unit of the table (free text) is not checked.
    """
    if not unit or not sensitivity_unit or "/" not in sensitivity_unit:
        return
    den = sensitivity_unit.split("/", 1)[1].strip().replace("²", "^2").replace(" ", "")
    if den.startswith("(") and den.endswith(")"):
        den = den[1:-1]
    known = {u for units in UNITS.values() for u in units}
    if den in known and den != unit:
        raise GearwhineInputError(
            f"{where}sensitivity_unit={sensitivity_unit!r} is per {den} but unit={unit!r}: the "
            f"sensitivity must convert the raw values into the channel's unit (give "
            f"unit = {den!r}, or a sensitivity per {unit})")


@dataclass(frozen=True, slots=True, kw_only=True)
class ChannelSpec:
    """One entry of a channel mapping (see the module docstring for the keys)."""

    source: str
    name: str
    quantity: str | None = None
    unit: str | None = None
    sensitivity: float | None = None
    sensitivity_unit: str | None = None
    angle_deg: float | None = None
    axial_position_m: float | None = None
    direction: str | None = None
    serial: str | None = None
    pulses_per_rev: int | None = None
    accept_clipped: bool = False
    required: bool = True

    def __post_init__(self) -> None:
        w = f"channel {self.source!r}: "
        if self.quantity is not None and self.quantity not in QUANTITIES:
            raise GearwhineInputError(f"{w}quantity={self.quantity!r} is not one of "
                                      f"{list(QUANTITIES)}")
        if self.unit is not None and self.quantity is not None:
            check_unit(self.quantity, self.unit, w)
        check_sensitivity_unit(self.unit, self.sensitivity_unit, w)
        if self.sensitivity is not None and not (math.isfinite(self.sensitivity)
                                                 and self.sensitivity > 0):
            raise GearwhineInputError(f"{w}sensitivity={self.sensitivity!r} must be > 0")
        if self.pulses_per_rev is not None and self.pulses_per_rev < 1:
            raise GearwhineInputError(f"{w}pulses_per_rev={self.pulses_per_rev!r} must be >= 1")

    def to_dict(self) -> dict[str, Any]:
        """Known fields as a dict (for hashing and JSON)."""
        out = {k: getattr(self, k) for k in ("source",) + _KEYS + ("required",)}
        return {k: v for k, v in out.items() if v is not None}


def _num(v: Any, key: str, where: str, *, positive: bool = False) -> float:
    if isinstance(v, bool) or not isinstance(v, (int, float)):
        raise GearwhineInputError(f"{where}{key}={v!r} must be a number")
    f = float(v)
    if not math.isfinite(f) or (positive and f <= 0):
        raise GearwhineInputError(f"{where}{key}={v!r} must be finite" + (" and > 0" if positive
                                                                          else ""))
    return f


def parse_channel_specs(table: Mapping[str, Any], where: str, *,
                        optional: frozenset[str] = frozenset()) -> tuple[ChannelSpec, ...]:
    """Parse a ``channels`` table (file channel name -> entry); strict about keys and values.

    Entries whose source name is in ``optional`` (defaults of a campaign) apply only when the
    file has that channel; every other entry must match a channel of the file.
    """
    if not isinstance(table, Mapping):
        raise GearwhineInputError(f"{where}'channels' must be a table")
    specs = []
    for source, entry in table.items():
        w = f"{where}channel {source!r}: "
        if not isinstance(entry, Mapping):
            raise GearwhineInputError(f"{w}entry must be a table")
        unknown = sorted(set(entry) - set(_KEYS))
        if unknown:
            raise GearwhineInputError(f"{w}unknown key {unknown[0]!r} (known: {list(_KEYS)})")
        kw: dict[str, Any] = {"source": str(source), "name": str(entry.get("name", source)),
                              "required": source not in optional}
        for key in ("quantity", "unit", "sensitivity_unit", "direction", "serial"):
            if key in entry:
                if not isinstance(entry[key], str) or not entry[key]:
                    raise GearwhineInputError(f"{w}{key}={entry[key]!r} must be a non-empty string")
                kw[key] = entry[key]
        if "quantity" in kw and kw["quantity"] not in QUANTITIES:
            raise GearwhineInputError(
                f"{w}quantity={kw['quantity']!r} is not one of {list(QUANTITIES)}"
            )
        if "unit" in kw:
            if "quantity" not in kw:
                raise GearwhineInputError(f"{w}unit given without quantity")
            check_unit(kw["quantity"], kw["unit"], w)
        if "sensitivity" in entry:
            kw["sensitivity"] = _num(entry["sensitivity"], "sensitivity", w, positive=True)
        for key in ("angle_deg", "axial_position_m"):
            if key in entry:
                kw[key] = _num(entry[key], key, w)
        if "pulses_per_rev" in entry:
            ppr = entry["pulses_per_rev"]
            if isinstance(ppr, bool) or not isinstance(ppr, int) or ppr < 1:
                raise GearwhineInputError(f"{w}pulses_per_rev={ppr!r} must be an integer >= 1")
            kw["pulses_per_rev"] = ppr
        if "accept_clipped" in entry:
            if not isinstance(entry["accept_clipped"], bool):
                raise GearwhineInputError(f"{w}accept_clipped must be true or false")
            kw["accept_clipped"] = entry["accept_clipped"]
        check_sensitivity_unit(kw.get("unit"), kw.get("sensitivity_unit"), w)
        specs.append(ChannelSpec(**kw))
    names = [s.name for s in specs if s.required]
    dup = sorted({n for n in names if names.count(n) > 1})
    if dup:
        raise GearwhineInputError(f"{where}two channels mapped to the name {dup[0]!r}")
    return tuple(specs)


def apply_channel_specs(raw: RawRecording, specs: tuple[ChannelSpec, ...],
                        where: str = "") -> RawRecording:
    """Rename and calibrate channels of ``raw`` (unmapped channels are kept as they are).

    The combined scale ``reader_scale / sensitivity`` is computed once, so a load of the file and
    a load of the store give the same float64 values.
    """
    where = where or (f"{raw.source}: " if raw.source else "")
    by_source = {s.source: s for s in specs}
    present = set(raw.channel_names)
    mapped = [by_source[c].name for c in present if c in by_source]
    unmapped = [c for c in present if c not in by_source]
    clash = sorted(set(mapped) & set(unmapped))
    if clash:
        raise GearwhineInputError(
            f"{where}channel {clash[0]!r}: a mapping renames another channel to the name of an "
            "unmapped channel"
        )
    missing = [s for s, spec in by_source.items()
               if s not in raw.channel_names and spec.required]
    if missing:
        raise GearwhineInputError(
            f"{where}channel {missing[0]!r} named in the mapping is not in the file "
            f"(file channels: {list(raw.channel_names)})"
        )
    out = []
    for c in raw.channels:
        s = by_source.get(c.name)
        if s is None:
            out.append(c)
            continue
        quantity = s.quantity or c.quantity
        unit = s.unit or c.unit
        if s.unit is None and s.quantity is not None:
            check_unit(quantity, unit, f"{where}channel {c.name!r}: ")
        check_sensitivity_unit(unit, s.sensitivity_unit, f"{where}channel {c.name!r}: ")
        scale, offset = c.scale, c.offset
        if s.sensitivity is not None:
            scale = c.scale / s.sensitivity
            offset = c.offset / s.sensitivity
        sensor_kw = c.sensor.to_dict()
        for key in ("angle_deg", "axial_position_m", "direction", "serial", "sensitivity",
                    "sensitivity_unit"):
            v = getattr(s, key)
            if v is not None:
                sensor_kw[key] = v
        out.append(c.replace(
            name=s.name, quantity=quantity, unit=unit, scale=scale, offset=offset,
            sensor=Sensor(**sensor_kw),
            pulses_per_rev=s.pulses_per_rev if s.pulses_per_rev is not None else c.pulses_per_rev,
        ))
    return raw.replace(channels=tuple(out))

