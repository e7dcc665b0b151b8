"""``gearwhine cache info | clear``: the cache of model results (excitation, modal basis).

The cache lives in ``$GEARWHINE_CACHE`` or the user cache folder (``~/.cache/gearwhine`` on
Linux); see :mod:`gearwhine.io.cache`. ``demo``, ``simulate`` and ``modes`` read and fill it;
their ``--no-cache`` option bypasses it.
"""

from __future__ import annotations

import json
import sys

from gearwhine.errors import GearwhineInputError

__all__ = ["register"]

#: Kinds of entry the commands write (``sector``: the gear-sector FE influence files).
KNOWN_KINDS = ("excitation", "modal", "sector")


def register(sub) -> None:
    """Add the ``cache`` sub-command."""
    p = sub.add_parser(
        "cache", help="show or clear the cache of model results (excitation, modal basis)",
        description="Show where the cache of model results (excitation, modal basis) is and "
        "what it holds, or clear it. It lives in $GEARWHINE_CACHE, else the user cache folder "
        "(~/.cache/gearwhine on Linux).")
    p.add_argument("--dir", default=None, metavar="DIR",
                   help="cache folder (default: $GEARWHINE_CACHE, else the user cache folder)")
    actions = p.add_subparsers(dest="action", metavar="ACTION")
    info = actions.add_parser("info", help="where the cache is, entries and size per kind")
    info.add_argument("--json", action="store_true", help="print the summary as JSON")
    info.set_defaults(func=_info)
    clear = actions.add_parser("clear", help="remove the cached entries")
    clear.add_argument("--kind", default=None,
                       help="only this kind of result (e.g. modal, excitation)")
    clear.set_defaults(func=_clear)
    prune = actions.add_parser("prune", help="remove the least recently used entries down to "
                               "a size (every write does this at $GEARWHINE_CACHE_MAX_MB)")
    prune.add_argument("--max-mb", type=float, default=None,
                       help="size to keep, MB (default $GEARWHINE_CACHE_MAX_MB, else 2000)")
    prune.set_defaults(func=_prune)
    p.set_defaults(func=_usage, _parser=p)


def _usage(args) -> int:
    args._parser.print_help(sys.stderr)
    return 2


def _size(n: int) -> str:
    for unit in ("B", "kB", "MB", "GB"):
        if n < 1000 or unit == "GB":
            return f"{n:.0f} {unit}" if unit == "B" else f"{n:.1f} {unit}"
        n /= 1000
    return f"{n} B"  # pragma: no cover


def _info(args) -> int:
    from gearwhine.io.cache import cache_info, max_cache_bytes

    max_cache_bytes()  # a bad $GEARWHINE_CACHE_MAX_MB: one line, exit 2 (not "limit: none")
    d = cache_info(args.dir)
    if args.json:
        json.dump(d, sys.stdout)
        sys.stdout.write("\n")
        return 0
    print(f"cache: {d['root']}")
    print(f"{d['entries']} entries, {_size(d['bytes'])}")
    for kind, v in sorted(d["kinds"].items()):
        print(f"  {kind:<12} {v['entries']:4d} entries  {_size(v['bytes']):>9}")
    lim = d.get("max_bytes")
    print(f"size limit: {_size(lim) if lim else 'none'} ($GEARWHINE_CACHE_MAX_MB; least "
          "recently used entries go first)")
    if d["temporary_files"]:
        print(f"{d['temporary_files']} temporary files of interrupted writes "
              "(removed by 'gearwhine cache clear')")
    return 0


def _clear(args) -> int:
    from gearwhine.io.cache import cache_info, clear

    info = cache_info(args.dir)
    root = info["root"]
    known = sorted(set(KNOWN_KINDS) | set(info["kinds"]))
    if args.kind is not None and args.kind not in known:
        # a typo used to print "removed 0 ... entries" and exit 0, the cache untouched
        raise GearwhineInputError(f"--kind {args.kind!r}: no such kind of cache entry "
                                  f"(kinds: {', '.join(known)})")
    n = clear(args.dir, kind=args.kind)
    what = f"{args.kind} entries" if args.kind else "entries"
    print(f"cache: removed {n} {what} from {root}")
    return 0


def _prune(args) -> int:
    import math

    from gearwhine.errors import GearwhineInputError
    from gearwhine.io.cache import cache_info, max_cache_bytes, prune

    if args.max_mb is None:
        limit = max_cache_bytes()
        if limit is None:
            print("cache: no size limit ($GEARWHINE_CACHE_MAX_MB=0); nothing pruned")
            return 0
    else:
        if not (math.isfinite(args.max_mb) and args.max_mb >= 0):
            raise GearwhineInputError(f"--max-mb={args.max_mb!r} must be >= 0")
        limit = int(args.max_mb * 1e6)
    root = cache_info(args.dir)["root"]
    n, freed = prune(args.dir, max_bytes=limit)
    left = cache_info(args.dir)["bytes"]
    print(f"cache: removed {n} entries ({_size(freed)}) from {root}; {_size(left)} left "
          f"(limit {_size(limit)})")
    return 0
