"""rpm–frequency waterfalls: a short-time Fourier transform per time step or per rpm step.

Each row is the one-sided spectrum of a frame of ``round(fs / freq_resolution_hz)`` samples,
tagged with the mean reference speed over the frame. Rows come every ``time_step_s`` (default:
from ``overlap``); with ``rpm_step`` the rows are averaged in power into rpm bins centred on
multiples of ``rpm_step`` (the "per rpm" map). Scalings as in
:mod:`gearwhine.correlate._spectral` (a sine of amplitude A reads A/sqrt(2) with ``"rms"``).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from gearwhine.correlate._spectral import (
    SCALINGS,
    amplitude_db,
    check_choice,
    check_confidence,
    check_rate,
    check_rpm,
    check_signal,
    enbw_bins,
    frame_means,
    frame_spectra,
    imshow_extent,
    readonly,
    scale_density,
    window_array,
)
from gearwhine.errors import GearwhineInputError

__all__ = ["Waterfall", "rpm_frequency_map"]


@dataclass(frozen=True, slots=True, kw_only=True)
class Waterfall:
    """rpm–frequency map.

    Parameters
    ----------
    freq_hz : ndarray, shape (n_freq,)
        Frequency axis, Hz (``k * freq_resolution_hz``).
    rpm : ndarray, shape (n_rows,)
        Reference speed of each row, rpm.
    time_s : ndarray, shape (n_rows,)
        Centre time of each row, s.
    amplitude : ndarray, shape (n_rows, n_freq)
        Spectrum in ``scaling``.
    density : ndarray, shape (n_rows, n_freq)
        One-sided PSD, unit^2/Hz.
    freq_resolution_hz : float
    scaling, window : str
    enbw : float
        Window equivalent noise bandwidth, bins.
    confidence : ndarray, shape (n_rows,), optional
        Mean speed confidence of each row (tacho-less speeds); None for measured speeds.
    n_dropped, n_frames : int
        Frames dropped for low speed confidence / frames analysed.
    """

    freq_hz: NDArray[np.float64]
    rpm: NDArray[np.float64]
    time_s: NDArray[np.float64]
    amplitude: NDArray[np.float64]
    density: NDArray[np.float64]
    freq_resolution_hz: float
    scaling: str
    window: str
    enbw: float
    confidence: NDArray[np.float64] | None = None
    n_dropped: int = 0
    n_frames: int = 0

    def __post_init__(self) -> None:
        for name in ("freq_hz", "rpm", "time_s", "amplitude", "density"):
            object.__setattr__(self, name, readonly(np.asarray(getattr(self, name), float)))
        if self.confidence is not None:
            object.__setattr__(self, "confidence", readonly(np.asarray(self.confidence, float)))
            if self.confidence.shape != self.rpm.shape:
                raise GearwhineInputError("Waterfall.confidence must have one value per row")
        shape = (self.rpm.size, self.freq_hz.size)
        if self.amplitude.shape != shape or self.density.shape != shape:
            raise GearwhineInputError(
                f"Waterfall amplitude/density must have shape {shape}, got "
                f"{self.amplitude.shape} / {self.density.shape}"
            )
        check_choice("scaling", self.scaling, SCALINGS)

    axis_kind = "freq"

    @property
    def axis(self) -> NDArray[np.float64]:
        """The spectral axis (Hz)."""
        return self.freq_hz

    @property
    def resolution(self) -> float:
        return self.freq_resolution_hz

    def extent(self) -> tuple[float, float, float, float]:
        """``extent`` for ``imshow(amplitude, origin="lower", aspect="auto")``: Hz × rpm."""
        return imshow_extent(self.freq_hz, self.rpm)

    def level_db(self, reference: float = 1.0) -> NDArray[np.float64]:
        """Amplitude in dB re ``reference`` (20 log10 for rms/peak, 10 log10 for power/psd)."""
        return amplitude_db(self.amplitude, self.scaling, reference)


#: Records longer than this (samples) are binned per rpm step frame chunk by frame chunk.
_STREAM_SAMPLES = 1 << 21
#: Frames transformed per chunk of the streamed, rpm-binned map.
_FRAME_CHUNK = 64


def _binned_streamed(x, fs, r, n, hop, w, df, kw, max_freq_hz, rpm_step, scaling, window):
    """The rpm-binned waterfall accumulated chunk by chunk: the same sums in the same row
    order as ``bin_rows_by_rpm`` over the full map, without holding the full map."""
    from gearwhine.correlate.blocks import as_block_rpm, frame_mean_rpm

    if not np.isfinite(rpm_step) or rpm_step <= 0:
        raise GearwhineInputError(f"rpm_step={rpm_step!r} must be finite and > 0")
    starts = np.arange(0, x.size - n + 1, hop, dtype=np.intp)
    rpm_rows = frame_mean_rpm(as_block_rpm(r, x.size, fs), starts, n)
    time_rows = (starts + 0.5 * (n - 1)) / fs
    k = np.round(rpm_rows / rpm_step).astype(np.int64)
    uniq, inv, counts = np.unique(k, return_inverse=True, return_counts=True)
    sums = None
    tsum = np.zeros((uniq.size, 1))
    np.add.at(tsum, inv, time_rows[:, None])
    rsum = np.zeros((uniq.size, 1))  # the measured mean speed of each bin, not its centre
    np.add.at(rsum, inv, rpm_rows[:, None])
    keep = None
    for c0 in range(0, starts.size, _FRAME_CHUNK):
        s0 = int(starts[c0])
        c1 = min(starts.size, c0 + _FRAME_CHUNK)
        seg = x[s0:int(starts[c1 - 1]) + n]
        psd, _ = frame_spectra(seg, n, hop, w, fs, chunk=_FRAME_CHUNK, **kw)
        if keep is None:
            freqs = np.arange(psd.shape[1]) * df
            keep = (freqs <= float(max_freq_hz) * (1 + 1e-12)) if max_freq_hz is not None \
                else np.ones(freqs.size, bool)
            freqs = freqs[keep]
            sums = np.zeros((uniq.size, freqs.size))
        np.add.at(sums, inv[c0:c1], psd[:, keep])
    psd = sums / counts[:, None]
    amp = scale_density(psd, w, fs, scaling)
    return Waterfall(freq_hz=freqs, rpm=(rsum / counts[:, None])[:, 0],
                     time_s=(tsum / counts[:, None])[:, 0], amplitude=amp, density=psd,
                     freq_resolution_hz=df, scaling=scaling, window=window, enbw=enbw_bins(w),
                     n_frames=int(starts.size))


def rpm_frequency_map(
    x: NDArray[np.float64], sample_rate_hz: float, rpm: NDArray[np.float64], *,
    freq_resolution_hz: float, max_freq_hz: float | None = None, window: str = "hann",
    overlap: float = 0.5, time_step_s: float | None = None, rpm_step: float | None = None,
    scaling: str = "rms", confidence: NDArray[np.float64] | None = None,
    min_confidence: float | None = None,
) -> Waterfall:
    """rpm–frequency waterfall (STFT), rows per time step or averaged per rpm step.

    Parameters
    ----------
    x : ndarray, shape (n_samples,)
    sample_rate_hz : float
    rpm : ndarray, shape (n_samples,)
        Reference speed sampled like ``x``, rpm.
    freq_resolution_hz : float
        Bin spacing, honoured exactly: frames of ``round(fs / freq_resolution_hz)`` samples,
        transformed by the DFT when that gives the spacing exactly, else by a chirp-z
        transform evaluated at ``k * freq_resolution_hz``.
    max_freq_hz : float, optional
        Upper end of the axis (default Nyquist).
    window : str
    overlap : float
        Frame overlap in [0, 1) (ignored when ``time_step_s`` is given).
    time_step_s : float, optional
        Hop between frames, s.
    rpm_step : float, optional
        Average rows in power into rpm bins.
    scaling : {"rms", "peak", "power", "psd"}
    confidence : ndarray, shape (n_samples,), optional
        Trust in ``rpm`` per sample (tacho-less speed); rows get their frame's mean.
    min_confidence : float, optional
        Frames below this confidence are dropped before the rpm binning.

    Returns
    -------
    Waterfall
        ``rpm`` the measured mean speed of each row (not the rpm-bin centre).
    """
    from gearwhine.correlate.blocks import BlockRpm, _check_speed, frame_mean_rpm

    x = check_signal(x)
    fs = check_rate(sample_rate_hz)
    if isinstance(rpm, BlockRpm):  # a long record: the speed per block, never per sample
        if rpm.n_samples != x.size:
            raise GearwhineInputError(f"rpm must be sampled like the signal: {x.size} samples, "
                                      f"got {rpm.n_samples}")
        _check_speed(rpm)
        r = rpm
    else:
        r = check_rpm(rpm, x.size)
    conf = check_confidence(confidence, x.size)
    check_choice("scaling", scaling, SCALINGS)
    df = float(freq_resolution_hz)
    if not np.isfinite(df) or df <= 0:
        raise GearwhineInputError(f"freq_resolution_hz={freq_resolution_hz!r} must be > 0")
    n = int(round(fs / df))
    if n < 8:
        raise GearwhineInputError(f"freq_resolution_hz={df:g} is too coarse for fs={fs:g}")
    if n > x.size:
        raise GearwhineInputError(
            f"freq_resolution_hz={df:g} needs frames of {n} samples; the record has {x.size}"
        )
    exact_dft = abs(fs / n - df) <= 1e-9 * df
    if exact_dft:
        df = fs / n
    if time_step_s is not None:
        if not time_step_s > 0:
            raise GearwhineInputError(f"time_step_s={time_step_s!r} must be > 0")
        hop = max(1, int(round(time_step_s * fs)))
    else:
        if not 0 <= overlap < 1:
            raise GearwhineInputError(f"overlap={overlap!r} must be in [0, 1)")
        hop = max(1, int(round(n * (1 - overlap))))
    w = window_array(window, n)
    if max_freq_hz is not None and not (np.isfinite(max_freq_hz) and max_freq_hz > df):
        # a negative or zero top frequency used to give an empty (or one-bin) result
        raise GearwhineInputError(f"max_freq_hz={max_freq_hz!r} must be above the frequency "
                                  f"resolution ({df:g} Hz)")
    top = fs / 2 if max_freq_hz is None else min(float(max_freq_hz), fs / 2)
    kw = {} if exact_dft else {"resolution": df,  # exactly k * df, by a chirp-z transform
                               "n_bins": int(np.floor(top / df + 1e-9)) + 1}
    if rpm_step is not None and conf is None and (isinstance(r, BlockRpm)
                                                  or x.size > _STREAM_SAMPLES):
        # a long record: binned chunk by chunk (a per-sample confidence is already the size
        # of the record, so a tacho-less map takes the in-memory path)
        return _binned_streamed(x, fs, r, n, hop, w, df, kw, max_freq_hz, rpm_step,
                                scaling, window)
    psd, starts = frame_spectra(x, n, hop, w, fs, **kw)
    if isinstance(r, BlockRpm):
        rpm_rows = frame_mean_rpm(r, starts, n)
    else:
        rpm_rows = frame_means(r, starts, n)
    row_conf = None if conf is None else frame_means(conf, starts, n)
    time_rows = (starts + 0.5 * (n - 1)) / fs
    freqs = np.arange(psd.shape[1]) * df
    if max_freq_hz is not None:
        keep = freqs <= float(max_freq_hz) * (1 + 1e-12)
        freqs, psd = freqs[keep], psd[:, keep]
    from gearwhine.correlate.orders import _drop_and_bin

    rpm_rows, time_rows, psd, row_conf, n_frames, n_drop = _drop_and_bin(
        rpm_rows, time_rows, psd, row_conf, min_confidence, rpm_step)
    amp = scale_density(psd, w, fs, scaling)
    return Waterfall(freq_hz=freqs, rpm=rpm_rows, time_s=time_rows, amplitude=amp, density=psd,
                     freq_resolution_hz=df, scaling=scaling, window=window, enbw=enbw_bins(w),
                     confidence=row_conf, n_dropped=n_drop, n_frames=n_frames)
