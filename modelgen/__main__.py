"""``python -m modelgen``: the command line."""

from .cli import main

raise SystemExit(main())
