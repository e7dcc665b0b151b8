"""``gearwhine modes``: the modal basis of a gear set (+ housing), energy ratios, plots.

    gearwhine modes FILE [--model lumped|full] [--fmax-hz F] [--json] [--out MODES.h5]
                         [--plot DIR] [--excitation EXC.h5]

FILE is a gear-set TOML file (or a bundled set's name, e.g. ``neufond2019``), or a TOML file with
only a ``[lumped]`` table (a published lumped benchmark, ``--model lumped``). ``--json`` prints
``{"frequencies_hz": [...], "mode_type": [...], "energy_ratio": [[...] per mesh]}``.
"""

from __future__ import annotations

import json
import sys
from pathlib import Path

import numpy as np

__all__ = ["register"]


def register(sub) -> None:
    """Add the ``modes`` sub-command."""
    p = sub.add_parser(
        "modes",
        help="modal basis of the gear set and housing, mesh energy ratios (eq. 20-22)",
        description="Modes below F of the gear set (lumped Lin & Parker model) or of the gear "
        "set coupled to the FE housing (full, default), with the energy ratio of each mesh.",
    )
    p.add_argument("file", metavar="FILE", help="gear-set TOML file or bundled set name")
    p.add_argument("--model", choices=("full", "lumped"), default="full",
                   help="full = gears + FE housing (default), lumped = the gear set alone")
    p.add_argument("--fmax-hz", type=float, default=10_000.0, metavar="F",
                   help="every mode below F Hz (default 10000)")
    p.add_argument("--json", action="store_true", help="print the result as JSON on stdout")
    p.add_argument("--out", metavar="MODES.h5", help="write the modal basis (.h5/.hdf5/.npz)")
    p.add_argument("--plot", metavar="DIR", help="write PNG plots into DIR")
    p.add_argument("--excitation", metavar="EXC.h5",
                   help="take the mean mesh stiffnesses from an excitation file (written by "
                   "gearwhine excitation --out)")
    p.add_argument("--no-cache", action="store_true",
                   help="rebuild the modal basis instead of reading it from the cache of model "
                   "results (gearwhine cache info)")
    p.set_defaults(func=_run)


def _mean_stiffness(path: str | None):
    if not path:
        return None
    from gearwhine.io.excitation_h5 import read_excitation

    exc = read_excitation(path)
    return np.asarray(exc.mean_stiffness_n_per_m, dtype=float)


def _run(args) -> int:
    from gearwhine.commands._progress import cache_logger
    from gearwhine.errors import GearwhineInputError
    from gearwhine.io.cache import cached_modal_basis
    from gearwhine.simulate.modal import load_modal_input

    if not (np.isfinite(args.fmax_hz) and args.fmax_hz > 0):
        raise GearwhineInputError(f"--fmax-hz={args.fmax_hz} must be > 0")
    from gearwhine.commands._outputs import check_outputs

    check_outputs(files=[("--out", args.out)], folders=[("--plot", args.plot)])
    source = load_modal_input(args.file)
    progress = None
    if args.model == "full" and not args.json:
        from gearwhine.commands._progress import Progress

        progress = Progress("modes")
    basis = cached_modal_basis(
        source, model=args.model, fmax_hz=args.fmax_hz,
        mean_stiffness_n_per_m=_mean_stiffness(args.excitation), progress=progress,
        enabled=not args.no_cache, on_event=None if args.json else cache_logger("modes"),
    )
    if args.out:
        from gearwhine.io.modal_h5 import write_modal_basis

        write_modal_basis(args.out, basis)
    if args.plot:
        _plots(basis, Path(args.plot))
    if args.json:
        json.dump({
            "frequencies_hz": basis.freq_hz.tolist(),
            "mode_type": list(basis.mode_type),
            "energy_ratio": basis.energy_ratio.tolist(),
        }, sys.stdout)
        sys.stdout.write("\n")
        return 0
    _print_table(basis)
    return 0


def _print_table(basis) -> None:
    n = basis.n_planets
    counts = {t: basis.mode_type.count(t) for t in dict.fromkeys(basis.mode_type)}
    meta = basis.metadata
    print(f"{basis.model} model: {basis.n_modes} modes below {basis.fmax_hz:g} Hz "
          f"({', '.join(f'{v} {k}' for k, v in counts.items())}); "
          f"{meta.get('n_dof', '?')} DOFs, {meta.get('time_s', 0.0):.1f} s")
    print(f"{'mode':>4} {'f [Hz]':>9} {'type':<14} {'max rho sun':>11} {'max rho ring':>12}")
    for k in range(basis.n_modes):
        print(f"{k:4d} {basis.freq_hz[k]:9.1f} {basis.mode_type[k]:<14} "
              f"{basis.energy_ratio[:n, k].max():11.3f} {basis.energy_ratio[n:, k].max():12.3f}")
    for label, rows in (("sun-planet", slice(0, n)), ("ring-planet", slice(n, 2 * n))):
        mean = basis.energy_ratio[rows].mean(axis=0)
        if basis.n_modes:
            k = int(np.argmax(mean))
            print(f"critical mode for the {label} meshes: {basis.freq_hz[k]:.1f} Hz "
                  f"({basis.mode_type[k]}, mean energy ratio {mean[k]:.3f})")


_COLOURS = {"rotational": "tab:blue", "translational": "tab:orange", "planet": "tab:green",
            "housing": "tab:gray", "other": "tab:purple", "shaft": "tab:brown"}


def _plots(basis, folder: Path) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    folder.mkdir(parents=True, exist_ok=True)
    types = list(_COLOURS)
    fig, ax = plt.subplots(figsize=(9, 3.9), layout="constrained")
    for i, t in enumerate(types):
        sel = np.array([m == t for m in basis.mode_type], dtype=bool)
        if np.any(sel):
            ax.vlines(basis.freq_hz[sel], i - 0.35, i + 0.35, colors=_COLOURS[t], lw=2,
                      label=f"{t} ({int(sel.sum())})")
    ax.set_yticks(range(len(types)), types)
    ax.set_xlim(0, basis.fmax_hz)
    ax.set_xlabel("natural frequency [Hz]")
    ax.set_title(f"{basis.model} model: {basis.n_modes} modes below {basis.fmax_hz:g} Hz")
    ax.grid(axis="x", alpha=0.3)
    ax.set_ylim(-0.6, len(types) - 0.4)
    fig.legend(loc="outside lower center", fontsize=8, ncol=6)
    fig.savefig(folder / "modes_by_type.png", dpi=120)
    plt.close(fig)

    n = basis.n_planets
    fig, axes = plt.subplots(n, 2, figsize=(11, 1.9 * n + 1), sharex=True, sharey=True,
                             constrained_layout=True, squeeze=False)
    width = basis.fmax_hz / 150
    colours = [_COLOURS[t] for t in basis.mode_type]
    for j in range(2 * n):
        ax = axes[j % n, j // n]
        ax.bar(basis.freq_hz, basis.energy_ratio[j], width=width, color=colours)
        kind = "sun-planet" if j < n else "ring-planet"
        ax.set_title(f"mesh {j}: {kind} {j % n}", fontsize=9)
        ax.grid(alpha=0.3)
        ax.set_ylim(0, max(0.05, float(basis.energy_ratio.max()) * 1.1))
    for ax in axes[-1]:
        ax.set_xlabel("natural frequency [Hz]")
        ax.set_xlim(0, basis.fmax_hz)
    for ax in axes[:, 0]:
        ax.set_ylabel("energy ratio")
    handles = [plt.Rectangle((0, 0), 1, 1, color=c) for c in _COLOURS.values()]
    fig.legend(handles, list(_COLOURS), loc="outside upper center", ncol=6, fontsize=8)
    fig.savefig(folder / "energy_ratio.png", dpi=120)
    plt.close(fig)
