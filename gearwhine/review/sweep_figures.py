"""Figures of a design sweep: each metric against each varied key, and a Pareto view.

Drawn in the client from the sweep table (:func:`gearwhine.io.sweep_h5.sweep_table`), never in
a worker. Failed variants are left out of the scatter plots and counted in the titles.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

__all__ = ["pareto_front", "plot_metrics_vs_keys", "plot_pareto", "key_axis"]

_LABELS = {
    "lw_mean_db": "Lw power average (dB re 1e-12 W)",
    "lw_max_db": "Lw max (dB re 1e-12 W)",
    "dte_max_um": "DTE max peak-to-peak (um)",
    "critical_speed_rpm": "speed of the largest DTE (rpm)",
    "dte_rms_max_um": "DTE max rms (um)",
    "ste_pp_max_um": "STE max peak-to-peak (um)",
    "load_sharing_factor": "load sharing factor K_gamma",
}


def pareto_front(a: NDArray[np.float64], b: NDArray[np.float64]) -> NDArray[np.bool_]:
    """Rows not dominated when minimising both ``a`` and ``b`` (NaN rows never on the front).

    Row i is dominated when some row j has ``a_j <= a_i`` and ``b_j <= b_i`` with one strict.
    """
    a = np.asarray(a, dtype=np.float64)
    b = np.asarray(b, dtype=np.float64)
    ok = np.isfinite(a) & np.isfinite(b)
    front = np.zeros(a.shape, dtype=bool)
    idx = np.flatnonzero(ok)
    if idx.size == 0:
        return front
    order = idx[np.lexsort((b[idx], a[idx]))]   # by a, then b
    best_b = np.inf
    for i in order:
        if b[i] < best_b:
            front[i] = True
            best_b = b[i]
    # equal (a, b) duplicates of a front point are on the front too
    fa, fb = a[front], b[front]
    for i in idx:
        if not front[i] and np.any((fa == a[i]) & (fb == b[i])):
            front[i] = True
    return front


def key_axis(values: Any) -> tuple[NDArray[np.float64], str]:
    """Numbers to plot a varied key's column against, and the axis suffix.

    A per-planet array column is plotted against its spread (max - min over the planets: a
    common offset of every planet is a carrier rotation, only the differences load a planet).
    A text column gets category indices.
    """
    if isinstance(values, np.ndarray) and values.ndim == 2:
        return values.max(axis=1) - values.min(axis=1), " (spread over planets)"
    if isinstance(values, np.ndarray):
        return values.astype(np.float64), ""
    cats = sorted(set(values))
    return np.array([cats.index(v) for v in values], dtype=np.float64), " (category)"


def _ok(table: Mapping[str, Any]) -> NDArray[np.bool_]:
    return np.array([s == "ok" for s in table["status"]], dtype=bool)


def plot_metrics_vs_keys(table: Mapping[str, Any], keys: Sequence[str], metrics: Sequence[str],
                         path: str | Path, *, title: str = "") -> Path:
    """A grid of scatter plots: each metric (rows) against each varied key (columns)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    ok = _ok(table)
    nr, nc = len(metrics), max(1, len(keys))
    fig, axes = plt.subplots(nr, nc, figsize=(3.6 * nc + 0.6, 2.6 * nr + 0.8), squeeze=False)
    for j, key in enumerate(keys):
        x, suffix = key_axis(table[key])
        for i, m in enumerate(metrics):
            ax = axes[i, j]
            y = np.asarray(table[m], dtype=np.float64)
            good = ok & np.isfinite(y)
            ax.scatter(x[good], y[good], s=14, alpha=0.7)
            if not good.any():
                ax.text(0.5, 0.5, "no finite value", ha="center", va="center",
                        transform=ax.transAxes, color="0.4")
            ax.grid(alpha=0.3)
            if j == 0:
                ax.set_ylabel(_LABELS.get(m, m), fontsize=8)
            if i == nr - 1:
                ax.set_xlabel(key + suffix, fontsize=8)
            ax.tick_params(labelsize=7)
    n_err = int((~ok).sum())
    fig.suptitle((title + ": " if title else "") + f"{ok.sum()} variants"
                 + (f" ({n_err} failed, not shown)" if n_err else ""), fontsize=10)
    return _save(fig, path)


def plot_pareto(table: Mapping[str, Any], x_metric: str, y_metric: str, path: str | Path, *,
                color_key: str | None = None, title: str = "") -> Path:
    """Two metrics against each other (both minimised), the non-dominated front highlighted."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    ok = _ok(table)
    x = np.where(ok, np.asarray(table[x_metric], float), np.nan)
    y = np.where(ok, np.asarray(table[y_metric], float), np.nan)
    front = pareto_front(x, y)
    fig, ax = plt.subplots(figsize=(6.4, 4.8))
    good = np.isfinite(x) & np.isfinite(y)
    if color_key is not None and good.any():
        c, suffix = key_axis(table[color_key])
        sc = ax.scatter(x[good], y[good], c=c[good], s=18, cmap="viridis", alpha=0.8)
        fig.colorbar(sc, ax=ax, label=color_key + suffix)
    else:
        ax.scatter(x[good], y[good], s=18, alpha=0.6, label="variants")
    o = np.argsort(x[front])
    ax.plot(x[front][o], y[front][o], "o-", color="C3", mfc="none", ms=9, lw=1.2,
            label=f"Pareto front ({int(front.sum())})")
    ax.set_xlabel(_LABELS.get(x_metric, x_metric))
    ax.set_ylabel(_LABELS.get(y_metric, y_metric))
    ax.grid(alpha=0.3)
    ax.legend(fontsize=8)
    n_bad = int((~good).sum())
    ax.set_title((title + ": " if title else "") + f"{int(good.sum())} variants"
                 + (f", {n_bad} without both metrics" if n_bad else ""), fontsize=10)
    return _save(fig, path)


def _save(fig, path: str | Path) -> Path:
    """Lay out, write (110 dpi) and close a figure; the path written."""
    import matplotlib.pyplot as plt

    fig.tight_layout()
    out = Path(path)
    fig.savefig(out, dpi=110)
    plt.close(fig)
    return out
