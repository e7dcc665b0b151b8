"""Campbell diagram and summed energy ratios of the seed set's modes, by family (issue 10).

    python3 bench/campbell_families.py [--basis FLEX.h5] [--outdir docs/img]

Full model (FE housing), every mode below 12 kHz of the bundled set with its flexible
drivetrain (``--basis``: a file written by ``gearwhine modes neufond2019 --fmax-hz 12000 --out
FLEX.h5``; without it the basis is built, ~1 min), so that the sun-side modes just above the
paper's 10 kHz basis show (the region above 10 kHz is shaded). Writes

* ``campbell_families.png``: mesh harmonics H1-H11 of the input (sun) shaft, 0-3000 rpm, the
  modes coloured by family (``shaft`` is the drivetrain's), thick where the summed sun- or
  ring-mesh energy ratio is at least 0.2 (the critical modes), circles at their crossings;
* ``energy_ratio_families.png``: the energy ratio summed over the N sun-planet (top) and the
  N ring-planet meshes (bottom) of every mode, coloured by family, with the 0.2 threshold and
  the paper's 6300 / 8300 Hz families marked.

Prints the critical modes.
"""

from __future__ import annotations

import os

os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")

import argparse
from pathlib import Path

import numpy as np

THRESHOLD = 0.2


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--basis", help="modal basis file of the bundled set (full model)")
    ap.add_argument("--outdir", default="docs/img")
    args = ap.parse_args()
    from gearwhine.simulate.gearset import load_gearset

    gs = load_gearset("neufond2019")
    if args.basis:
        from gearwhine.io.modal_h5 import read_modal_basis

        modal = read_modal_basis(args.basis)
    else:
        from gearwhine.simulate.modal import build_modal_basis

        modal = build_modal_basis(gs, model="full", fmax_hz=12_000.0)
    n = modal.n_planets
    sun = modal.energy_ratio[:n].sum(axis=0)
    ring = modal.energy_ratio[n:].sum(axis=0)
    crit = [int(k) for k in np.flatnonzero((sun >= THRESHOLD) | (ring >= THRESHOLD))]
    counts = {t: modal.mode_type.count(t) for t in dict.fromkeys(modal.mode_type)}
    print(f"{modal.model} model: {modal.n_modes} modes below {modal.fmax_hz:g} Hz "
          f"({', '.join(f'{v} {k}' for k, v in counts.items())})")
    for k in crit:
        print(f"  critical {modal.freq_hz[k]:8.1f} Hz {modal.mode_type[k]:<13s} summed sun "
              f"{sun[k]:.3f} ring {ring[k]:.3f}")

    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from gearwhine.review import figures as F

    z_s, z_r = gs.sun.teeth, gs.ring.teeth
    order = z_s * z_r / (z_s + z_r)  # mesh order of the input shaft (21.6)
    orders = {f"H{h}": h * order for h in range(1, 12) if h * order * 50.0 <= modal.fmax_hz}
    out = Path(args.outdir)
    out.mkdir(parents=True, exist_ok=True)
    fig = F.campbell_figure((0.0, 3000.0), orders, modal.freq_hz, mode_type=modal.mode_type,
                            fmax_hz=modal.fmax_hz, highlight_modes=crit, crossing_modes=crit,
                            title="neufond2019, full model + flexible drivetrain "
                                  "(thick: summed energy ratio >= 0.2)")
    fig.axes[0].axhspan(10_000.0, modal.fmax_hz, color="0.85", zorder=0)
    fig.axes[0].text(1500.0, 10_080.0, "above the paper's 10 kHz basis", fontsize=8)
    F.save_figure(fig, out / "campbell_families.png")
    print(f"wrote {out / 'campbell_families.png'}")

    colours = {"rotational": "tab:blue", "translational": "tab:orange", "planet": "tab:green",
               "housing": "tab:gray", "other": "tab:purple", "shaft": "tab:brown"}
    fig, axes = plt.subplots(2, 1, figsize=(10, 6), sharex=True, layout="constrained")
    c = [colours.get(t, "k") for t in modal.mode_type]
    for ax, y, label, paper in ((axes[0], sun, "sun-planet meshes", 6300.0),
                                (axes[1], ring, "ring-planet meshes", 8300.0)):
        ax.axvspan(10_000.0, modal.fmax_hz, color="0.88", zorder=0)
        ax.bar(modal.freq_hz, y, width=modal.fmax_hz / 150, color=c)
        ax.axhline(THRESHOLD, color="k", ls=":", lw=0.8)
        ax.axvline(paper, color="k", ls="--", lw=0.8)
        ax.text(paper, 0.95 * max(0.3, y.max() * 1.1), f" paper ~{paper:.0f} Hz", fontsize=8,
                va="top")
        ax.set_ylim(0, max(0.3, y.max() * 1.1))
        ax.set_ylabel(f"energy ratio summed\nover the {n} {label}")
        ax.grid(alpha=0.3)
    axes[0].text(10_050.0, 0.25, "above the paper's\n10 kHz basis", fontsize=8)
    axes[1].set_xlim(0, modal.fmax_hz)
    axes[1].set_xlabel("natural frequency [Hz]")
    seen = list(dict.fromkeys(modal.mode_type))
    handles = [plt.Rectangle((0, 0), 1, 1, color=colours.get(t, "k")) for t in seen]
    fig.legend(handles, [f"{t} ({modal.mode_type.count(t)})" for t in seen],
               loc="outside upper center", ncol=len(seen), fontsize=8)
    fig.savefig(out / "energy_ratio_families.png", dpi=110)
    print(f"wrote {out / 'energy_ratio_families.png'}")


if __name__ == "__main__":
    main()
