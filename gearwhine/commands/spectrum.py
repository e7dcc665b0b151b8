"""``gearwhine spectrum``: the averaged spectrum of a constant-speed recording, lines marked.

Frequency axis always; with a speed (``--rpm``, a tacho or rpm channel, ``--track-order``) also
the order axis of ``--reference``, the mesh harmonics and their sidebands marked and rated
(``snr_db`` over the local floor, ``significant``). ``--envelope LO,HI`` does it on the Hilbert
envelope of the band (bearing and local gear faults).
"""

from __future__ import annotations

import argparse
import math
import sys
from pathlib import Path

from gearwhine.errors import GearwhineInputError

__all__ = ["register"]


def register(sub) -> None:
    from gearwhine.commands.correlate import REFS

    p = sub.add_parser("spectrum", help="averaged spectrum of a constant-speed recording, "
                       "mesh harmonics / sidebands / given orders marked and rated → PNG / CSV",
                       description=__doc__.split("\n\n")[0].replace("``", ""))
    p.add_argument("rec", metavar="REC", help="recording (any format load_recording reads, "
                   "or STORE.h5:RUN)")
    p.add_argument("--channel", help="signal channel: a name or a pattern such as '*_DE_time' "
                   "(default: the first acceleration channel)")
    p.add_argument("--png", help="output figure")
    p.add_argument("--csv", help="output CSV: freq_hz, order (given a speed), the level in "
                   "--scaling, psd; the rated lines in OUT.lines.csv")
    p.add_argument("--resolution", type=float, default=1.0,
                   help="frequency resolution, Hz (default 1; the frame is round(fs / it))")
    p.add_argument("--max-freq", type=float, help="upper frequency, Hz (default Nyquist)")
    p.add_argument("--window", default="hann",
                   help="analysis window, any scipy.signal.get_window name (default hann)")
    p.add_argument("--scaling", choices=("rms", "peak", "power", "psd"), default="rms",
                   help="spectrum scaling: rms amplitude (default), peak, mean square or power "
                   "spectral density")
    p.add_argument("--mesh-order", type=float,
                   help="mesh order of --reference (default: from the gear set, e.g. 21.6 "
                   "for the seed set on the sun; a spur pinion of 23 teeth: 23)")
    p.add_argument("--harmonics", default="1,2,3", help="mesh harmonics marked (default 1,2,3; "
                   "'none' for none, e.g. a bearing rig)")
    p.add_argument("--sideband-spacing", type=float,
                   help="sideband spacing, orders of --reference (default: the planet-pass "
                   "order of the gear set; a spur pair: 1, the shaft)")
    p.add_argument("--n-sidebands", type=int, default=3,
                   help="sidebands marked on each side of each harmonic (default 3)")
    p.add_argument("--lines", help="more orders to mark and rate, comma separated (e.g. "
                   "3.5848 for a bearing's BPFO)")
    p.add_argument("--db-range", type=float, default=80.0, help="plotted range, dB")
    # speed and reader options shared with orders / waterfall
    p.add_argument("--tacho", help="tacho or rpm channel (default: the channel whose quantity "
                   "is tacho, else rpm; none: frequency axis only)")
    p.add_argument("--ppr", type=int, help="tacho pulses per revolution")
    p.add_argument("--tacho-shaft", choices=REFS, help="shaft the speed is measured on "
                   "(default sun)")
    p.add_argument("--reference", choices=REFS, default="sun",
                   help="shaft whose speed defines order 1 (default sun)")
    p.add_argument("--gearset", help="gear-set TOML or bundled name (mesh order, planet pass)")
    p.add_argument("--teeth", help="ZS,ZR,N instead of --gearset")
    p.add_argument("--smoothing-revs", type=float, default=1.0, help=argparse.SUPPRESS)
    p.add_argument("--track-order", type=float,
                   help="no tacho: follow this order of --tacho-shaft (tacho-less rpm)")
    p.add_argument("--rpm-range", help="LO,HI search range for --track-order, rpm")
    from gearwhine.commands.correlate import _add_trust_options

    _add_trust_options(p)
    p.set_defaults(func=_cmd_spectrum)


def _speed(rec, args, kin):
    """reference_speed, or None when the recording has no speed and none is given."""
    from gearwhine.commands.correlate import reference_speed

    given = args.rpm is not None or args.track_order or args.tacho
    if not given and not (rec.channels_of("tacho") or rec.channels_of("rpm")
                          or rec.metadata.get("tacho_channel")):
        return None
    return reference_speed(rec, args, kin)


def _marked_lines(args, kin, speed_known: bool):
    """[(kind, harmonic, offset, order)] of the lines to rate."""
    if not speed_known:
        if args.mesh_order is not None or args.lines or args.sideband_spacing is not None:
            raise GearwhineInputError("--mesh-order/--lines/--sideband-spacing need a speed: "
                                      "--rpm, a tacho (--tacho) or --track-order")
        return []
    from gearwhine.commands.correlate import _floats

    # "is None", not "or": an explicit 0 is refused below, not replaced by the default
    mesh = args.mesh_order if args.mesh_order is not None else kin.mesh_order(args.reference)
    spacing = (args.sideband_spacing if args.sideband_spacing is not None
               else float(kin.convert_order(1.0, "planet_pass", args.reference)))
    if not (mesh > 0 and spacing > 0):
        raise GearwhineInputError(f"--mesh-order={mesh:g} and --sideband-spacing={spacing:g} "
                                  "must be > 0")
    if args.n_sidebands < 0:
        raise GearwhineInputError(f"--n-sidebands={args.n_sidebands} must be >= 0")
    out = []
    no_mesh = args.harmonics.strip().lower() in ("", "none", "0")
    for h in ([] if no_mesh else (int(v) for v in _floats(args.harmonics, "--harmonics"))):
        if h < 1:
            raise GearwhineInputError(f"--harmonics={args.harmonics!r} must be >= 1")
        for k in range(-args.n_sidebands, args.n_sidebands + 1):
            o = h * mesh + k * spacing
            if o > 0:
                out.append(("mesh" if k == 0 else "sideband", h, k, o))
    for o in (_floats(args.lines, "--lines") if args.lines else []):
        if o <= 0:
            raise GearwhineInputError(f"--lines={args.lines!r} must be > 0")
        out.append(("line", 0, 0, o))
    return out


def _cmd_spectrum(args) -> int:
    import numpy as np
    import pandas as pd

    from gearwhine.commands._outputs import check_output_options

    check_output_options(args)  # before anything is computed or written

    import gearwhine.correlate as gc
    from gearwhine.commands.correlate import (
        _kinematics,
        _load,
        _signal_channel,
        analysis_signal,
        check_trusted,
        is_constant_speed,
    )

    if not args.png and not args.csv:
        raise GearwhineInputError("spectrum needs --png and/or --csv")
    rec = _load(args.rec, args)
    kin = _kinematics(args, rec)
    sig = _signal_channel(rec, args.channel)
    fs = rec.sample_rate_hz
    sp = _speed(rec, args, kin)
    x, env = analysis_signal(sig, fs, args)
    rpm = None
    keep = slice(None)
    if sp is not None:
        rpm = sp.rpm
        if sp.confidence is not None:  # tacho-less: the spectrum of the trusted stretch only
            ok = sp.confidence >= args.min_confidence
            check_trusted("spectrum", int(np.count_nonzero(ok)),
                          int(np.count_nonzero(~ok)), ok.size, sp, args, unit="samples")
            idx = np.flatnonzero(ok)
            keep = slice(int(idx[0]), int(idx[-1]) + 1)
            if np.count_nonzero(~ok[keep]):
                print(f"gearwhine spectrum: warning: the trusted speed is not contiguous; "
                      f"{np.count_nonzero(~ok[keep])} untrusted samples inside "
                      f"{keep.start / fs:.2f}-{keep.stop / fs:.2f} s are kept", file=sys.stderr)
        if not is_constant_speed(rpm[keep]):
            r = rpm[keep]
            print(f"gearwhine spectrum: warning: the speed varies by "
                  f"{100 * float(np.ptp(r)) / float(np.mean(r)):.1f} % over the record; lines "
                  "smear in an averaged spectrum (use orders or waterfall)", file=sys.stderr)
        rpm = rpm[keep]
    spec = gc.averaged_spectrum(x[keep], fs, freq_resolution_hz=args.resolution,
                                max_freq_hz=args.max_freq, window=args.window,
                                scaling=args.scaling, rpm=rpm)
    marked = _marked_lines(args, kin, rpm is not None)
    shaft_hz = spec.rpm / 60.0 if rpm is not None else math.nan
    lines = None
    if marked:
        freqs = np.array([m[3] for m in marked]) * shaft_hz
        inside = freqs < spec.freq_hz[-1] - 45 * spec.freq_resolution_hz
        if not inside.any():
            raise GearwhineInputError(f"every marked line lies above {spec.freq_hz[-1]:g} Hz "
                                      "(raise --max-freq or lower --harmonics)")
        if not inside.all():
            print(f"gearwhine spectrum: warning: {int(np.count_nonzero(~inside))} marked "
                  f"line(s) lie too close to or above {spec.freq_hz[-1]:g} Hz to be rated "
                  "(raise --max-freq)", file=sys.stderr)
        marked = [m for m, k in zip(marked, inside, strict=True) if k]
        freqs = freqs[inside]
        sigf = spec.significance(freqs)
        lines = pd.DataFrame({
            "kind": [m[0] for m in marked], "harmonic": [m[1] for m in marked],
            "offset": [m[2] for m in marked], "order": [m[3] for m in marked],
            "freq_hz": freqs, "level_rms": sigf.level_rms, "snr_db": sigf.snr_db,
            "significant": sigf.significant})
    written = []
    if args.csv:
        out = Path(args.csv)
        out.parent.mkdir(parents=True, exist_ok=True)
        data = {"freq_hz": spec.freq_hz}
        if rpm is not None:
            data["order"] = spec.order
        data[args.scaling] = spec.amplitude
        data["psd"] = spec.density
        pd.DataFrame(data).to_csv(out, index=False)
        written.append(str(out))
        if lines is not None:
            lp = out.with_suffix(".lines.csv")
            lines.to_csv(lp, index=False)
            written.append(str(lp))
    if args.png:
        _plot(args, spec, lines, sig, env, sp)
        written.append(args.png)
    speed = "no speed" if sp is None else f"{spec.rpm:.2f} rpm ({args.reference}) from {sp.what}"
    print(f"spectrum: {env}{sig.name!r}, {spec.n_averages} averages of "
          f"{1 / spec.freq_resolution_hz:g} s, {speed} -> {', '.join(written)}",
          file=sys.stderr)
    if lines is not None:
        for _, row in lines[lines["kind"] != "sideband"].iterrows():
            what = (f"mesh harmonic {row['harmonic']}" if row["kind"] == "mesh"
                    else f"order {row['order']:g}")
            verdict = "significant" if row["significant"] else "NOT significant"
            # snr_db is -inf when the band holds no more than the floor's expected energy
            level = (f"{row['snr_db']:.1f} dB over the local floor" if np.isfinite(
                row["snr_db"]) else "not above the local floor")
            print(f"  {what}: order {row['order']:g} = {row['freq_hz']:.3f} Hz, "
                  f"{level}, {verdict}", file=sys.stderr)
        sb = lines[lines["kind"] == "sideband"]
        if len(sb):
            print(f"  sidebands: {int(sb['significant'].sum())} of {len(sb)} significant",
                  file=sys.stderr)
    return 0


def _plot(args, spec, lines, sig, env, sp) -> None:
    import numpy as np

    from gearwhine.commands.correlate import PlotStyle, _db_reference, _figure, no_offset

    plt, fig, ax = _figure(figsize=(11, 5))
    # the same reference as every other figure (README: dB re 1e-6 m/s^2 for acceleration)
    ref, ref_label = _db_reference(sig.unit)
    db = spec.level_db(ref**2 if args.scaling in ("power", "psd") else ref)
    ax.plot(spec.freq_hz, db, "k-", lw=0.6)
    top = float(np.max(db))
    ax.set_ylim(top - args.db_range, top + 8)
    ax.set_xlim(0, spec.freq_hz[-1])
    label = {"rms": "rms", "peak": "peak", "power": "mean square", "psd": "PSD"}[args.scaling]
    ax.set_ylabel(f"{ref_label} ({label})")
    ax.set_xlabel("frequency [Hz]")
    no_offset(ax.xaxis)
    ax.grid(alpha=0.3)
    if lines is not None:
        for _, row in lines.iterrows():
            ok = bool(row["significant"])
            col = {"mesh": "C3", "sideband": "C1", "line": "C2"}[row["kind"]] if ok else "0.6"
            ls = "-" if row["kind"] != "sideband" else ":"
            ax.axvline(row["freq_hz"], color=col, ls=ls, lw=0.9 if ok else 0.6, alpha=0.9)
            if row["kind"] != "sideband" or ok:
                name = (f"{row['harmonic']}×mesh" if row["kind"] == "mesh" else
                        f"{row['offset']:+d}" if row["kind"] == "sideband" else
                        f"{row['order']:g}")
                # labels staggered by offset so neighbouring sidebands do not overlap
                y = top + 7 - 6 * (abs(int(row["offset"])) % 3)
                snr = f"{row['snr_db']:.0f} dB" if np.isfinite(row["snr_db"]) else "floor"
                ax.text(row["freq_hz"], y, f"{name}\n{snr}",
                        rotation=0, fontsize=6, ha="center", va="top", color=col,
                        bbox={"fc": "w", "ec": "none", "alpha": 0.7, "pad": 0.5})
    if sp is not None:
        f_per_order = spec.rpm / 60.0
        sec = ax.secondary_xaxis("top", functions=(lambda f: f / f_per_order,
                                                   lambda o: o * f_per_order))
        sec.set_xlabel(f"order of the {args.reference} ({spec.rpm:.2f} rpm)", fontsize=8)
        no_offset(sec.xaxis)
    title = (f"{Path(args.rec).name} — {env}{sig.name}: {spec.n_averages} averages, "
             f"{spec.freq_resolution_hz:.3g} Hz resolution"
             + ("" if lines is None else
                "\nmarked: mesh harmonics (red), sidebands (orange dotted), given orders "
                "(green); grey = not significant (< 6 dB over the local floor)"))
    ax.set_title(title, fontsize=8)
    fig.tight_layout()
    Path(args.png).parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(args.png, dpi=PlotStyle.dpi)
    plt.close(fig)
