"""Averaged spectra of constant-speed records, and the significance of the lines they show.

Averaged spectrum (:func:`averaged_spectrum`)
---------------------------------------------
Welch's method: frames of ``round(fs / freq_resolution_hz)`` samples, window (Hann default),
50 % overlap, one-sided densities averaged in power (scalings as in
:mod:`gearwhine.correlate._spectral`: a sine of amplitude A reads A/√2 with ``"rms"``). Given a
speed, the record also carries the order axis ``freq_hz / (rpm / 60)`` (the measured mean speed).

Significance of a line (:func:`line_significance`)
--------------------------------------------------
The level of a line is the band energy of its band ``centre ± half_width`` (Parseval, as the
order cuts). The *local noise floor* is the median density of the bins within
``floor_half_width`` of the centre, leaving out the bands of every line named (the line itself
and its neighbours), divided by the median of a χ²(2M)/2M variable (M averaged frames: ln 2 for
a single frame, → 1 for many) so that it estimates the *mean* noise density. Then

.. math:: \\mathrm{SNR} = 10 \\log_{10} \\frac{E_{band} - N_0 B}{N_0 B}

with ``N_0`` the floor density and ``B`` the band width: the line's power over the noise power in
its own band (a sine of amplitude A in white noise of density N_0 gives A²/2 / (N_0 B)). A line
is *significant* when ``SNR >= SIGNIFICANCE_DB`` (6 dB: band energy five times the noise
expected in the band; for a Hann band of 4 bins, pure noise of a single frame reaches that with
a probability of order 1e-4, and far less once frames are averaged).
A band with no energy above the floor reads ``-inf`` dB.

Leakage (:func:`peaks_in_band`): a local maximum of the density inside a band, farther than the
window's main lobe from the band's centre, more than ``LEAKAGE_DB`` above the floor and within
20 dB of the band's strongest bin, is another line whose energy the band also collects.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from gearwhine.correlate._spectral import (
    SCALINGS,
    amplitude_db,
    band_weights,
    check_choice,
    check_rate,
    check_signal,
    enbw_bins,
    frame_spectra,
    readonly,
    scale_density,
    window_array,
)
from gearwhine.errors import GearwhineInputError

__all__ = [
    "SIGNIFICANCE_DB",
    "LEAKAGE_DB",
    "Spectrum",
    "LineSignificance",
    "averaged_spectrum",
    "line_significance",
    "peaks_in_band",
    "median_to_mean",
]

#: A line is significant when its power is at least this far above the noise in its band, dB.
SIGNIFICANCE_DB = 6.0
#: A peak inside a cut band this far above the floor is a neighbouring line (leakage), dB.
LEAKAGE_DB = 10.0


def median_to_mean(n_averages: float) -> float:
    """Median of χ²(2M)/(2M): the median of an M-frame averaged noise density over its mean."""
    from scipy.stats import chi2

    m = max(float(n_averages), 1.0)
    return float(chi2.median(2.0 * m) / (2.0 * m))


@dataclass(frozen=True, slots=True, kw_only=True)
class Spectrum:
    """An averaged spectrum of one channel.

    Parameters
    ----------
    freq_hz : ndarray, shape (n_freq,)
        ``k * freq_resolution_hz``, Hz.
    amplitude : ndarray, shape (n_freq,)
        In ``scaling``.
    density : ndarray, shape (n_freq,)
        One-sided PSD, unit^2/Hz.
    freq_resolution_hz : float
    n_averages : int
        Frames averaged.
    scaling, window : str
    enbw : float
        Window equivalent noise bandwidth, bins.
    rpm : float
        Mean reference speed over the record, rpm (nan when no speed is known).
    rpm_std : float
        Standard deviation of the speed over the record, rpm (0 for a given constant speed).
    """

    freq_hz: NDArray[np.float64]
    amplitude: NDArray[np.float64]
    density: NDArray[np.float64]
    freq_resolution_hz: float
    n_averages: int
    scaling: str
    window: str
    enbw: float
    rpm: float = float("nan")
    rpm_std: float = 0.0

    def __post_init__(self) -> None:
        for name in ("freq_hz", "amplitude", "density"):
            object.__setattr__(self, name, readonly(np.asarray(getattr(self, name), float)))
        if not (self.amplitude.shape == self.density.shape == self.freq_hz.shape):
            raise GearwhineInputError("Spectrum arrays must share one shape")
        check_choice("scaling", self.scaling, SCALINGS)

    @property
    def order(self) -> NDArray[np.float64]:
        """The order axis of the reference shaft (nan without a speed)."""
        return self.freq_hz / (self.rpm / 60.0)

    def level_db(self, reference: float = 1.0) -> NDArray[np.float64]:
        """Amplitude in dB re ``reference`` (20 log10 for rms/peak, 10 log10 for power/psd)."""
        return amplitude_db(self.amplitude, self.scaling, reference)

    def significance(self, freq_hz, *, half_width_hz: float | None = None,
                     exclude_hz=None, floor_half_width_hz: float | None = None
                     ) -> LineSignificance:
        """:func:`line_significance` of lines at ``freq_hz`` (default band: the window's main
        lobe; floor over ±40 bins)."""
        from gearwhine.correlate._spectral import main_lobe_half_width_bins

        d = self.freq_resolution_hz
        hw = half_width_hz or main_lobe_half_width_bins(self.window) * d
        return line_significance(self.freq_hz, self.density, freq_hz, half_width=hw,
                                 n_averages=self.n_averages,
                                 floor_half_width=floor_half_width_hz or 40 * d,
                                 exclude=exclude_hz)


@dataclass(frozen=True, slots=True, kw_only=True)
class LineSignificance:
    """Level and significance of lines of a spectrum.

    Parameters
    ----------
    centre : ndarray, shape (n_lines,)
        Line positions (Hz or orders, the spectrum's axis).
    level_rms : ndarray, shape (n_lines,)
        Band rms, signal unit (noise included).
    snr_db : ndarray, shape (n_lines,)
        Line power over the noise power in its band, dB (module docstring).
    significant : ndarray of bool, shape (n_lines,)
        ``snr_db >= SIGNIFICANCE_DB``.
    floor_density : ndarray, shape (n_lines,)
        Local mean noise density, unit^2 per axis unit.
    half_width : float
        Band half width, axis units.
    """

    centre: NDArray[np.float64]
    level_rms: NDArray[np.float64]
    snr_db: NDArray[np.float64]
    significant: NDArray[np.bool_]
    floor_density: NDArray[np.float64]
    half_width: float

    def __post_init__(self) -> None:
        for name in ("centre", "level_rms", "snr_db", "floor_density"):
            object.__setattr__(self, name, readonly(np.asarray(getattr(self, name), float)))
        object.__setattr__(self, "significant",
                           readonly(np.asarray(self.significant, dtype=bool)))


def line_significance(
    axis: NDArray[np.float64], density: NDArray[np.float64], centres, *, half_width: float,
    n_averages: float = 1.0, floor_half_width: float | None = None, exclude=None,
    exclude_half_width: float | None = None, threshold_db: float = SIGNIFICANCE_DB,
) -> LineSignificance:
    """Band level, local noise floor and SNR of lines (module docstring).

    Parameters
    ----------
    axis : ndarray, shape (n_bins,)
        Uniform bin centres (Hz or orders).
    density : ndarray, shape (n_bins,)
        One-sided density averaged over ``n_averages`` frames, unit^2 per axis unit.
    centres : sequence of float
        Line positions on ``axis``.
    half_width : float
        Half width of each line's band, axis units (>= the window's main lobe half width).
    n_averages : float
        Frames averaged into ``density`` (sets the median → mean factor of the floor).
    floor_half_width : float, optional
        The floor uses bins within this distance of the centre; default 20 band half widths.
    exclude : sequence of float, optional
        Other line positions whose bands are left out of every floor; the lines in
        ``centres`` always are.
    exclude_half_width : float, optional
        Half width of the bins left out around ``centres`` and ``exclude`` (default
        ``half_width``).
    threshold_db : float
        Significance threshold, dB.

    Returns
    -------
    LineSignificance
    """
    a = np.asarray(axis, dtype=np.float64)
    d = np.asarray(density, dtype=np.float64)
    c = np.atleast_1d(np.asarray(centres, dtype=np.float64))
    if a.ndim != 1 or d.shape != a.shape or a.size < 8:
        raise GearwhineInputError("line_significance needs a 1-D axis and density of >= 8 bins")
    hw = float(half_width)
    if not hw > 0:
        raise GearwhineInputError(f"half_width={half_width!r} must be > 0")
    step = float(a[1] - a[0])
    fw = 20.0 * hw if floor_half_width is None else float(floor_half_width)
    ex = np.concatenate([c, np.atleast_1d(np.asarray(
        [] if exclude is None else exclude, dtype=np.float64))])
    ehw = hw if exclude_half_width is None else float(exclude_half_width)
    # bins inside any line's band are not noise
    near_line = np.zeros(a.size, dtype=bool)
    if ex.size:
        k = np.searchsorted(np.sort(ex), a)
        s_ex = np.sort(ex)
        left = np.abs(a - s_ex[np.clip(k - 1, 0, s_ex.size - 1)])
        right = np.abs(a - s_ex[np.clip(k, 0, s_ex.size - 1)])
        near_line = np.minimum(left, right) <= ehw + 0.5 * step
    near_line |= a <= 0.0  # the DC bin is not noise
    wgt = band_weights(a, c - hw, c + hw)
    energy = np.sum(wgt * d[None, :], axis=1) * step
    m2m = median_to_mean(n_averages)
    floor = np.empty(c.size)
    for j, cj in enumerate(c):
        sel = (np.abs(a - cj) <= fw) & ~near_line
        if np.count_nonzero(sel) < 5:
            raise GearwhineInputError(
                f"line at {cj:g}: fewer than 5 bins of floor within ±{fw:g} outside the "
                "line bands; widen the spectrum or the floor window"
            )
        floor[j] = np.median(d[sel]) / m2m
    noise = floor * 2.0 * hw
    with np.errstate(divide="ignore"):
        snr = 10.0 * np.log10(np.maximum(energy - noise, 0.0) / np.maximum(noise, 1e-300))
    return LineSignificance(centre=c, level_rms=np.sqrt(energy), snr_db=snr,
                            significant=snr >= float(threshold_db), floor_density=floor,
                            half_width=hw)


def peaks_in_band(
    axis: NDArray[np.float64], density: NDArray[np.float64], centre: float, half_width: float,
    *, lobe_half_width: float, n_averages: float = 1.0, threshold_db: float = LEAKAGE_DB,
) -> NDArray[np.float64]:
    """Positions of other lines inside the band ``centre ± half_width`` (module docstring).

    Parameters
    ----------
    axis, density : ndarray, shape (n_bins,)
    centre, half_width : float
        The band, axis units.
    lobe_half_width : float
        Main-lobe half width of the window, axis units (peaks closer to the centre are the
        line itself).
    n_averages : float
        Frames averaged into ``density``.
    threshold_db : float

    Returns
    -------
    ndarray
        Axis positions of the neighbouring peaks inside the band (empty when none).
    """
    a = np.asarray(axis, dtype=np.float64)
    d = np.asarray(density, dtype=np.float64)
    inb = np.flatnonzero(np.abs(a - centre) <= half_width)
    if inb.size < 3 or a.size < 8:
        return np.zeros(0)
    floor = np.median(d) / median_to_mean(n_averages)
    top = d[inb].max()
    k = inb[(inb > 0) & (inb < a.size - 1)]
    is_peak = (d[k] > d[k - 1]) & (d[k] >= d[k + 1])
    far = np.abs(a[k] - centre) > lobe_half_width
    strong = (d[k] > floor * 10 ** (threshold_db / 10)) & (d[k] >= 0.01 * top)
    return a[k[is_peak & far & strong]]


def averaged_spectrum(
    x: NDArray[np.float64], sample_rate_hz: float, *, freq_resolution_hz: float,
    max_freq_hz: float | None = None, window: str = "hann", overlap: float = 0.5,
    scaling: str = "rms", rpm: NDArray[np.float64] | float | None = None,
) -> Spectrum:
    """Welch-averaged spectrum of a record (module docstring).

    Parameters
    ----------
    x : ndarray, shape (n_samples,)
    sample_rate_hz : float
    freq_resolution_hz : float
        Bin spacing; frames of ``round(fs / freq_resolution_hz)`` samples (the spacing is then
        ``fs / n``, reported in the result).
    max_freq_hz : float, optional
        Upper end (default Nyquist).
    window : str
    overlap : float
        Frame overlap in [0, 1).
    scaling : {"rms", "peak", "power", "psd"}
    rpm : float or ndarray (n_samples,), optional
        Reference speed (constant or sampled like ``x``): gives the order axis.

    Returns
    -------
    Spectrum

    Examples
    --------
    >>> import numpy as np
    >>> fs = 10_240.0; t = np.arange(int(10 * fs)) / fs
    >>> s = averaged_spectrum(3.0 * np.sin(2 * np.pi * 500 * t), fs, freq_resolution_hz=5.0)
    >>> round(float(s.amplitude[100]), 4)                   # 3 / sqrt(2) at 500 Hz
    2.1213
    """
    x = check_signal(x)
    fs = check_rate(sample_rate_hz)
    check_choice("scaling", scaling, SCALINGS)
    df = float(freq_resolution_hz)
    if not (np.isfinite(df) and df > 0):
        raise GearwhineInputError(f"freq_resolution_hz={freq_resolution_hz!r} must be > 0")
    n = int(round(fs / df))
    if n < 16:
        raise GearwhineInputError(f"freq_resolution_hz={df:g} is too coarse for fs={fs:g} Hz")
    if n > x.size:
        raise GearwhineInputError(
            f"freq_resolution_hz={df:g} needs frames of {n / fs:g} s; the record is "
            f"{x.size / fs:g} s")
    if not 0 <= overlap < 1:
        raise GearwhineInputError(f"overlap={overlap!r} must be in [0, 1)")
    if max_freq_hz is not None and not (np.isfinite(max_freq_hz) and max_freq_hz > df):
        # a negative or zero top frequency used to give an empty (or one-bin) result
        raise GearwhineInputError(f"max_freq_hz={max_freq_hz!r} must be above the frequency "
                                  f"resolution ({df:g} Hz)")
    hop = max(1, int(round(n * (1 - overlap))))
    w = window_array(window, n)
    psd, starts = frame_spectra(x, n, hop, w, fs)
    dens = psd.mean(axis=0)
    freqs = np.arange(dens.size) * (fs / n)
    if max_freq_hz is not None:
        keep = freqs <= float(max_freq_hz) * (1 + 1e-12)
        freqs, dens = freqs[keep], dens[keep]
    r_mean, r_std = float("nan"), 0.0
    if rpm is not None:
        r = np.asarray(rpm, dtype=np.float64)
        if r.ndim == 0:
            r = np.full(x.size, float(r))
        if r.shape != x.shape or not np.all(np.isfinite(r)) or np.any(r <= 0):
            raise GearwhineInputError("rpm must be > 0 and a constant or sampled like x")
        r_mean, r_std = float(r.mean()), float(r.std())
    amp = scale_density(dens, w, fs, scaling)
    return Spectrum(freq_hz=freqs, amplitude=amp, density=dens, freq_resolution_hz=fs / n,
                    n_averages=int(starts.size), scaling=scaling, window=window,
                    enbw=enbw_bins(w), rpm=r_mean, rpm_std=r_std)
