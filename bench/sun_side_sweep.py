"""Where the sun-side critical mode falls over the plausible input shafts and bearings.

    python3 bench/sun_side_sweep.py [--out docs/img/sun_side_sweep.png] [--n 9]

Seed set (neufond2019, its bundled flexible drivetrain), lumped model (shaft bearings on
ground), the mean mesh stiffnesses of the default loaded contact at 100 N m (computed once:
the same for every point, so that only the drivetrain varies). Three sweeps:

* every input-shaft diameter scaled by ``d_factor`` (0.6-1.6: the 16 mm sun seat from 9.6 to
  25.6 mm, the 30 mm bearing seats from 18 to 48 mm) for input bearing radial stiffnesses
  3e7-1e9 N/m (ball bearings from light radial load with clearance to heavily preloaded);
* the planet support (pin + needle bearing) between 1e8 and 2e9 N/m;
* a heavier sun body (mass added with the sun's radius of gyration, 0-1.2 kg): what the sun
  side would need to reach the paper's 6300 Hz.

The sun-side critical frequency is the lowest mode whose energy ratio summed over the N sun-
planet meshes (eq. 22) is at least 0.2 (the issue's criterion for "energy mostly in the sun
meshes"); printed with that ratio, and the ring-side critical likewise (ring meshes). The
strongest sun-mesh mode (the sun's rotation against its meshes, ~16.8 kHz, summed ratio 0.86)
hardly depends on the drivetrain: the sun's own inertia sets it. Writes a PNG with the paper's
6300 Hz (sun side) and 8300 Hz (ring side) marked."""

from __future__ import annotations

import os

os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")

import argparse
import dataclasses
import time

import numpy as np

from gearwhine.simulate.drivetrain import drivetrain_params_from_gearset
from gearwhine.simulate.gearset import load_gearset
from gearwhine.simulate.lumped import lumped_params_from_gearset
from gearwhine.simulate.modal import build_modal_basis

THRESHOLD = 0.2  # summed energy ratio of a mesh family for a "critical" mode
K_MESH = None  # the excitation's mean mesh stiffnesses, N/m (set in main)


def critical(gs, dt, params=None) -> tuple[float, float, float, float]:
    src = gs if params is None else params
    b = build_modal_basis(src, model="lumped", fmax_hz=20_000.0, mean_stiffness_n_per_m=K_MESH,
                          drivetrain=dt)
    n = b.n_planets
    sun, ring = b.energy_ratio[:n].sum(axis=0), b.energy_ratio[n:].sum(axis=0)
    ks = int(np.flatnonzero(sun >= THRESHOLD)[0])
    kr = int(np.flatnonzero(ring >= THRESHOLD)[0])
    return b.freq_hz[ks], sun[ks], b.freq_hz[kr], ring[kr]


def scaled_input(dt, d_factor: float, k_bearing: float):
    sh = dt.input_shaft
    segs = tuple(dataclasses.replace(s, outer_diameter_m=s.outer_diameter_m * d_factor,
                                     inner_diameter_m=s.inner_diameter_m * d_factor)
                 for s in sh.segments)
    bearings = tuple(
        dataclasses.replace(b, stiffness=dataclasses.replace(b.stiffness,
                                                             radial_n_per_m=k_bearing))
        if b.shaft == "input" else b for b in dt.bearings)
    return dataclasses.replace(dt, input_shaft=dataclasses.replace(sh, segments=segs),
                               bearings=bearings)


def planet_support(dt, k_planet: float):
    """Pin rigid (no [planet_pin]), one planet bearing of k_planet."""
    bearings = tuple(dataclasses.replace(b, stiffness=dataclasses.replace(
        b.stiffness, radial_n_per_m=k_planet)) if b.shaft == "planet" else b
        for b in dt.bearings)
    return dataclasses.replace(dt, planet_pin=None, bearings=bearings)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--out", default="docs/img/sun_side_sweep.png")
    ap.add_argument("--n", type=int, default=9, help="diameter factors per curve")
    args = ap.parse_args()
    t0 = time.perf_counter()
    gs = load_gearset("neufond2019")
    global K_MESH
    K_MESH = lumped_params_from_gearset(gs).mesh_stiffness_n_per_m  # default contact model
    print(f"mean mesh stiffnesses: sun-planet {K_MESH[0]:.3e}, ring-planet {K_MESH[-1]:.3e} N/m")
    dt = drivetrain_params_from_gearset(gs)
    f0 = critical(gs, dt)
    print(f"bundled drivetrain: sun-side critical {f0[0]:.0f} Hz (summed sun ratio {f0[1]:.2f}), "
          f"ring-side {f0[2]:.0f} Hz (summed ring ratio {f0[3]:.2f})")
    factors = np.linspace(0.6, 1.6, args.n)
    k_list = (3e7, 1e8, 1.6e8, 3e8, 1e9)
    sun_f = np.zeros((len(k_list), factors.size))
    sun_r = np.zeros_like(sun_f)
    for i, kb in enumerate(k_list):
        for j, fac in enumerate(factors):
            f_s, r_s, _, _ = critical(gs, scaled_input(dt, fac, kb))
            sun_f[i, j], sun_r[i, j] = f_s, r_s
        print(f"input bearings {kb:.1e} N/m: sun-side critical [Hz] "
              + " ".join(f"{v:6.0f}" for v in sun_f[i])
              + f"  (d factor {factors[0]:.2f}-{factors[-1]:.2f}; summed ratio "
              f"{sun_r[i].min():.2f}-{sun_r[i].max():.2f})")
    kp_list = np.geomspace(1e8, 2e9, 7)
    ring = np.array([critical(gs, planet_support(dt, kp)) for kp in kp_list])
    for kp, row in zip(kp_list, ring, strict=True):
        print(f"planet support {kp:.2e} N/m: sun-side {row[0]:.0f} Hz ({row[1]:.2f}), ring-side "
              f"{row[2]:.0f} Hz ({row[3]:.2f})")
    # what the sun side would need: extra mass on the sun (same radius of gyration)
    p0 = lumped_params_from_gearset(gs, mean_stiffness_n_per_m=K_MESH)
    extra = np.linspace(0.0, 1.2, 7)
    added = []
    for m_add in extra:
        ms, js = p0.mass_kg["sun"], p0.inertia_over_r2_kg["sun"]
        p = dataclasses.replace(p0, mass_kg={**p0.mass_kg, "sun": ms + m_add},
                                inertia_over_r2_kg={**p0.inertia_over_r2_kg,
                                                    "sun": js * (ms + m_add) / ms})
        added.append(critical(gs, dt, p))
    added = np.array(added)
    for m_add, row in zip(extra, added, strict=True):
        print(f"sun mass +{m_add:.1f} kg: sun-side critical {row[0]:.0f} Hz ({row[1]:.2f})")
    print(f"{time.perf_counter() - t0:.1f} s")

    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(1, 3, figsize=(15, 4.4), layout="constrained")
    ax = axes[0]
    for i, kb in enumerate(k_list):
        ax.plot(16.0 * factors, sun_f[i] / 1e3, "o-", ms=3, label=f"input bearings {kb:.1e} N/m")
    ax.axhline(6.3, color="k", ls="--", lw=1)
    ax.text(16.0 * factors[0], 6.45, "paper: 6300 Hz", fontsize=8)
    ax.axhline(10.0, color="gray", ls=":", lw=1)
    ax.text(16.0 * factors[-1], 10.05, "10 kHz basis limit", fontsize=8, color="gray",
            ha="right", va="bottom")
    ax.plot([16.0], [f0[0] / 1e3], "k*", ms=12, label="bundled values (ASSUMED)")
    ax.set_xlabel("sun-seat diameter [mm] (all input-shaft diameters scaled alike)")
    ax.set_ylabel("sun-side critical mode [kHz]")
    ax.set_title("sun side: lowest mode with summed sun-mesh energy ratio >= 0.2", fontsize=9)
    ax.grid(alpha=0.3)
    ax.legend(fontsize=7)
    ax = axes[1]
    ax.semilogx(kp_list, ring[:, 2] / 1e3, "o-", ms=3, label="ring-side critical")
    ax.semilogx(kp_list, ring[:, 0] / 1e3, "s-", ms=3, label="sun-side critical")
    ax.axhline(8.3, color="k", ls="--", lw=1)
    ax.text(kp_list[0], 8.45, "paper: 8300 Hz", fontsize=8)
    ax.axhline(6.3, color="k", ls=":", lw=1)
    ax.axvline(3e8, color="gray", lw=0.8)
    ax.text(3.1e8, ax.get_ylim()[0] + 0.3, "former planet spring", fontsize=7, color="gray",
            rotation=90)
    ax.set_xlabel("planet support stiffness (pin + needle bearing) [N/m]")
    ax.set_ylabel("critical mode [kHz]")
    ax.set_title("planet side", fontsize=9)
    ax.grid(alpha=0.3, which="both")
    ax.legend(fontsize=7)
    ax = axes[2]
    ax.plot(p0.mass_kg["sun"] + extra, added[:, 0] / 1e3, "o-", ms=3)
    ax.axhline(6.3, color="k", ls="--", lw=1)
    ax.text(p0.mass_kg["sun"], 6.45, "paper: 6300 Hz", fontsize=8)
    ax.set_xlabel(f"sun gear body mass [kg] (bundled: {p0.mass_kg['sun']:.2f} kg)")
    ax.set_ylabel("sun-side critical mode [kHz]")
    ax.set_title("sun side vs a heavier sun body (same radius of gyration)", fontsize=9)
    ax.grid(alpha=0.3)
    fig.suptitle("neufond2019, lumped model with the flexible drivetrain (bearings on ground)",
                 fontsize=10)
    os.makedirs(os.path.dirname(args.out) or ".", exist_ok=True)
    fig.savefig(args.out, dpi=120)
    print(f"wrote {args.out}")


if __name__ == "__main__":
    main()
