"""``gearwhine campaign import|list|show|check`` and ``gearwhine convert``.

Thin: parse, call :mod:`gearwhine.io`, print. Heavy imports (h5py, mcap) happen inside the
functions so ``gearwhine --help`` stays fast.
"""

from __future__ import annotations

import json
import sys
import warnings
from typing import Any

__all__ = ["register"]


def register(sub) -> None:
    """Add ``campaign`` (with sub-commands) and ``convert`` to the CLI."""
    p = sub.add_parser("campaign", help="import bench campaigns into an HDF5 store and inspect it")
    csub = p.add_subparsers(dest="campaign_command", metavar="SUBCOMMAND")
    p.set_defaults(func=lambda args: _no_sub(p))

    pi = csub.add_parser("import", help="validate a campaign and import every run into a store")
    pi.add_argument("campaign", help="campaign directory (holding campaign.toml) or the manifest")
    pi.add_argument("--store", required=True, help="the HDF5 store (created when absent)")
    pi.add_argument("--update", action="store_true",
                    help="replace stored runs whose source file or manifest entry changed")
    pi.add_argument("--compression", choices=("lzf", "gzip"), default=None,
                    help="compress new runs' datasets (default: none, fastest to read)")
    pi.add_argument("--json", action="store_true", help="print the import report as JSON")
    pi.add_argument("--allow-outside", action="store_true",
                    help="accept manifest paths outside the campaign folder (absolute paths, "
                    "'..', symlinks out); refused by default")
    pi.set_defaults(func=_import)

    pc = csub.add_parser("check", help="validate a campaign (every run) without writing: the "
                         "same checks as import")
    pc.add_argument("campaign", help="campaign directory or manifest")
    pc.add_argument("--allow-outside", action="store_true",
                    help="accept manifest paths outside the campaign folder")
    pc.set_defaults(func=_check)

    pl = csub.add_parser("list", help="list the runs of a store")
    pl.add_argument("store", help="the HDF5 store")
    pl.add_argument("--json", action="store_true", help="JSON for scripts")
    pl.set_defaults(func=_list)

    ps = csub.add_parser("show", help="show one run: conditions, channels, sensors, levels")
    ps.add_argument("store", help="the HDF5 store")
    ps.add_argument("run", help="run name")
    ps.add_argument("--json", action="store_true", help="JSON for scripts")
    ps.set_defaults(func=_show)

    from gearwhine.commands.batch import register_campaign_analyse  # campaign analyse (#15)

    register_campaign_analyse(csub)

    pv = sub.add_parser("convert", help="convert a recording (any readable format, or "
                                        "STORE.h5:RUN) to HDF5, MCAP, WAV or CSV")
    pv.add_argument("input", help="recording file, FILE.h5:GROUP or STORE.h5:RUN")
    pv.add_argument("output", help="output file; format from the suffix (.h5 .mcap .wav .csv)")
    pv.add_argument("--format", dest="out_format", default=None,
                    choices=("hdf5", "mcap", "wav", "csv"), help="output format (default: suffix)")
    pv.add_argument("--in-format", default=None, help="input format (default: detected)")
    pv.add_argument("--sample-rate-hz", type=float, default=None,
                    help="sample rate for a CSV without a time column")
    pv.set_defaults(func=_convert)


def _no_sub(parser) -> int:
    parser.print_help(sys.stderr)
    return 2


def _print_warnings(command: str, caught: list[warnings.WarningMessage]) -> None:
    for w in caught:
        print(f"gearwhine {command}: warning: {w.message}", file=sys.stderr)


def _import(args) -> int:
    from gearwhine.commands._progress import Progress
    from gearwhine.io.store import import_campaign

    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        report = import_campaign(args.campaign, args.store, update=args.update,
                                 compression=args.compression,
                                 allow_outside=args.allow_outside,
                                 progress=None if args.json else Progress("import"))
    _print_warnings("campaign import", caught)
    if args.json:
        print(json.dumps(report.to_dict(), indent=2))
        return 0
    if not report.store_changed:
        print(f"{report.store}: campaign {report.campaign!r} unchanged "
              f"({len(report.unchanged)} runs); store not modified")
    else:
        print(f"{report.store}: campaign {report.campaign!r}: "
              f"{len(report.added)} added, {len(report.updated)} updated, "
              f"{len(report.unchanged)} unchanged")
    for label, names in (("added", report.added), ("updated", report.updated)):
        for n in names:
            print(f"  {label}: {n}")
    for line in report.changes:
        print(f"  change: {line}")
    for n in report.not_in_manifest:
        print(f"  kept (no longer in the manifest): {n}")
    return 0


def _check(args) -> int:
    from gearwhine.io.store import check_campaign

    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        manifest, prepared = check_campaign(args.campaign, allow_outside=args.allow_outside)
        for run, raw, notes in prepared:
            print(f"ok: {run.name}: {run.file} ({len(raw.channels)} channels, "
                  f"{raw.n_samples / raw.sample_rate_hz:.2f} s at {raw.sample_rate_hz:g} Hz)")
            for n in notes:
                print(f"  note: {n}")
    _print_warnings("campaign check", caught)
    print(f"{manifest.path}: {len(manifest.runs)} runs valid"
          + (" (SYNTHETIC campaign)" if manifest.campaign.synthetic else ""))
    return 0


def _fmt_table(rows: list[list[str]]) -> str:
    widths = [max(len(r[k]) for r in rows) for k in range(len(rows[0]))]
    return "\n".join("  ".join(c.ljust(w) for c, w in zip(r, widths, strict=True)).rstrip()
                     for r in rows)


def _list(args) -> int:
    from gearwhine.io.store import list_runs

    runs = list_runs(args.store)
    if args.json:
        print(json.dumps([r.to_dict() for r in runs], indent=2))
        return 0
    if not runs:
        print(f"{args.store}: no runs")
        return 0
    rows = [["run", "campaign", "direction", "torque_Nm", "duration_s", "rate_Hz", "channels",
             "flags"]]
    for r in runs:
        flags = []
        if r.synthetic:
            flags.append("synthetic")
        if r.clipped_channels:
            flags.append("clipped:" + ",".join(r.clipped_channels))
        rows.append([r.name, r.campaign, r.direction, f"{r.output_torque_nm:g}",
                     f"{r.duration_s:.2f}", f"{r.sample_rate_hz:g}", str(len(r.channels)),
                     " ".join(flags)])
    print(_fmt_table(rows))
    return 0


def _jsonable(obj: Any) -> Any:
    from gearwhine.io._util import _default

    return json.loads(json.dumps(obj, default=_default))


def _show(args) -> int:
    from gearwhine.io.store import show_run

    info = show_run(args.store, args.run)
    if args.json:
        print(json.dumps(_jsonable(info), indent=2))
        return 0
    print(f"run {info['name']} (campaign {info['campaign']}"
          + (", SYNTHETIC" if info["synthetic"] else "") + ")")
    for key in ("file", "format", "direction", "output_torque_nm", "date", "sample_rate_hz",
                "n_samples", "duration_s", "speed_range_rpm", "tacho_channel", "pulses_per_rev",
                "source_sha256", "imported_at", "notes"):
        v = info.get(key)
        if v not in (None, ""):
            print(f"  {key}: {v:.6g}" if isinstance(v, float) else f"  {key}: {v}")
    rows = [["channel", "quantity", "unit", "stored", "peak", "rms", "sensor", "flags"]]
    for c in info["channel_details"]:
        sensor = " ".join(f"{k}={v}" for k, v in c["sensor"].items())
        flags = ("clipped " if c["clipped"] else "") + (
            f"ppr={c['pulses_per_rev']}" if c["pulses_per_rev"] else "")
        rows.append([c["name"], c["quantity"], c["unit"], c["stored_dtype"], f"{c['peak']:.4g}",
                     f"{c['rms']:.4g}", sensor, flags.strip()])
    print(_fmt_table(rows))
    return 0


def _check_convert_output(source: str, output: str) -> None:
    """Refuse an output that would destroy data: the input file itself (``STORE.h5:RUN`` to
    ``STORE.h5`` replaced the whole store by one run) or any existing campaign store."""
    from pathlib import Path

    from gearwhine.commands._outputs import check_outputs
    from gearwhine.errors import GearwhineInputError
    from gearwhine.io.store import is_store

    # a missing folder or one under a file: one line naming OUT, not the temporary file's name
    check_outputs(files=[("OUT", output)])
    out = Path(output)
    if not out.is_file():
        return
    src = Path(source)
    if not src.exists() and ":" in source:
        src = Path(source.rsplit(":", 1)[0])
    if src.exists() and src.resolve() == out.resolve():
        raise GearwhineInputError(f"{output}: is the input file; convert writes a new file, "
                                  "choose another output name")
    try:
        store = is_store(out)
    except (OSError, ValueError):  # not an HDF5 file: overwriting it is the user's choice
        store = False
    if store:
        raise GearwhineInputError(f"{output}: is a campaign store; convert will not overwrite "
                                  "it, choose another output name")


def _convert(args) -> int:
    from gearwhine.io.load import load_raw, write_recording

    _check_convert_output(args.input, args.output)
    options = {}
    if args.sample_rate_hz is not None:
        options["sample_rate_hz"] = args.sample_rate_hz
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        raw = load_raw(args.input, format=args.in_format, **options)
        rec = raw.to_recording()  # rejects NaN/inf, flags clipping
        clipped = {c.name: c.clipped for c in rec.channels}
        raw = raw.replace(channels=tuple(c.replace(clipped=clipped[c.name])
                                         for c in raw.channels))
        out = write_recording(args.output, raw, format=args.out_format)
    _print_warnings("convert", caught)
    print(f"{out}: {len(raw.channels)} channels, {raw.n_samples} samples at "
          f"{raw.sample_rate_hz:g} Hz")
    return 0
