"""The per-run analysis: a run-up recording (or a simulation's line spectra) through the
correlate tools, and the comparison of two analyses. No plotting, no file formats: the same
code runs in a ``gearwhine campaign analyse`` worker process and in ``gearwhine demo``.

Composition only: the numerics are the other :mod:`gearwhine.correlate` modules' (tacho -> rpm,
rpm-frequency waterfalls, order cuts, order maps and planetary sideband families, the common
grid and the scores). This module decides *what* an analysis holds and records it with its axes:

analyse_lines      a simulated channel given as line spectra -> :class:`ChannelAnalysis`
analyse_run        one recording (measured, or a simulation's continuous recording) ->
                   :class:`RunAnalysis` (rpm trace, per accelerometer: waterfall, order cuts of
                   the mesh harmonics, noise floor, sideband families, envelope)
compare_channels   a simulated and a measured :class:`ChannelAnalysis` -> :class:`ChannelComparison`
                   (both put on one rpm x frequency grid, every score table)
scores_long_table  all score tables of several comparisons as one long table (``scores.csv``)
pair_channels      each measured channel with its simulated counterpart (name, else angle)
minmax_envelope    decimated min/max envelope of a signal (what a timeline draws)
time_at_rpm        first time a run-up reaches given speeds

Simulation and measurement are analysed with the *same* options, so a difference in the
scores is a difference in the signals, not in the processing.
:mod:`gearwhine.review.comparison` re-exports everything here (it used to live there).
"""

from __future__ import annotations

import math
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field
from types import MappingProxyType
from typing import TYPE_CHECKING, Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from gearwhine.errors import GearwhineInputError

if TYPE_CHECKING:  # pragma: no cover
    import pandas as pd

    from gearwhine.correlate.cuts import OrderCuts
    from gearwhine.correlate.kinematics import PlanetaryKinematics
    from gearwhine.correlate.scores import CommonGrid, PowerMap, WaterfallSimilarity
    from gearwhine.correlate.sidebands import SidebandFamily
    from gearwhine.correlate.waterfall import Waterfall
    from gearwhine.io.recording import Recording

__all__ = [
    "AnalysisOptions",
    "ChannelAnalysis",
    "RunAnalysis",
    "ChannelComparison",
    "analyse_run",
    "analyse_lines",
    "spread_lines_to_bins",
    "sweep_rate_at",
    "compare_channels",
    "scores_long_table",
    "ABSOLUTE_LEVEL_COLUMNS",
    "level_reference",
    "score_unit",
    "mesh_order_labels",
    "pair_channels",
    "minmax_envelope",
    "time_at_rpm",
]


def minmax_envelope(
    x: ArrayLike, sample_rate_hz: float, *, n_points: int = 2000
) -> tuple[NDArray[np.float64], NDArray[np.float64], NDArray[np.float64]]:
    """Decimated envelope of a signal: minimum and maximum of consecutive blocks.

    A min/max envelope keeps every peak of the record (unlike decimation after low-pass
    filtering, which would smooth the impacts and resonances a reviewer looks for) at a size a
    viewer draws instantly.

    Parameters
    ----------
    x : array_like, shape (n_samples,)
        The signal.
    sample_rate_hz : float
        Its sample rate, Hz.
    n_points : int
        Number of blocks (at most ``n_samples``); blocks have ``n_samples // n_points`` samples,
        the trailing remainder forms no block of its own but joins the last one.

    Returns
    -------
    t_s : ndarray, shape (n_blocks,)
        Centre time of each block, s from the first sample.
    lower, upper : ndarray, shape (n_blocks,)
        Minimum and maximum of each block, in the signal's unit.
    """
    x = np.asarray(x, dtype=np.float64)
    if x.ndim != 1 or x.size == 0:
        raise GearwhineInputError(f"envelope input must be a non-empty 1-D array, got {x.shape}")
    if not sample_rate_hz > 0:
        raise GearwhineInputError(f"{sample_rate_hz=} must be > 0")
    n_blocks = max(1, min(int(n_points), x.size))
    block = x.size // n_blocks
    edges = np.arange(n_blocks + 1) * block
    edges[-1] = x.size
    lower = np.minimum.reduceat(x, edges[:-1])
    upper = np.maximum.reduceat(x, edges[:-1])
    t_s = 0.5 * (edges[:-1] + edges[1:] - 1) / float(sample_rate_hz)
    return t_s, lower, upper


def time_at_rpm(
    time_s: ArrayLike, rpm: ArrayLike, rpm_values: ArrayLike
) -> NDArray[np.float64]:
    """First time at which a run-up (or run-down) reaches given speeds.

    Parameters
    ----------
    time_s : array_like, shape (n,)
        Times of the rpm trace, s, increasing.
    rpm : array_like, shape (n,)
        The rpm trace. A run-up is read through its running maximum, a run-down (last value
        below the first) through its running minimum, so speed jitter cannot move the cursor
        back in time.
    rpm_values : array_like, shape (m,)
        Speeds to locate, rpm.

    Returns
    -------
    ndarray, shape (m,)
        Time of each speed, s; NaN for speeds the run never reaches.
    """
    t = np.asarray(time_s, dtype=np.float64)
    r = np.asarray(rpm, dtype=np.float64)
    q = np.asarray(rpm_values, dtype=np.float64)
    if t.shape != r.shape or t.ndim != 1 or t.size < 2:
        raise GearwhineInputError(f"time_s {t.shape} and rpm {r.shape} must be equal 1-D (n>=2)")
    down = r[-1] < r[0]
    # a run-down is a run-up of -rpm: the first index where the running extreme reaches q
    env = -np.minimum.accumulate(r) if down else np.maximum.accumulate(r)
    q_ = -q if down else q
    idx = np.searchsorted(env, q_, side="left")
    out = np.full(q.shape, np.nan)
    ok = (idx > 0) & (idx < env.size)
    i1 = idx[ok]
    i0 = i1 - 1
    span = env[i1] - env[i0]
    frac = (q_[ok] - env[i0]) / np.where(span > 0, span, 1.0)
    out[ok] = t[i0] + frac * (t[i1] - t[i0])
    out[(idx == 0) & (q_ == env[0])] = t[0]
    return out


def _ro(a: Any) -> NDArray[np.float64]:
    arr = np.array(a, dtype=np.float64, copy=True)
    arr.flags.writeable = False
    return arr


@dataclass(frozen=True, slots=True, kw_only=True)
class AnalysisOptions:
    """How a run is analysed (the same for simulation and measurement).

    Parameters
    ----------
    harmonics : tuple of int
        Mesh harmonics whose order cuts are taken (orders ``h * Zr * Zs / (Zs + Zr)`` of the
        sun, e.g. 21.6, 43.2 ... for the seed set).
    freq_resolution_hz : float
        Waterfall bin spacing, Hz. 12.5 Hz (80 ms frames) keeps the smear of the fourth mesh
        harmonic during a 225 rpm/s ramp (86.4 orders x 18 rpm / 60 = 26 Hz) to two bins.
    max_freq_hz : float
        Top of the waterfall, Hz (10 kHz: the modal basis' default f_max).
    rpm_step : float
        Waterfall rows averaged in power into rpm cells of this width.
    sideband_harmonics : tuple of int
        Mesh harmonics whose sideband families (carrier orders ``h Zr + m``) are cut.
    n_sidebands : int
        Largest offset ``|m|``, carrier orders.
    carrier_order_resolution : float
        Order resolution of the carrier-order map the families are cut from; the Hann main
        lobe (4 bins = 0.5 carrier order at 0.125) fits between neighbouring lines.
    cut_bandwidth_hz : float, optional
        Full bandwidth of the order cuts, Hz, the same for simulation and measurement
        (``None``: four waterfall bins, the Hann main lobe: 50 Hz at 12.5 Hz).
    envelope_points : int
        Blocks of the min/max envelopes.
    rpm_trace_points : int
        Samples of the rpm trace kept for the timeline.
    """

    harmonics: tuple[int, ...] = (1, 2, 3, 4)
    freq_resolution_hz: float = 12.5
    max_freq_hz: float = 10_000.0
    rpm_step: float = 25.0
    sideband_harmonics: tuple[int, ...] = (1, 2)
    n_sidebands: int = 6
    carrier_order_resolution: float = 0.125
    cut_bandwidth_hz: float | None = None
    envelope_points: int = 2000
    rpm_trace_points: int = 4000

    def __post_init__(self) -> None:
        if not self.harmonics or any(int(h) < 1 for h in self.harmonics):
            raise GearwhineInputError(f"harmonics={self.harmonics!r} must be integers >= 1")
        for name in ("freq_resolution_hz", "max_freq_hz", "rpm_step", "carrier_order_resolution"):
            v = float(getattr(self, name))
            if not (math.isfinite(v) and v > 0):
                raise GearwhineInputError(f"{name}={v!r} must be finite and > 0")
        if int(self.n_sidebands) < 0:
            raise GearwhineInputError(f"n_sidebands={self.n_sidebands!r} must be >= 0")
        if self.cut_bandwidth_hz is not None and not float(self.cut_bandwidth_hz) > 0:
            raise GearwhineInputError(f"cut_bandwidth_hz={self.cut_bandwidth_hz!r} must be > 0")

    @property
    def cut_band_hz(self) -> float:
        """The order-cut bandwidth in use, Hz."""
        return float(self.cut_bandwidth_hz or 4.0 * self.freq_resolution_hz)


@dataclass(frozen=True, slots=True, kw_only=True)
class ChannelAnalysis:
    """One accelerometer channel of a run, analysed.

    Parameters
    ----------
    name, unit : str
        Channel name and unit.
    angle_deg : float, optional
        Sensor angle on the housing, deg.
    waterfall : Waterfall
        rpm-frequency map (rows per ``rpm_step`` cell), rms.
    cuts : OrderCuts
        Order cuts of the mesh harmonics (sun orders), rms.
    floor : OrderCuts
        The noise floor each cut would read (:func:`gearwhine.correlate.scores.noise_floor_cuts`).
    sidebands : tuple of SidebandFamily
        One family per ``AnalysisOptions.sideband_harmonics`` (empty when the run is too short
        for the carrier-order resolution).
    envelope : (t_s, lower, upper)
        Min/max envelope, s and ``unit``.
    """

    name: str
    unit: str
    angle_deg: float | None
    waterfall: Waterfall
    cuts: OrderCuts
    floor: OrderCuts
    sidebands: tuple[SidebandFamily, ...]
    envelope: tuple[NDArray[np.float64], NDArray[np.float64], NDArray[np.float64]]
    notes: tuple[str, ...] = ()


@dataclass(frozen=True, slots=True, kw_only=True)
class RunAnalysis:
    """A run analysed: the rpm trace and every accelerometer channel.

    Parameters
    ----------
    source : str
        Where the recording came from.
    time_s, rpm : ndarray, shape (n,)
        The reference-shaft (sun) rpm trace, decimated for the timeline.
    kinematics : PlanetaryKinematics
    channels : tuple of ChannelAnalysis
    metadata : mapping
        The recording's metadata.
    rpm_confidence : ndarray, shape (n,), optional
        Confidence 0..1 of a tacho-less speed at the trace points
        (:func:`gearwhine.correlate.tacho.rpm_from_order`); None for a measured speed.
    """

    source: str
    time_s: NDArray[np.float64]
    rpm: NDArray[np.float64]
    kinematics: PlanetaryKinematics
    channels: tuple[ChannelAnalysis, ...]
    metadata: Mapping[str, Any] = field(default_factory=dict)
    rpm_confidence: NDArray[np.float64] | None = None

    def __post_init__(self) -> None:
        object.__setattr__(self, "time_s", _ro(self.time_s))
        object.__setattr__(self, "rpm", _ro(self.rpm))
        if self.rpm_confidence is not None:
            conf = _ro(self.rpm_confidence)
            if conf.shape != self.time_s.shape:
                raise GearwhineInputError(
                    f"{self.source}: rpm_confidence has shape {conf.shape}, the trace "
                    f"{self.time_s.shape}")
            object.__setattr__(self, "rpm_confidence", conf)
        object.__setattr__(self, "metadata", MappingProxyType(dict(self.metadata)))

    def channel(self, name: str) -> ChannelAnalysis:
        """The analysed channel called ``name``."""
        for c in self.channels:
            if c.name == name:
                return c
        raise GearwhineInputError(
            f"{self.source}: no analysed channel {name!r}; channels are "
            f"{[c.name for c in self.channels]}"
        )


def mesh_order_labels(kinematics: PlanetaryKinematics, harmonics: Sequence[int]
                      ) -> tuple[NDArray[np.float64], tuple[str, ...]]:
    """Sun orders of the mesh harmonics and their labels (``"H1 (21.6)"``)."""
    orders = np.array([kinematics.mesh_order("sun", int(h)) for h in harmonics])
    labels = tuple(f"H{int(h)} ({o:g})" for h, o in zip(harmonics, orders, strict=True))
    return orders, labels


def _tacho_channel(recording: Recording, tacho: str | None):
    if tacho is not None:
        ch = recording.channel(tacho)
        if ch.quantity not in ("tacho", "voltage", "other"):
            raise GearwhineInputError(
                f"{recording.source or 'recording'}: channel {tacho!r} is {ch.quantity}, not a "
                "tacho (quantity 'tacho', 'voltage' or 'other')"
            )
        return ch
    found = recording.channels_of("tacho")
    if not found:
        raise GearwhineInputError(
            f"{recording.source or 'recording'}: no tacho channel (quantity 'tacho'); "
            f"channels are {list(recording.channel_names)}; name one with --tacho"
        )
    return found[0]


def analyse_run(
    recording: Recording,
    kinematics: PlanetaryKinematics,
    *,
    channels: Sequence[str] | None = None,
    tacho: str | None = None,
    pulses_per_rev: int | None = None,
    options: AnalysisOptions | None = None,
    progress: Callable[[int, int], None] | None = None,
    rpm: ArrayLike | None = None,
    rpm_confidence: ArrayLike | None = None,
    min_confidence: float = 0.5,
) -> RunAnalysis:
    """Analyse a run-up recording: rpm from the tacho (or given), then each accelerometer.

    Parameters
    ----------
    recording : Recording
        With a tacho channel on the input (sun) shaft and acceleration channels.
    kinematics : PlanetaryKinematics
        Tooth counts and planet layout (``kinematics_from_gearset``).
    channels : sequence of str, optional
        Channels to analyse (acceleration, or a signal of quantity ``"other"``/``"voltage"``
        named on purpose); default every channel of quantity ``"acceleration"``.
    tacho : str, optional
        Tacho channel; default the first of quantity ``"tacho"``.
    pulses_per_rev : int, optional
        Default the tacho channel's ``pulses_per_rev`` (else 1).
    options : AnalysisOptions, optional
    progress : callable (done, total), optional
    rpm : array_like, shape (n_samples,), optional
        The sun speed sampled like the recording, rpm, instead of the tacho (e.g. a tacho-less
        speed, :func:`gearwhine.correlate.tacho.rpm_from_order`, or a constant).
    rpm_confidence : array_like, shape (n_samples,), optional
        Per-sample confidence 0..1 of ``rpm``: waterfall and order-map frames below
        ``min_confidence`` are dropped (their ``n_dropped``), and the trace keeps it.
    min_confidence : float
        Threshold for ``rpm_confidence`` (default 0.5).

    Returns
    -------
    RunAnalysis
    """
    import warnings

    from gearwhine.correlate.cuts import order_cuts
    from gearwhine.correlate.orders import order_map
    from gearwhine.correlate.scores import noise_floor_cuts
    from gearwhine.correlate.sidebands import sideband_family
    from gearwhine.correlate.tacho import rpm_from_tacho
    from gearwhine.correlate.waterfall import rpm_frequency_map

    opt = options or AnalysisOptions()
    src = recording.source or "recording"
    fs = recording.sample_rate_hz
    conf = None
    if rpm is None:
        if rpm_confidence is not None:
            raise GearwhineInputError(f"{src}: rpm_confidence needs the rpm it belongs to")
        tch = _tacho_channel(recording, tacho)
        ppr = int(pulses_per_rev or tch.pulses_per_rev or 1)
        rpm = np.asarray(rpm_from_tacho(tch.data, fs, pulses_per_rev=ppr).rpm)
    else:
        rpm = np.asarray(rpm, dtype=np.float64)
        if rpm.shape != (recording.n_samples,):
            raise GearwhineInputError(f"{src}: rpm has shape {rpm.shape}; the recording has "
                                      f"{recording.n_samples} samples")
        if rpm_confidence is not None:
            conf = np.asarray(rpm_confidence, dtype=np.float64)
            if conf.shape != rpm.shape:
                raise GearwhineInputError(f"{src}: rpm_confidence has shape {conf.shape}, "
                                          f"rpm {rpm.shape}")
    trust = {} if conf is None else {"confidence": conf, "min_confidence": min_confidence}
    names = list(channels) if channels else [c.name for c in recording.channels_of("acceleration")]
    if not names:
        raise GearwhineInputError(
            f"{src}: no acceleration channel; channels are {list(recording.channel_names)} "
            "(name the signal to analyse, e.g. --channel NAME)"
        )
    orders, labels = mesh_order_labels(kinematics, opt.harmonics)
    rpm_c = np.asarray(kinematics.convert_rpm(rpm, "sun", "carrier"))
    top_family = max(opt.sideband_harmonics, default=0) * kinematics.z_ring + opt.n_sidebands
    out = []
    for i, name in enumerate(names):
        ch = recording.channel(name)
        # a channel named explicitly may be of unknown quantity (a MAT file's "other", a raw
        # voltage); never a speed channel
        if ch.quantity not in ("acceleration", "other", "voltage") or (
                ch.quantity != "acceleration" and not channels):
            raise GearwhineInputError(f"{src}: channel {name!r} is {ch.quantity}, not "
                                      "acceleration")
        x = ch.data
        wf = rpm_frequency_map(x, fs, rpm, freq_resolution_hz=opt.freq_resolution_hz,
                               max_freq_hz=opt.max_freq_hz, rpm_step=opt.rpm_step, **trust)
        cuts = order_cuts(wf, orders, labels=labels, bandwidth=opt.cut_band_hz,
                          bandwidth_unit="hz")
        floor = noise_floor_cuts(wf, cuts)
        fams = []
        notes = []
        if opt.sideband_harmonics:
            try:
                with warnings.catch_warnings():
                    warnings.simplefilter("ignore")
                    om = order_map(x, fs, rpm_c, order_resolution=opt.carrier_order_resolution,
                                   max_order=top_family + 2.0, **trust)
                fams = [sideband_family(om, kinematics, reference="carrier", harmonic=h,
                                        n_max=opt.n_sidebands)
                        for h in opt.sideband_harmonics]
            except GearwhineInputError as exc:  # too short a run for the order resolution
                notes.append(f"sidebands not cut: {exc}")
        env = minmax_envelope(x, fs, n_points=opt.envelope_points)
        out.append(ChannelAnalysis(name=name, unit=ch.unit, angle_deg=ch.sensor.angle_deg,
                                   waterfall=wf, cuts=cuts, floor=floor, sidebands=tuple(fams),
                                   envelope=env, notes=tuple(notes)))
        if progress is not None:
            progress(i + 1, len(names))
    step = max(1, rpm.size // opt.rpm_trace_points)
    t = np.arange(rpm.size) / fs
    return RunAnalysis(source=src, time_s=t[::step], rpm=rpm[::step], kinematics=kinematics,
                       channels=tuple(out), metadata=dict(recording.metadata),
                       rpm_confidence=None if conf is None else conf[::step])


def spread_lines_to_bins(
    freq_hz: NDArray[np.float64], power: NDArray[np.float64], width_hz: NDArray[np.float64],
    bin_hz: float, n_bins: int,
) -> NDArray[np.float64]:
    """Mean-square power of lines spread uniformly over bands, summed into bins.

    Line ``i`` of row ``s`` puts ``power[s, i]`` uniformly over
    ``[f - w/2, f + w/2]`` (``w = width_hz[s, i]``); bin ``k`` covers
    ``[(k - 1/2) bin_hz, (k + 1/2) bin_hz]`` and receives the overlapping fraction (exact,
    difference arrays on the bin edges); a line narrower than a bin falls whole into the bin
    holding its frequency. Power outside ``[-bin/2, (n_bins - 1/2) bin]`` is dropped.

    Parameters
    ----------
    freq_hz, power, width_hz : ndarray, shape (n_rows, n_lines)
        Line frequencies (Hz), mean squares (unit^2) and spread widths (Hz, >= 0).
    bin_hz : float
        Bin width (Hz).
    n_bins : int

    Returns
    -------
    ndarray, shape (n_rows, n_bins)
        Power per bin; each row's total equals the power of its lines inside the axis.
    """
    f = np.asarray(freq_hz, dtype=np.float64)
    p = np.asarray(power, dtype=np.float64)
    w = np.maximum(np.asarray(width_hz, dtype=np.float64), 0.0)
    n_rows = f.shape[0]
    out = np.zeros((n_rows, n_bins))
    narrow = w < bin_hz
    # narrow lines: whole into the bin that holds the frequency
    k = np.rint(f / bin_hz).astype(np.int64)
    ok = narrow & (k >= 0) & (k < n_bins) & (p > 0)
    rows = np.broadcast_to(np.arange(n_rows)[:, None], f.shape)
    np.add.at(out, (rows[ok], k[ok]), p[ok])
    # wide lines: a uniform density p / w between lo and hi, in bin-edge coordinates u
    wide = ~narrow & (p > 0)
    if wide.any():
        lo = (f[wide] - w[wide] / 2) / bin_hz + 0.5
        hi = (f[wide] + w[wide] / 2) / bin_hz + 0.5
        dens = p[wide] / (hi - lo)                  # power per bin-width
        lo = np.clip(lo, 0.0, n_bins)
        hi = np.clip(hi, 0.0, n_bins)
        r = rows[wide]
        # bin k (u in [k, k + 1]) gets dens * (g_lo(k) - g_hi(k)) with g_a(k) the length of
        # [k, k + 1] above a: 0 below floor(a), 1 - frac(a) at floor(a), 1 above; g_a is the
        # running sum of (1 - frac) at floor(a) and frac at floor(a) + 1
        diff = np.zeros((n_rows, n_bins + 2))
        for edge, sign in ((lo, 1.0), (hi, -1.0)):
            i = np.floor(edge).astype(np.int64)
            frac = edge - i
            np.add.at(diff, (r, i), sign * dens * (1.0 - frac))
            np.add.at(diff, (r, np.minimum(i + 1, n_bins + 1)), sign * dens * frac)
        # the running sum leaves round-off (~1e-16 of a line's power) where it should be 0
        out += np.maximum(np.cumsum(diff, axis=1)[:, :n_bins], 0.0)
    return out


def analyse_lines(
    speed_rpm: NDArray[np.float64],
    freq_hz: NDArray[np.float64],
    amplitude: NDArray[np.float64],
    kinematics: PlanetaryKinematics,
    *,
    name: str,
    unit: str = "m/s^2",
    angle_deg: float | None = None,
    options: AnalysisOptions | None = None,
    sweep_rate_rpm_s: NDArray[np.float64] | None = None,
) -> ChannelAnalysis:
    """Analyse a simulated channel given as line spectra (rms per line, per speed).

    The lines go into the bins of a waterfall at the options' resolution and whole into the
    bins of a carrier-order map (``order_map_from_lines``), then the same order cuts and
    sideband families are taken as from a measurement. A line spectrum has no noise: its floor
    is zero.

    Run-up smear: during one STFT frame of a run-up the speed changes, so a line of order o
    sweeps ``o * (d rpm / dt) * T_frame / 60`` Hz (at 300 rpm and 125 rpm/s the 80th mesh
    harmonic sweeps 290 Hz in an 80 ms frame). With ``sweep_rate_rpm_s`` (the measured run's
    speed rate at each simulated speed) each simulated line's power is spread uniformly over
    the band it would sweep in one frame (:func:`spread_lines_to_bins`), so the simulated
    waterfall is the one the bench's analyser would show for this run-up; without it the lines
    go whole into their bins (``waterfall_from_lines``, a stationary analyser). The order map
    needs no such step (orders do not move with the speed).

    Parameters
    ----------
    speed_rpm : ndarray, shape (n_speeds,)
        Input (sun) speeds, rpm.
    freq_hz : ndarray, shape (n_lines,) or (n_speeds, n_lines)
        Line frequencies, Hz.
    amplitude : ndarray, shape (n_speeds, n_lines)
        rms amplitude of each line, ``unit``.
    kinematics : PlanetaryKinematics
    name, unit, angle_deg
        The simulated sensor.
    options : AnalysisOptions, optional
    sweep_rate_rpm_s : ndarray, shape (n_speeds,), optional
        Speed rate of the run-up being compared at each simulated speed, rpm/s (see above);
        the frame length is ``1 / options.freq_resolution_hz``.

    Returns
    -------
    ChannelAnalysis
        ``envelope`` empty (no time signal).
    """
    from gearwhine.correlate.cuts import OrderCuts, order_cuts
    from gearwhine.correlate.lines import order_map_from_lines, waterfall_from_lines
    from gearwhine.correlate.sidebands import sideband_family

    opt = options or AnalysisOptions()
    r = np.asarray(speed_rpm, dtype=np.float64)
    f = np.asarray(freq_hz, dtype=np.float64)
    a = np.asarray(amplitude, dtype=np.float64)
    if sweep_rate_rpm_s is None:
        wf = waterfall_from_lines(r, f, a, freq_resolution_hz=opt.freq_resolution_hz,
                                  max_freq_hz=opt.max_freq_hz)
    else:
        from gearwhine.correlate.waterfall import Waterfall

        rate = np.abs(np.asarray(sweep_rate_rpm_s, dtype=np.float64))
        if rate.shape != r.shape:
            raise GearwhineInputError(
                f"sweep_rate_rpm_s has shape {rate.shape}; speed_rpm has {r.shape}")
        ff = np.broadcast_to(f, a.shape) if f.ndim == 1 else f
        df = float(opt.freq_resolution_hz)
        n_bins = int(np.floor(opt.max_freq_hz / df)) + 1
        width = ff * (rate / r)[:, None] / df  # Hz swept per frame: f * rate / rpm * T_frame
        power = spread_lines_to_bins(ff, np.nan_to_num(a) ** 2, width, df, n_bins)
        wf = Waterfall(freq_hz=np.arange(n_bins) * df, rpm=r, time_s=np.zeros(r.size),
                       amplitude=np.sqrt(power), density=power / df, freq_resolution_hz=df,
                       scaling="rms", window="rectangular", enbw=1.0)
    orders, labels = mesh_order_labels(kinematics, opt.harmonics)
    cuts = order_cuts(wf, orders, labels=labels, bandwidth=opt.cut_band_hz,
                      bandwidth_unit="hz", warn_narrow=False)
    floor = OrderCuts(orders=cuts.orders, rpm=cuts.rpm, time_s=cuts.time_s,
                      amplitude=np.zeros_like(cuts.amplitude),
                      bandwidth_orders=cuts.bandwidth_orders, method="floor",
                      scaling=cuts.scaling, labels=cuts.labels)
    fams, notes = [], []
    if opt.sideband_harmonics:
        r_c = np.asarray(kinematics.convert_rpm(r, "sun", "carrier"))
        top = max(opt.sideband_harmonics) * kinematics.z_ring + opt.n_sidebands
        om = order_map_from_lines(r_c, f, a, order_resolution=opt.carrier_order_resolution,
                                  max_order=top + 2.0)
        try:
            fams = [sideband_family(om, kinematics, reference="carrier", harmonic=h,
                                    n_max=opt.n_sidebands) for h in opt.sideband_harmonics]
        except GearwhineInputError as exc:
            notes.append(f"sidebands not cut: {exc}")
    empty = np.zeros(0)
    return ChannelAnalysis(name=name, unit=unit, angle_deg=angle_deg, waterfall=wf, cuts=cuts,
                           floor=floor, sidebands=tuple(fams), envelope=(empty, empty, empty),
                           notes=tuple(notes))


def sweep_rate_at(analysis: RunAnalysis, speed_rpm: NDArray[np.float64], *,
                  smoothing_s: float = 1.0) -> NDArray[np.float64]:
    """Speed rate of a run, rpm/s, at given speeds (for :func:`analyse_lines`' smear).

    The rate is the slope of a local quadratic fit of the run's rpm trace over
    ``smoothing_s`` (Savitzky-Golay derivative, so tacho jitter does not count as
    acceleration), read at each speed at the first time the run reaches it; speeds outside
    the run get the rate at its nearest end.
    """
    from scipy.signal import savgol_filter

    t, r = analysis.time_s, analysis.rpm
    if t.size < 5:
        raise GearwhineInputError(f"{analysis.source}: rpm trace too short for a rate")
    dt = float(np.median(np.diff(t)))
    n = max(5, int(round(smoothing_s / dt)) | 1)  # an odd window of >= 5 points
    if n > t.size:
        n = t.size if t.size % 2 else t.size - 1
    rate = savgol_filter(r, n, 2, deriv=1, delta=dt, mode="interp")
    q = np.asarray(speed_rpm, dtype=np.float64)
    lo, hi = float(np.min(r)), float(np.max(r))
    tq = time_at_rpm(t, r, np.clip(q, lo, hi))
    tq = np.where(np.isfinite(tq), tq, np.where(q <= lo, t[0], t[-1]))
    return np.interp(tq, t, rate)


# --------------------------------------------------------------------------------------------
# comparison
# --------------------------------------------------------------------------------------------
@dataclass(frozen=True, slots=True, kw_only=True)
class ChannelComparison:
    """A simulated channel against a measured one, on one grid, with every score.

    Parameters
    ----------
    run : str
        Name of the measured run.
    sensor : str
        Measured channel name.
    simulated_sensor : str
        The simulation's channel compared with it.
    measured, simulated : ChannelAnalysis
    grid : CommonGrid
        The common rpm x frequency grid.
    measured_map, simulated_map : PowerMap
        Both waterfalls on the grid (mean square per cell).
    similarity : WaterfallSimilarity
    scores : mapping of str to DataFrame
        ``"order_cuts"``, ``"resonances"``, ``"waterfall"``, ``"sidebands"`` (per line),
        ``"sideband_summary"`` (per family).
    """

    run: str
    sensor: str
    simulated_sensor: str
    measured: ChannelAnalysis
    simulated: ChannelAnalysis
    grid: CommonGrid
    measured_map: PowerMap
    simulated_map: PowerMap
    similarity: WaterfallSimilarity
    scores: Mapping[str, pd.DataFrame]

    def __post_init__(self) -> None:
        object.__setattr__(self, "scores", MappingProxyType(dict(self.scores)))

    def amplitude_maps(self) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        """(measured, simulated) rms amplitude per grid cell, (n_rpm, n_freq); NaN uncovered."""
        return np.sqrt(self.measured_map.power), np.sqrt(self.simulated_map.power)


def _with_floor(sim: SidebandFamily, meas: SidebandFamily) -> SidebandFamily:
    """The simulated family with the measured family's weakest line added in power.

    The bench's weakest line (rms over the run-up) is its noise floor in the family's band; a
    line the model cancels (exactly, or to -500 dB) is then scored as "at the floor" rather
    than as a -500 dB outlier that decides the family's shape correlation alone.
    """
    import dataclasses

    floor2 = float(np.min(np.mean(np.asarray(meas.amplitude) ** 2, axis=0)))
    a = np.sqrt(np.asarray(sim.amplitude) ** 2 + floor2)
    m = sim.theory.offsets
    a2 = a**2
    centre = a2[:, m == 0][:, 0]
    up, lo = a2[:, m > 0].sum(axis=1), a2[:, m < 0].sum(axis=1)
    return dataclasses.replace(sim, amplitude=a, energy_ratio=(up + lo) / centre,
                               asymmetry=(up - lo) / (up + lo))


def compare_channels(
    measured: ChannelAnalysis,
    simulated: ChannelAnalysis,
    *,
    run: str = "",
    rpm_step: float | None = None,
    axis_step: float | None = None,
    max_freq_hz: float | None = None,
    resonance_max_rpm_error: float = 200.0,
) -> ChannelComparison:
    """Score a simulated channel against a measured one (H5's common grid and scores).

    Parameters
    ----------
    measured, simulated : ChannelAnalysis
        Analysed with the same :class:`AnalysisOptions`.
    run : str
        Run name for the tables.
    rpm_step, axis_step, max_freq_hz : float, optional
        The common grid: default rpm step the coarser of the two maps, axis step four bins of
        the coarser waterfall (a Hann main lobe), up to the smaller top.

    resonance_max_rpm_error : float
        A measured order-cut peak is matched to a simulated one only within this many rpm
        (200 rpm: a 7 % frequency error at 3000 rpm); farther peaks are reported unmatched.

    Notes
    -----
    ``measured_map`` / ``simulated_map`` are the two waterfalls on the grid as they are; the
    2-D similarity scores the simulated map *plus the measured noise floor* (median cell power
    of each measured rpm row) against the measured one, the usual way to compare a noiseless
    model with a noisy measurement.

    Returns
    -------
    ChannelComparison
    """
    import pandas as pd

    from gearwhine.correlate.scores import (
        PowerMap,
        common_grid,
        order_cut_scores,
        resonance_scores,
        sideband_scores,
        sideband_summary,
        to_common_grid,
        waterfall_similarity,
    )

    mu, su = str(measured.unit or ""), str(simulated.unit or "")
    if mu and su and mu != su:
        # the same numbers in g and m/s^2 would be scored as equal (19.8 dB off)
        raise GearwhineInputError(
            f"measured {measured.name!r} is in {mu}, simulated {simulated.name!r} in {su}: "
            "the levels cannot be compared (record or convert both in the same unit)")
    if axis_step is None:
        # a cell holds the measured window's main lobe (Hann: 4 bins), so a line has the same
        # level on both sides (H5's common-grid condition) instead of leaking into neighbours
        axis_step = 4.0 * max(measured.waterfall.freq_resolution_hz,
                              simulated.waterfall.freq_resolution_hz)
    grid = common_grid(simulated.waterfall, measured.waterfall, rpm_step=rpm_step,
                       axis_step=axis_step, axis_max=max_freq_hz)
    mm = to_common_grid(measured.waterfall, grid, label="measured")
    sm = to_common_grid(simulated.waterfall, grid, label="simulated")
    # the model predicts the signal, the bench records signal + noise: the simulated map is
    # scored with the measured noise floor (median cell of each measured row) added, so cells
    # where the model has no line compare as "noise" rather than as -inf dB
    with np.errstate(all="ignore"):
        floor = np.nanmedian(mm.power, axis=1)
    scored = PowerMap(rpm=sm.rpm, axis=sm.axis, axis_kind=sm.axis_kind,
                      power=sm.power + np.nan_to_num(floor)[:, None], resolution=sm.resolution,
                      label="simulated + measured floor")
    sim_wf = waterfall_similarity(scored, mm)
    ref, _ = level_reference(measured.unit)
    tables: dict[str, pd.DataFrame] = {
        "order_cuts": order_cut_scores(simulated.cuts, measured.cuts, noise_floor=measured.floor),
        "resonances": resonance_scores(simulated.cuts, measured.cuts,
                                       max_rpm_error=resonance_max_rpm_error, reference=ref),
        "waterfall": sim_wf.to_frame(),
    }
    per_line, summary = [], []
    by_h = {f.theory.harmonic: f for f in simulated.sidebands}
    for fam in measured.sidebands:
        other = by_h.get(fam.theory.harmonic)
        if other is None:
            continue
        # a line the simulation cancels exactly (perfect, equally spaced planets) is read at
        # the measured floor under the family (the weakest measured line at each speed) and
        # flagged sim_present=False by the score (H5's sideband_scores), never -6000 dB
        per_line.append(sideband_scores(other, fam, reference=ref))
        with np.errstate(divide="ignore"):
            summary.append(sideband_summary(_with_floor(other, fam), fam))
    if per_line:
        tables["sidebands"] = pd.concat(per_line, ignore_index=True)
        tables["sideband_summary"] = pd.concat(summary, ignore_index=True)
    return ChannelComparison(run=run, sensor=measured.name, simulated_sensor=simulated.name,
                             measured=measured, simulated=simulated, grid=grid,
                             measured_map=mm, simulated_map=sm, similarity=sim_wf,
                             scores=tables)


#: Absolute-level score columns (dB re :func:`level_reference`); every other dB column is a
#: level difference or ratio (plain dB).
ABSOLUTE_LEVEL_COLUMNS = ("meas_level_db", "sim_level_db", "meas_mean_db", "sim_mean_db")


def level_reference(unit: str) -> tuple[float, str]:
    """dB reference of levels in ``unit``: (value in that unit, label).

    Acceleration in m/s^2 is referred to 1e-6 m/s^2 (ISO 1683's reference for acceleration
    levels), every other unit to 1 of itself.
    """
    u = str(unit).strip().replace("²", "^2").replace(" ", "")
    if u in ("m/s^2", "m/s2", "m*s^-2", "ms^-2"):
        return 1e-6, "dB re 1e-6 m/s^2"
    return 1.0, f"dB re 1 {unit}" if unit else "dB re 1"


def score_unit(metric: str, level_label: str = "dB re 1e-6 m/s^2") -> str:
    """Unit of a score column (``scores.csv``'s ``unit``, the report's column headers).

    Parameters
    ----------
    metric : str
        Column name of a score table (:mod:`gearwhine.correlate.scores`).
    level_label : str
        Unit of the absolute levels (:func:`level_reference`).
    """
    m = str(metric)
    if m in ABSOLUTE_LEVEL_COLUMNS:
        return level_label
    if m.endswith(("_db", "_db_error")) or "db_error" in m:
        return "dB"
    if "correlation" in m or m in ("theory_factor", "sim_present", "top_overlap") or \
            "asymmetry" in m or "top_survive" in m:
        return "1"
    if m.endswith("_pct"):
        return "%"
    if m.endswith("_hz"):
        return "Hz"
    if "rpm" in m:
        return "rpm"
    if m.startswith("n_"):
        return "count"
    if m in ("order", "carrier_order", "offset", "shift_order"):
        return "order"
    return ""


def scores_long_table(comparisons: Sequence[ChannelComparison]) -> pd.DataFrame:
    """Every score of every comparison, one row per value (for ``scores.csv``).

    Columns: ``run``, ``sensor``, ``table``, ``item`` (the order label, carrier order or
    harmonic the row is about; empty for one-row tables), ``metric``, ``value`` (float;
    flags as 1.0 / 0.0; text columns such as the theory label are left out), ``unit``
    (:func:`score_unit`: absolute levels in dB re 1e-6 m/s^2 for acceleration, differences
    in dB, ``1`` for correlations and ratios).
    """
    import pandas as pd

    key_cols = {"order_cuts": "label", "resonances": "label", "sidebands": "carrier_order",
                "sideband_summary": "harmonic", "waterfall": None}
    rows = []
    for c in comparisons:
        label = level_reference(c.measured.unit)[1]
        for table, df in c.scores.items():
            key = key_cols.get(table)
            for i, rec in enumerate(df.to_dict("records")):
                item = str(rec.get(key, "")) if key else ""
                if table == "resonances":
                    item = f"{item} #{i}"
                for metric, value in rec.items():
                    if metric == key or isinstance(value, str):
                        continue
                    rows.append({"run": c.run, "sensor": c.sensor, "table": table,
                                 "item": item, "metric": metric, "value": float(value),
                                 "unit": score_unit(metric, label)})
    return pd.DataFrame(rows, columns=["run", "sensor", "table", "item", "metric", "value",
                                       "unit"])


# --------------------------------------------------------------------------------------------
# pairing and export
# --------------------------------------------------------------------------------------------
def pair_channels(
    measured: RunAnalysis, simulated: RunAnalysis
) -> list[tuple[ChannelAnalysis, ChannelAnalysis]]:
    """Pair each measured channel with a simulated one: same name, else nearest sensor angle.

    Raises when no pairing is possible (the message lists both sides' channels).
    """
    by_name = {c.name: c for c in simulated.channels}
    pairs = []
    for m in measured.channels:
        s = by_name.get(m.name)
        if s is None and m.angle_deg is not None:
            cands = [c for c in simulated.channels if c.angle_deg is not None]
            if cands:
                s = min(cands, key=lambda c: abs(((c.angle_deg - m.angle_deg) + 180) % 360 - 180))
        if s is None and len(simulated.channels) == 1:
            s = simulated.channels[0]
        if s is not None:
            pairs.append((m, s))
    if not pairs:
        raise GearwhineInputError(
            f"cannot pair channels: measured {[c.name for c in measured.channels]}, "
            f"simulated {[c.name for c in simulated.channels]} (no common name or angle)"
        )
    return pairs
