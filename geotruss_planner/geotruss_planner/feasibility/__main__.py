"""``python -m geotruss_planner.feasibility``: the same as ``geotruss-feasibility``."""

from .cli import main

raise SystemExit(main())
