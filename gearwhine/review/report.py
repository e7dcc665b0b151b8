"""The comparison report: one self-contained, offline HTML file.

Figures are embedded as base64 PNG (``data:`` URIs), score tables are rendered from pandas
DataFrames, and the run / gear-set metadata and a plain statement of what is synthetic head the
page. The file references nothing outside itself (no scripts, style sheets, fonts or images to
fetch), so it opens the same on a laptop without network as on a web server.
"""

from __future__ import annotations

import base64
import html
import json
import math
from collections.abc import Mapping, Sequence
from datetime import UTC, datetime
from pathlib import Path
from typing import TYPE_CHECKING, Any

from gearwhine.errors import GearwhineInputError

if TYPE_CHECKING:  # pragma: no cover
    import pandas as pd
    from matplotlib.figure import Figure

__all__ = ["render_report", "write_report"]

_CSS = """
body{font-family:system-ui,-apple-system,"Segoe UI",Roboto,sans-serif;margin:2em auto;
max-width:1400px;padding:0 1em;color:#222;line-height:1.4}
h1{font-size:1.6em;margin-bottom:.2em} h2{font-size:1.25em;border-bottom:1px solid #ccc;
padding-bottom:.2em;margin-top:1.6em} h3{font-size:1.05em}
.synthetic{background:#fff4d6;border:1px solid #e0b84a;border-radius:4px;padding:.6em 1em}
.notes li{margin:.2em 0}
table{border-collapse:collapse;font-size:.85em;margin:.5em 0 1em}
th,td{border:1px solid #ccc;padding:.25em .6em;text-align:right}
th{background:#f0f0f0} td.key,th.key{text-align:left}
figure{margin:1em 0} figure img{max-width:100%;border:1px solid #ddd}
figcaption{font-size:.9em;color:#444;margin-top:.3em}
.meta td{text-align:left;vertical-align:top} .meta td.key{font-weight:600;white-space:nowrap}
footer{margin-top:2em;font-size:.8em;color:#666}
.wide{overflow-x:auto;max-width:100%}
"""


def _png_bytes(item: Figure | bytes | str | Path) -> bytes:
    if isinstance(item, bytes | bytearray):
        data = bytes(item)
    elif isinstance(item, str | Path):
        data = Path(item).read_bytes()
    else:
        from gearwhine.review.figures import figure_png_bytes

        data = figure_png_bytes(item)
    if not data.startswith(b"\x89PNG\r\n\x1a\n"):
        raise GearwhineInputError("report figures must be PNG images (matplotlib Figure, PNG "
                                  "bytes or a .png path)")
    return data


def _value_html(value: Any) -> str:
    if isinstance(value, float):
        return html.escape(f"{value:.6g}" if math.isfinite(value) else str(value))
    if isinstance(value, Mapping | list | tuple):
        return "<code>" + html.escape(json.dumps(value, default=str, ensure_ascii=False)) + \
            "</code>"
    return html.escape(str(value))


def _metadata_html(metadata: Mapping[str, Any]) -> str:
    rows = "".join(
        f'<tr><td class="key">{html.escape(str(k))}</td><td>{_value_html(v)}</td></tr>'
        for k, v in metadata.items()
    )
    return f'<table class="meta">{rows}</table>'


def _table_html(df: pd.DataFrame) -> str:
    import pandas as pd

    # no pandas row index in the page: a meaningful index (e.g. run, sensor) becomes columns
    if not isinstance(df.index, pd.RangeIndex):
        df = df.reset_index()
    # values as given (callers round them, e.g. review.comparison.presentable_table); up to
    # 6 significant digits, never an exponent for ordinary magnitudes
    # wide score tables scroll sideways inside the page instead of running off its edge
    return ('<div class="wide">' + df.to_html(border=0, na_rep="–", float_format=_float_text,
                                              escape=True, index=False) + "</div>")


def _float_text(v: float) -> str:
    if not math.isfinite(v):
        return str(v)
    v = v + 0.0  # -0.0 (a rounded tiny negative) reads as 0
    if v != 0 and (abs(v) >= 1e6 or abs(v) < 1e-3):
        return f"{v:.4g}"
    return f"{round(v, 6):.6g}" if abs(v) < 1e5 else f"{v:.0f}"


def render_report(
    *,
    title: str,
    figures: Mapping[str, Figure | bytes | str | Path] | Sequence[tuple[str, Any]] = (),
    tables: Mapping[str, pd.DataFrame] | None = None,
    metadata: Mapping[str, Mapping[str, Any]] | None = None,
    synthetic_statement: str | None = None,
    notes: Sequence[str] = (),
    generated_by: str = "gearwhine",
) -> str:
    """The report as one HTML string (UTF-8, no external references).

    Parameters
    ----------
    title : str
        Page title and heading.
    figures : mapping of str to figure, or sequence of (caption, figure)
        Caption -> a matplotlib Figure, PNG bytes or a path to a PNG; embedded in order as
        base64 ``data:image/png`` images.
    tables : mapping of str to pandas.DataFrame, optional
        Heading -> score table, rendered with ``DataFrame.to_html`` (values escaped, no row
        index: a non-default index is shown as columns). The first is the headline table,
        shown before the figures; the others follow them.
    metadata : mapping of str to mapping, optional
        Section heading (e.g. ``"run"``, ``"gear set"``) -> key/value pairs shown as a table at
        the end; nested values are shown as JSON.
    synthetic_statement : str, optional
        A plain statement of what in the comparison is synthetic, shown boxed at the top.
    notes : sequence of str
        Further remarks (e.g. what is missing or approximated), shown as a list.
    generated_by : str
        Footer text (tool and version).

    Returns
    -------
    str
        The HTML document.
    """
    if not title:
        raise GearwhineInputError("report title must not be empty")
    items = list(figures.items()) if isinstance(figures, Mapping) else list(figures)
    parts = [
        "<!DOCTYPE html>",
        '<html lang="en"><head><meta charset="utf-8">',
        f"<title>{html.escape(title)}</title>",
        f"<style>{_CSS}</style></head><body>",
        f"<h1>{html.escape(title)}</h1>",
    ]
    if synthetic_statement:
        parts.append(f'<p class="synthetic"><strong>Synthetic data.</strong> '
                     f"{html.escape(synthetic_statement)}</p>")
    if notes:
        parts.append('<ul class="notes">' + "".join(f"<li>{html.escape(n)}</li>" for n in notes)
                     + "</ul>")
    table_items = list((tables or {}).items())
    if table_items:  # the first table is the headline: right under the statement
        parts.append("<h2>Scores</h2>")
        heading, df = table_items[0]
        parts.append(f"<h3>{html.escape(str(heading))}</h3>")
        parts.append(_table_html(df))
    if items:
        parts.append("<h2>Figures</h2>")
        for caption, fig in items:
            b64 = base64.b64encode(_png_bytes(fig)).decode("ascii")
            cap = html.escape(str(caption))
            parts.append(f'<figure><img alt="{cap}" src="data:image/png;base64,{b64}">'
                         f"<figcaption>{cap}</figcaption></figure>")
    if len(table_items) > 1:
        parts.append("<h2>Score tables</h2>")
        for heading, df in table_items[1:]:
            parts.append(f"<h3>{html.escape(str(heading))}</h3>")
            parts.append(_table_html(df))
    for heading, section in (metadata or {}).items():
        parts.append(f"<h2>{html.escape(str(heading))}</h2>")
        parts.append(_metadata_html(section))
    stamp = datetime.now(UTC).strftime("%Y-%m-%d %H:%M UTC")
    parts.append(f"<footer>{html.escape(generated_by)} · {stamp}</footer></body></html>")
    return "\n".join(parts)


def write_report(path: str | Path, **kwargs: Any) -> Path:
    """Write :func:`render_report`'s page to ``path`` (UTF-8) and return the path.

    Parameters
    ----------
    path : str or Path
        Output file, typically ``report.html``; parent folders are created.
    **kwargs
        Passed to :func:`render_report`.
    """
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(render_report(**kwargs), encoding="utf-8")
    return path
