"""``gearwhine sweep`` and ``gearwhine campaign analyse``: batch work on Dask distributed.

``gearwhine sweep SPEC.toml --out SWEEP.h5 [--csv OUT.csv] [--scheduler ADDRESS] [--workers N]
[--plot DIR] [--pareto X,Y]``: every variant of a design sweep (``docs/batch.md``), resumable.

``gearwhine campaign analyse STORE.h5 [--sim SIM.h5 ...] [--scheduler ADDRESS] [--workers N]``:
order cuts, waterfalls, sideband families (and scores against the simulations) of every run
and sensor, written into the store per run.

Thin: parse, call :mod:`gearwhine.batch`, print. Progress goes to stderr as tasks done / total,
rate and ETA.
"""

from __future__ import annotations

import sys
import time

__all__ = ["register", "register_campaign_analyse", "RateProgress"]


class RateProgress:
    """Callable ``(done, total)`` writing ``label: done/total, rate, ETA`` to stderr.

    On a terminal the line is redrawn; otherwise a line is printed at most every
    ``interval_s`` and at the end, so logs stay short.
    """

    def __init__(self, label: str, *, unit: str = "tasks", stream=None,
                 interval_s: float = 2.0) -> None:
        self.label = label
        self.unit = unit
        self.stream = stream if stream is not None else sys.stderr
        self.interval_s = float(interval_s)
        self.t0 = time.perf_counter()
        self._last = -1e9
        self._tty = bool(getattr(self.stream, "isatty", lambda: False)())

    def __call__(self, done: int, total: int) -> None:
        now = time.perf_counter()
        if done == 0:  # the work starts now (after the cluster came up)
            self.t0 = now
        if done < total and done > 0 and now - self._last < (0.2 if self._tty
                                                              else self.interval_s):
            return
        self._last = now
        el = now - self.t0
        rate = done / el if el > 0 and done else 0.0
        eta = (total - done) / rate if rate > 0 else float("nan")
        eta_s = f"ETA {eta:.0f} s" if eta == eta else "ETA -"
        line = (f"{self.label}: {done}/{total} {self.unit} done, {rate:.2f} {self.unit}/s, "
                f"{eta_s}, {el:.1f} s elapsed")
        if self._tty:
            self.stream.write("\r" + line + ("\n" if done >= total else ""))
        else:
            self.stream.write(line + "\n")
        self.stream.flush()


def _log(msg: str) -> None:
    print(msg, file=sys.stderr)


def _engine_args(p) -> None:
    p.add_argument("--scheduler", metavar="ADDRESS", default=None,
                   help="Dask scheduler address (tcp://host:8786); default: a local cluster")
    p.add_argument("--workers", type=int, metavar="N", default=None,
                   help="worker processes of the local cluster (default: CPU count)")
    p.add_argument("--flush-s", type=float, default=5.0,
                   help="rewrite the output (atomically) at most this often while results "
                        "arrive (default 5 s; 0: after every result)")


def register(sub) -> None:
    """Add the ``sweep`` sub-command."""
    p = sub.add_parser("sweep", help="design sweep: every variant of SPEC.toml on Dask "
                                     "(resumable) -> SWEEP.h5, CSV, plots")
    p.add_argument("spec", metavar="SPEC.toml", help="sweep spec ([sweep], [vary], "
                                                     "[monte_carlo]; docs/batch.md)")
    p.add_argument("--out", required=True, metavar="SWEEP.h5", help="output (resumed when "
                                                                    "present)")
    p.add_argument("--csv", metavar="OUT.csv", default=None, help="also write the table as CSV")
    _engine_args(p)
    p.add_argument("--plot", metavar="DIR", default=None,
                   help="write metrics_vs_keys.png and pareto.png to DIR")
    p.add_argument("--pareto", metavar="X,Y", default="dte_max_um,lw_max_db",
                   help="the two metrics of the Pareto view (default dte_max_um,lw_max_db)")
    p.set_defaults(func=_sweep)


def register_campaign_analyse(csub) -> None:
    """Add ``campaign analyse`` to the ``campaign`` sub-command group."""
    p = csub.add_parser("analyse", help="order cuts, waterfalls, sidebands (and scores with "
                                        "--sim) of every run and sensor, into the store")
    p.add_argument("store", metavar="STORE.h5", help="the campaign store")
    p.add_argument("--sim", metavar="SIM.h5", action="append", default=[],
                   help="simulation(s) to score against (gearwhine simulate output); each run "
                        "takes the one nearest its torque; repeat for several torques")
    p.add_argument("--runs", metavar="A,B", default=None, help="only these runs")
    p.add_argument("--gearset", metavar="FILE", default=None,
                   help="gear set for the kinematics (default: each campaign's own)")
    p.add_argument("--max-freq-hz", type=float, default=10_000.0,
                   help="top of the waterfalls (default 10000)")
    _engine_args(p)
    p.set_defaults(func=_analyse)


def _check_engine(args) -> None:
    from gearwhine.errors import GearwhineInputError

    if args.workers is not None and args.workers < 1:
        raise GearwhineInputError(f"--workers {args.workers} must be >= 1")
    if args.scheduler is not None and args.workers is not None:
        raise GearwhineInputError("--workers sizes a local cluster; with --scheduler the "
                                  "cluster's own workers are used")
    if not args.flush_s >= 0:
        raise GearwhineInputError(f"--flush-s {args.flush_s} must be >= 0")


def _sweep(args) -> int:
    from pathlib import Path

    from gearwhine.batch.spec import load_sweep_spec
    from gearwhine.batch.sweep import METRICS, run_sweep
    from gearwhine.errors import GearwhineInputError

    _check_engine(args)
    pareto = [s.strip() for s in args.pareto.split(",")]
    if len(pareto) != 2 or any(m not in METRICS for m in pareto):
        raise GearwhineInputError(f"--pareto {args.pareto!r} must be two metrics of "
                                  f"{', '.join(METRICS)}")
    spec = load_sweep_spec(args.spec)
    if args.plot is not None and not Path(args.plot).parent.is_dir():
        raise GearwhineInputError(f"--plot {args.plot}: directory {Path(args.plot).parent} "
                                  "does not exist")
    rep = run_sweep(spec, args.out, csv=args.csv, scheduler=args.scheduler,
                    n_workers=args.workers, progress=RateProgress("sweep", unit="variants"),
                    log=_log, flush_s=args.flush_s)
    print(f"{rep.path}: {rep.total} variants ({rep.already} already there, {rep.computed} "
          f"computed, {rep.errors} failed with an error row)"
          + ("" if rep.file_changed else "; file not modified")
          + (f"; table in {rep.csv}" if rep.csv else ""))
    if args.plot is not None:
        _sweep_plots(spec, rep, Path(args.plot), pareto)
    if rep.lost:
        for k, why in list(rep.lost.items())[:10]:
            print(f"gearwhine sweep: variant {k} not computed: {why}", file=sys.stderr)
        print(f"gearwhine sweep: {len(rep.lost)} variants could not be computed (workers "
              "lost); run the same command again to compute them", file=sys.stderr)
        return 1
    return 0


def _sweep_plots(spec, rep, folder, pareto) -> None:
    from gearwhine.batch.spec import expand_variants
    from gearwhine.io.sweep_h5 import read_sweep, sweep_table
    from gearwhine.review.sweep_figures import plot_metrics_vs_keys, plot_pareto

    folder.mkdir(parents=True, exist_ok=True)
    stored = read_sweep(rep.path)
    table = sweep_table(spec, expand_variants(spec), stored.results)
    keys = list(spec.keys)
    title = f"{spec.gearset} sweep"
    a = plot_metrics_vs_keys(table, keys, ["lw_mean_db", "lw_max_db", "dte_max_um",
                                           "critical_speed_rpm"],
                             folder / "metrics_vs_keys.png", title=title)
    b = plot_pareto(table, pareto[0], pareto[1], folder / "pareto.png",
                    color_key=keys[0] if keys else None, title=title)
    print(f"plots: {a}, {b}")


def _warn_rounding_level_sims(paths) -> None:
    """One stderr line per --sim whose housing accelerometer is at rounding level (as
    ``compare`` does): its scores would compare noise with the measurement."""
    import sys
    from pathlib import Path

    from gearwhine.commands.correlate import _sim_metadata

    for path in paths:
        if not Path(path).is_file():
            continue  # analyse_campaign names a missing file
        level = _sim_metadata(str(path), None).get("housing_relative_level")
        if isinstance(level, (int, float)) and level < 1e-9:  # runup.ROUNDOFF_LEVEL
            print(f"gearwhine campaign analyse: warning: --sim {path}: the simulated housing "
                  f"accelerometer is at rounding level ({level:.1e} of the mesh deflections); "
                  "its scores compare noise with the measurement (simulate with --model full)",
                  file=sys.stderr)


def _analyse(args) -> int:
    from gearwhine.batch.campaign import analyse_campaign

    _check_engine(args)
    runs = [r.strip() for r in args.runs.split(",") if r.strip()] if args.runs else None
    _warn_rounding_level_sims(args.sim)
    rep = analyse_campaign(args.store, sims=args.sim, runs=runs, gearset=args.gearset,
                           max_freq_hz=args.max_freq_hz, scheduler=args.scheduler,
                           n_workers=args.workers, progress=RateProgress("analyse",
                                                                         unit="runs"),
                           log=_log, flush_s=args.flush_s)
    print(f"{rep.store}: {rep.total} runs ({rep.already} already analysed, {rep.computed} "
          f"analysed, {rep.errors} failed with an error entry)"
          + ("" if rep.store_changed else "; store not modified"))
    for run, msg in rep.failed.items():
        print(f"  failed: {run}: {msg}")
    if rep.lost:
        print(f"gearwhine campaign analyse: {len(rep.lost)} runs could not be analysed "
              f"(workers lost: {next(iter(rep.lost.values()))}); run the same command again",
              file=sys.stderr)
        return 1
    return 0
