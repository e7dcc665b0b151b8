"""Maps from line spectra (simulation output: rms per line at given frequencies).

A simulated waterfall is a set of lines, not an STFT: each line's mean square is put whole into
the bin that contains its frequency (or order), so band-energy cuts and the common grid read
the line's rms exactly. The maps carry ``window="rectangular"`` (main lobe: one bin each side).
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

from gearwhine.correlate.orders import OrderMap
from gearwhine.correlate.waterfall import Waterfall
from gearwhine.errors import GearwhineInputError

__all__ = ["waterfall_from_lines", "order_map_from_lines"]


def _lines(speed_rpm, freq, amplitude) -> tuple[NDArray, NDArray, NDArray]:
    r = np.asarray(speed_rpm, dtype=np.float64).ravel()
    f = np.asarray(freq, dtype=np.float64)
    a = np.asarray(amplitude, dtype=np.float64)
    if a.ndim != 2 or a.shape[0] != r.size:
        raise GearwhineInputError(
            f"line amplitudes must be (n_speeds={r.size}, n_lines), got {a.shape}"
        )
    if f.ndim == 1:
        f = np.broadcast_to(f, a.shape)
    if f.shape != a.shape:
        raise GearwhineInputError(f"line frequencies {f.shape} do not match amplitudes {a.shape}")
    if not (np.all(np.isfinite(r)) and np.all(r > 0)):
        raise GearwhineInputError("speeds must be finite and > 0")
    return r, f, np.nan_to_num(a, nan=0.0)


def _bin(pos: NDArray, power: NDArray, step: float, n_bins: int) -> NDArray:
    k = np.rint(pos / step).astype(np.int64)
    ok = (k >= 0) & (k < n_bins)
    out = np.zeros((pos.shape[0], n_bins))
    rows = np.broadcast_to(np.arange(pos.shape[0])[:, None], pos.shape)
    np.add.at(out, (rows[ok], k[ok]), power[ok])
    return out


def waterfall_from_lines(
    speed_rpm: NDArray[np.float64], freq_hz: NDArray[np.float64],
    amplitude: NDArray[np.float64], *, freq_resolution_hz: float,
    max_freq_hz: float | None = None,
) -> Waterfall:
    """A :class:`Waterfall` from line spectra.

    Parameters
    ----------
    speed_rpm : ndarray, shape (n_speeds,)
    freq_hz : ndarray, shape (n_lines,) or (n_speeds, n_lines)
    amplitude : ndarray, shape (n_speeds, n_lines)
        rms amplitude of each line.
    freq_resolution_hz : float
        Bin width of the map.
    max_freq_hz : float, optional
        Upper end of the axis (default: the highest line + one bin).

    Returns
    -------
    Waterfall
        ``window="rectangular"``, ``scaling="rms"``.
    """
    r, f, a = _lines(speed_rpm, freq_hz, amplitude)
    df = float(freq_resolution_hz)
    if not df > 0:
        raise GearwhineInputError(f"freq_resolution_hz={freq_resolution_hz!r} must be > 0")
    top = float(max_freq_hz) if max_freq_hz else float(np.nanmax(f)) + df
    n = int(np.floor(top / df)) + 1
    power = _bin(f, a**2, df, n)
    return Waterfall(freq_hz=np.arange(n) * df, rpm=r, time_s=np.zeros(r.size),
                     amplitude=np.sqrt(power), density=power / df, freq_resolution_hz=df,
                     scaling="rms", window="rectangular", enbw=1.0)


def order_map_from_lines(
    speed_rpm: NDArray[np.float64], freq_hz: NDArray[np.float64],
    amplitude: NDArray[np.float64], *, order_resolution: float, max_order: float,
) -> OrderMap:
    """An :class:`OrderMap` from line spectra: order = ``f / (speed_rpm / 60)``.

    Parameters
    ----------
    speed_rpm : ndarray, shape (n_speeds,)
        Speed of the reference shaft, rpm.
    freq_hz : ndarray, shape (n_lines,) or (n_speeds, n_lines)
    amplitude : ndarray, shape (n_speeds, n_lines)
        rms amplitude of each line.
    order_resolution : float
        Bin width, orders.
    max_order : float
        Upper end of the order axis.

    Returns
    -------
    OrderMap
    """
    r, f, a = _lines(speed_rpm, freq_hz, amplitude)
    dr = float(order_resolution)
    if not dr > 0 or not max_order > dr:
        raise GearwhineInputError(f"order_resolution={order_resolution!r} must be > 0 and "
                                  f"< max_order={max_order!r}")
    n = int(np.floor(float(max_order) / dr + 1e-9)) + 1
    power = _bin(f / (r[:, None] / 60.0), a**2, dr, n)
    return OrderMap(order=np.arange(n) * dr, rpm=r, time_s=np.zeros(r.size),
                    amplitude=np.sqrt(power), density=power / dr, order_resolution=dr,
                    scaling="rms", window="rectangular", enbw=1.0,
                    samples_per_rev=float("nan"))
