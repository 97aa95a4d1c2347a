"""JSON-safe numbers for the feasibility documents (``json.dumps(..., allow_nan=False)``)."""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from geotruss_core.truss.geometry import FloatArray


def json_number(x: float | None) -> float | None:
    """JSON-safe float: None for NaN/inf, -0.0 folded to 0.0."""
    if x is None or not math.isfinite(x):
        return None
    return float(x) + 0.0


def json_array(a: FloatArray) -> list[Any]:
    """JSON-safe nested list (9 decimals), None where a value is not finite."""
    r = np.round(np.asarray(a, dtype=float), 9)
    if r.ndim == 0:
        return [json_number(float(r))]
    if r.ndim == 1:
        return [json_number(float(v)) for v in r]
    return [json_array(row) for row in r]


def format_or_na(x: float | None, spec: str = ".2f") -> str:
    """format(x, spec), or 'n/a' padded to the same width when x is None."""
    if x is None:
        return "n/a".rjust(len(format(0.0, spec)))
    return format(x, spec)
