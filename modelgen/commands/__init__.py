"""Sub-commands of ``python -m modelgen``, one module each, found automatically.

A command module defines ``NAME`` (the sub-command), ``HELP`` (one line),
``add_arguments(parser)`` and ``run(args) -> int``.
"""
