"""``gearwhine gearset show`` and ``gearwhine excitation``: gear-set geometry and mesh excitations.

``gearwhine gearset show FILE [--speed-rpm R] [--json]`` prints geometry, contact ratios,
frequencies at input speed R, mesh phases and the phasing class. ``gearwhine excitation FILE
--torque-nm T --out EXC.h5 [--positions P] [--slices S] [--plot DIR]`` computes the STE and
mesh stiffness of all meshes, stores them (HDF5) and optionally plots them. FILE is a gear-set
TOML file or the name of a bundled set (``neufond2019``).
"""

from __future__ import annotations

import json
import math
import sys
from pathlib import Path

__all__ = ["register", "gearset_summary", "harmonic_content_lines"]


def register(sub) -> None:
    """Add the ``gearset`` and ``excitation`` sub-commands."""
    p = sub.add_parser("gearset", help="gear-set geometry, frequencies and mesh phasing")
    gsub = p.add_subparsers(dest="gearset_command", metavar="ACTION")
    show = gsub.add_parser("show", help="geometry, contact ratios, frequencies, phases")
    show.add_argument("file", metavar="FILE", help="gear-set TOML file or bundled name "
                      "(e.g. neufond2019)")
    show.add_argument("--speed-rpm", type=float, default=None,
                      help="input (sun) speed in rpm (default: the set's input_speed_rpm)")
    show.add_argument("--json", action="store_true", help="print JSON")
    show.set_defaults(func=_show)
    p.set_defaults(func=_gearset_help, _parser=p)

    e = sub.add_parser("excitation", help="STE and mesh stiffness of all meshes (HDF5, plots)")
    e.add_argument("file", metavar="FILE", help="gear-set TOML file or bundled name")
    e.add_argument("--torque-nm", type=float, required=True, help="output (carrier) torque, N m")
    e.add_argument("--out", required=True, metavar="EXC.h5", help="output HDF5 file")
    e.add_argument("--positions", type=_positions, default=None,
                   help="sun positions per mesh period, or 'auto' (doubled until STE "
                        "harmonics 1..[model] n_harmonics_converged change < "
                        "harmonic_tolerance); default: the set's [model] value, 256")
    e.add_argument("--slices", type=int, default=None,
                   help="slices across the face width (default: [model] value, 20)")
    e.add_argument("--contact", choices=("extended", "theoretical"), default=None,
                   help="contact beyond the theoretical path (default: [model] contact)")
    e.add_argument("--body-coupling", choices=("sector", "none"), default=None,
                   help="adjacent teeth coupled through the body by a sector FE model "
                        "(default: [model] body_coupling; cached in the gearwhine cache "
                        "folder, see gearwhine cache info)")
    e.add_argument("--plot", metavar="DIR", default=None, help="write PNG plots to DIR")
    e.set_defaults(func=_excitation)


def _positions(text: str):
    """``--positions``: an integer or ``auto``."""
    import argparse

    if text == "auto":
        return "auto"
    try:
        return int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"{text!r} must be an integer or 'auto'") from None


def _gearset_help(args) -> int:
    args._parser.print_help(sys.stderr)
    return 2


def gearset_summary(gs, speed_rpm: float | None = None) -> dict:
    """The JSON document of ``gearwhine gearset show`` (issue 3 contract keys first)."""
    from gearwhine.simulate.geometry import compute_geometry, kinematics
    from gearwhine.simulate.phasing import mesh_phases

    geo = compute_geometry(gs)
    kin = kinematics(gs, speed_rpm)
    ph = mesh_phases(gs, geo)
    sp, pr = geo.sun_planet, geo.planet_ring

    def mm(x: float) -> float:
        return round(x * 1e3, 9)

    return {
        "operating_pressure_angle_deg": {
            "sun_planet": math.degrees(sp.operating_pressure_angle_rad),
            "planet_ring": math.degrees(pr.operating_pressure_angle_rad),
        },
        "contact_ratio": {"sun_planet": sp.contact_ratio, "planet_ring": pr.contact_ratio},
        "carrier_frequency_hz": kin.carrier_frequency_hz,
        "mesh_frequency_hz": kin.mesh_frequency_hz,
        "planet_pass_frequency_hz": kin.planet_pass_frequency_hz,
        "planet_phase": {"sun": [float(x) for x in ph.sun], "ring": [float(x) for x in ph.ring]},
        "phasing": ph.phasing,
        "name": gs.name,
        "input_speed_rpm": kin.input_speed_rpm,
        "sun_frequency_hz": kin.sun_frequency_hz,
        "planet_spin_frequency_hz": kin.planet_spin_frequency_hz,
        "planet_spin_relative_hz": kin.planet_spin_relative_hz,
        "n_planets": gs.n_planets,
        "planet_angles_deg": [math.degrees(a) for a in gs.planet_angles_rad],
        "teeth": {"sun": gs.sun.teeth, "planet": gs.planet.teeth, "ring": gs.ring.teeth},
        "profile_shift": {g.role: g.profile_shift for g in (geo.sun, geo.planet, geo.ring)},
        "base_radius_mm": {g.role: mm(g.base_radius_m) for g in (geo.sun, geo.planet, geo.ring)},
        "tip_diameter_mm": {g.role: mm(2 * g.tip_radius_m)
                            for g in (geo.sun, geo.planet, geo.ring)},
        "root_diameter_mm": {g.role: mm(2 * g.root_radius_m)
                             for g in (geo.sun, geo.planet, geo.ring)},
        "path_of_contact_mm": {"sun_planet": mm(sp.path_length_m),
                               "planet_ring": mm(pr.path_length_m)},
        "overlap_ratio": sp.overlap_ratio,
        "base_pitch_mm": mm(geo.base_pitch_m),
        "center_distance_mm": mm(geo.center_distance_m),
        "sun_to_ring_phase": ph.sun_to_ring,
    }


def _show(args) -> int:
    from gearwhine.simulate.gearset import load_gearset

    gs = load_gearset(args.file)
    from gearwhine.simulate.modal import housing_params_from_gearset

    # [housing] is passed through by load_gearset and read only by the full model: a typo
    # there (support = "flang") is reported here, where the file is checked, not silently kept
    housing_params_from_gearset(gs)
    if args.speed_rpm is not None and not (math.isfinite(args.speed_rpm) and args.speed_rpm > 0):
        raise ValueError(f"--speed-rpm={args.speed_rpm!r} must be > 0")
    d = gearset_summary(gs, args.speed_rpm)
    if args.json:
        print(json.dumps(d, indent=2))
        return 0
    t = d["teeth"]
    print(f"gear set {d['name']}: Zs={t['sun']} Zp={t['planet']} Zr={t['ring']}, "
          f"N={d['n_planets']} planets at {', '.join(f'{a:g}' for a in d['planet_angles_deg'])}"
          " deg")
    x = d["profile_shift"]
    print(f"  centre distance {d['center_distance_mm']:g} mm, profile shifts x_s={x['sun']:.4f} "
          f"x_p={x['planet']:.4f} x_r={x['ring']:.4f}")
    for role in ("sun", "planet", "ring"):
        print(f"  {role:6s} base radius {d['base_radius_mm'][role]:.4f} mm, tip diameter "
              f"{d['tip_diameter_mm'][role]:.4f} mm, root diameter "
              f"{d['root_diameter_mm'][role]:.4f} mm")
    for k in ("sun_planet", "planet_ring"):
        print(f"  {k:11s} alpha_w {d['operating_pressure_angle_deg'][k]:.4f} deg, path "
              f"{d['path_of_contact_mm'][k]:.4f} mm, contact ratio {d['contact_ratio'][k]:.4f}")
    print(f"  base pitch {d['base_pitch_mm']:.4f} mm, overlap ratio {d['overlap_ratio']:.4f}")
    print(f"  at {d['input_speed_rpm']:g} rpm: sun {d['sun_frequency_hz']:.4g} Hz, carrier "
          f"{d['carrier_frequency_hz']:.6g} Hz, mesh {d['mesh_frequency_hz']:.6g} Hz, planet pass "
          f"{d['planet_pass_frequency_hz']:.6g} Hz, planet spin {d['planet_spin_frequency_hz']:.6g}"
          f" Hz (relative to carrier {d['planet_spin_relative_hz']:.6g} Hz)")
    ps = d["planet_phase"]
    print(f"  planet phases (mesh periods) sun {[round(v, 6) for v in ps['sun']]} ring "
          f"{[round(v, 6) for v in ps['ring']]}; sun-to-ring {d['sun_to_ring_phase']:.6f}; "
          f"phasing {d['phasing']}")
    return 0


def _excitation(args) -> int:
    from gearwhine.commands._progress import Progress
    from gearwhine.io.excitation_h5 import write_excitation
    from gearwhine.simulate.excitation import compute_excitation
    from gearwhine.simulate.gearset import load_gearset

    gs = load_gearset(args.file)
    if not (math.isfinite(args.torque_nm) and args.torque_nm > 0):
        raise ValueError(f"--torque-nm={args.torque_nm!r} must be > 0")
    if isinstance(args.positions, int) and args.positions < 8:
        raise ValueError(f"--positions={args.positions} must be >= 8")
    if args.slices is not None and not 1 <= args.slices <= 400:
        raise ValueError(f"--slices={args.slices} must be in [1, 400]")
    out = Path(args.out)
    if out.parent and not out.parent.exists():
        raise ValueError(f"--out {out}: folder {out.parent} does not exist")
    from gearwhine.commands._outputs import check_outputs

    check_outputs(folders=[("--plot", args.plot)])
    import warnings

    from gearwhine.io.sector_cache import sector_influence_cached
    from gearwhine.simulate.excitation import UnloadedPlanetWarning

    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always", UnloadedPlanetWarning)
        exc = compute_excitation(gs, torque_nm=args.torque_nm, n_positions=args.positions,
                                 n_slices=args.slices, progress=Progress("excitation"),
                                 contact=args.contact, body_coupling=args.body_coupling,
                                 body_influence=sector_influence_cached)
    for w in caught:  # an unloaded planet: one line each, as `gearwhine simulate` says it
        if issubclass(w.category, UnloadedPlanetWarning):
            print(f"gearwhine excitation: warning: {w.message}", file=sys.stderr)
        else:
            warnings.warn_explicit(w.message, w.category, w.filename, w.lineno)
    write_excitation(out, exc)
    n = exc.n_planets
    h = exc.harmonics(6)
    d = exc.diagnostics
    print(f"excitation of {gs.name} at {exc.torque_nm:g} N m -> {out}")
    print(f"  contact {d.get('contact')}, body coupling {d.get('body_coupling')}, "
          f"{exc.n_positions} positions, {exc.load_distribution_n.shape[-1]} slices")
    loaded = exc.loaded_meshes
    for j in range(exc.n_meshes):
        kind = "sun-planet" if j < n else "ring-planet"
        if not loaded[j]:
            # an unloaded planet's mesh: no contact anywhere, so its approach (STE) is not
            # defined by the contact and the dynamics give it no spring; printing the solver's
            # placeholder as an STE would be a wrong number
            print(f"  mesh {j} ({kind} {j % n}): separated, carries no load at "
                  f"{exc.torque_nm:g} N m (no STE, no mesh spring)")
            continue
        amps = " ".join(f"{a * 1e9:.1f}" for a in h.amplitude[j])
        print(f"  mesh {j} ({kind} {j % n}): mean STE {exc.mean_ste_m[j] * 1e6:.4f} um, mean "
              f"stiffness {exc.mean_stiffness_n_per_m[j] / 1e6:.2f} N/um, mean load "
              f"{exc.load_n[j].mean():.2f} N, STE H1..H6 [nm] {amps}")
    for line in harmonic_content_lines(exc):
        print(line)
    print(f"  load sharing {[round(float(v), 6) for v in exc.load_sharing]}")
    if args.plot:
        written = _plots(exc, Path(args.plot), gs.name)
        for p in written:
            print(f"  wrote {p}")
    return 0


def harmonic_content_lines(exc) -> list[str]:
    """The STE harmonic content printed by ``gearwhine excitation``: rms amplitude per band of
    mesh harmonics (sun-planet and ring-planet mesh of the first loaded planet), the bands'
    share of the fluctuation, the extended-contact length and the sampling criterion."""
    import numpy as np

    n = exc.n_planets
    loaded = exc.loaded_meshes
    hmax = exc.n_positions // 2 - 1
    h = exc.harmonics(hmax).amplitude
    bands = [(1, 1), (2, 10), (11, 20), (21, 60), (61, 100), (101, hmax)]
    out = ["  STE harmonic content (rms amplitude of each band of mesh harmonics, nm; share of "
           "the fluctuation power):"]
    for first, kind in ((0, "sun-planet"), (n, "ring-planet")):
        ok = np.flatnonzero(loaded[first:first + n])
        if ok.size == 0:
            out.append(f"    {kind}: every mesh separated")
            continue
        j = first + int(ok[0])
        if ok[0] != 0:
            kind = f"{kind} (planet {ok[0]}; planet 0 separated)"
        tot = float(np.sum(h[j] ** 2)) or 1.0
        cells = []
        for a, b in bands:
            if a > hmax:
                continue
            bb = min(b, hmax)
            pw = float(np.sum(h[j, a - 1:bb] ** 2))
            lab = f"H{a}" if a == bb else f"H{a}-{bb}"
            cells.append(f"{lab} {np.sqrt(pw) * 1e9:.2f} ({100 * pw / tot:.1f} %)")
        out.append(f"    {kind}: " + ", ".join(cells))
    d = exc.diagnostics
    ext = d.get("extended_contact_m")
    if ext is not None:
        out.append(f"  extended contact beyond the theoretical path: sun-planet "
                   f"{ext[0] * 1e3:.3f} mm, planet-ring {ext[1] * 1e3:.3f} mm")
    if "sampling_change" in d:
        out.append(f"  sampling: {exc.n_positions} positions (auto); STE H1..H"
                   f"{d['n_harmonics_converged']} change {100 * d['sampling_change']:.2f} % "
                   f"between {d['n_positions_checked']} and {exc.n_positions} positions "
                   f"(criterion {100 * d['harmonic_tolerance']:g} %: "
                   f"{'met' if d['sampling_converged'] else 'NOT met'})")
    else:
        out.append(f"  sampling: {exc.n_positions} positions (fixed; --positions auto checks "
                   "the harmonics' convergence)")
    return out


def _plots(exc, folder: Path, name: str) -> list[Path]:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    import numpy as np

    folder.mkdir(parents=True, exist_ok=True)
    n = exc.n_planets
    ph = exc.mesh_phase
    labels = [f"sun-planet {j}" if j < n else f"ring-planet {j - n}" for j in range(exc.n_meshes)]
    styles = ["-", "--", ":", "-.", (0, (5, 1)), (0, (1, 1))]
    colors = ["C0"] * n + ["C3"] * n
    written = []

    def _curves(y, ylabel, fname, title):
        fig, ax = plt.subplots(figsize=(8, 4.5))
        for j in range(exc.n_meshes):
            ax.plot(ph, y[j], color=colors[j], ls=styles[(j % n) % len(styles)], label=labels[j])
        ax.set_xlabel("sun position [mesh periods]")
        ax.set_ylabel(ylabel)
        ax.set_title(title)
        ax.grid(alpha=0.3)
        ax.legend(fontsize=8, ncol=2)
        fig.tight_layout()
        path = folder / fname
        fig.savefig(path, dpi=110)
        plt.close(fig)
        written.append(path)

    sep = ~exc.loaded_meshes
    for j in np.flatnonzero(sep):
        labels[j] += " (separated: no STE)"
    _curves(np.where(sep[:, None], np.nan, exc.ste_m * 1e6), "STE [um]", "ste.png",
            f"{name}: static transmission error at {exc.torque_nm:g} N m")
    _curves(exc.k_mesh_n_per_m / 1e6, "mesh stiffness [N/um]", "stiffness.png",
            f"{name}: mesh stiffness dF/dSTE (eq. 19)")

    hs = exc.harmonics(10, "ste")
    hk = exc.harmonics(10, "stiffness")
    fig, axes = plt.subplots(1, 2, figsize=(10, 4.2))
    width = 0.8 / exc.n_meshes
    for j in range(exc.n_meshes):
        off = (j - exc.n_meshes / 2 + 0.5) * width
        axes[0].bar(hs.order + off, np.where(sep[j], 0.0, hs.amplitude[j] * 1e9), width,
                    color=colors[j],
                    alpha=0.5 + 0.5 * (j % n == 0), label=labels[j])
        axes[1].bar(hk.order + off, hk.amplitude[j] / 1e6, width, color=colors[j],
                    alpha=0.5 + 0.5 * (j % n == 0), label=labels[j])
    axes[0].set_ylabel("STE harmonic amplitude [nm]")
    axes[1].set_ylabel("stiffness harmonic amplitude [N/um]")
    for ax in axes:
        ax.set_xlabel("harmonic of the mesh frequency")
        ax.set_xticks(hs.order)
        ax.grid(alpha=0.3, axis="y")
    axes[0].legend(fontsize=7, ncol=2)
    fig.suptitle(f"{name}: spectra H1..H10")
    fig.tight_layout()
    path = folder / "spectra.png"
    fig.savefig(path, dpi=110)
    plt.close(fig)
    written.append(path)

    fig, axes = plt.subplots(1, 2, figsize=(10, 4.2), gridspec_kw={"width_ratios": [2, 1]})
    for j in range(exc.n_meshes):
        axes[0].plot(ph, exc.load_n[j], color=colors[j], ls=styles[(j % n) % len(styles)],
                     label=labels[j])
    axes[0].set_xlabel("sun position [mesh periods]")
    axes[0].set_ylabel("mesh load F_j [N]")
    axes[0].ticklabel_format(axis="y", useOffset=False)
    lo, hi = float(exc.load_n.min()), float(exc.load_n.max())
    pad = max(0.05 * (hi - lo), 0.02 * max(abs(hi), 1e-9))
    axes[0].set_ylim(lo - pad, hi + pad)
    axes[0].grid(alpha=0.3)
    axes[0].legend(fontsize=7, ncol=2)
    axes[1].bar(np.arange(n), exc.load_sharing, color="C2")
    axes[1].axhline(1.0 / n, color="k", lw=0.8, ls="--", label="1/N")
    axes[1].set_xlabel("planet")
    axes[1].set_ylabel("load share")
    axes[1].set_xticks(np.arange(n))
    axes[1].legend(fontsize=8)
    fig.suptitle(f"{name}: mesh loads and load sharing at {exc.torque_nm:g} N m")
    fig.tight_layout()
    path = folder / "load_sharing.png"
    fig.savefig(path, dpi=110)
    plt.close(fig)
    written.append(path)
    return written
