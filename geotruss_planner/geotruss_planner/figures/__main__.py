"""``python -m geotruss_planner.figures``: the same as ``geotruss-plan-figures``."""

from .cli import main

raise SystemExit(main())
