"""DTE versus mesh frequency on the seed set, flexible drivetrain and rigid gear bodies.

    python3 bench/dte_vs_mesh.py [--flexible FLEX.h5] [--rigid RIGID.h5]
                                 [--out docs/img/dte_vs_mesh_frequency.png]

The paper's Figure (DTE rms against mesh frequency, 100 N m): maximum at 2100 Hz, the 3rd mesh
harmonic on the ~6300 Hz sun-side critical modes plus the 4th on the ~8300 Hz ring-side ones.
Full model (FE housing), every mode below 10 kHz, the paper's truncated basis (no residual
compliance, as tests/validation/test_sim3_seed_paper.py), 64 harmonics, mesh frequencies
100-4000 Hz every 10 Hz. The modal bases are built (minutes) or read from files written with
``gearwhine modes neufond2019 --out FLEX.h5`` (``--rigid``: the set without its drivetrain
tables). Prints each curve's maximum and the harmonic / mode that explains it.
"""

from __future__ import annotations

import os

os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")

import argparse

import numpy as np


def basis_for(gs, path: str | None, exc):
    from gearwhine.simulate.modal import build_modal_basis

    if path:
        from gearwhine.io.modal_h5 import read_modal_basis

        return read_modal_basis(path)
    return build_modal_basis(gs, mean_stiffness_n_per_m=exc.mean_stiffness_n_per_m,
                             model="full", fmax_hz=10_000.0)


def explain(modal, f_mesh: float) -> str:
    n = modal.n_planets
    strength = modal.energy_ratio.sum(axis=0)
    best = None
    for p in range(1, 7):
        for k in np.flatnonzero(modal.freq_hz > 0):
            if abs(p * f_mesh / modal.freq_hz[k] - 1) < 0.015 and (
                    best is None or strength[k] > strength[best[1]]):
                best = (p, k)
    if best is None:
        return "no mode within 1.5 % of a harmonic"
    p, k = best
    er = modal.energy_ratio[:, k]
    return (f"H{p} on {modal.freq_hz[k]:.0f} Hz ({modal.mode_type[k]}, summed sun "
            f"{er[:n].sum():.2f} / ring {er[n:].sum():.2f})")


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--flexible", help="modal basis file of the bundled (flexible) set")
    ap.add_argument("--rigid", help="modal basis file of the rigid-body set")
    ap.add_argument("--out", default="docs/img/dte_vs_mesh_frequency.png")
    args = ap.parse_args()
    from gearwhine.simulate.drivetrain import without_drivetrain
    from gearwhine.simulate.excitation import compute_excitation
    from gearwhine.simulate.gearset import load_gearset
    from gearwhine.simulate.runup import run_up

    gs = load_gearset("neufond2019")
    exc = compute_excitation(gs, torque_nm=100.0, n_positions=128)
    fm = np.arange(100.0, 4000.0, 10.0)
    speeds = fm * 60.0 / (gs.ring.teeth * gs.sun.teeth / (gs.sun.teeth + gs.ring.teeth))
    n = gs.n_planets
    curves = {}
    for label, g, path in (("flexible drivetrain", gs, args.flexible),
                           ("rigid gear bodies", without_drivetrain(gs), args.rigid)):
        modal = basis_for(g, path, exc)
        ru = run_up(g, exc, modal, speeds, n_harmonics=64, residual_compliance=None)
        dte = {"sun mesh e1": ru.dte[:, 0].std(axis=-1), "ring mesh e4": ru.dte[:, n].std(
            axis=-1), "e1 + e4": (ru.dte[:, 0] + ru.dte[:, n]).std(axis=-1)}
        curves[label] = dte
        i_3000 = int(np.argmin(np.abs(fm - 1080.0)))  # 3000 rpm
        for name, y in dte.items():
            i = int(np.argmax(y))
            print(f"{label}, {name}: maximum at {fm[i]:.0f} Hz ({y[i] * 1e9:.0f} nm rms): "
                  f"{explain(modal, fm[i])}; at 3000 rpm (1080 Hz) {y[i_3000] / y[i]:.2f} of it")
            peaks = [k for k in range(1, y.size - 1) if y[k] >= y[k - 1] and y[k] >= y[k + 1]]
            for k in sorted(peaks, key=lambda k: -y[k])[1:4]:
                print(f"    next peak {fm[k]:.0f} Hz ({y[k] * 1e9:.0f} nm): "
                      f"{explain(modal, fm[k])}")

    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(3, 1, figsize=(9, 8), sharex=True, layout="constrained")
    for ax, name in zip(axes, ("sun mesh e1", "ring mesh e4", "e1 + e4"), strict=True):
        for label, style in (("flexible drivetrain", "-"), ("rigid gear bodies", "--")):
            ax.plot(fm, curves[label][name] * 1e9, style, lw=1.2, label=label)
        ax.axvline(2100.0, color="k", lw=0.8, ls=":")
        ax.set_ylabel(f"{name}\nDTE rms [nm]")
        ax.grid(alpha=0.3)
    axes[0].text(2120.0, axes[0].get_ylim()[1] * 0.9, "paper's maximum 2100 Hz", fontsize=8)
    axes[0].legend(fontsize=8)
    axes[-1].set_xlabel("mesh frequency [Hz]")
    fig.suptitle("neufond2019, full model, 100 N m, modes < 10 kHz (no residual)", fontsize=10)
    os.makedirs(os.path.dirname(args.out) or ".", exist_ok=True)
    fig.savefig(args.out, dpi=110)
    print(f"wrote {args.out}")


if __name__ == "__main__":
    main()
