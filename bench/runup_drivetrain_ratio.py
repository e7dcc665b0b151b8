"""Cost of the flexible drivetrain in the whole chain (issue 10 target: <= 20 % slower).

Runs bench/runup.py's default chain (excitation -> modal basis -> sweep -> fixed-frame transfer
-> sound power) on the bundled seed set with its drivetrain tables and on the same set with the
tables removed (:func:`gearwhine.simulate.drivetrain.without_drivetrain`), in ONE process, with
the same inputs, alternating the two for ``--repeats`` rounds, and prints the minimum time of
each stage and of the chain per variant and their ratio (the minimum is the least disturbed by
the other users of a shared machine).

    python3 bench/runup_drivetrain_ratio.py [--model full|lumped] [--repeats 3]
"""

from __future__ import annotations

import os

os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")
os.environ.setdefault("OMP_NUM_THREADS", "1")

import argparse
import time

import numpy as np


def chain(gs, model: str, harmonics: int) -> tuple[dict[str, float], int]:
    """One run of the default chain; per-stage times in s and the number of modes."""
    from gearwhine.simulate.excitation import compute_excitation
    from gearwhine.simulate.modal import build_modal_basis
    from gearwhine.simulate.modulation import lines_to_grid
    from gearwhine.simulate.runup import (
        acoustic_setup,
        housing_transfer,
        radiated_power,
        run_up,
    )

    t = {}
    t0 = time.perf_counter()
    exc = compute_excitation(gs, torque_nm=100.0, n_positions=2 * harmonics)
    t["excitation"] = time.perf_counter() - t0
    t1 = time.perf_counter()
    modal = build_modal_basis(gs, mean_stiffness_n_per_m=exc.mean_stiffness_n_per_m,
                              model=model, fmax_hz=10_000.0)
    t["modal basis"] = time.perf_counter() - t1
    t2 = time.perf_counter()
    ru = run_up(gs, exc, modal, np.arange(0.0, 3000.0 + 1e-9, 10.0), n_harmonics=harmonics)
    t["sweep"] = time.perf_counter() - t2
    t3 = time.perf_counter()
    spec = housing_transfer(ru, exc, modal, gs.ring.teeth, gs.planet_angles_rad,
                            [("housing", 0.0)], fmax_hz=10_000.0)["housing"]
    lines_to_grid(spec.freq_hz, spec.rms, np.arange(0.0, 10_000.0 + 2.5, 5.0))
    ac = acoustic_setup(gs)
    radiated_power(ru, modal.surface_shapes, modal.surface_area_m2, ac["critical_hz"])
    t["transfer + power"] = time.perf_counter() - t3
    t["whole chain"] = time.perf_counter() - t0
    return t, modal.n_modes


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--model", choices=("full", "lumped"), default="full")
    ap.add_argument("--harmonics", type=int, default=128)
    ap.add_argument("--repeats", type=int, default=3)
    args = ap.parse_args()

    from gearwhine.simulate.drivetrain import without_drivetrain
    from gearwhine.simulate.gearset import bundled_gearset_path, load_gearset

    flex = load_gearset(bundled_gearset_path("neufond2019"))
    variants = {"drivetrain": flex, "rigid": without_drivetrain(flex)}
    best: dict[str, dict[str, float]] = {}
    modes: dict[str, int] = {}
    load0 = os.getloadavg()
    for rep in range(args.repeats):
        for name, gs in (variants.items() if rep % 2 == 0 else reversed(variants.items())):
            t, modes[name] = chain(gs, args.model, args.harmonics)
            print(f"  round {rep + 1} {name:10s} whole chain {t['whole chain']:7.2f} s "
                  f"(modal basis {t['modal basis']:6.2f} s) load {os.getloadavg()[0]:.2f}",
                  flush=True)
            best[name] = {k: min(v, best.get(name, {}).get(k, np.inf)) for k, v in t.items()}
    load1 = os.getloadavg()
    print(f"seed set neufond2019, model={args.model}, {args.harmonics} harmonics, 301 speeds; "
          f"min of {args.repeats} rounds; load average {load0[0]:.2f} -> {load1[0]:.2f}")
    print(f"  {'stage':18s} {'drivetrain':>11s} {'rigid':>9s} {'ratio':>7s}")
    for k in best["rigid"]:
        a, b = best["drivetrain"][k], best["rigid"][k]
        print(f"  {k:18s} {a:9.2f} s {b:7.2f} s {a / b:7.3f}")
    r = best["drivetrain"]["whole chain"] / best["rigid"]["whole chain"]
    print(f"  modes below 10 kHz: drivetrain {modes['drivetrain']}, rigid {modes['rigid']}")
    print(f"whole chain ratio {r:.3f} (target <= 1.20: {'PASS' if r <= 1.20 else 'FAIL'})")


if __name__ == "__main__":
    main()
