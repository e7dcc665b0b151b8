"""``gearwhine demo``: placeholder until the main-job issue lands."""

from __future__ import annotations

import sys


def register(sub) -> None:
    p = sub.add_parser("demo", help="the main job on the embedded defaults (not built yet)")
    p.add_argument("--out", default="gearwhine-demo", help="output folder")
    p.set_defaults(func=_run)


def _run(args) -> int:
    print("gearwhine demo: not built yet (see the main-job issue)", file=sys.stderr)
    return 0
