"""Smoke test of geotruss-control-benchmark (synthetic plan, no node run)."""

from __future__ import annotations

import json
from pathlib import Path

from geotruss_experiments.controller_benchmark import main


def test_benchmark_synthetic(tmp_path: Path, capsys) -> None:
    out = tmp_path / "bench.json"
    assert (
        main(["--synthetic", "--loop-duration", "0", "--max-time", "30", "--json", str(out)]) == 0
    )
    text = capsys.readouterr().out
    assert "PG-QP" in text and "RF-QP" in text and "PS-QP" in text
    rep = json.loads(out.read_text())
    assert rep["traversal"]["finished"]
    for c in ("pg", "rf", "ps"):
        r = rep["solve"][c]
        assert r["cycles"] == rep["traversal"]["cycles"] and r["failures"] == 0
        assert r["solve_ms_median"] > 0.0
    assert rep["solve"]["ps"]["e_perp_ratio"] < 1e-9
