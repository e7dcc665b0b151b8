"""``gearwhine simulate``: the whole whine chain over a speed sweep → SIM.h5 (+ plots, recording).

``gearwhine simulate FILE --speeds-rpm 100:3000:10 --torque-nm T --out SIM.h5 [--plot DIR]
[--recording REC.h5 [--duration-s D]] [--modulation transfer|window]``: excitation (STE, mesh
stiffness) → modal basis → stationary responses by the iterative spectral method → housing
acceleration waterfall at a fixed sensor (planets moving past it through the housing's
fixed-frame transfer, or eq. 30-32's windows) → sound power. FILE is a gear-set TOML file or a
bundled name (``neufond2019``).
"""

from __future__ import annotations

import math
import sys
from pathlib import Path

__all__ = ["register", "add_modulation_options", "check_modulation_args",
           "load_transfer_option", "modulation_label"]


def register(sub) -> None:
    """Add the ``simulate`` sub-command."""
    p = sub.add_parser(
        "simulate", help="excitation → modes → spectral solver → housing waterfall, Lw (SIM.h5)")
    p.add_argument("file", metavar="FILE", help="gear-set TOML file or bundled name")
    p.add_argument("--speeds-rpm", required=True, metavar="START:STOP:STEP",
                   help="input (sun) speeds, rpm: START:STOP:STEP (START > STOP: a run-down, "
                   "e.g. 3000:300:10), a comma list, or one value")
    p.add_argument("--torque-nm", type=float, required=True, help="output (carrier) torque, N m")
    p.add_argument("--out", required=True, metavar="SIM.h5", help="output HDF5 file")
    p.add_argument("--plot", metavar="DIR", default=None, help="write PNG plots to DIR")
    p.add_argument("--recording", metavar="REC.h5", default=None,
                   help="also write the simulated housing acceleration + 1/rev sun tacho as a "
                        "continuous recording (gearwhine HDF5 layout; also stored in SIM.h5 "
                        "under /recording)")
    p.add_argument("--duration-s", type=float, default=None,
                   help="recording length: the sweep's duration (default 30 s) or, for one "
                        "speed, the constant-speed length (default 10 s)")
    p.add_argument("--sample-rate-hz", type=float, default=25_600.0,
                   help="recording sample rate (default 25600)")
    p.add_argument("--model", choices=("lumped", "full"), default="full",
                   help="modal model: lumped gear set, or gear set + FE housing (default)")
    p.add_argument("--fmax-hz", type=float, default=10_000.0,
                   help="top of the response band: waterfall, mesh harmonics, housing transfer "
                   "(default 10000); the modal basis keeps every mode below --basis-fmax-hz")
    p.add_argument("--basis-fmax-hz", type=float, default=None,
                   help="modal basis cut-off, Hz (default 1.5 x --fmax-hz: modes just above "
                   "the band still respond inside it; give --fmax-hz here for the old basis)")
    p.add_argument("--harmonics", type=int, default=None,
                   help="mesh harmonics P of the spectral solver (default: those below "
                        "--fmax-hz at the lowest speed, at most 128; with --positions N: "
                        "N // 2)")
    p.add_argument("--positions", type=int, default=None,
                   help="sun positions per mesh period for the excitation (default: chosen "
                        "so that the STE harmonics the response uses are converged to 2 %%, "
                        "see docs/excitation.md)")
    p.add_argument("--method", choices=("gmres", "ism", "direct"), default="gmres",
                   help="spectral solver: Krylov (default), plain ISM fixed point, dense")
    p.add_argument("--stability", choices=("hill", "floquet", "none"), default="hill",
                   help="stability check of the stationary response (default hill)")
    add_modulation_options(p)
    p.add_argument("--sensor-angle-deg", type=float, default=0.0,
                   help="angular position of the housing accelerometer (default 0)")
    p.add_argument("--sensor-axial-mm", type=float, default=None,
                   help="accelerometer axial position from the input face, mm (default: the "
                        "ring's face-width centre; --modulation transfer)")
    p.add_argument("--sensor-direction", default="radial",
                   help="accelerometer direction: radial (default), tangential, axial, x, y")
    p.add_argument("--freq-resolution-hz", type=float, default=5.0,
                   help="waterfall bin width (default 5 Hz)")
    p.add_argument("--no-cache", action="store_true",
                   help="recompute the excitation and the modal basis instead of reading them "
                   "from the cache of model results (gearwhine cache info)")
    p.set_defaults(func=_run)


def add_modulation_options(p) -> None:
    """``--modulation transfer|window``, ``--window-width``, ``--transfer``: the one planet-pass
    model option set, with the same defaults, for simulate, compare and demo."""
    p.add_argument("--modulation", choices=("transfer", "window"), default="transfer",
                   help="planet-pass model: 'transfer' (default) = planets moving past the "
                        "sensor through the housing's fixed-frame transfer H_s(theta, f); "
                        "'window' = eq. 30-32 literally (Hann windows on the housing points "
                        "in front of the planets)")
    p.add_argument("--window-width", type=float, default=1.0,
                   help="with --modulation window: Hann window length in units of "
                        "T_carrier/N (default 1, eq. 31-32 literally)")
    p.add_argument("--transfer", metavar="FRF.h5", default=None,
                   help="with --modulation transfer: your own housing FRFs H_s(theta, f) "
                        "(gearwhine.io.transfer_h5 schema) instead of the built-in FE")
    p.add_argument("--transfer-sensor", metavar="NAME", default=None,
                   help="sensor of the --transfer table to use (default: its first)")
    p.add_argument("--housing-frf", action="store_true",
                   help="with --modulation transfer: the FE housing alone's FRFs at 36 ring "
                        "angles (the physical transfer of a housing that is not axisymmetric, "
                        "e.g. feet; one more eigen-solution)")


def check_modulation_args(args, n_planets: int | None) -> None:
    """One-line errors for inconsistent modulation options (width checked against N if known)."""
    from gearwhine.errors import GearwhineInputError

    w = args.window_width
    if not (math.isfinite(w) and w > 0):
        raise GearwhineInputError(f"--window-width={w} must be > 0")
    if n_planets is not None and w > n_planets:
        raise GearwhineInputError(f"--window-width={w} must be <= the number of planets "
                                  f"({n_planets})")
    if args.modulation != "transfer" and (args.transfer or args.transfer_sensor
                                          or getattr(args, "housing_frf", False)):
        raise GearwhineInputError("--transfer / --transfer-sensor / --housing-frf need "
                                  "--modulation transfer")
    if args.transfer and getattr(args, "housing_frf", False):
        raise GearwhineInputError("give either --transfer FRF.h5 or --housing-frf")


def load_transfer_option(args, name: str = "housing"):
    """The --transfer table's path for one sensor, renamed ``name``; None without --transfer."""
    if not getattr(args, "transfer", None):
        return None
    import dataclasses

    from gearwhine.io.transfer_h5 import read_transfer_table

    tr = read_transfer_table(args.transfer)
    i = 0 if args.transfer_sensor is None else tr.sensor_index(args.transfer_sensor)
    return dataclasses.replace(tr, sensor_names=(name,), table=tr.table[[i]])


def modulation_label(modulation: str, window_width: float, transfer_source: str | None) -> str:
    """The sentence reports use to say which planet-pass model produced a result."""
    if modulation == "window":
        return (f"window: eq. 30-32 Hann windows {window_width:g} T_c/N wide on the housing "
                "points in front of the planets")
    return ("transfer: planets moving past the fixed sensor through the housing's transfer "
            "H_s(theta, f), " + (transfer_source or "built-in from the modal basis"))


def _positive(name: str, v: float | None) -> None:
    from gearwhine.errors import GearwhineInputError

    if v is not None and not (math.isfinite(v) and v > 0):
        raise GearwhineInputError(f"--{name}={v} must be > 0")


def _run(args) -> int:
    import numpy as np

    from gearwhine.commands._progress import Progress, cache_logger
    from gearwhine.errors import GearwhineInputError
    from gearwhine.io.cache import cached_excitation, cached_modal_basis
    from gearwhine.simulate.gearset import resolve_gearset
    from gearwhine.simulate.runup import (
        acoustic_setup,
        parse_speeds_rpm,
        simulate_whine,
        synthesize_run,
    )

    for name in ("torque-nm", "duration-s", "sample-rate-hz", "fmax-hz", "freq-resolution-hz"):
        _positive(name, getattr(args, name.replace("-", "_")))
    from gearwhine.simulate.runup import basis_fmax_hz

    f_basis = basis_fmax_hz(args.fmax_hz, args.basis_fmax_hz)   # checked before any work
    if args.harmonics is not None and args.harmonics < 1:
        raise GearwhineInputError(f"--harmonics={args.harmonics} must be >= 1")
    if args.duration_s is not None and args.recording is None:
        raise GearwhineInputError("--duration-s needs --recording")
    if args.positions is not None and args.positions < 8:
        raise GearwhineInputError(f"--positions={args.positions} must be >= 8")
    if args.positions is None and args.harmonics is not None and args.harmonics > 128:
        raise GearwhineInputError(f"--harmonics={args.harmonics} must be <= 128 without "
                                  "--positions (give --positions N >= 2 x harmonics)")
    if args.positions is not None and args.harmonics is not None and \
            args.harmonics > args.positions // 2:
        raise GearwhineInputError(f"--harmonics={args.harmonics} must be <= --positions // 2 = "
                                  f"{args.positions // 2}")
    speeds = parse_speeds_rpm(args.speeds_rpm)
    gs = resolve_gearset(args.file)
    # a run-down is solved on the ascending grid (stationary responses do not depend on the
    # sweep direction), stored ascending in SIM.h5, and synthesised as a run-down recording
    rundown = speeds.size > 1 and speeds[0] > speeds[-1]
    speeds = np.sort(speeds) if rundown else speeds
    check_modulation_args(args, gs.n_planets)
    from gearwhine.simulate.housing import direction_vector

    direction_vector(args.sensor_direction, 0.0)  # one-line error for a bad direction
    axial_m = None if args.sensor_axial_mm is None else 1e-3 * args.sensor_axial_mm
    if axial_m is not None and not math.isfinite(axial_m):
        raise GearwhineInputError(f"--sensor-axial-mm={args.sensor_axial_mm} must be finite")
    byo = load_transfer_option(args)
    if args.housing_frf:
        from gearwhine.simulate.transfer import housing_frf_transfer

        byo = housing_frf_transfer(gs, [("housing", args.sensor_angle_deg, axial_m,
                                         args.sensor_direction)], fmax_hz=args.fmax_hz)
    args.modulation_description = modulation_label(
        args.modulation, args.window_width, None if byo is None else byo.source)
    out = Path(args.out)
    if not out.parent.exists():
        raise GearwhineInputError(f"--out {out}: directory {out.parent} does not exist")
    from gearwhine.commands._outputs import check_outputs

    check_outputs(files=[("--recording", args.recording)], folders=[("--plot", args.plot)])
    from gearwhine.io.sector_cache import sector_influence_cached

    positions, n_conv = args.positions, None
    if positions is None:   # converge every STE harmonic the response uses (as the demo)
        from gearwhine.simulate.runup import converged_sampling

        positions, n_conv, h = converged_sampling(gs, speeds, args.fmax_hz, args.harmonics)
        if args.harmonics is None:
            args.harmonics = h
    use_cache = not args.no_cache
    import warnings

    from gearwhine.simulate.excitation import UnloadedPlanetWarning

    with warnings.catch_warnings(record=True) as caught_exc:
        warnings.simplefilter("always", UnloadedPlanetWarning)
        exc = cached_excitation(gs, torque_nm=args.torque_nm, n_positions=positions,
                                progress=Progress("excitation"), n_harmonics_converged=n_conv,
                                body_influence=sector_influence_cached, enabled=use_cache,
                                on_event=cache_logger("simulate"))
    for w in caught_exc:  # an unloaded planet: one line, and the chain runs on
        if issubclass(w.category, UnloadedPlanetWarning):
            print(f"gearwhine simulate: warning: {w.message}", file=sys.stderr)
        else:
            warnings.warn_explicit(w.message, w.category, w.filename, w.lineno)
    sensor = ("housing", args.sensor_angle_deg, axial_m, args.sensor_direction)
    modal = cached_modal_basis(gs, mean_stiffness_n_per_m=exc.mean_stiffness_n_per_m,
                               model=args.model, fmax_hz=f_basis, sensors=[sensor],
                               progress=Progress("modes") if args.model == "full" else None,
                               enabled=use_cache, on_event=cache_logger("simulate"))
    ac = acoustic_setup(gs)
    import warnings

    from gearwhine.simulate.runup import HousingRoundoffWarning

    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always", HousingRoundoffWarning)
        whine = simulate_whine(
            gs, exc, modal, speeds, critical_hz=ac["critical_hz"], n_harmonics=args.harmonics,
            method=args.method, stability=args.stability, window_width=args.window_width,
            sensor_angle_rad=math.radians(args.sensor_angle_deg), modulation=args.modulation,
            sensor_axial_position_m=axial_m, sensor_direction=args.sensor_direction,
            transfers=None if byo is None else [byo],
            freq_resolution_hz=args.freq_resolution_hz, fmax_hz=args.fmax_hz,
            radiation_model=ac["model"], radiation_exponent=ac["exponent"],
            progress=Progress("sweep"))
    for w in caught:
        if issubclass(w.category, HousingRoundoffWarning):
            print(f"gearwhine simulate: warning: {w.message}", file=sys.stderr)
        else:  # not ours: let it through unchanged
            warnings.warn_explicit(w.message, w.category, w.filename, w.lineno)
    ru = whine.runup
    rec = None
    if args.recording is not None:
        dur = args.duration_s if args.duration_s is not None else (
            10.0 if speeds.size == 1 else 30.0)
        run = synthesize_run(_reversed(whine) if rundown else whine, gs, duration_s=dur,
                             sample_rate_hz=args.sample_rate_hz)
        rec = _recording(run, args, gs)
    from gearwhine.io.simulation_h5 import Simulation, write_simulation

    bad = ~ru.good
    lw = np.where(bad, np.nan, whine.power.lw_db)
    lwh = np.where(bad[:, None], np.nan, whine.power.lw_harmonic_db)
    wf = np.where(bad[:, None], np.nan, whine.waterfall)
    meta = {
        "gearset_source": str(gs.source), "torque_nm": args.torque_nm, "model": args.model,
        "fmax_hz": args.fmax_hz, "basis_fmax_hz": f_basis, "n_modes": int(modal.n_modes),
        "method": args.method,
        "stability": args.stability, "window_width": args.window_width,
        "modulation": args.modulation, "dte_basis": whine.dte_basis,
        "modulation_description": args.modulation_description,
        "sensor_axial_position_m": float("nan") if axial_m is None else axial_m,
        "sensor_direction": args.sensor_direction,
        "sensor_angle_deg": args.sensor_angle_deg, "critical_frequency_hz": ac["critical_hz"],
        "n_positions": int(exc.ste_m.shape[1]), "n_harmonics": int(ru.harmonic.max()),
        "residual_compliance": "auto (static compliance of the modes above f_max)"
        if getattr(modal, "mesh_compliance_m_per_n", None) is not None else "none",
        "sweep": "run-down" if rundown else "run-up",
        "radiation_model": ac["model"], "radiation_exponent": ac["exponent"],
        "radiating_thickness_m": ac["thickness_m"], "air_density_kg_m3": 1.2,
        "sound_speed_m_s": 343.0, "freq_resolution_hz": args.freq_resolution_hz,
        "n_unconverged": int((~ru.converged).sum()), "n_unstable": int((~ru.stable).sum()),
        # housing motion / mesh deflection: below 1e-9 the waterfall and Lw are rounding noise
        "housing_relative_level": float(whine.housing_level[0]),
        "surface_relative_level": float(whine.housing_level[1]),
    }
    sim = Simulation(
        speed_rpm=ru.speed_rpm, mesh_frequency_hz=ru.mesh_frequency_hz,
        carrier_frequency_hz=ru.carrier_frequency_hz, freq_hz=whine.freq_hz,
        waterfall={"housing": wf}, lw_db=lw, harmonic=ru.harmonic, lw_harmonic_db=lwh,
        dte_harmonics=ru.dte_harmonics, converged=ru.converged, stable=ru.stable,
        n_iter=ru.n_iter, excitation=exc, modal=modal, gearset_name=gs.name, metadata=meta)
    write_simulation(out, sim, recording=rec)
    if rec is not None:
        from gearwhine.io import write_recording

        write_recording(args.recording, rec)
    if args.plot:
        _plots(Path(args.plot), whine, gs)
    n_bad_c = int((~ru.converged).sum())
    n_bad_s = int((~ru.stable).sum())
    print(f"{out}: modulation {meta['modulation_description']}", file=sys.stderr)
    print(f"{out}: {speeds.size} speeds, {modal.n_modes} modes, "
          f"{n_bad_c} unconverged, {n_bad_s} unstable; Lw max {np.nanmax(lw):.1f} dB")
    if n_bad_c or n_bad_s:
        bad_rpm = ", ".join(f"{s:g}" for s in ru.speed_rpm[bad][:10])
        print(f"gearwhine simulate: warning: unconverged/unstable speeds (rpm): {bad_rpm}"
              + (" ..." if bad.sum() > 10 else ""), file=sys.stderr)
    return 0


def _reversed(whine):
    """The sweep record in descending speed order (a run-down for :func:`synthesize_run`)."""
    import dataclasses

    import numpy as np

    ru = whine.runup
    n = ru.speed_rpm.size

    def flip(obj):
        kw = {}
        for f in dataclasses.fields(obj):
            v = getattr(obj, f.name)
            if isinstance(v, np.ndarray) and v.ndim >= 1 and v.shape[0] == n:
                kw[f.name] = v[::-1]
        return dataclasses.replace(obj, **kw)

    # synthesize_run reads the sweep from whine.runup only
    return dataclasses.replace(whine, runup=flip(ru))


def _recording(run, args, gs):
    from gearwhine.io.recording import Channel, Recording, Sensor

    acc = Channel(name="housing", unit="m/s^2", quantity="acceleration", data=run.acceleration,
                  sensor=Sensor(angle_deg=float(args.sensor_angle_deg),
                                axial_position_m=(None if args.sensor_axial_mm is None
                                                  else 1e-3 * args.sensor_axial_mm),
                                direction=args.sensor_direction),
                  metadata={"simulated": True})
    tacho = Channel(name="tacho", unit="V", quantity="tacho", data=run.tacho_v,
                    pulses_per_rev=1, metadata={"shaft": "sun (input)", "simulated": True})
    rpm = Channel(name="speed_rpm", unit="rpm", quantity="rpm", data=run.speed_rpm,
                  metadata={"shaft": "sun (input)", "simulated": True})
    return Recording(sample_rate_hz=run.sample_rate_hz, channels=(acc, tacho, rpm),
                     source=f"gearwhine simulate {gs.name}",
                     metadata={"simulated": True, "gearset": gs.name,
                               "torque_nm": args.torque_nm, "modulation": args.modulation,
                               "modulation_description": args.modulation_description})


def _plots(folder: Path, whine, gs) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    import numpy as np

    folder.mkdir(parents=True, exist_ok=True)
    ru = whine.runup
    n = gs.n_planets
    fm = ru.mesh_frequency_hz
    # DTE (rms of the fluctuating part) vs mesh frequency
    dte_rms = np.nanstd(ru.dte, axis=-1) * 1e6
    fig, axes = plt.subplots(3, 1, figsize=(8, 9), sharex=True)
    for j in range(n):
        axes[0].plot(fm, dte_rms[:, j], label=f"e{j + 1} sun-planet {j}")
        axes[1].plot(fm, dte_rms[:, n + j], label=f"e{n + j + 1} ring-planet {j}")
        axes[2].plot(fm, np.nanstd(ru.dte[:, j] + ru.dte[:, n + j], axis=-1) * 1e6,
                     label=f"e{j + 1} + e{n + j + 1}")
    for ax, title in zip(axes, ("sun-planet meshes", "ring-planet meshes", "sums"), strict=True):
        ax.set_ylabel("DTE rms (µm)")
        ax.set_title(title)
        ax.legend(fontsize=7)
        ax.grid(alpha=0.3)
    bad = ~ru.good
    if bad.any():
        for ax in axes:
            for f in fm[bad]:
                ax.axvline(f, color="r", alpha=0.2, lw=0.5)
    axes[-1].set_xlabel("mesh frequency (Hz)")
    fig.tight_layout()
    fig.savefig(folder / "dte_vs_mesh_frequency.png", dpi=120)
    plt.close(fig)
    # waterfall
    fig, ax = plt.subplots(figsize=(8, 6))
    ax.set_facecolor(plt.get_cmap("viridis")(0.0))  # empty bins read as "below the scale"
    wf = whine.waterfall
    freq = whine.freq_hz
    df = freq[1] - freq[0]
    block = max(1, int(np.ceil(freq.size / 1000)))  # ~1 column per pixel: power-sum bins
    if block > 1:
        nb = freq.size // block
        wf = np.sqrt(np.sum(wf[:, : nb * block].reshape(wf.shape[0], nb, block) ** 2, axis=2))
        freq = freq[: nb * block].reshape(nb, block).mean(axis=1)
        df = df * block
    with np.errstate(divide="ignore", invalid="ignore"):
        db = 20 * np.log10(np.where(wf > 0, wf, np.nan) / 1e-6)
    top = np.nanmax(db) if np.isfinite(db).any() else 0.0
    ext = (freq[0] - df / 2, freq[-1] + df / 2, ru.speed_rpm[0], ru.speed_rpm[-1])
    im = ax.imshow(db, origin="lower", aspect="auto", extent=ext, vmin=top - 80, vmax=top,
                   cmap="viridis", interpolation="nearest")
    fig.colorbar(im, ax=ax, label=f"acceleration, dB re 1e-6 m/s^2 (rms per {df:g} Hz)")
    ax.set_xlabel("frequency (Hz)")
    ax.set_ylabel("input speed (rpm)")
    from gearwhine.simulate.runup import ROUNDOFF_LEVEL

    # the stderr warning of a rounding-level housing goes into the figures too: a PNG looked
    # at later must not read as physics
    noise = [f"\nAT ROUNDING LEVEL ({v:.1e} of the mesh deflections): not physics"
             if v < ROUNDOFF_LEVEL else "" for v in np.asarray(whine.housing_level, float)]
    ax.set_title(f"{gs.name}: housing acceleration ({whine.modulation} planet-pass model)"
                 f"{noise[0]}", color="red" if noise[0] else "black")
    fig.tight_layout()
    fig.savefig(folder / "waterfall.png", dpi=120)
    plt.close(fig)
    # Lw vs speed
    fig, ax = plt.subplots(figsize=(8, 4))
    lw = np.where(ru.good, whine.power.lw_db, np.nan)
    ax.plot(ru.speed_rpm, lw)
    ax.set_xlabel("input speed (rpm)")
    ax.set_ylabel("Lw (dB re 1e-12 W)")
    ax.set_title(f"{gs.name}: radiated sound power{noise[1]}",
                 color="red" if noise[1] else "black")
    ax.grid(alpha=0.3)
    fig.tight_layout()
    fig.savefig(folder / "lw_vs_speed.png", dpi=120)
    plt.close(fig)
