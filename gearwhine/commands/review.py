"""``gearwhine review REC [--sim SIM.h5] --rrd OUT.rrd [--spawn] [--screenshot OUT.png]``:
a Rerun review timeline.

REC is any recording :func:`gearwhine.io.load_recording` reads (``STORE.h5:RUN`` included).
The run is analysed (tacho -> rpm, waterfalls, order cuts, sideband families); with ``--sim``
the simulation (its line spectra, or its continuous recording ``SIM.h5:recording``) is analysed
the same way and scored against it. The result is a ``.rrd`` file with a ``time`` and an ``rpm``
timeline and a default layout (``docs/review.md``); ``rerun OUT.rrd`` opens it.
"""

from __future__ import annotations

import sys
from pathlib import Path

__all__ = ["register"]


def register(sub) -> None:
    p = sub.add_parser(
        "review", help="Rerun timeline (.rrd) of a run-up, optionally against a simulation",
        description=__doc__.split("\n\n")[0].replace("``", ""),
    )
    p.add_argument("rec", metavar="REC", help="recording (any format, or STORE.h5:RUN)")
    p.add_argument("--sim", metavar="SIM.h5", help="simulation file (gearwhine simulate --out)")
    p.add_argument("--rrd", required=True, metavar="OUT.rrd", help="Rerun file to write")
    p.add_argument("--spawn", action="store_true", help="open the Rerun viewer on the file")
    p.add_argument("--screenshot", metavar="OUT.png", help="render the file in the real viewer "
                   "under a virtual X server (needs xvfb-run and a Vulkan driver, e.g. Debian "
                   "xvfb mesa-vulkan-drivers) and save a screenshot")
    p.add_argument("--screenshot-size", default="1920x1080", metavar="WxH",
                   help="viewer window size of --screenshot, pixels (default 1920x1080)")
    p.add_argument("--timeline", choices=("time", "rpm"), default="time",
                   help="timeline the viewer opens on (default time)")
    p.add_argument("--channel", help="accelerometer whose spectra and waterfalls are shown "
                   "(default: the first acceleration channel)")
    p.add_argument("--tacho", help="tacho channel (default: the first of quantity 'tacho')")
    p.add_argument("--ppr", type=int, help="tacho pulses per revolution (default: the "
                   "channel's, else 1)")
    p.add_argument("--track-order", type=float,
                   help="no tacho: follow this sun order in --channel (e.g. the mesh order "
                   "Zs Zr / (Zs + Zr) = 21.6 for the seed set); its per-frame confidence is "
                   "logged on the timeline as /rpm_confidence")
    p.add_argument("--rpm-range", help="LO,HI search range of --track-order, sun rpm")
    p.add_argument("--rpm", type=float, help="no tacho: constant sun speed, rpm")
    from gearwhine.commands.correlate import add_speed_trust_options

    add_speed_trust_options(p)
    p.add_argument("--gearset", default=None, help="gear-set TOML or bundled name (default: "
                   "the simulation's, else the recording's metadata, else neufond2019)")
    p.add_argument("--max-freq-hz", type=float, default=10_000.0, help="top of the waterfalls")
    p.add_argument("--freq-resolution-hz", type=float, default=12.5,
                   help="waterfall bin spacing, Hz")
    from gearwhine.commands.correlate import add_reader_options

    add_reader_options(p, envelope=False)
    p.set_defaults(func=_run)


def resolve_gearset(name: str | None, recording=None, simulation=None):
    """The gear set to use: explicit name/path, the simulation's, the recording's, bundled."""
    from gearwhine.simulate.gearset import load_gearset

    if name:
        return load_gearset(name)
    for obj in (simulation, recording):
        gs = getattr(obj, "gearset", None) if obj is not None else None
        if gs is not None and not isinstance(gs, str | Path):
            return gs
    meta = dict(getattr(recording, "metadata", {}) or {})
    ref = meta.get("gearset")
    if isinstance(ref, str) and ref:
        return load_gearset(ref.removeprefix("bundled:"))
    return load_gearset("neufond2019")


def load_simulation_channels(sim_path: str, kinematics, options):
    """Analyse a simulation file: a list of ChannelAnalysis and the Simulation (or None).

    Line spectra (``read_simulation``) are preferred: they are the spectral solver's answer
    itself; a file that only holds ``/recording`` is analysed as a recording.
    """
    from gearwhine.errors import GearwhineInputError
    from gearwhine.review.comparison import analyse_lines

    p = Path(sim_path)
    if not p.is_file():
        raise GearwhineInputError(f"{p}: no such simulation file")
    try:
        from gearwhine.io.simulation_h5 import read_simulation
    except ImportError:  # pragma: no cover - the simulation file reader is part of the package
        read_simulation = None
    sim = None
    why = ""
    if read_simulation is not None:
        try:
            sim = read_simulation(p)
        except GearwhineInputError as exc:
            sim, why = None, str(exc)
    if sim is not None and dict(sim.waterfall):
        out = []
        angles = dict(getattr(sim, "sensor_angles_deg", {}) or {})
        for name, amp in dict(sim.waterfall).items():
            out.append(analyse_lines(sim.speed_rpm, sim.freq_hz, amp, kinematics, name=name,
                                     angle_deg=angles.get(name), options=options))
        return out, sim
    from gearwhine.io import load_recording
    from gearwhine.review.comparison import analyse_run

    try:
        rec = load_recording(f"{p}:recording")
    except GearwhineInputError as exc:
        raise GearwhineInputError(
            f"{p}: not a gearwhine simulation file ({why or 'no waterfall'}) and no "
            f"/recording in it ({exc})") from None
    return list(analyse_run(rec, kinematics, options=options).channels), None


def _tacholess_speed(rec, args, kin):
    """The sun speed without a tacho: --track-order (with its confidence) or --rpm."""
    import argparse
    import math

    from gearwhine.commands.correlate import reference_speed

    if not (math.isfinite(args.min_confidence) and 0 <= args.min_confidence <= 1):
        raise ValueError(f"--min-confidence={args.min_confidence!r} must be in [0, 1]")
    ns = argparse.Namespace(rpm=args.rpm, track_order=args.track_order,
                            rpm_range=args.rpm_range, frame_s=args.frame_s,
                            min_confidence=args.min_confidence, channel=args.channel,
                            tacho=None, tacho_shaft="sun", reference="sun", ppr=None)
    sp = reference_speed(rec, ns, kin)
    print(f"review: speed: {sp.what}", file=sys.stderr)
    return sp


def _window_size(text: str) -> tuple[int, int]:
    """``"1920x1080"`` -> (1920, 1080); each side 200..8192 px."""
    try:
        w, h = (int(v) for v in str(text).lower().split("x"))
    except ValueError:
        raise ValueError(
            f"--screenshot-size {text!r}: expected WIDTHxHEIGHT, e.g. 1920x1080") from None
    if not (200 <= w <= 8192 and 200 <= h <= 8192):
        raise ValueError(f"--screenshot-size {text!r}: each side must be 200..8192 px")
    return w, h


def _run(args) -> int:
    import warnings

    if args.ppr is not None and args.ppr < 1:  # 0 used to be read as "not given"
        raise ValueError(f"--ppr={args.ppr} must be >= 1")

    from gearwhine.commands._progress import Progress
    from gearwhine.correlate.kinematics import kinematics_from_gearset
    from gearwhine.review.comparison import (
        AnalysisOptions,
        RunAnalysis,
        analyse_run,
        compare_channels,
        info_markdown,
        pair_channels,
        write_review_rrd,
    )

    out = Path(args.rrd)
    if out.suffix.lower() != ".rrd":
        raise ValueError(f"--rrd {out}: the output must end in .rrd")
    if args.screenshot and Path(args.screenshot).suffix.lower() != ".png":
        raise ValueError(f"--screenshot {args.screenshot}: the screenshot must end in .png")
    size = _window_size(args.screenshot_size)
    from gearwhine.commands.correlate import _load

    rec = _load(args.rec, args)
    gs = resolve_gearset(args.gearset, rec)
    kin = kinematics_from_gearset(gs)
    if not args.gearset and not dict(rec.metadata).get("gearset"):
        # the order cuts are labelled with this set's mesh orders: say it is an assumption
        print(f"review: warning: no gear set given (--gearset) or recorded: the bundled "
              f"{gs.name} is assumed (mesh order {kin.mesh_order('sun'):g} of the sun)",
              file=sys.stderr)
    opt = AnalysisOptions(max_freq_hz=args.max_freq_hz,
                          freq_resolution_hz=args.freq_resolution_hz)
    speed = {}
    sp = None
    if args.track_order is not None or args.rpm is not None:
        sp = _tacholess_speed(rec, args, kin)
        if sp.confidence is not None and not (sp.confidence >= args.min_confidence).any():
            from gearwhine.commands.correlate import check_trusted

            check_trusted("review", 0, 0, 0, sp, args)      # one line, exit 2
        speed = {"rpm": sp.rpm, "rpm_confidence": sp.confidence,
                 "min_confidence": args.min_confidence}
    elif args.rpm_range or args.frame_s is not None:
        raise ValueError("--rpm-range and --frame-s go with --track-order")
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", UserWarning)
        named = None
        if args.channel and args.channel in rec.channel_names and (
                rec.channel(args.channel).quantity != "acceleration"):
            named = [args.channel]       # a signal of unknown quantity, named on purpose
        elif not args.channel and not rec.channels_of("acceleration"):
            only = [c.name for c in rec.channels if c.quantity in ("other", "voltage")]
            if len(only) == 1:  # the only signal (a MAT file's Data1), as orders/spectrum take
                named = only
        meas = analyse_run(rec, kin, channels=named, tacho=args.tacho,
                           pulses_per_rev=args.ppr, options=opt,
                           progress=Progress("review: analysing"), **speed)
    channel = args.channel or meas.channels[0].name
    meas.channel(channel)  # named error if absent
    if sp is not None and sp.confidence is not None:
        from gearwhine.commands.correlate import check_trusted

        wf = meas.channel(channel).waterfall
        check_trusted("review", wf.rpm.size, wf.n_dropped, wf.n_frames, sp, args)
    comparison = None
    scores = {}
    if args.sim:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", UserWarning)
            sim_channels, _ = load_simulation_channels(args.sim, kin, opt)
        sim_run = RunAnalysis(source=args.sim, time_s=[0.0, 1.0], rpm=[0.0, 0.0],
                              kinematics=kin, channels=tuple(sim_channels))
        pairs = dict((m.name, s) for m, s in pair_channels(meas, sim_run))
        if channel not in pairs:
            raise ValueError(f"{args.sim}: no simulated channel pairs with {channel!r}")
        comparison = compare_channels(meas.channel(channel), pairs[channel],
                                      run=rec.source or args.rec)
        scores = dict(comparison.scores)
    info = info_markdown(
        f"gearwhine review: {args.rec}",
        {"run": {"recording": args.rec, "channel": channel,
                 "sample_rate_hz": rec.sample_rate_hz, "duration_s": round(rec.duration_s, 3),
                 **{k: v for k, v in dict(rec.metadata).items() if not isinstance(v, dict)}},
         "gear set": {"name": gs.name, "z_sun": kin.z_sun, "z_ring": kin.z_ring,
                      "n_planets": kin.n_planets},
         **({"simulation": {"file": args.sim, "compared with": comparison.simulated_sensor}}
            if comparison is not None else {})},
        statement=("The recording is marked synthetic." if dict(rec.metadata).get("synthetic")
                   else None),
    )
    write_review_rrd(out, meas, channel=channel, comparison=comparison, scores=scores, info=info,
                     timeline=args.timeline)
    print(f"review: wrote {out} ({out.stat().st_size / 1e6:.2f} MB); open it with: rerun {out}",
          file=sys.stderr)
    if args.screenshot:
        from gearwhine.review.screenshot import render_screenshot

        shot = render_screenshot(out, args.screenshot, width=size[0], height=size[1])
        print(f"review: wrote {shot} (the viewer's view of {out})", file=sys.stderr)
    if args.spawn:
        import shutil
        import subprocess

        viewer = shutil.which("rerun")
        if viewer is None:
            raise OSError("the rerun viewer is not on PATH (pip install rerun-sdk)")
        subprocess.Popen([viewer, str(out)])  # our own file, no shell
    return 0
