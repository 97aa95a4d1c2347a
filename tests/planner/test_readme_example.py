"""The README's plain-Python planner example runs as written and says what it claims."""

from __future__ import annotations

import contextlib
import io
import re
from pathlib import Path

README = Path(__file__).resolve().parents[2] / "README.md"


def _example() -> str:
    text = README.read_text()
    section = text.split("### Without ROS: the planner core", 1)[1]
    match = re.search(r"```python\n(.*?)```", section, re.S)
    assert match, "the README's planner-core section has no python block"
    return match.group(1)


def test_readme_planner_core_example_runs() -> None:
    out = io.StringIO()
    scope: dict[str, object] = {}
    with contextlib.redirect_stdout(out):
        exec(compile(_example(), str(README), "exec"), scope)  # noqa: S102
    lines = out.getvalue().splitlines()
    assert lines[0].startswith("True ["), lines  # feasible, with every phase's method
    plan, full = scope["plan"], scope["full"]
    assert [ph.method for ph in plan.phases] == ["projected"] * 5  # type: ignore[attr-defined]
    assert not scope["source"].alternates  # type: ignore[attr-defined]  # 0.075 m: below it
    prim_ev, full_ev = (int(v) for v in lines[1].split())
    assert prim_ev == plan.stats.objective_evaluations < full_ev  # type: ignore[attr-defined]
    assert full_ev == full.stats.objective_evaluations  # type: ignore[attr-defined]
    assert lines[2] == "(21, 4)"
