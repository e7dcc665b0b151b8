"""Benchmark of the spectral run-up (issue 5): seed set, every mode below 10 kHz, 128 harmonics,
0-3000 rpm in 10 rpm steps.

Prints the whole chain's time (excitation -> modal basis -> sweep -> fixed-frame transfer ->
power; the window modulation timed beside it, both as ratios to the chain), the
sweep time (target < 5 s), and the speed-up over the reference time integrator (Newmark) at
1 % DTE accuracy, measured in the same run on a few speeds (target >= 100x).

    python3 bench/runup.py [--model full|lumped] [--ti-speeds 600,1800,3000] [--rigid]

``--rigid`` runs the former model (the bundled set without its flexible-drivetrain tables:
rigid gear bodies on springs). The time ratio of the drivetrain (issue 10) is measured in one
process, alternating the two sets, by ``bench/runup_drivetrain_ratio.py``.

BLAS threads are pinned to one (small matrices; on a loaded 2-core machine OpenBLAS threads
spin and slow batched LAPACK calls by an order of magnitude).
"""

from __future__ import annotations

import os

os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")
os.environ.setdefault("OMP_NUM_THREADS", "1")

import argparse
import time

import numpy as np


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--model", choices=("full", "lumped"), default="full")
    ap.add_argument("--harmonics", type=int, default=128)
    ap.add_argument("--ti-speeds", default="600,1800,3000",
                    help="speeds (rpm) integrated in time for the ratio")
    ap.add_argument("--oversample", type=int, default=None,
                    help="Newmark steps per excitation sample (default: newmark_oversample, "
                         "from the modes and the mesh frequency)")
    ap.add_argument("--rigid", action="store_true",
                    help="rigid gear bodies (the drivetrain tables removed)")
    args = ap.parse_args()

    from gearwhine.simulate.excitation import compute_excitation
    from gearwhine.simulate.gearset import bundled_gearset_path, load_gearset
    from gearwhine.simulate.modal import build_modal_basis
    from gearwhine.simulate.modulation import lines_to_grid
    from gearwhine.simulate.runup import (
        acoustic_setup,
        housing_modulation,
        housing_transfer,
        radiated_power,
        run_up,
    )
    from gearwhine.simulate.timeint import newmark_oversample, steady_state_response

    t = {}
    t0 = time.perf_counter()
    gs = load_gearset(bundled_gearset_path("neufond2019"))
    if args.rigid:
        from gearwhine.simulate.drivetrain import without_drivetrain

        gs = without_drivetrain(gs)
    exc = compute_excitation(gs, torque_nm=100.0, n_positions=2 * args.harmonics)
    t["excitation"] = time.perf_counter() - t0
    t1 = time.perf_counter()
    modal = build_modal_basis(gs, mean_stiffness_n_per_m=exc.mean_stiffness_n_per_m,
                              model=args.model, fmax_hz=10_000.0)
    t["modal basis"] = time.perf_counter() - t1
    speeds = np.arange(0.0, 3000.0 + 1e-9, 10.0)
    t2 = time.perf_counter()
    ru = run_up(gs, exc, modal, speeds, n_harmonics=args.harmonics)
    t["sweep (gmres + hill)"] = time.perf_counter() - t2
    grid = np.arange(0.0, 10_000.0 + 2.5, 5.0)
    t3 = time.perf_counter()
    spec_w = housing_modulation(ru, gs.ring.teeth, gs.planet_angles_rad)
    lines_to_grid(spec_w.freq_hz, spec_w.rms, grid)
    t["window modulation + waterfall"] = time.perf_counter() - t3
    t3 = time.perf_counter()
    # the default: fixed-frame transfer grid (angular series of the basis' rings, eq. T3) and
    # the lines of eq. T1 for one sensor
    spec = housing_transfer(ru, exc, modal, gs.ring.teeth, gs.planet_angles_rad,
                            [("housing", 0.0)], fmax_hz=10_000.0)["housing"]
    wf = lines_to_grid(spec.freq_hz, spec.rms, grid)
    t["transfer grid + waterfall"] = time.perf_counter() - t3
    t4 = time.perf_counter()
    ac = acoustic_setup(gs)
    pw = radiated_power(ru, modal.surface_shapes, modal.surface_area_m2, ac["critical_hz"])
    t["sound power"] = time.perf_counter() - t4
    chain = time.perf_counter() - t0 - t["window modulation + waterfall"]  # the default chain

    print(f"seed set neufond2019{' (rigid gear bodies)' if args.rigid else ''}, "
          f"model={args.model}: {modal.n_modes} modes below 10 kHz, "
          f"{args.harmonics} harmonics, {speeds.size} speeds 0-3000 rpm")
    for k, v in t.items():
        print(f"  {k:24s} {v:8.3f} s")
    print(f"  {'whole chain (transfer)':24s} {chain:8.3f} s")
    tt, tw = t["transfer grid + waterfall"], t["window modulation + waterfall"]
    print(f"  transfer grid + waterfall / whole chain without it: {tt / (chain - tt):.3f} "
          f"(target <= 0.30: {'PASS' if tt / (chain - tt) <= 0.30 else 'FAIL'}); "
          f"window instead: {tw / (chain - tt):.3f}; transfer / window: {tt / tw:.2f}")
    print(f"  converged {ru.converged.sum()}/{speeds.size}, stable {ru.stable.sum()}/"
          f"{speeds.size}, GMRES matvecs median {np.median(ru.n_iter):.0f} max {ru.n_iter.max()}")
    # sweep variants
    t5 = time.perf_counter()
    ism = run_up(gs, exc, modal, speeds, n_harmonics=args.harmonics, method="ism",
                 stability="none")
    t_ism = time.perf_counter() - t5
    t6 = time.perf_counter()
    run_up(gs, exc, modal, speeds, n_harmonics=args.harmonics, stability="none")
    t_kry = time.perf_counter() - t6
    print(f"  sweep without stability: gmres {t_kry:.3f} s, plain ISM {t_ism:.3f} s "
          f"(ISM converged {ism.converged.sum()}/{speeds.size})")
    sweep_target = t["sweep (gmres + hill)"]
    print(f"  sweep target < 5 s: {'PASS' if sweep_target < 5 else 'FAIL'} "
          f"({sweep_target:.2f} s)")

    # time integration at a few speeds, to 1 % DTE rms accuracy
    ti_speeds = np.array([float(s) for s in args.ti_speeds.split(",")])
    fm = ti_speeds / 60.0 * gs.sun.teeth / (gs.sun.teeth + gs.ring.teeth) * gs.ring.teeth
    ovs = args.oversample if args.oversample is not None else newmark_oversample(
        modal.omega_rad_s, modal.zeta, exc.ste_m.shape[1], fm)
    t7 = time.perf_counter()
    ti = steady_state_response(modal.omega_rad_s, modal.zeta, modal.r, exc.k_mesh_n_per_m,
                               exc.ste_m, fm, oversample=ovs, tol=1e-3)
    t_ti = time.perf_counter() - t7
    # same modal equations as the time integrator: without the residual compliance of the
    # modes above the basis (run_up's "auto" adds it when the basis carries the total)
    same = run_up(gs, exc, modal, ti_speeds, n_harmonics=args.harmonics,
                  residual_compliance=None)
    rms_ism = np.std(same.dte, axis=-1)
    rms_ti = ti.dte_rms
    err = np.abs(rms_ti - rms_ism) / rms_ism
    print(f"time integration (Newmark, {ovs * exc.ste_m.shape[1]} steps/period) at "
          f"{ti_speeds.tolist()} rpm: {t_ti:.2f} s, periods {ti.n_periods.tolist()}, "
          f"converged {ti.converged.tolist()}")
    print(f"  DTE rms relative difference to the spectral solution: max {err.max():.2e} "
          f"({'within' if err.max() < 0.01 else 'NOT within'} 1 %)")
    per_ti = t_ti / ti_speeds.size
    per_sp = sweep_target / speeds.size
    print(f"  per speed: time integration {per_ti:.3f} s, spectral {per_sp * 1e3:.2f} ms "
          f"-> speed-up {per_ti / per_sp:.0f}x (target >= 100x)")
    print(f"  whole sweep by time integration (extrapolated): {per_ti * speeds.size:.0f} s")
    lw = pw.lw_db[speeds > 0]
    print(f"Lw (speeds > 0) {np.nanmin(lw):.1f} .. {np.nanmax(lw):.1f} dB; waterfall max "
          f"{np.nanmax(wf):.3g} m/s^2 rms")
    from gearwhine.simulate.runup import ROUNDOFF_LEVEL, housing_relative_level

    lev = housing_relative_level(ru, modal)
    note = (" -> ROUNDING NOISE, not physics (use --model full)" if max(lev) < ROUNDOFF_LEVEL
            else "")
    print(f"housing / mesh deflection: accelerometer {lev[0]:.2e}, surface {lev[1]:.2e}{note}")


if __name__ == "__main__":
    main()
