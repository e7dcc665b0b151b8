"""``gearwhine orders | waterfall | sidebands | compare``: order analysis of recordings.

REC is any file :func:`gearwhine.io.load_recording` reads, or ``STORE.h5:RUN``. Heavy imports
(matplotlib, h5py, pandas) happen inside the functions so ``gearwhine --help`` stays fast.
"""

from __future__ import annotations

import argparse
import math
import sys
from pathlib import Path
from typing import Any

from gearwhine.errors import GearwhineInputError

__all__ = ["register", "PlotStyle", "plot_map", "plot_families"]

REFS = ("sun", "carrier", "mesh")


class PlotStyle:
    """Shared figure defaults (H6's review may reuse the plot helpers of this module)."""

    dpi = 120
    cmap = "viridis"


# ---------------------------------------------------------------------------------------------
# argument helpers


def _floats(text: str, what: str) -> list[float]:
    try:
        vals = [float(v) for v in text.split(",") if v.strip()]
    except ValueError:
        raise GearwhineInputError(f"{what}={text!r} is not a comma-separated list of numbers")\
            from None
    if not vals or not all(math.isfinite(v) for v in vals):
        raise GearwhineInputError(f"{what}={text!r} must hold finite numbers")
    return vals


def _add_source(p: argparse.ArgumentParser, *, rec: bool = True) -> None:
    if rec:
        p.add_argument("rec", metavar="REC", help="recording (any format load_recording reads, "
                       "or STORE.h5:RUN)")
    p.add_argument("--channel", help="signal channel (default: the first acceleration channel)")
    p.add_argument("--tacho", help="tacho or rpm channel (default: the channel whose quantity "
                   "is tacho, else rpm)")
    p.add_argument("--ppr", type=int, help="tacho pulses per revolution (default: the "
                   "channel's pulses_per_rev, else 1)")
    p.add_argument("--tacho-shaft", choices=REFS,
                   help="shaft the tacho sits on (default: the recording's tacho_shaft "
                   "metadata, else sun = input)")
    p.add_argument("--reference", choices=REFS, default="sun",
                   help="shaft whose speed defines order 1 (default sun)")
    p.add_argument("--gearset", help="gear-set TOML (or a bundled name, e.g. neufond2019) for "
                   "the tooth counts; default the recording's gearset metadata, else the "
                   "bundled seed set")
    p.add_argument("--teeth", help="ZS,ZR,N instead of --gearset (e.g. 27,108,3)")
    p.add_argument("--smoothing-revs", type=float, default=1.0,
                   help="tacho speed averaged over this many revolutions (default 1; more "
                   "lowers the reference phase noise that high orders multiply)")
    p.add_argument("--track-order", type=float,
                   help="no tacho: follow this order of --tacho-shaft (tacho-less rpm)")
    p.add_argument("--rpm-range", help="LO,HI search range for --track-order, rpm")
    _add_trust_options(p)


def _add_trust_options(p: argparse.ArgumentParser) -> None:
    """Options of #13: constant speed, tacho-less trust, envelope, reader options."""
    p.add_argument("--rpm", type=float,
                   help="constant speed of --tacho-shaft, rpm (no tacho: e.g. a nominal speed)")
    add_speed_trust_options(p)
    add_reader_options(p)


def add_speed_trust_options(p: argparse.ArgumentParser) -> None:
    """--frame-s and --min-confidence of a tacho-less speed (--track-order)."""
    p.add_argument("--frame-s", type=float,
                   help="--track-order: analysis frame of the speed ridge, s (default 0.16 s, "
                   "longer when needed to put 16 bins across --rpm-range)")
    p.add_argument("--min-confidence", type=float, default=0.5,
                   help="--track-order: drop rows whose speed confidence (0-1: ridge "
                   "prominence over the local floor x continuity) is below this (default 0.5)")


def add_reader_options(p: argparse.ArgumentParser, *, envelope: bool = True) -> None:
    """--sample-rate-hz, CSV dialect overrides and (optionally) --envelope."""
    p.add_argument("--sample-rate-hz", type=float,
                   help="sample rate for a CSV without a time column or a MAT file without "
                   "one (checked against the file's rate when it has one)")
    p.add_argument("--delimiter", help="CSV field separator (default: detected; , ; tab | or "
                   "' ' for whitespace)")
    p.add_argument("--decimal", choices=(".", ","), help="CSV decimal separator (default: "
                   "detected)")
    p.add_argument("--skip-lines", type=int, help="CSV preamble lines before the names row "
                   "(default: detected)")
    if envelope:
        p.add_argument("--envelope", metavar="LO,HI",
                       help="envelope analysis: band-pass LO-HI Hz, Hilbert envelope, then the "
                       "same analysis (bearing faults, local tooth damage)")


def register(sub) -> None:
    p = sub.add_parser("orders", help="order cuts (COT or Vold-Kalman) of a recording → CSV")
    _add_source(p)
    p.add_argument("--orders", required=True, help="orders, comma separated (e.g. 21.6,43.2)")
    p.add_argument("--method", choices=("cot", "vkf"), default="cot",
                   help="computed order tracking (default) or Vold-Kalman filter")
    p.add_argument("--bandwidth", type=float,
                   help="band (cot: full width, default the window main lobe; vkf: -3 dB "
                   "full width, default 2 %% of the order)")
    p.add_argument("--bandwidth-unit", choices=("order", "percent", "hz"),
                   help="unit of --bandwidth (default: order for cot, hz for vkf)")
    p.add_argument("--order-resolution", type=float, default=0.1,
                   help="order resolution of the COT map (default 0.1)")
    p.add_argument("--rpm-step", type=float, default=10.0,
                   help="rows every RPM_STEP rpm (power average; 0: one row per COT frame)")
    p.add_argument("--csv", required=True, help="output CSV: rpm (of the --reference shaft) + "
                   "one column per order headed as given, rms in the channel's unit")
    p.set_defaults(func=_cmd_orders)

    p = sub.add_parser("waterfall", help="rpm-frequency (or order) waterfall → PNG / CSV")
    _add_source(p)
    p.add_argument("--kind", choices=("freq", "order"), default="freq",
                   help="rpm-frequency map (default) or rpm-order map")
    p.add_argument("--resolution", type=float,
                   help="Hz (freq, default 5) or orders (order, default 0.1)")
    p.add_argument("--max-freq", type=float, help="upper frequency, Hz (default Nyquist)")
    p.add_argument("--max-order", type=float, default=100.0, help="upper order (order maps)")
    p.add_argument("--rpm-step", type=float, help="average rows per rpm step")
    p.add_argument("--scaling", choices=("rms", "peak", "power", "psd"), default="rms",
                   help="spectrum scaling: rms amplitude (default), peak, mean square or power "
                   "spectral density")
    p.add_argument("--window", default="hann",
                   help="analysis window, any scipy.signal.get_window name (default hann)")
    p.add_argument("--orders", help="orders to overlay as lines (freq maps)")
    p.add_argument("--db-range", type=float, default=60.0, help="colour range, dB")
    p.add_argument("--png", help="output figure")
    p.add_argument("--csv", help="output CSV (rpm rows, one column per bin)")
    p.set_defaults(func=_cmd_waterfall)

    p = sub.add_parser("sidebands", help="planetary sideband families around mesh harmonics")
    _add_source(p)
    p.add_argument("--harmonics", default="1", help="mesh harmonics, comma separated")
    p.add_argument("--n-max", type=int, default=6, help="largest sideband offset, carrier "
                   "orders")
    p.add_argument("--order-resolution", type=float, default=0.25,
                   help="resolution in carrier orders (default 0.25)")
    p.add_argument("--rpm-step", type=float, help="average rows per step of the --reference "
                   "rpm")
    p.add_argument("--csv", required=True, help="output CSV (wide: rpm, energy_ratio, "
                   "asymmetry, one column per carrier order); a .lines.csv beside it")
    p.add_argument("--png", help="output figure")
    p.set_defaults(func=_cmd_sidebands)

    p = sub.add_parser("compare", help="score a simulation against a measured run-up")
    p.add_argument("--sim", required=True, help="simulated recording, SIM.h5:recording or a "
                   "simulation file")
    p.add_argument("--measured", required=True, help="measured recording (REC)")
    _add_source(p, rec=False)
    p.add_argument("--sim-channel", help="simulated channel (default: --channel if present, "
                   "else the first acceleration channel)")
    p.add_argument("--orders", help="orders of --reference, comma separated (default: mesh "
                   "harmonics 1-4, as in gearwhine demo)")
    p.add_argument("--harmonics", default="1,2", help="mesh harmonics for sideband scores")
    p.add_argument("--n-max", type=int, default=6,
                   help="largest sideband offset, carrier orders (default 6)")
    p.add_argument("--freq-resolution", type=float, default=5.0,
                   help="waterfall bin width, Hz (default 5)")
    p.add_argument("--max-freq", type=float, help="Hz (default: 1.2 x the highest order at "
                   "the top speed)")
    p.add_argument("--rpm-step", type=float, default=25.0,
                   help="rpm cells of the maps and of the common grid (default 25)")
    p.add_argument("--modulation", choices=("transfer", "window"), default="transfer",
                   help="planet-pass model the simulation is expected to use (default "
                        "transfer, as simulate and demo); compare reports the one the file "
                        "records and warns when they differ")
    p.add_argument("--out", required=True, help="output folder")
    p.set_defaults(func=_cmd_compare)


# ---------------------------------------------------------------------------------------------
# inputs


def _kinematics(args, rec=None) -> Any:
    """Tooth counts: --teeth, else --gearset, else the recording's ``gearset`` metadata
    (``bundled:NAME`` or a path), else the bundled seed set."""
    from gearwhine.correlate import PlanetaryKinematics, kinematics_from_gearset

    if getattr(args, "teeth", None):
        v = _floats(args.teeth, "--teeth")
        if len(v) != 3 or any(x != int(x) for x in v):
            raise GearwhineInputError(f"--teeth={args.teeth!r} must be ZS,ZR,N integers")
        return PlanetaryKinematics(z_sun=int(v[0]), z_ring=int(v[1]), n_planets=int(v[2]))
    name = getattr(args, "gearset", None)
    if not name and rec is not None:
        meta = str(rec.metadata.get("gearset", "") or "")
        name = meta.split(":", 1)[1] if meta.startswith("bundled:") else (meta or None)
    if name and name.startswith("bundled:"):
        name = name.split(":", 1)[1]
    try:
        from gearwhine.simulate import gearset as gs_mod
    except ImportError:  # H2's module not available: the seed set's numbers
        if name:
            raise GearwhineInputError(f"--gearset={name!r}: gear-set reader not available") \
                from None
        return PlanetaryKinematics(z_sun=27, z_ring=108, n_planets=3)
    if name and (Path(name).exists() or Path(name).suffix.lower() == ".toml" or "/" in name):
        if not Path(name).is_file():
            raise GearwhineInputError(
                f"--gearset {name!r}: " + ("is a directory, not a gear-set file"
                                           if Path(name).is_dir() else "file does not exist"))
        return kinematics_from_gearset(gs_mod.load_gearset(name))
    return kinematics_from_gearset(gs_mod.load_gearset(
        gs_mod.bundled_gearset_path(name or "neufond2019")))


def _load(path: str, args=None):
    """load_recording with the reader options of ``args`` (--sample-rate-hz, CSV dialect);
    the readers' warnings become one line each on stderr."""
    import warnings

    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        try:
            return _load_quiet(path, args)
        finally:
            cmd = getattr(args, "command", None) or "correlate"
            for w in caught:
                print(f"gearwhine {cmd}: warning: {w.message}", file=sys.stderr)


def _load_quiet(path: str, args=None):
    from gearwhine.io import load_recording
    from gearwhine.io._util import split_member
    from gearwhine.io.load import detect_format

    opts: dict[str, Any] = {}
    fs = getattr(args, "sample_rate_hz", None)
    csv_opts = {k: getattr(args, k, None) for k in ("delimiter", "decimal", "skip_lines")}
    csv_opts = {k: v for k, v in csv_opts.items() if v is not None}
    if fs is None and not csv_opts:
        return load_recording(path)
    if fs is not None and not (math.isfinite(fs) and fs > 0):
        raise GearwhineInputError(f"--sample-rate-hz={fs!r} must be > 0")
    p, member = split_member(path)
    fmt = detect_format(p) if p.exists() and member is None else "hdf5"
    if csv_opts and fmt != "csv":
        raise GearwhineInputError(f"{path}: --delimiter/--decimal/--skip-lines apply to CSV "
                                  f"files, this is {fmt}")
    if fmt in ("csv", "matlab"):
        opts.update(csv_opts)
        if fs is not None:
            opts["sample_rate_hz"] = fs
        return load_recording(path, **opts)
    rec = load_recording(path)
    if fs is not None and not math.isclose(rec.sample_rate_hz, fs, rel_tol=1e-9):
        raise GearwhineInputError(f"{path}: sample-rate mismatch: the file says "
                                  f"{rec.sample_rate_hz:.9g} Hz, --sample-rate-hz={fs:g}")
    return rec


def _db_reference(unit: str) -> tuple[float, str]:
    """dB reference of plots and level tables: 1e-6 m/s^2 for acceleration, else 1 unit."""
    from gearwhine.review.comparison import level_reference

    ref, label = level_reference(unit)
    return ref, (label if ref != 1.0 else f"dB re 1 {unit_label(unit)}")


def _signal_channel(rec, name: str | None):
    if name:
        if name not in rec.channel_names and any(c in name for c in "*?["):
            import fnmatch

            hits = [n for n in rec.channel_names if fnmatch.fnmatchcase(n, name)]
            if len(hits) != 1:
                raise GearwhineInputError(
                    f"{rec.source or 'recording'}: --channel {name!r} matches {hits or 'no'} "
                    f"channel{'s' if len(hits) != 1 else ''} of {list(rec.channel_names)}")
            name = hits[0]
        return rec.channel(name)
    acc = rec.channels_of("acceleration") or tuple(
        c for c in rec.channels if c.quantity not in ("tacho", "rpm"))
    if not acc:
        raise GearwhineInputError(f"{rec.source or 'recording'}: no signal channel; channels "
                                  f"are {list(rec.channel_names)}")
    return acc[0]


def _reference_rpm(rec, args, kin):
    """(rpm of --reference sampled like the recording, description)."""
    sp = reference_speed(rec, args, kin)
    return sp.rpm, sp.what


def reference_speed(rec, args, kin, *, blocks: bool = False):
    """The speed of --reference: a namespace with ``rpm`` (sampled like the recording),
    ``what`` (a description), ``confidence`` (per sample, tacho-less only, else None),
    ``profile`` (the RpmProfile of the tacho shaft) and ``constant`` (True for --rpm).

    With ``blocks``, a tacho's speed is a :class:`~gearwhine.correlate.blocks.BlockRpm`
    (evaluated per block from the pulses, never stored per sample: long recordings)."""
    import types

    import numpy as np

    from gearwhine.correlate import RpmProfile

    if getattr(args, "rpm", None) is not None:
        if args.track_order:
            raise GearwhineInputError("give --rpm or --track-order, not both")
        if not (math.isfinite(args.rpm) and args.rpm > 0):
            raise GearwhineInputError(f"--rpm={args.rpm!r} must be > 0")
        shaft = args.tacho_shaft or str(rec.metadata.get("tacho_shaft", "sun") or "sun")
        prof = RpmProfile(rpm=np.full(rec.n_samples, float(args.rpm)),
                          sample_rate_hz=rec.sample_rate_hz, method="channel")
        if shaft not in REFS:
            raise GearwhineInputError(f"{rec.source or 'recording'}: tacho_shaft={shaft!r} is "
                                      f"not one of {list(REFS)}; give --tacho-shaft")
        rpm = kin.convert_rpm(prof.rpm, shaft, args.reference)
        return types.SimpleNamespace(rpm=np.asarray(rpm), what=f"--rpm {args.rpm:g} "
                                     f"(constant, {shaft})", confidence=None, profile=prof,
                                     constant=True)
    rpm, what, prof = _reference_rpm_profile(rec, args, kin, blocks=blocks)
    return types.SimpleNamespace(rpm=rpm, what=what,
                                 confidence=getattr(prof, "confidence", None), profile=prof,
                                 constant=False)


def _reference_rpm_profile(rec, args, kin, *, blocks: bool = False):
    import numpy as np

    from gearwhine.correlate import rpm_from_channel, rpm_from_order, rpm_from_tacho
    from gearwhine.correlate.blocks import BlockRpm

    fs = rec.sample_rate_hz
    if args.track_order:
        if not args.rpm_range:
            raise GearwhineInputError("--track-order needs --rpm-range LO,HI")
        lo_hi = _floats(args.rpm_range, "--rpm-range")
        if len(lo_hi) != 2:
            raise GearwhineInputError(f"--rpm-range={args.rpm_range!r} must be LO,HI")
        sig = _signal_channel(rec, args.channel)
        prof = rpm_from_order(sig.data, fs, order=args.track_order, rpm_range=tuple(lo_hi),
                              frame_s=getattr(args, "frame_s", None))
        conf = prof.diagnostics["ridge_confidence"]
        mc = getattr(args, "min_confidence", 0.5)
        _check_ridge_inside(prof, args)
        what = (f"tacho-less (order {args.track_order:g}, ridge SNR "
                f"{float(np.median(prof.diagnostics['ridge_snr_db'])):.1f} dB, "
                f"{int(np.count_nonzero(conf >= mc))}/{conf.size} frames trusted)")
    else:
        meta_tacho = rec.metadata.get("tacho_channel")
        if args.tacho:
            ch = rec.channel(args.tacho)
            if ch.quantity in ("acceleration", "velocity", "displacement", "sound_pressure"):
                # its zero crossings would be read as pulses: a speed of thousands of rpm
                raise GearwhineInputError(
                    f"{rec.source or 'recording'}: --tacho {args.tacho!r} is an {ch.quantity} "
                    f"channel, not a tacho or rpm channel (channels "
                    f"{list(rec.channel_names)}); without a tacho use --track-order or --rpm")
        elif meta_tacho and meta_tacho in rec.channel_names:
            ch = rec.channel(meta_tacho)
        else:
            cands = rec.channels_of("tacho") or rec.channels_of("rpm")
            if not cands:
                raise GearwhineInputError(
                    f"{rec.source or 'recording'}: no tacho or rpm channel (channels "
                    f"{list(rec.channel_names)}); give --tacho NAME or --track-order"
                )
            ch = cands[0]
        if ch.quantity == "rpm" or ch.unit in ("rpm", "1/min", "rev/min", "rad/s"):
            prof = rpm_from_channel(ch.data, fs, unit=ch.unit if ch.unit else "rpm")
            what = f"rpm channel {ch.name!r}"
        else:
            if args.ppr is not None and args.ppr < 1:  # not "or": --ppr 0 is not the default
                raise GearwhineInputError(f"--ppr={args.ppr} must be >= 1")
            ppr = args.ppr or ch.pulses_per_rev or int(
                rec.metadata.get("tacho_pulses_per_rev", 0) or 1)
            if ppr < 1:
                raise GearwhineInputError(f"--ppr={ppr} must be >= 1")
            if blocks:
                from gearwhine.correlate.tacho import pulse_rpm_blocks, tacho_pulses

                p = tacho_pulses(ch.data, fs, pulses_per_rev=ppr)
                prof = argparse.Namespace(rpm=pulse_rpm_blocks(
                    p, ch.n_samples, fs, smoothing_revs=getattr(args, "smoothing_revs", 1.0)),
                    confidence=None, diagnostics={})
            else:
                prof = rpm_from_tacho(ch.data, fs, pulses_per_rev=ppr,
                                      smoothing_revs=getattr(args, "smoothing_revs", 1.0))
                p = prof.pulses
            what = (f"tacho {ch.name!r} ({ppr} ppr, {p.n_pulses} pulses, {p.n_inserted} "
                    f"inserted, {p.n_removed} removed)")
    shaft = args.tacho_shaft or str(rec.metadata.get("tacho_shaft", "sun") or "sun")
    if shaft not in REFS:
        raise GearwhineInputError(f"{rec.source or 'recording'}: tacho_shaft={shaft!r} is not "
                                  f"one of {list(REFS)}; give --tacho-shaft")
    if isinstance(prof.rpm, BlockRpm):
        rpm = prof.rpm.scaled(kin.convert_rpm(1.0, shaft, args.reference))
        lo = rpm.min()
    else:
        rpm = kin.convert_rpm(prof.rpm, shaft, args.reference)
        if blocks and getattr(prof, "confidence", None) is None:
            rpm = BlockRpm(n_samples=rpm.size, sample_rate_hz=fs, array=rpm)
        lo = float(np.min(rpm))
    if not lo > 0:
        raise GearwhineInputError(f"{what}: speed is not > 0 everywhere (min {lo:g} rpm)")
    return rpm, what, prof


def _check_ridge_inside(prof, args) -> None:
    """Refuse a tacho-less speed that sits on an edge of --rpm-range in most trusted frames:
    the ridge search stops there, so the order's line lies outside the range (or the line of
    another order was locked), and the speed would be silently wrong."""
    import numpy as np

    d = prof.diagnostics
    lo, hi = d["rpm_range"]
    bin_rpm = 60.0 / (float(d["frame_s"]) * float(d["order"]))  # one STFT bin, rpm
    ridge = np.asarray(d["ridge_rpm"], float)
    trusted = np.asarray(d["ridge_confidence"], float) >= getattr(args, "min_confidence", 0.5)
    if not trusted.any():
        return
    at_edge = trusted & ((ridge - lo <= bin_rpm) | (hi - ridge <= bin_rpm))
    if np.count_nonzero(at_edge) >= 0.5 * np.count_nonzero(trusted):
        raise GearwhineInputError(
            f"--track-order {float(d['order']):g}: the speed found sits on an edge of "
            f"--rpm-range {lo:g},{hi:g} (median {float(np.median(ridge[at_edge])):.0f} rpm in "
            f"{np.count_nonzero(at_edge)} of {np.count_nonzero(trusted)} trusted frames): the "
            "order's line is outside the range or another line was followed; widen or move "
            "--rpm-range")


def _load_for_analysis(args):
    """The recording with only the channels the analysis uses, and the reference speed.

    For formats that read a subset of channels (gearwhine HDF5, stores, MCAP) the tacho is
    loaded alone, reduced to its pulses and dropped before the signal channel is loaded: peak
    memory about one channel, whatever the duration. Other formats, reader options
    (--sample-rate-hz, CSV dialect), --rpm, --track-order and channel patterns take the
    whole-recording path. Returns ``(rec, sig, sp, kin)``; ``sp.rpm`` may be a BlockRpm.
    """
    import warnings

    from gearwhine.io import load_recording
    from gearwhine.io.load import probe_channels

    simple = (getattr(args, "rpm", None) is None and not args.track_order
              and getattr(args, "sample_rate_hz", None) is None
              and not any(getattr(args, k, None) is not None
                          for k in ("delimiter", "decimal", "skip_lines"))
              and not (args.channel and any(c in args.channel for c in "*?[")))
    info = probe_channels(args.rec) if simple else None
    if info is None:
        rec = _load(args.rec, args)
        kin = _kinematics(args, rec)
        sig = _signal_channel(rec, args.channel)
        return rec, sig, reference_speed(rec, args, kin, blocks=True), kin
    names, quant, meta = info["names"], info["quantity"], info["metadata"]
    if args.channel:
        if args.channel not in names:
            raise GearwhineInputError(f"{args.rec}: no channel {args.channel!r}; channels are "
                                      f"{names}")
        sig_name = args.channel
    else:
        cands = [n for n in names if quant[n] == "acceleration"] or [
            n for n in names if quant[n] not in ("tacho", "rpm")]
        if not cands:
            raise GearwhineInputError(f"{args.rec}: no signal channel; channels are {names}")
        sig_name = cands[0]
    meta_tacho = meta.get("tacho_channel")
    if args.tacho:
        if args.tacho not in names:
            raise GearwhineInputError(f"{args.rec}: no channel {args.tacho!r}; channels are "
                                      f"{names}")
        tname = args.tacho
    elif meta_tacho in names:
        tname = meta_tacho
    else:
        cands = [n for n in names if quant[n] == "tacho"] or [
            n for n in names if quant[n] == "rpm"]
        if not cands:
            raise GearwhineInputError(
                f"{args.rec}: no tacho or rpm channel (channels {names}); give --tacho NAME "
                "or --track-order")
        tname = cands[0]
    cmd = getattr(args, "command", None) or "correlate"
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        trec = load_recording(args.rec, channels=[tname])
        kin = _kinematics(args, trec)
        targs = argparse.Namespace(**{**vars(args), "tacho": tname})
        sp = reference_speed(trec, targs, kin, blocks=True)
        del trec, targs  # the tacho samples are no longer needed: only its pulses
        rec = load_recording(args.rec, channels=[sig_name])
    for w in caught:
        print(f"gearwhine {cmd}: warning: {w.message}", file=sys.stderr)
    return rec, rec.channel(sig_name), sp, kin


def _check_orders_observable(orders, rpm, fs: float, what: str) -> None:
    """Refuse, before any work, orders that lie above Nyquist at every speed of the run."""
    import numpy as np

    lo = rpm.min() if hasattr(rpm, "scaled") else float(np.min(rpm))
    nyq = fs / 2
    bad = [o for o in orders if o * lo / 60.0 >= nyq]
    if bad:
        o = max(bad)
        raise GearwhineInputError(
            f"{what}: order {o:g} is {o * lo / 60.0:.4g} Hz already at the lowest speed "
            f"({lo:.4g} rpm), above Nyquist ({nyq:g} Hz) for the whole run; it would need a "
            f"sample rate above {2 * o * lo / 60.0:.4g} Hz"
        )


def analysis_signal(sig, fs: float, args) -> tuple[Any, str]:
    """(samples, description): the channel, or its Hilbert envelope in --envelope LO,HI."""
    band = getattr(args, "envelope", None)
    if not band:
        return sig.data, ""
    from gearwhine.correlate import envelope

    lo_hi = _floats(band, "--envelope")
    if len(lo_hi) != 2:
        raise GearwhineInputError(f"--envelope={band!r} must be LO,HI in Hz")
    return envelope(sig.data, fs, tuple(lo_hi)), f"envelope {lo_hi[0]:g}-{lo_hi[1]:g} Hz of "


def trust(sp, args) -> dict[str, Any]:
    """confidence / min_confidence keywords for the maps (tacho-less speeds only)."""
    if sp.confidence is None:
        return {}
    mc = getattr(args, "min_confidence", 0.5)
    if not (math.isfinite(mc) and 0 <= mc <= 1):
        raise GearwhineInputError(f"--min-confidence={mc!r} must be in [0, 1]")
    return {"confidence": sp.confidence, "min_confidence": mc}


def check_trusted(command: str, n_rows: int, n_dropped: int, n_frames: int, sp, args, *,
                  unit: str = "frames") -> None:
    """Warn (one line) about rows dropped for low speed confidence; exit 2 when none is left."""
    if sp.confidence is None:
        return
    import numpy as np

    mc = getattr(args, "min_confidence", 0.5)
    d = sp.profile.diagnostics
    snr = float(np.median(d["ridge_snr_db"]))
    if n_rows == 0:
        raise GearwhineInputError(
            f"tacho-less speed from order {args.track_order:g} is not trusted anywhere: ridge "
            f"SNR {snr:.1f} dB (median over {d['ridge_snr_db'].size} frames; trust needs ~"
            f"{RIDGE_SNR_HINT_DB:g} dB), every frame below --min-confidence {mc:g}")
    if n_dropped:
        print(f"gearwhine {command}: warning: dropped {n_dropped} of {n_frames} {unit} whose "
              f"tacho-less speed confidence is below {mc:g} (order {args.track_order:g}, ridge "
              f"SNR {snr:.1f} dB median)", file=sys.stderr)


RIDGE_SNR_HINT_DB = 12.0


# ---------------------------------------------------------------------------------------------
# commands


def _cmd_orders(args) -> int:
    import numpy as np

    from gearwhine.commands._outputs import check_output_options

    check_output_options(args)  # before anything is computed or written

    import gearwhine.correlate as gc

    labels = [t.strip() for t in args.orders.split(",") if t.strip()]
    orders = _floats(args.orders, "--orders")
    if len(set(orders)) != len(orders):
        dup = next(o for o in orders if orders.count(o) > 1)
        raise GearwhineInputError(f"--orders={args.orders!r} names order {dup:g} twice (one "
                                  "CSV column per order)")
    if any(o <= 0 for o in orders):
        raise GearwhineInputError(f"--orders={args.orders!r} must be > 0")
    if args.method == "vkf" and args.bandwidth_unit == "order":
        raise GearwhineInputError("--method vkf takes --bandwidth-unit hz or percent")
    if args.method == "cot":
        rec, sig, sp, kin = _load_for_analysis(args)
    else:
        rec = _load(args.rec, args)
        kin = _kinematics(args, rec)
        sig = _signal_channel(rec, args.channel)
        sp = reference_speed(rec, args, kin)
    rpm, what = sp.rpm, sp.what
    fs = rec.sample_rate_hz
    _check_orders_observable(orders, rpm, fs, f"{args.rec}: --orders")
    x, env = analysis_signal(sig, fs, args)
    kw_trust = trust(sp, args)
    if args.method == "cot":
        unit = args.bandwidth_unit or "order"
        bw = args.bandwidth
        top = max(orders) + (0 if bw is None else (
            bw if unit == "order" else bw / 100 * max(orders) if unit == "percent"
            else bw / (float(rpm.min()) / 60.0)))
        max_order = max(1.25 * top, max(orders) + 10 * args.order_resolution)
        m = gc.order_map(x, fs, rpm, order_resolution=args.order_resolution,
                         max_order=max_order, rpm_step=args.rpm_step or None, **kw_trust)
        check_trusted("orders", m.rpm.size, m.n_dropped, m.n_frames, sp, args)
        cuts = _cuts_warned(m, orders, bw, unit, labels)
    else:
        unit = args.bandwidth_unit or "hz"
        if unit == "order":
            raise GearwhineInputError("--method vkf takes --bandwidth-unit hz or percent")
        if args.bandwidth is None:
            kw = {"bandwidth_percent": 2.0}
        elif unit == "hz":
            kw = {"bandwidth_hz": args.bandwidth}
        else:
            kw = {"bandwidth_percent": args.bandwidth}
        res = gc.vold_kalman(x, fs, rpm, orders, labels=tuple(labels),
                             return_waveforms=False, **kw)
        conf = None
        if kw_trust:
            import numpy as np

            conf = np.interp(res.time_s, np.arange(x.size) / fs, kw_trust["confidence"])
        cuts = res.cuts_by_rpm(args.rpm_step or 10.0, confidence=conf,
                               min_confidence=kw_trust.get("min_confidence"))
        if conf is not None:
            n_bad = int(np.count_nonzero(conf < kw_trust["min_confidence"]))
            check_trusted("orders", cuts.rpm.size, n_bad, conf.size, sp, args,
                          unit="samples")
    df = cuts.to_frame()
    out = Path(args.csv)
    out.parent.mkdir(parents=True, exist_ok=True)
    df.to_csv(out, index=False)
    print(f"orders: {env}{sig.name!r} [{sig.unit} rms], rpm from {what}; {len(df)} rows, "
          f"{args.method} -> {out}", file=sys.stderr)
    return 0


def _cuts_warned(m, orders, bw, unit, labels):
    """order_cuts with its leakage warnings printed as one line each on stderr."""
    import warnings

    import gearwhine.correlate as gc

    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        cuts = gc.order_cuts(m, orders, bandwidth=bw, bandwidth_unit=unit, labels=tuple(labels))
    for w in caught:
        print(f"gearwhine orders: warning: {w.message}", file=sys.stderr)
    return cuts


def unit_label(unit: str) -> str:
    """A unit for an axis label; files without units say so instead of 're 1 1'."""
    return unit if unit not in ("", "1") else "(unit of the file)"


def is_constant_speed(rpm) -> bool:
    """A speed that varies by less than 0.5 % (a constant-speed record: draw against time)."""
    import numpy as np

    r = np.asarray(rpm, dtype=float)
    return r.size == 0 or float(np.ptp(r)) <= 0.005 * float(np.mean(r))


def no_offset(axis) -> None:
    """Plain tick labels (no '1e-9+1.797e3' offset notation) on a matplotlib axis."""
    from matplotlib.ticker import ScalarFormatter

    fmt = ScalarFormatter(useOffset=False)
    fmt.set_scientific(False)
    axis.set_major_formatter(fmt)


def plot_map(ax, spectral_map, *, db_range: float = 60.0, reference: float = 1.0,
             title: str = "", unit: str = "", against: str = "auto") -> Any:
    """Draw an OrderMap / Waterfall / PowerMap in dB on ``ax``; returns the image.

    ``against``: ``"rpm"``, ``"time"`` or ``"auto"`` (time for a constant-speed map, whose rpm
    axis would have no extent)."""
    import numpy as np

    from gearwhine.correlate._spectral import imshow_extent

    db = spectral_map.level_db(reference)
    top = float(np.nanmax(db)) if np.isfinite(db).any() else 0.0
    t = getattr(spectral_map, "time_s", None)
    r_rows = np.asarray(spectral_map.rpm, float)
    monotonic = r_rows.size < 2 or bool(np.all(np.diff(r_rows) >= 0)
                                        or np.all(np.diff(r_rows) <= 0))
    if against == "auto":  # time when rpm cannot be an axis: constant, or wandering speed
        against = "time" if t is not None and t.size > 1 and (
            is_constant_speed(r_rows) or not monotonic) else "rpm"
    if against == "time":
        order = np.argsort(t)
        db = db[order]
        extent = imshow_extent(spectral_map.axis, t[order])
    else:
        extent = spectral_map.extent()
    im = ax.imshow(db, origin="lower", aspect="auto", extent=extent,
                   vmin=top - db_range, vmax=top, cmap=PlotStyle.cmap, interpolation="nearest")
    kind = getattr(spectral_map, "axis_kind", "freq")
    ax.set_xlabel("frequency [Hz]" if kind == "freq" else "order")
    if against == "time":
        r = r_rows
        if is_constant_speed(r):
            ax.set_ylabel(f"time [s]  (constant speed {float(np.mean(r)):.1f} rpm, "
                          f"± {float(np.std(r)):.2g})")
        else:
            ax.set_ylabel(f"time [s]  (speed {float(r.min()):.0f}-{float(r.max()):.0f} rpm, "
                          "not monotonic)")
    else:
        ax.set_ylabel("rpm")
    no_offset(ax.yaxis)
    no_offset(ax.xaxis)
    if title:
        ax.set_title(title, fontsize=9)
    return im


def _figure(nrows: int = 1, ncols: int = 1, **kw):
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt, *plt.subplots(nrows, ncols, **kw)


def _cmd_waterfall(args) -> int:
    import numpy as np

    from gearwhine.commands._outputs import check_output_options

    check_output_options(args)  # before anything is computed or written

    import gearwhine.correlate as gc

    if not args.png and not args.csv:
        raise GearwhineInputError("waterfall needs --png and/or --csv")
    rec, sig, sp, kin = _load_for_analysis(args)
    rpm, what = sp.rpm, sp.what
    fs = rec.sample_rate_hz
    x, env = analysis_signal(sig, fs, args)
    kw_trust = trust(sp, args)
    if args.kind == "freq":
        m = gc.rpm_frequency_map(x, fs, rpm, freq_resolution_hz=args.resolution or 5.0,
                                 max_freq_hz=args.max_freq, window=args.window,
                                 rpm_step=args.rpm_step, scaling=args.scaling, **kw_trust)
    else:
        m = gc.order_map(x, fs, rpm, order_resolution=args.resolution or 0.1,
                         max_order=args.max_order, window=args.window, rpm_step=args.rpm_step,
                         scaling=args.scaling, **kw_trust)
    check_trusted("waterfall", m.rpm.size, m.n_dropped, m.n_frames, sp, args)
    constant = sp.constant or is_constant_speed(m.rpm)
    r_rows = np.asarray(m.rpm, float)
    wandering = r_rows.size > 1 and not (np.all(np.diff(r_rows) >= 0)
                                         or np.all(np.diff(r_rows) <= 0))
    if args.csv:
        import pandas as pd

        df = pd.DataFrame(m.amplitude, columns=[f"{v:g}" for v in m.axis])
        df.insert(0, "rpm", m.rpm)
        df.insert(1, "time_s", m.time_s)
        if m.confidence is not None:
            df.insert(2, "rpm_confidence", m.confidence)
        Path(args.csv).parent.mkdir(parents=True, exist_ok=True)
        df.to_csv(args.csv, index=False)
    if args.png:
        plt, fig, ax = _figure(figsize=(8, 5))
        dbref, dblabel = _db_reference(sig.unit)
        im = plot_map(ax, m, db_range=args.db_range, reference=dbref,
                      against="time" if constant or wandering else "rpm",
                      title=f"{Path(args.rec).name} — {env}{sig.name} ({args.scaling})\n"
                            f"rpm of the {args.reference} from {what}")
        label = {"rms": "rms", "peak": "peak", "power": "mean square",
                 "psd": "PSD, per Hz"}[args.scaling]
        fig.colorbar(im, ax=ax, label=f"{dblabel} ({label})")
        if args.orders:
            ords = _floats(args.orders, "--orders")
            ext = ax.images[0].get_extent()
            if constant or args.kind == "order":  # vertical: orders (or their frequencies)
                r0 = float(np.mean(m.rpm))
                for o in ords:
                    xo = o * r0 / 60.0 if args.kind == "freq" else o
                    ax.axvline(xo, color="w", ls="--", lw=0.8)
                    ax.text(xo, ext[3], f" {o:g}", color="w", fontsize=7, va="top")
            elif args.kind == "freq":
                r = np.array([m.rpm.min(), m.rpm.max()])
                for o in ords:
                    ax.plot(o * r / 60.0, r, "w--", lw=0.8)
                    ax.text(o * r[1] / 60.0, r[1], f" {o:g}", color="w", fontsize=7,
                            va="top")
            ax.set_xlim(ext[:2])
            ax.set_ylim(ext[2:])
        Path(args.png).parent.mkdir(parents=True, exist_ok=True)
        fig.tight_layout()
        fig.savefig(args.png, dpi=PlotStyle.dpi)
        plt.close(fig)
    print(f"waterfall: {env}{sig.name!r}, {m.amplitude.shape[0]} rows x "
          f"{m.amplitude.shape[1]} bins{' (constant speed: against time)' if constant else ''}"
          f" -> {', '.join(str(p) for p in (args.png, args.csv) if p)}", file=sys.stderr)
    return 0


def _carrier_map(x, fs, rpm_ref, kin, reference, *, order_resolution, max_order, rpm_step,
                 **kw_trust):
    import gearwhine.correlate as gc
    from gearwhine.correlate.blocks import BlockRpm

    rpm_c = (rpm_ref.scaled(kin.convert_rpm(1.0, reference, "carrier"))
             if isinstance(rpm_ref, BlockRpm) else kin.convert_rpm(rpm_ref, reference, "carrier"))
    step = None if rpm_step is None else float(kin.convert_rpm(rpm_step, reference, "carrier"))
    m = gc.order_map(x, fs, rpm_c, order_resolution=order_resolution, max_order=max_order,
                     rpm_step=step, **kw_trust)
    return m


def _families(cmap, kin, harmonics, n_max):
    import gearwhine.correlate as gc

    return [gc.sideband_family(cmap, kin, reference="carrier", harmonic=h, n_max=n_max)
            for h in harmonics]


def _cmd_sidebands(args) -> int:
    import pandas as pd

    from gearwhine.commands._outputs import check_output_options

    check_output_options(args)  # before anything is computed or written

    harmonics = [int(h) for h in _floats(args.harmonics, "--harmonics")]
    rec, sig, sp, kin = _load_for_analysis(args)
    rpm, what = sp.rpm, sp.what
    x, env = analysis_signal(sig, rec.sample_rate_hz, args)
    # the floor of each line comes from up to n_max + 4 carrier orders around it
    top = (max(harmonics) * kin.z_ring + args.n_max + 6)
    cmap = _carrier_map(x, rec.sample_rate_hz, rpm, kin, args.reference,
                        order_resolution=args.order_resolution, max_order=top,
                        rpm_step=args.rpm_step, **trust(sp, args))
    check_trusted("sidebands", cmap.rpm.size, cmap.n_dropped, cmap.n_frames, sp, args)
    fams = _families(cmap, kin, harmonics, args.n_max)
    for f in fams:
        if f.snr_db is not None and not f.mesh_significant:
            print(f"gearwhine sidebands: warning: mesh harmonic {f.theory.harmonic} (carrier "
                  f"order {f.theory.harmonic * kin.z_ring}) is not significant: "
                  f"{f.mesh_snr_db:.1f} dB over its local noise floor (< 6 dB); the family's "
                  "energy ratio and asymmetry are noise", file=sys.stderr)
    rpm_ref = kin.convert_rpm(fams[0].rpm, "carrier", args.reference)
    wide, lines = [], []
    dbref, dblabel = _db_reference(sig.unit)
    for f in fams:
        d = f.to_frame().drop(columns=["rpm"])
        d = d.rename(columns={"energy_ratio": f"energy_ratio_h{f.theory.harmonic}",
                              "asymmetry": f"asymmetry_h{f.theory.harmonic}"})
        wide.append(d)
        ln = f.lines_frame(reference_level=dbref)
        ln.insert(0, "harmonic", f.theory.harmonic)
        ln["level_unit"] = dblabel  # mean_level_db's reference (dB re 1e-6 m/s^2 for m/s^2)
        lines.append(ln)
    df = pd.concat([pd.DataFrame({"rpm": rpm_ref})] + wide, axis=1)
    out = Path(args.csv)
    out.parent.mkdir(parents=True, exist_ok=True)
    df.to_csv(out, index=False)
    lines_path = out.with_suffix(".lines.csv")
    pd.concat(lines, ignore_index=True).to_csv(lines_path, index=False)
    if args.png:
        plot_families(args.png, fams, rpm_ref, title=f"{Path(args.rec).name} — {sig.name}",
                      unit=sig.unit, reference=args.reference)
    print(f"sidebands: {env}{sig.name!r}, harmonics {harmonics}, rpm from {what} -> {out}, "
          f"{lines_path}", file=sys.stderr)
    return 0


def _stem_family(ax, f, insignificant: bool, title: str, unit: str, rpm: float,
                 reference: str) -> None:
    import numpy as np

    ms = np.mean(f.amplitude**2, axis=0)
    db = 10 * np.log10(np.maximum(ms, 1e-300))
    sig = np.ones(db.size, bool) if f.significant is None else np.asarray(f.significant)
    for j, q in enumerate(f.theory.carrier_orders):
        surv = f.theory.labels[j] == "survives"
        col = "C0" if (sig[j] and not insignificant) else "0.65"
        ax.plot([q, q], [db.min() - 10, db[j]], "-" if surv else ":", color=col, lw=2)
        ax.plot(q, db[j], "o", color=col, ms=4)
        if f.snr_db is not None:
            ax.text(q, db[j], f"{f.snr_db[j]:.0f}", fontsize=6, ha="center", va="bottom",
                    color=col)
    ax.set_xlabel(f"carrier order (constant {reference} speed {rpm:.1f} rpm)")
    ax.set_ylabel(f"dB re 1 {unit_label(unit)} rms")
    no_offset(ax.xaxis)
    ax.set_title(f"{title}\nmesh harmonic {f.theory.harmonic}: line levels, SNR (dB) above "
                 "each; solid: survive, dotted: cancel, grey: not significant"
                 + (f"\nMESH LINE NOT SIGNIFICANT ({f.mesh_snr_db:.1f} dB over the floor): "
                    "the family is noise" if insignificant else ""), fontsize=8,
                 color="0.4" if insignificant else "k")
    ax.grid(alpha=0.3)


def plot_families(path, fams, rpm_ref, *, title: str = "", unit: str = "",
                  reference: str = "sun", others=None) -> None:
    """One panel per family: level of each surviving line (solid) and cancelling line
    (dotted) versus rpm; ``others`` (sim families) dashed in the same colours."""
    import numpy as np

    dbref, dblabel = _db_reference(unit)
    plt, fig, axes = _figure(len(fams), 1, figsize=(8, 3.2 * len(fams)), squeeze=False)
    constant = is_constant_speed(rpm_ref) and others is None
    for i, f in enumerate(fams):
        ax = axes[i, 0]
        insignificant = f.snr_db is not None and not f.mesh_significant
        if constant:  # one speed: the family as a line spectrum (mean level of each line)
            _stem_family(ax, f, insignificant, title, unit, float(np.mean(rpm_ref)), reference)
            continue
        for j, q in enumerate(f.theory.carrier_orders):
            surv = f.theory.labels[j] == "survives"
            db = 20 * np.log10(np.maximum(f.amplitude[:, j], 1e-300) / dbref)
            grey = not surv or insignificant or (
                f.significant is not None and not f.significant[j])
            snr = "" if f.snr_db is None else f", {f.snr_db[j]:.0f} dB SNR"
            line, = ax.plot(rpm_ref, db, "-" if surv else ":", lw=1.2 if surv else 0.7,
                            color="0.6" if grey else None,
                            label=f"{q} ({f.theory.offsets[j]:+d}{snr})" if surv else None)
            if others is not None and surv:  # overlay the surviving lines only
                g = others[i]
                ax.plot(g[1], 20 * np.log10(np.maximum(g[0].amplitude[:, j], 1e-300) / dbref),
                        "--", color=line.get_color(), lw=0.9)
        ax.set_xlabel(f"{reference} rpm")
        no_offset(ax.xaxis)
        ax.set_ylabel(f"{dblabel} rms")
        ax.set_title(f"{title}  mesh harmonic {f.theory.harmonic}: carrier orders "
                     f"(solid: survive, dotted: cancel, grey: not significant)"
                     + ("\nMESH LINE NOT SIGNIFICANT "
                        f"({f.mesh_snr_db:.1f} dB over the floor): the family is noise"
                        if insignificant else ""), fontsize=8,
                     color="0.4" if insignificant else "k")
        ax.legend(fontsize=6, ncol=4)
        ax.grid(alpha=0.3)
    fig.tight_layout()
    Path(path).parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=PlotStyle.dpi)
    plt.close(fig)


# ---------------------------------------------------------------------------------------------
# compare


def _simulation_source(path: str):
    """('recording', Recording) or ('lines', Simulation-like) for --sim."""
    p = Path(path.split(":", 1)[0]) if ":" in path and not Path(path).exists() else Path(path)
    if ":" not in path and p.suffix.lower() in (".h5", ".hdf5", ".hdf") and p.exists():
        import h5py

        with h5py.File(p, "r") as f:
            fmt = f.attrs.get("format", f.attrs.get("gearwhine_format", ""))
            fmt = fmt.decode() if isinstance(fmt, bytes) else str(fmt)
            has_rec = "recording" in f
        if fmt in ("gearwhine-simulation", "gearwhine.simulation"):
            if has_rec:
                return "recording", _load(f"{p}:recording")
            return "lines", _read_sim_lines(p)
    return "recording", _load(path)


def _sim_metadata(path: str, sim) -> dict:
    """The simulation's metadata (SIM.h5's ``metadata_json``), else the recording's."""
    import json

    meta = dict(getattr(sim, "metadata", {}) or {})
    p = Path(path.split(":", 1)[0]) if ":" in path and not Path(path).exists() else Path(path)
    filed: dict = {}
    if p.suffix.lower() in (".h5", ".hdf5", ".hdf") and p.exists():
        import h5py

        try:
            with h5py.File(p, "r") as f:
                filed = dict(json.loads(f.attrs.get("metadata_json", "{}") or "{}"))
        except (OSError, ValueError):
            filed = {}
    # the recording's own planet-pass model first when it records one (as before)
    return {**filed, **meta} if "modulation" in meta else {**meta, **filed}


def _warn_sim_vs_run(sim_meta: dict, meas) -> None:
    """One line each: a simulated housing at rounding level (its scores measure noise), or a
    simulation at another output torque than the measured run."""
    level = sim_meta.get("housing_relative_level")
    if isinstance(level, (int, float)) and level < 1e-9:  # runup.ROUNDOFF_LEVEL
        print(f"compare: warning: the simulated housing accelerometer is at rounding level "
              f"({level:.1e} of the mesh deflections, model {sim_meta.get('model', '?')}); "
              "its scores compare noise with the measurement (simulate with --model full)",
              file=sys.stderr)
    t_sim = sim_meta.get("torque_nm")
    t_run = dict(getattr(meas, "metadata", {}) or {}).get("output_torque_nm")
    try:
        t_sim, t_run = float(t_sim), float(t_run)
    except (TypeError, ValueError):
        return
    if math.isfinite(t_sim) and math.isfinite(t_run) and abs(t_sim - t_run) > 0.02 * max(
            abs(t_run), 1.0):
        print(f"compare: warning: the simulation is at {t_sim:g} N m output torque, the "
              f"measured run at {t_run:g} N m", file=sys.stderr)


def _sim_modulation(path: str, sim) -> tuple[str, str]:
    """(model, description) of the planet-pass model a simulation records, or "unknown"."""
    meta = _sim_metadata(path, sim)
    used = str(meta.get("modulation", "unknown"))
    text = str(meta.get("modulation_description", used))
    if used == "unknown":
        text = "unknown (the simulation does not record it: made before --modulation existed)"
    return used, text


def _read_sim_lines(path: Path):
    """speed_rpm, freq_hz and waterfall/<sensor> of SIM.h5 (H4's layout, read directly so the
    comparison needs nothing else from the file)."""
    import types

    import h5py
    import numpy as np

    with h5py.File(path, "r") as f:
        missing = [k for k in ("speed_rpm", "freq_hz", "waterfall") if k not in f]
        if missing:
            raise GearwhineInputError(f"{path}: simulation file lacks {missing} and /recording")
        wf = {k: np.asarray(v[()], dtype=np.float64) for k, v in f["waterfall"].items()}
        return types.SimpleNamespace(speed_rpm=np.asarray(f["speed_rpm"][()], float),
                                     freq_hz=np.asarray(f["freq_hz"][()], float),
                                     waterfall=wf, source=str(path))


def _sim_lines_waterfall(sim, channel: str | None, freq_resolution_hz: float):
    """Waterfall of a simulation file's line spectra (sun rpm assumed for speed_rpm)."""
    import numpy as np

    import gearwhine.correlate as gc

    wf = dict(sim.waterfall)
    if not wf:
        raise GearwhineInputError(f"{getattr(sim, 'source', 'simulation')}: no waterfall")
    name = channel if channel in wf else next(iter(wf))
    amp = np.asarray(wf[name], dtype=np.float64)
    speed = np.asarray(sim.speed_rpm, float)
    freq = np.asarray(sim.freq_hz, float)
    ok = np.all(np.isfinite(amp), axis=1) & np.isfinite(speed)  # unconverged rows are NaN
    if not ok.any():
        raise GearwhineInputError(f"{getattr(sim, 'source', 'simulation')}: every speed of "
                                  f"waterfall {name!r} is NaN (unconverged)")
    speed, amp = speed[ok], amp[ok]
    return name, gc.waterfall_from_lines(speed, freq, amp,
                                         freq_resolution_hz=freq_resolution_hz), (speed, freq, amp)


#: Units compare brings to SI before scoring: (factor to the SI unit, SI unit).
_TO_SI = {"g": (9.80665, "m/s^2"), "mm/s": (1e-3, "m/s"), "mm": (1e-3, "m"), "um": (1e-6, "m")}


def _in_si(ch):
    """The channel in SI units (g -> m/s^2, mm/s -> m/s, mm, um -> m), else unchanged."""
    import dataclasses

    factor, unit = _TO_SI.get(ch.unit, (1.0, ch.unit))
    if factor == 1.0:
        return ch
    return dataclasses.replace(ch, data=ch.data * factor, unit=unit)


def _cmd_compare(args) -> int:
    import numpy as np
    import pandas as pd

    from gearwhine.commands._outputs import check_output_options

    check_output_options(args)  # before anything is computed or written

    import gearwhine.correlate as gc

    if getattr(args, "envelope", None):
        raise GearwhineInputError("--envelope is for orders, waterfall, spectrum and sidebands; "
                                  "compare scores the raw signals")
    # the simulation first: a wrong --sim file fails in a second, not after the analysis
    kind, sim = _simulation_source(args.sim)
    if args.sim_channel:
        names = list(sim.waterfall) if kind == "lines" else list(sim.channel_names)
        if args.sim_channel not in names:
            raise GearwhineInputError(f"--sim {args.sim}: no channel {args.sim_channel!r} "
                                      f"(has {names})")
    meas = _load(args.measured, args)
    kin = _kinematics(args, meas)
    ref = args.reference
    orders = (_floats(args.orders, "--orders") if args.orders
              else [kin.mesh_order(ref, h) for h in (1, 2, 3, 4)])
    labels = ([t.strip() for t in args.orders.split(",") if t.strip()] if args.orders
              else [f"{o:g}" for o in orders])
    harmonics = [int(h) for h in _floats(args.harmonics, "--harmonics")]
    out = Path(args.out)
    msig = _in_si(_signal_channel(meas, args.channel))
    msp = reference_speed(meas, args, kin)
    mrpm, mwhat, mtrust = msp.rpm, msp.what, trust(msp, args)
    fs_m = meas.sample_rate_hz
    fmax = args.max_freq or min(fs_m / 2, 1.2 * max(orders) * float(mrpm.max()) / 60.0)
    df_hz = args.freq_resolution
    mwf = gc.rpm_frequency_map(msig.data, fs_m, mrpm, freq_resolution_hz=df_hz,
                               max_freq_hz=fmax, rpm_step=args.rpm_step, **mtrust)
    mo = max(orders) * 1.25
    res_o = 0.1
    mmap = gc.order_map(msig.data, fs_m, mrpm, order_resolution=res_o, max_order=mo,
                        rpm_step=args.rpm_step, **mtrust)
    check_trusted("compare", mmap.rpm.size, mmap.n_dropped, mmap.n_frames, msp, args)
    mcuts = gc.order_cuts(mmap, orders, labels=tuple(labels))
    floor = gc.noise_floor_cuts(mmap, mcuts)

    used, used_text = _sim_modulation(args.sim, sim)
    print(f"compare: the simulation's planet-pass model: {used_text}", file=sys.stderr)
    _warn_sim_vs_run(_sim_metadata(args.sim, sim), meas)
    if used != args.modulation:
        print(f"compare: warning: the simulation used --modulation {used}, not "
              f"{args.modulation} (--modulation)", file=sys.stderr)
    sim_fams = None
    if kind == "recording":
        ssig = _in_si(_signal_channel(sim, args.sim_channel or (
            args.channel if args.channel in sim.channel_names else None)))
        if ssig.unit != msig.unit:
            # same numbers in different units were scored as equal (0 dB for g vs m/s^2)
            raise GearwhineInputError(
                f"--sim {args.sim}: channel {ssig.name!r} is in {ssig.unit or 'no unit'}, the "
                f"measured {msig.name!r} in {msig.unit or 'no unit'}: the levels cannot be "
                "compared")
        # the simulated recording's own tacho (its metadata / channel ppr, sun by default)
        sargs = argparse.Namespace(**{**vars(args), "tacho": None, "channel": ssig.name,
                                      "track_order": None, "ppr": None, "tacho_shaft": None,
                                      "rpm": None})
        srpm, swhat = _reference_rpm(sim, sargs, kin)
        fs_s = sim.sample_rate_hz
        swf = gc.rpm_frequency_map(ssig.data, fs_s, srpm, freq_resolution_hz=df_hz,
                                   max_freq_hz=min(fmax, fs_s / 2), rpm_step=args.rpm_step)
        smap = gc.order_map(ssig.data, fs_s, srpm, order_resolution=res_o, max_order=mo,
                            rpm_step=args.rpm_step)
        scuts = gc.order_cuts(smap, orders, labels=tuple(labels))
        sname = ssig.name
    else:
        sname, swf, raw = _sim_lines_waterfall(sim, args.sim_channel or args.channel, df_hz)
        if msig.unit != "m/s^2":
            print(f"compare: warning: the simulation's waterfall is in m/s^2, the measured "
                  f"{msig.name!r} in {msig.unit or 'no unit'}: levels are not comparable",
                  file=sys.stderr)
        swhat = "simulation speeds"
        if ref != "sun":
            swf = gc.Waterfall(freq_hz=swf.freq_hz, rpm=kin.convert_rpm(swf.rpm, "sun", ref),
                               time_s=swf.time_s, amplitude=swf.amplitude, density=swf.density,
                               freq_resolution_hz=swf.freq_resolution_hz, scaling="rms",
                               window=swf.window, enbw=swf.enbw)
        scuts = gc.order_cuts(swf, orders, bandwidth=2 * df_hz, bandwidth_unit="hz",
                              labels=tuple(labels), warn_narrow=False)

    # the common grid before anything is written: no overlap leaves no half-written folder
    try:
        grid = gc.common_grid(swf, mwf, rpm_step=args.rpm_step, axis_step=df_hz)
    except GearwhineInputError as exc:
        raise GearwhineInputError(
            f"{exc}: simulated {np.nanmin(swf.rpm):.0f}-{np.nanmax(swf.rpm):.0f} rpm, "
            f"{float(swf.freq_hz[0]):g}-{float(swf.freq_hz[-1]):g} Hz; measured "
            f"{np.nanmin(mwf.rpm):.0f}-{np.nanmax(mwf.rpm):.0f} rpm, "
            f"{float(mwf.freq_hz[0]):g}-{float(mwf.freq_hz[-1]):g} Hz ({ref} rpm)") from None
    out.mkdir(parents=True, exist_ok=True)
    written = []

    def save(df, name):
        df.to_csv(out / name, index=False)
        written.append(name)

    save(pd.DataFrame([{"key": "modulation", "value": used},
                       {"key": "modulation_description", "value": used_text},
                       {"key": "expected_modulation", "value": args.modulation}]),
         "simulation_info.csv")
    save(gc.order_cut_scores(scuts, mcuts, noise_floor=floor), "order_scores.csv")
    f_scale = 1.0
    dbref, _ = _db_reference(msig.unit)
    save(gc.resonance_scores(scuts, mcuts, order_frequency_scale=f_scale, noise_floor=floor,
                             reference=dbref), "resonances.csv")
    sg = gc.to_common_grid(swf, grid, label="sim")
    mg = gc.to_common_grid(mwf, grid, label="measured")
    sim_score = gc.waterfall_similarity(sg, mg)
    save(sim_score.to_frame(), "waterfall_similarity.csv")
    save(scuts.to_frame(), "order_cuts_sim.csv")
    save(mcuts.to_frame(), "order_cuts_measured.csv")

    # sideband families: measured by COT in carrier orders; simulated likewise or from lines
    sb_rows, sb_sum = [], []
    meas_fams = None
    try:
        top = max(harmonics) * kin.z_ring + args.n_max + 2
        mc = _carrier_map(msig.data, fs_m, mrpm, kin, ref, order_resolution=0.25,
                          max_order=top, rpm_step=args.rpm_step, **mtrust)
        meas_fams = _families(mc, kin, harmonics, args.n_max)
        if kind == "recording":
            sc = _carrier_map(ssig.data, fs_s, srpm, kin, ref, order_resolution=0.25,
                              max_order=top, rpm_step=args.rpm_step)
        else:
            # the simulation's own lines (speed_rpm of the sun), not the coarse common grid
            rpm_c = kin.convert_rpm(raw[0], "sun", "carrier")
            sc = gc.order_map_from_lines(rpm_c, raw[1], raw[2], order_resolution=0.25,
                                         max_order=top)
        sim_fams = _families(sc, kin, harmonics, args.n_max)
        for fs_, fm_ in zip(sim_fams, meas_fams, strict=True):
            sb_rows.append(gc.sideband_scores(fs_, fm_, reference=dbref))
            sb_sum.append(gc.sideband_summary(fs_, fm_))
        save(pd.concat(sb_rows, ignore_index=True), "sideband_scores.csv")
        save(pd.concat(sb_sum, ignore_index=True), "sideband_summary.csv")
    except GearwhineInputError as exc:
        print(f"compare: sideband scores skipped: {exc}", file=sys.stderr)

    _plot_compare(out, swf, mwf, sg, mg, sim_score, scuts, mcuts, floor, msig.unit, ref)
    written += ["waterfalls.png", "order_cuts.png"]
    if meas_fams and sim_fams:
        plot_families(out / "sidebands.png", meas_fams,
                      kin.convert_rpm(meas_fams[0].rpm, "carrier", ref),
                      title="measured (solid; grey dotted: cancelling) vs sim (dashed)",
                      unit=msig.unit, reference=ref,
                      others=[(g, kin.convert_rpm(g.rpm, "carrier", ref)) for g in sim_fams])
        written.append("sidebands.png")
    print(f"compare: measured {msig.name!r} (rpm from {mwhat}) vs sim {sname!r} "
          f"({swhat}); wrote {', '.join(written)} in {out}", file=sys.stderr)
    return 0


def _plot_compare(out, swf, mwf, sg, mg, score, scuts, mcuts, floor, unit, ref) -> None:
    import numpy as np

    dbref, dblabel = _db_reference(unit)
    plt, fig, axes = _figure(1, 3, figsize=(15, 4.8))
    top = np.nanmax(mg.level_db(dbref))
    for ax, m, t in ((axes[0], mg, "measured"), (axes[1], sg, "simulated")):
        db = m.level_db(dbref)
        im = ax.imshow(db, origin="lower", aspect="auto", extent=m.extent(), vmin=top - 60,
                       vmax=top, cmap=PlotStyle.cmap, interpolation="nearest")
        ax.set_title(f"{t} (common grid)", fontsize=9)
        ax.set_xlabel("frequency [Hz]")
        ax.set_ylabel(f"{ref} rpm")
    fig.colorbar(im, ax=axes[1], label=f"{dblabel} rms")
    im = axes[2].imshow(score.level_error_db, origin="lower", aspect="auto",
                        extent=mg.extent(), vmin=-20, vmax=20, cmap="RdBu_r",
                        interpolation="nearest")
    axes[2].set_title(f"sim − measured, corr {score.correlation:.2f}, "
                      f"shift {score.shift:+.1f} Hz", fontsize=9)
    axes[2].set_xlabel("frequency [Hz]")
    fig.colorbar(im, ax=axes[2], label="dB")
    fig.tight_layout()
    fig.savefig(out / "waterfalls.png", dpi=PlotStyle.dpi)
    plt.close(fig)

    n = mcuts.orders.size
    plt, fig, axes = _figure(n, 1, figsize=(8, 2.8 * n), squeeze=False)
    for j in range(n):
        ax = axes[j, 0]
        ax.plot(mcuts.rpm, mcuts.level_db(dbref)[:, j], "k-", lw=1.2, label="measured")
        ax.plot(scuts.rpm, scuts.level_db(dbref)[:, j], "C3--", lw=1.2, label="simulated")
        ax.plot(floor.rpm, floor.level_db(dbref)[:, j], ":", color="0.5", lw=0.8,
                label="measured floor")
        ax.set_title(f"order {mcuts.labels[j]} ({ref})", fontsize=9)
        ax.set_ylabel(f"{dblabel} rms")
        ax.grid(alpha=0.3)
        ax.legend(fontsize=7)
    axes[-1, 0].set_xlabel(f"{ref} rpm")
    fig.tight_layout()
    fig.savefig(out / "order_cuts.png", dpi=PlotStyle.dpi)
    plt.close(fig)
