"""python -m geotruss_experiments.capability: the geotruss-capability command."""

from . import main

raise SystemExit(main())
