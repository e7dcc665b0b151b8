"""Assemble a review: analyse a run-up recording with the correlate tools, compare two analyses.

Composition only: the numerics are :mod:`gearwhine.correlate`'s (tacho -> rpm, rpm-frequency
waterfalls, order cuts, order maps and planetary sideband families, the common grid and the
scores). This module decides *what* a review shows and records it with its axes:

analyse_lines      a simulated channel given as line spectra -> :class:`ChannelAnalysis`
analyse_run        one recording (measured, or a simulation's continuous recording) ->
                   :class:`RunAnalysis` (rpm trace, per accelerometer: waterfall, order cuts of
                   the mesh harmonics, noise floor, sideband families, envelope)
compare_channels   a simulated and a measured :class:`ChannelAnalysis` -> :class:`ChannelComparison`
                   (both put on one rpm x frequency grid, every score table)
scores_long_table  all score tables of several comparisons as one long table (``scores.csv``)

Simulation and measurement are analysed with the *same* options, so a difference in the
scores is a difference in the signals, not in the processing.

The analysis itself (everything above but the Rerun export) lives in
:mod:`gearwhine.correlate.pipeline`, without plotting imports, and is re-exported here;
this module adds what a review draws: :func:`info_markdown`, :func:`write_review_rrd`.
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import TYPE_CHECKING, Any

import numpy as np
from numpy.typing import NDArray

from gearwhine.errors import GearwhineInputError

if TYPE_CHECKING:  # pragma: no cover
    import pandas as pd

    from gearwhine.correlate.cuts import OrderCuts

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
    "presentable_table",
    "mesh_order_labels",
    "pair_channels",
    "info_markdown",
    "write_review_rrd",
]



# The per-run analysis lives in gearwhine.correlate.pipeline (no plotting imports, so batch
# workers can run it); it is re-exported here so existing imports keep working.
from gearwhine.correlate.pipeline import (
    ABSOLUTE_LEVEL_COLUMNS,
    AnalysisOptions,
    ChannelAnalysis,
    ChannelComparison,
    RunAnalysis,
    analyse_lines,
    analyse_run,
    compare_channels,
    level_reference,
    mesh_order_labels,
    pair_channels,
    score_unit,
    scores_long_table,
    spread_lines_to_bins,
    sweep_rate_at,
)

_DIGITS = {"dB": 2, "Hz": 1, "%": 2, "rpm": 0, "1": 3, "order": 4, "count": 0}


def presentable_table(df: pd.DataFrame, *, level_label: str = "dB re 1e-6 m/s^2"
                      ) -> pd.DataFrame:
    """A score table for people: index as columns, units in the headers, values rounded.

    dB values to 0.01 dB, frequencies to 0.1 Hz, speeds to 1 rpm, ratios and correlations to
    three decimals, orders to four (the report's tables; ``scores.csv`` keeps full
    precision with a ``unit`` column).
    """
    import pandas as pd

    out = df.copy()
    if not isinstance(out.index, pd.RangeIndex):
        out = out.reset_index()
    names = {}
    for c in out.columns:
        unit = score_unit(c, level_label) if level_label else ""
        if unit and unit not in ("1", "count", str(c)):
            names[c] = f"{c} [{unit}]"
        if out[c].dtype.kind == "f":
            out[c] = out[c].round(_DIGITS.get("dB" if unit.startswith("dB") else unit, 4))
    return out.rename(columns=names)


def _cuts_dict(cuts: OrderCuts) -> dict[str, NDArray[np.float64]]:
    return {lab: cuts.amplitude[:, j] for j, lab in enumerate(cuts.labels)}


def info_markdown(title: str, sections: Mapping[str, Mapping[str, Any]],
                  statement: str | None = None) -> str:
    """A Markdown page of metadata sections (for the Rerun ``/info`` document)."""
    lines = [f"# {title}", ""]
    if statement:
        lines += [f"**Synthetic data.** {statement}", ""]
    for head, sec in sections.items():
        lines += [f"## {head}", "", "| key | value |", "|---|---|"]
        lines += [f"| {k} | {str(v).replace('|', '/')} |" for k, v in sec.items()]
        lines.append("")
    return "\n".join(lines)


def write_review_rrd(
    path,
    analysis: RunAnalysis,
    *,
    channel: str | None = None,
    comparison: ChannelComparison | None = None,
    simulated_cuts: OrderCuts | None = None,
    scores: Mapping[str, pd.DataFrame] | None = None,
    info: str | None = None,
    series: Mapping[str, tuple[Any, Any]] | None = None,
    timeline: str = "time",
):
    """Write the Rerun review of an analysed run (and its comparison) to ``path``.

    The spectra and waterfalls are those of ``channel`` (default the comparison's sensor, else
    the first analysed channel): on the common grid when a comparison is given, else the
    measured waterfall's own grid. Every channel's envelope is logged.
    """
    from gearwhine.review.rerun_export import export_review_rrd

    name = channel or (comparison.sensor if comparison is not None else analysis.channels[0].name)
    ch = analysis.channel(name)
    envelopes = {c.name: c.envelope for c in analysis.channels}
    if comparison is not None:
        meas_amp, sim_amp = comparison.amplitude_maps()
        rows, freq = comparison.grid.rpm, comparison.grid.axis
        keep = np.isfinite(meas_amp).all(axis=1) & np.isfinite(sim_amp).all(axis=1)
        meas_amp, sim_amp, rows = meas_amp[keep], sim_amp[keep], rows[keep]
        sim_cuts = comparison.simulated.cuts
    else:
        meas_amp, sim_amp = np.asarray(ch.waterfall.amplitude), None
        rows, freq = ch.waterfall.rpm, ch.waterfall.freq_hz
        sim_cuts = simulated_cuts
    order = np.argsort(rows)
    rows = rows[order]
    meas_amp = meas_amp[order]
    sim_amp = None if sim_amp is None else sim_amp[order]
    if rows.size and np.any(np.diff(rows) <= 0):
        raise GearwhineInputError(f"{analysis.source}: waterfall rows are not distinct speeds")
    from pathlib import Path

    from gearwhine.review.rerun_export import _run_name, review_ids

    app_id, rec_id = review_ids(
        _run_name(analysis.source, Path(path).stem), name,
        comparison.simulated_sensor if comparison is not None else None)
    # a tacho-less speed's confidence (#13): per sample of the trace when the analysis has one,
    # else the measured order cuts' per-row confidence (OrderCuts.confidence)
    conf = getattr(analysis, "rpm_confidence", None)
    if conf is not None and np.shape(conf) != np.shape(analysis.time_s):
        conf = None
    if conf is None and getattr(ch.cuts, "confidence", None) is not None:
        conf = (ch.cuts.rpm, ch.cuts.confidence)
    return export_review_rrd(
        path, time_s=analysis.time_s, rpm=analysis.rpm, envelopes=envelopes,
        speed_rpm=rows, freq_hz=freq, measured=meas_amp, simulated=sim_amp,
        cuts_rpm_measured=ch.cuts.rpm, cuts_measured=_cuts_dict(ch.cuts),
        cuts_rpm_simulated=None if sim_cuts is None else sim_cuts.rpm,
        cuts_simulated=None if sim_cuts is None else _cuts_dict(sim_cuts),
        scores=scores, info_markdown=info, series=series, unit=ch.unit,
        db_ref=level_reference(ch.unit)[0],  # 1e-6 for m/s^2 only: "dB re 1e-6 1" misled
        application_id=app_id, recording_id=rec_id, rpm_confidence=conf, timeline=timeline,
    )
