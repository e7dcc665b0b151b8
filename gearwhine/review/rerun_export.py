"""The review timeline: a Rerun (.rrd) recording of a measured run-up beside its simulation.

Two timelines index everything that varies along the run: ``time`` (a duration, seconds from the
first sample of the measured recording) and ``rpm`` (a sequence, the reference-shaft speed
rounded to 1 rpm). Scrubbing either one moves the cursor through the run-up; the spectra, the
cursor on the waterfalls and the order-cut plots follow it.

Entity layout (see ``docs/review.md``)
--------------------------------------
======================================  ==========================================================
``/rpm``                                reference-shaft speed, rpm (Scalars)
``/accel/<channel>/upper``, ``/lower``  decimated min/max envelope of each accelerometer, in its
                                        unit (Scalars)
``/spectrum/measured``                  measured spectrum at the cursor, dB (BarChart over Hz)
``/spectrum/simulated``                 simulated spectrum at the cursor's speed, dB
``/waterfall/<side>``                   waterfall images on one colour scale (``measured``,
                                        ``simulated``) and the ``difference`` map, rpm across,
                                        frequency up; ``/waterfall/<side>/cursor`` marks the
                                        cursor's speed
``/waterfall_db/<side>``                the same maps as float32 tensors (dB), for inspection
``/orders/<label>/measured|simulated``  order cuts, dB (Scalars)
``/series/<name>``                      further speed-indexed curves, e.g. the simulated Lw
``/scores/<table>``                     score tables (Markdown text)
``/info``                               run and gear-set metadata, what is synthetic (Markdown)
======================================  ==========================================================

The default blueprint puts the rpm, envelopes and order cuts on the left, the two spectra and the
three waterfall images on the right, the scores and the metadata in tabs. ``rerun OUT.rrd`` opens
the file with that layout.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from gearwhine.errors import GearwhineInputError
from gearwhine.review.figures import ACCELERATION_DB_REF, shared_db_limits, to_db

if TYPE_CHECKING:  # pragma: no cover
    import pandas as pd

__all__ = [
    "APPLICATION_ID",
    "minmax_envelope",
    "time_at_rpm",
    "dataframe_markdown",
    "review_blueprint",
    "export_review_rrd",
]

#: Application id of every review recording (the viewer groups recordings by it).
APPLICATION_ID = "gearwhine-review"

_MEAS_RGB = (31, 119, 180)
_SIM_RGB = (255, 127, 14)


# --------------------------------------------------------------------------------------------
# helpers on plain arrays
# --------------------------------------------------------------------------------------------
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


def dataframe_markdown(df: pd.DataFrame, *, float_format: str = ".4g") -> str:
    """A pandas DataFrame as a Markdown table (index included), without extra dependencies."""
    cols = [str(df.index.name or "")] + [str(c) for c in df.columns]

    def fmt(v: Any) -> str:
        if isinstance(v, float | np.floating):
            return format(float(v), float_format) if math.isfinite(v) else str(v)
        return str(v).replace("|", "\\|")

    lines = ["| " + " | ".join(cols) + " |", "|" + "---|" * len(cols)]
    for idx, row in zip(df.index, df.itertuples(index=False), strict=True):
        lines.append("| " + " | ".join([fmt(idx)] + [fmt(v) for v in row]) + " |")
    return "\n".join(lines)


def _colour_image(levels_db: NDArray[np.float64], vmin: float, vmax: float, cmap: str):
    """(n_rpm, n_freq) dB -> (n_freq, n_rpm, 3) uint8 RGB, frequency increasing upwards."""
    from matplotlib import colormaps

    lut = (np.asarray(colormaps[cmap](np.linspace(0.0, 1.0, 256)))[:, :3] * 255).astype(np.uint8)
    z = np.clip((levels_db - vmin) / (vmax - vmin), 0.0, 1.0)
    z = np.where(np.isfinite(z), z, 0.0)
    return lut[np.round(z * 255).astype(np.intp)].transpose(1, 0, 2)[::-1].copy()


def _rpm_sequence(rpm: NDArray[np.float64]) -> NDArray[np.int64]:
    return np.round(rpm).astype(np.int64)


# --------------------------------------------------------------------------------------------
# blueprint
# --------------------------------------------------------------------------------------------
def review_blueprint(*, has_simulation: bool = True, has_series: bool = False,
                     timeline: str = "time"):
    """The default layout of a review recording (a ``rerun.blueprint.Blueprint``).

    Left column: rpm, accelerometer envelopes, order cuts (time-series views). Right column:
    measured and simulated spectra at the cursor (bar charts), the waterfall images (measured,
    simulated, difference), and tabs with the scores and the run information.
    """
    import rerun.blueprint as rrb

    spectra = [rrb.BarChartView(origin="/spectrum/measured", name="measured spectrum (dB)")]
    images = [rrb.Spatial2DView(origin="/waterfall/measured", name="measured waterfall")]
    if has_simulation:
        spectra.append(rrb.BarChartView(origin="/spectrum/simulated",
                                        name="simulated spectrum (dB)"))
        images += [rrb.Spatial2DView(origin="/waterfall/simulated", name="simulated waterfall"),
                   rrb.Spatial2DView(origin="/waterfall/difference",
                                     name="simulated - measured (dB)")]
    views = [rrb.TimeSeriesView(origin="/rpm", name="rpm"),
             rrb.TimeSeriesView(origin="/accel", name="accelerometer envelopes"),
             rrb.TimeSeriesView(origin="/orders", name="order cuts (dB)")]
    shares = [1, 1, 2]
    if has_series:
        views.append(rrb.TimeSeriesView(origin="/series", name="simulated curves"))
        shares.append(1)
    left = rrb.Vertical(*views, row_shares=shares)
    right = rrb.Vertical(
        rrb.Horizontal(*spectra),
        rrb.Horizontal(*images),
        rrb.Tabs(rrb.TextDocumentView(origin="/scores", name="scores"),
                 rrb.TextDocumentView(origin="/info", name="run info"),
                 rrb.TensorView(origin="/waterfall_db", name="waterfall tensors")),
        row_shares=[2, 2, 1],
    )
    return rrb.Blueprint(
        rrb.Horizontal(left, right, column_shares=[2, 3]),
        rrb.TimePanel(timeline=timeline, expanded=True),
        collapse_panels=False,
    )


# --------------------------------------------------------------------------------------------
# export
# --------------------------------------------------------------------------------------------
def export_review_rrd(
    path: str | Path,
    *,
    time_s: ArrayLike,
    rpm: ArrayLike,
    envelopes: Mapping[str, tuple[ArrayLike, ArrayLike, ArrayLike]] | None = None,
    speed_rpm: ArrayLike | None = None,
    freq_hz: ArrayLike | None = None,
    measured: ArrayLike | None = None,
    simulated: ArrayLike | None = None,
    cuts_rpm_measured: ArrayLike | None = None,
    cuts_measured: Mapping[str, ArrayLike] | None = None,
    cuts_rpm_simulated: ArrayLike | None = None,
    cuts_simulated: Mapping[str, ArrayLike] | None = None,
    scores: Mapping[str, pd.DataFrame] | None = None,
    info_markdown: str | None = None,
    series: Mapping[str, tuple[ArrayLike, ArrayLike]] | None = None,
    level_db: bool = False,
    db_ref: float = ACCELERATION_DB_REF,
    unit: str = "m/s^2",
    dynamic_range_db: float = 60.0,
    difference_range_db: float = 20.0,
    recording_id: str | None = None,
) -> Path:
    """Write a review recording (.rrd) of a measured run-up and, optionally, its simulation.

    Parameters
    ----------
    path : str or Path
        Output ``.rrd`` file.
    time_s, rpm : array_like, shape (n,)
        The measured rpm trace: times (s from the first sample) and reference-shaft speed (rpm).
        It places every speed-indexed item on the ``time`` timeline as well.
    envelopes : mapping of str to (t_s, lower, upper), optional
        Channel name -> a decimated envelope (see :func:`minmax_envelope`), in ``unit``.
    speed_rpm : array_like, shape (n_rpm,), optional
        Rows of the waterfalls, rpm (the common grid of measurement and simulation).
    freq_hz : array_like, shape (n_freq,), optional
        Columns of the waterfalls, Hz.
    measured, simulated : array_like, shape (n_rpm, n_freq), optional
        rms amplitude waterfalls on that grid (dB if ``level_db``). Each row is also logged as
        the spectrum at that speed (and at the time the run reaches it).
    cuts_rpm_measured, cuts_measured : optional
        Speeds (n_m,) and label -> order cut (n_m,), rms amplitude (dB if ``level_db``).
    cuts_rpm_simulated, cuts_simulated : optional
        The same for the simulation.
    scores : mapping of str to pandas.DataFrame, optional
        Score tables, logged as Markdown under ``/scores/<name>``.
    info_markdown : str, optional
        Run / gear-set metadata and the synthetic-data statement, Markdown.
    series : mapping of str to (speed_rpm, values), optional
        Further speed-indexed curves (e.g. ``"Lw simulated [dB re 1e-12 W]"``), logged as
        Scalars under ``/series/<name>`` on both timelines.
    level_db, db_ref, unit, dynamic_range_db, difference_range_db
        Level conversion and colour scales, as in
        :func:`gearwhine.review.figures.waterfall_comparison_figure` (one scale for both
        waterfalls).
    recording_id : str, optional
        Rerun recording id; default derived from the file name, so re-exports compare equal.

    Returns
    -------
    Path
        ``path``.
    """
    import rerun as rr

    path = Path(path)
    t = np.asarray(time_s, dtype=np.float64)
    r = np.asarray(rpm, dtype=np.float64)
    if t.ndim != 1 or t.shape != r.shape or t.size < 2:
        raise GearwhineInputError(
            f"time_s {t.shape} and rpm {r.shape} must be 1-D arrays of one length >= 2"
        )
    if not (np.isfinite(t).all() and np.isfinite(r).all()):
        raise GearwhineInputError("the rpm trace holds NaN or inf")
    have_wf = measured is not None
    if have_wf and (speed_rpm is None or freq_hz is None):
        raise GearwhineInputError("waterfalls need speed_rpm and freq_hz")
    path.parent.mkdir(parents=True, exist_ok=True)

    rec = rr.RecordingStream(APPLICATION_ID, recording_id=recording_id or f"review-{path.stem}",
                             send_properties=False)
    rec.set_log_time_enabled(False)
    rec.set_log_tick_enabled(False)
    rec.save(path, default_blueprint=review_blueprint(has_simulation=simulated is not None,
                                                      has_series=bool(series)))

    def columns(entity: str, times: NDArray, speeds: NDArray, values: NDArray) -> None:
        ok = np.isfinite(times) & np.isfinite(speeds) & np.isfinite(values)
        if not ok.any():
            return
        rec.send_columns(
            entity,
            indexes=[rr.TimeColumn("time", duration=times[ok]),
                     rr.TimeColumn("rpm", sequence=_rpm_sequence(speeds[ok]))],
            columns=rr.Scalars.columns(scalars=values[ok]),
        )

    # rpm trace
    rec.log("/rpm", rr.SeriesLines(names="rpm", colors=[(0, 0, 0)]), static=True)
    columns("/rpm", t, r, r)

    # accelerometer envelopes, on both timelines (rpm of each block from the trace)
    for name, (te, lo, hi) in (envelopes or {}).items():
        te = np.asarray(te, dtype=np.float64)
        re = np.interp(te, t, r)
        for side, vals in (("upper", hi), ("lower", lo)):
            ent = f"/accel/{name}/{side}"
            rec.log(ent, rr.SeriesLines(names=f"{name} {side} [{unit}]", colors=[_MEAS_RGB]),
                    static=True)
            columns(ent, te, re, np.asarray(vals, dtype=np.float64))

    # waterfalls: images, tensors, spectra at the cursor
    if have_wf:
        rpm_rows = np.asarray(speed_rpm, dtype=np.float64)
        f = np.asarray(freq_hz, dtype=np.float64)
        shape = (rpm_rows.size, f.size)
        sides = {"measured": measured}
        if simulated is not None:
            sides["simulated"] = simulated
        levels = {}
        for side, z in sides.items():
            z = np.asarray(z, dtype=np.float64)
            if z.shape != shape:
                raise GearwhineInputError(
                    f"{side} waterfall has shape {z.shape}; (n_rpm, n_freq) = {shape}"
                )
            levels[side] = to_db(z, db_ref=db_ref, level_db=level_db)
        vmin, vmax = shared_db_limits(*levels.values(), dynamic_range_db=dynamic_range_db)
        for side, lev in levels.items():
            rec.log(f"/waterfall/{side}", rr.Image(_colour_image(lev, vmin, vmax, "viridis")),
                    static=True)
            rec.log(f"/waterfall_db/{side}",
                    rr.Tensor(lev.astype(np.float32), dim_names=["rpm", "frequency"],
                              value_range=(vmin, vmax)), static=True)
        if "simulated" in levels:
            d = levels["simulated"] - levels["measured"]
            d = np.where((levels["simulated"] < vmin) & (levels["measured"] < vmin), 0.0, d)
            rec.log("/waterfall/difference",
                    rr.Image(_colour_image(d, -difference_range_db, difference_range_db,
                                           "RdBu_r")), static=True)
        row_times = time_at_rpm(t, r, rpm_rows)
        n_f = f.size
        colour = {"measured": _MEAS_RGB, "simulated": _SIM_RGB}
        for i, speed in enumerate(rpm_rows):
            rec.reset_time()
            rec.set_time("rpm", sequence=int(round(speed)))
            if np.isfinite(row_times[i]):
                rec.set_time("time", duration=float(row_times[i]))
            for side, lev in levels.items():
                vals = np.clip(lev[i], vmin, None).astype(np.float32)
                rec.log(f"/spectrum/{side}", rr.BarChart(vals, abscissa=f.astype(np.float32),
                                                         color=colour[side]))
            # the cursor: a vertical line at this speed's column (image pixel coordinates)
            for side in (*levels, "difference") if "simulated" in levels else levels:
                rec.log(f"/waterfall/{side}/cursor",
                        rr.LineStrips2D([[(i + 0.5, 0.0), (i + 0.5, float(n_f))]],
                                        colors=[(255, 255, 255)], radii=[0.6]))

    # order cuts
    for side, crpm, cuts, rgb in (("measured", cuts_rpm_measured, cuts_measured, _MEAS_RGB),
                                  ("simulated", cuts_rpm_simulated, cuts_simulated, _SIM_RGB)):
        if not cuts:
            continue
        if crpm is None:
            raise GearwhineInputError(f"order cuts {side}: their rpm axis is missing")
        cr = np.asarray(crpm, dtype=np.float64)
        ct = time_at_rpm(t, r, cr)
        for label, vals in cuts.items():
            v = np.asarray(vals, dtype=np.float64)
            if v.shape != cr.shape:
                raise GearwhineInputError(
                    f"order cut {label!r} ({side}) has shape {v.shape}; its rpm axis {cr.shape}"
                )
            ent = f"/orders/{_entity_name(label)}/{side}"
            rec.log(ent, rr.SeriesLines(names=f"{label} {side}", colors=[rgb],
                                        widths=[1.5 if side == "measured" else 2.5]),
                    static=True)
            db = to_db(v, db_ref=db_ref, level_db=level_db)
            # speeds the measured run never reaches still belong on the rpm timeline
            reach = np.isfinite(ct)
            columns(ent, ct[reach], cr[reach], db[reach])
            if (~reach).any():
                rec.send_columns(ent, indexes=[rr.TimeColumn(
                    "rpm", sequence=_rpm_sequence(cr[~reach]))],
                    columns=rr.Scalars.columns(scalars=db[~reach]))

    # further speed-indexed curves
    for label, (srpm, vals) in (series or {}).items():
        sr = np.asarray(srpm, dtype=np.float64)
        sv = np.asarray(vals, dtype=np.float64)
        if sv.shape != sr.shape:
            raise GearwhineInputError(f"series {label!r} has shape {sv.shape}; its rpm {sr.shape}")
        ent = f"/series/{_entity_name(label)}"
        rec.log(ent, rr.SeriesLines(names=label, colors=[_SIM_RGB]), static=True)
        st = time_at_rpm(t, r, sr)
        reach = np.isfinite(st)
        columns(ent, st[reach], sr[reach], sv[reach])
        if (~reach).any():
            ok = np.isfinite(sv) & ~reach
            rec.send_columns(ent, indexes=[rr.TimeColumn("rpm", sequence=_rpm_sequence(sr[ok]))],
                             columns=rr.Scalars.columns(scalars=sv[ok]))

    # scores and information
    for name, df in (scores or {}).items():
        rec.log(f"/scores/{_entity_name(name)}",
                rr.TextDocument(f"### {name}\n\n" + dataframe_markdown(df),
                                media_type=rr.MediaType.MARKDOWN), static=True)
    if info_markdown:
        rec.log("/info", rr.TextDocument(info_markdown, media_type=rr.MediaType.MARKDOWN),
                static=True)
    rec.flush()
    rec.disconnect()
    return path


def _entity_name(label: str) -> str:
    """An entity-path-safe name: letters, digits, ``_ - .`` kept, the rest replaced by ``_``."""
    out = "".join(c if (c.isalnum() or c in "_-.") else "_" for c in str(label))
    return out.strip("_") or "unnamed"
