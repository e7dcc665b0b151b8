"""CLI sub-command groups, one module per area; each exposes ``register(subparsers)``.

Each ``register`` adds its sub-commands with ``set_defaults(func=...)``; ``func(args)`` returns an
exit code. They parse, call the library and write; no numerics live here.
"""
