"""Benchmark of the excitation computation (issue 3, "Performance").

Prints:

1. the wall time of ``compute_excitation`` on the seed set (6 meshes, 256 positions per mesh
   period, 20 slices, nominal torque + two torque levels for the central difference);
   target < 5 s;
2. the contact solver's time per position against scipy's generic constrained minimiser
   (SLSQP) on the same QP, with the relative difference of the solutions; target >= 20x faster
   and 1e-9 relative. Done for the perfect seed set and for a modified one (crowning, tip relief,
   planet position error) whose loaded zone must be searched.

Run: ``python3 bench/excitation.py [--scipy-positions K]``.
"""

from __future__ import annotations

import argparse
import copy
import time
import tomllib

import numpy as np

from gearwhine.simulate.contact import (
    assemble_compliance,
    build_contact_model,
    mesh_nodes,
    solve_contact,
    solve_contact_scipy,
    sun_mesh_total_force_n,
)
from gearwhine.simulate.excitation import compute_excitation
from gearwhine.simulate.gearset import bundled_gearset_path, gearset_from_dict, load_gearset


def _modified():
    with open(bundled_gearset_path("neufond2019"), "rb") as fh:
        d = copy.deepcopy(tomllib.load(fh))
    d["sun"]["modification"] = {"crowning_um": 3.0, "tip_relief_um": 4.0,
                                "tip_relief_length_mm": 1.0}
    d["planet"]["modification"] = {"crowning_um": 2.0}
    d["errors"]["planet_position_error_um"] = [0.0, 3.0, -1.0]
    return gearset_from_dict(d)


def bench_solver(gs, label: str, n_scipy: int, n_pos: int = 256, n_slices: int = 20) -> None:
    model = build_contact_model(gs, n_slices=n_slices)
    phase = np.arange(n_pos) / n_pos
    roll, ip, gap = mesh_nodes(model, phase)
    ft = sun_mesh_total_force_n(gs, model.geometry, gs.output_torque_nm)
    w = ft / (gs.n_planets * gs.face_width_m * np.array(
        [model.geometry.sun_planet.contact_ratio, model.geometry.planet_ring.contact_ratio]))
    h = assemble_compliance(model, roll, ip, w)
    solve_contact(h, gap, ip, ft, gs.n_planets)  # warm-up
    reps = 5
    t0 = time.perf_counter()
    for _ in range(reps):
        sol = solve_contact(h, gap, ip, ft, gs.n_planets)
    t_ours = (time.perf_counter() - t0) / reps / n_pos
    idx = np.linspace(0, n_pos - 1, n_scipy).astype(int)
    t_sc = []
    errs = []
    for k in idx:
        t0 = time.perf_counter()
        ref, _ = solve_contact_scipy(h[k], gap[k], ip[k], ft, gs.n_planets)
        t_sc.append(time.perf_counter() - t0)
        errs.append(np.linalg.norm(ref - sol.load_n[k]) / np.linalg.norm(sol.load_n[k]))
    t_scipy = float(np.mean(t_sc))
    n_var = int(ip[idx].sum() / n_scipy)
    print(f"[{label}] contact QP, {n_pos} positions x {2 * gs.n_planets} meshes x "
          f"{n_slices} slices (~{n_var} variables/position), {sol.n_iter} pivoting iterations")
    print(f"  ours : {t_ours * 1e3:9.4f} ms / position (batched over {n_pos} positions)")
    print(f"  scipy: {t_scipy * 1e3:9.4f} ms / position (SLSQP, preconditioned, "
          f"{n_scipy} positions)")
    print(f"  speed-up {t_scipy / t_ours:10.1f}x (target >= 20x); max relative difference of "
          f"the loads {max(errs):.2e} (target 1e-9)")


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--scipy-positions", type=int, default=4)
    args = ap.parse_args()
    gs = load_gearset("neufond2019")
    compute_excitation(gs, n_positions=16, n_slices=4)  # warm-up (imports, caches)
    times = []
    for _ in range(3):
        t0 = time.perf_counter()
        exc = compute_excitation(gs, torque_nm=100.0, n_positions=256, n_slices=20)
        times.append(time.perf_counter() - t0)
    print(f"compute_excitation(neufond2019, 100 N m, 256 positions, 20 slices, 3 torque levels): "
          f"best {min(times):.3f} s, median {np.median(times):.3f} s (target < 5 s)")
    a = exc.harmonics(6).amplitude
    print(f"  mean STE sun/ring {exc.mean_ste_m[0] * 1e6:.4f} / {exc.mean_ste_m[3] * 1e6:.4f} um,"
          f" mean stiffness {exc.mean_stiffness_n_per_m[0] / 1e6:.2f} / "
          f"{exc.mean_stiffness_n_per_m[3] / 1e6:.2f} N/um, H6/H1 "
          f"{a[0, 5] / a[0, 0]:.3f} / {a[3, 5] / a[3, 0]:.3f}")
    t0 = time.perf_counter()
    compute_excitation(_modified(), torque_nm=100.0, n_positions=256, n_slices=20)
    print(f"  modified set (crowning, tip relief, position error): "
          f"{time.perf_counter() - t0:.3f} s")
    bench_solver(gs, "seed set, perfect", args.scipy_positions)
    bench_solver(_modified(), "modified set", args.scipy_positions)


if __name__ == "__main__":
    main()
