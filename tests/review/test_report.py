"""The HTML report: self-contained, escaped, figures and tables embedded."""

from __future__ import annotations

import base64
import re

import numpy as np
import pandas as pd
import pytest

from gearwhine.errors import GearwhineInputError
from gearwhine.review.figures import acoustic_power_figure
from gearwhine.review.report import render_report, write_report


def test_report_is_self_contained_with_figures_tables_and_metadata(tmp_path):
    fig = acoustic_power_figure(np.array([100.0, 200.0]), np.array([40.0, 45.0]))
    scores = pd.DataFrame({"mean_db": [1.25, -0.5], "corr": [0.9, 0.7]},
                          index=pd.Index(["21.6", "43.2"], name="order"))
    path = write_report(
        tmp_path / "out" / "report.html",
        title="demo <report>",
        figures={"Lw versus speed": fig},
        tables={"order cuts": scores},
        metadata={"run": {"torque_nm": 100.0, "sensors": ["acc_0", "acc_120"],
                          "note": "<script>alert(1)</script>"}},
        synthetic_statement="The measured runs come from the virtual bench.",
        notes=["no FE housing"],
    )
    text = path.read_text(encoding="utf-8")
    assert text.startswith("<!DOCTYPE html>")
    # every image is an embedded PNG that decodes; nothing is fetched from outside
    imgs = re.findall(r'<img alt="([^"]*)" src="data:image/png;base64,([A-Za-z0-9+/=]+)"', text)
    assert [alt for alt, _ in imgs] == ["Lw versus speed"]
    assert base64.b64decode(imgs[0][1]).startswith(b"\x89PNG\r\n\x1a\n")
    assert not re.search(r'(src|href)="(https?:)?//', text)
    assert "<script" not in text.replace("&lt;script", "")  # user text is escaped, no scripts
    assert "demo &lt;report&gt;" in text
    # the score table is there with its values and index name
    assert "<th>mean_db</th>" in text and "1.25" in text and "order" in text
    assert "Synthetic data." in text and "virtual bench" in text
    assert "torque_nm" in text and "acc_120" in text


def test_report_accepts_png_bytes_and_rejects_other_images(tmp_path):
    fig = acoustic_power_figure(np.array([100.0, 200.0]), np.array([40.0, 45.0]))
    p = tmp_path / "lw.png"
    fig.savefig(p, dpi=30)
    html = render_report(title="t", figures=[("from file", p), ("bytes", p.read_bytes())])
    assert html.count("data:image/png;base64,") == 2
    with pytest.raises(GearwhineInputError, match="PNG"):
        render_report(title="t", figures={"jpeg": b"\xff\xd8\xff\xe0"})
    with pytest.raises(GearwhineInputError, match="title"):
        render_report(title="")


def test_report_order_headline_table_figures_details_metadata():
    fig = acoustic_power_figure(np.array([100.0, 200.0]), np.array([40.0, 45.0]))
    df = pd.DataFrame({"a": [1.0]})
    html = render_report(title="t", figures={"F": fig}, tables={"head": df, "detail": df},
                         metadata={"meta": {"k": 1}})
    pos = [html.index(s) for s in ("<h3>head</h3>", "<figure>", "<h3>detail</h3>",
                                   "<h2>meta</h2>")]
    assert pos == sorted(pos)


def test_score_tables_scroll_and_never_print_negative_zero(tmp_path):
    df = pd.DataFrame({"run": ["a", "b"], "frequency_shift_hz [Hz]": [-0.0, -0.3],
                       **{f"metric_{i}": [1.0, 2.0] for i in range(30)}})
    html = render_report(title="t", tables={"summary": df})
    cell = html.split("frequency_shift_hz [Hz]</th>")[1]
    assert "<td>-0</td>" not in html and "<td>0</td>" in cell and "<td>-0.3</td>" in cell
    # a 32-column table stays inside the page: it scrolls sideways in its own box
    assert '<div class="wide"><table' in html and ".wide{overflow-x:auto" in html
