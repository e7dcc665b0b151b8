"""``gearwhine demo [--out DIR]``: the main job on the embedded defaults.

Simulates the bundled gear set over the run-up, imports the virtual-bench campaign (synthetic)
into a store, tracks orders and sidebands, scores the simulation against the bench and writes
``DIR/report.html``, ``DIR/scores.csv``, the PNG figures and ``DIR/review.rrd``. Progress on
stderr. See ``docs/review.md``.
"""

from __future__ import annotations

import sys

__all__ = ["register"]


#: Reduced configuration of ``--quick`` (what the report says was left out).
QUICK_SPEEDS = "400:3000:100"
QUICK_RUN = "runup-100Nm"


def register(sub) -> None:
    """Add the ``demo`` sub-command."""
    p = sub.add_parser(
        "demo", help="the main job: simulate, import the virtual bench, compare, report",
        description="Simulate the bundled gear set over the run-up, import the virtual-bench "
        "campaign (synthetic) into a store, track orders and sidebands, score the simulation "
        "against the bench and write report.html, scores.csv, the PNG figures and review.rrd "
        "into the output folder. Model results (excitation, modal basis) are cached: a second "
        "run is much faster.",
    )
    p.add_argument("--out", default="gearwhine-demo", help="output folder (default "
                   "gearwhine-demo)")
    p.add_argument("--speeds-rpm", default=None, metavar="START:STOP:STEP",
                   help="simulated input (sun) speeds, rpm (default 300:3000:25; START > STOP "
                   "is accepted, e.g. 3000:300:10: the stationary responses are solved on the "
                   "same grid ascending)")
    p.add_argument("--runs", default=None, help="comma-separated runs of the campaign to "
                   "compare (default: all)")
    p.add_argument("--quick", action="store_true",
                   help=f"reduced configuration, marked as such in the report: run {QUICK_RUN} "
                   f"only, speeds {QUICK_SPEEDS}")
    p.add_argument("--campaign", default=None, metavar="DIR",
                   help="campaign folder (default: campaigns/neufond2019-virtual-bench of the "
                   "source checkout)")
    p.add_argument("--model", choices=("full", "lumped"), default="full",
                   help="modal model (default full: gear set + FE housing)")
    from gearwhine.commands.simulate import add_modulation_options

    add_modulation_options(p)
    p.add_argument("--modal", default=None, metavar="MODES.h5",
                   help="use this modal basis (gearwhine modes --out, or an FE export in the "
                   "gearwhine.io.modal_h5 schema) instead of building one")
    p.add_argument("--per-torque-modal", action="store_true",
                   help="one modal basis per torque (slower; default: one, reused)")
    p.add_argument("--no-cache", action="store_true",
                   help="recompute the excitations and the modal basis instead of reading them "
                   "from the cache of model results (gearwhine cache info)")
    p.set_defaults(func=_run)


def _run(args) -> int:
    import time

    from gearwhine.commands._progress import Progress
    from gearwhine.review.demo import run_demo
    from gearwhine.simulate.runup import parse_speeds_rpm

    t0 = time.perf_counter()
    speeds = None
    reduced = []
    if args.speeds_rpm:
        speeds = parse_speeds_rpm(args.speeds_rpm)
    elif args.quick:
        speeds = parse_speeds_rpm(QUICK_SPEEDS)
        reduced.append(f"speeds {QUICK_SPEEDS} rpm instead of 300:3000:25")
    runs = [r.strip() for r in args.runs.split(",") if r.strip()] if args.runs else None
    if args.quick and runs is None:
        runs = [QUICK_RUN]
        reduced.append(f"run {QUICK_RUN} only")

    def log(msg: str) -> None:
        print(msg, file=sys.stderr, flush=True)

    from gearwhine.commands.simulate import check_modulation_args

    check_modulation_args(args, None)  # the width against N: in run_demo
    from pathlib import Path

    from gearwhine.errors import GearwhineInputError

    out = Path(args.out)
    blocker = next((p for p in (out, *out.parents) if p.exists()), None)
    if blocker is not None and not blocker.is_dir():
        raise GearwhineInputError(f"--out {out}: {blocker} is a file, not a folder")
    if args.transfer_sensor:
        raise GearwhineInputError("demo: --transfer-sensor does not apply (the table's sensors "
                                  "are matched to the bench channels by name)")
    res = run_demo(args.out, campaign_dir=args.campaign, runs=runs, speeds_rpm=speeds,
                   model=args.model, per_torque_modal=args.per_torque_modal,
                   window_width=args.window_width, modal_path=args.modal,
                   modulation=args.modulation, transfer_path=args.transfer,
                   housing_frf=args.housing_frf, log=log,
                   progress_factory=lambda label: Progress(label), use_cache=not args.no_cache,
                   reduced="; ".join(reduced) or None)
    wall = time.perf_counter() - t0
    log(f"demo: wrote {res.report}, {res.scores_csv}, {res.rrd} and {len(res.figures)} "
        f"figures in {wall:.0f} s")
    h = res.headline
    log(f"demo: headline {h['run']} / {h['sensor']}: waterfall correlation "
        f"{h['waterfall_correlation']:.3f}, mean level error {h['waterfall_mean_db_error']:+.1f}"
        f" dB (rms {h['waterfall_rms_db_error']:.1f} dB)")
    log(f"demo: open the timeline with: rerun {res.rrd}")
    return 0
