"""Meta-tests: rules about the code base itself that a reviewer would otherwise check by eye."""

from __future__ import annotations

import ast
import re
import subprocess
import sys
from pathlib import Path

import pytest

from teleweld.wire import (
    MESSAGE_REASONS,
    AlarmKind,
    CellPhase,
    ControlState,
    EventKind,
    Severity,
)

ROOT = Path(__file__).resolve().parents[1]
SRC = ROOT / "src" / "teleweld"
MAX_LINES = 120

# split by issue 13 work (the lead empties this list at merge): none in extrapolation/ or
# evaluate/ exceed the limit on this branch. Files other helpers own right now (the GUI
# app, the synthetic welder, the robot simulator's loop) are listed so that this branch
# does not edit them; the lead empties this list at merge.
ALLOWED_LONG: set[str] = set()


def _functions(path: Path):
    tree = ast.parse(path.read_text(encoding="utf-8"))
    module = ".".join(path.relative_to(SRC.parent).with_suffix("").parts)

    def walk(node, prefix):
        for child in ast.iter_child_nodes(node):
            if isinstance(child, ast.FunctionDef | ast.AsyncFunctionDef):
                name = f"{prefix}.{child.name}"
                yield name, child.end_lineno - child.lineno + 1
                yield from walk(child, name)
            elif isinstance(child, ast.ClassDef):
                yield from walk(child, f"{prefix}.{child.name}")

    yield from walk(tree, module)


def test_no_function_in_src_is_longer_than_120_lines():
    long = {
        name: lines
        for path in sorted(SRC.rglob("*.py"))
        for name, lines in _functions(path)
        if lines > MAX_LINES and name not in ALLOWED_LONG
    }
    assert long == {}, f"functions over {MAX_LINES} lines: {long}"


def test_the_line_counter_sees_a_long_function():
    body = "\n".join(f"    x{i} = {i}" for i in range(MAX_LINES + 5))
    tree = ast.parse(f"def long():\n{body}\n")
    node = tree.body[0]
    assert node.end_lineno - node.lineno + 1 == MAX_LINES + 6


def test_the_service_loop_is_at_most_80_lines():
    path = SRC / "service" / "_loop.py"
    lengths = dict(_functions(path))
    assert lengths["teleweld.service._loop.Service._serve"] <= 80


def _documented(section: str) -> set[str]:
    text = (ROOT / "docs" / "wire-formats.md").read_text(encoding="utf-8")
    start = text.index(section)
    block = text[start:].split("\n\n", 2)[1]  # the list right after the heading line
    return set(re.findall(r"^- `([a-z-]+)`", block, flags=re.MULTILINE))


@pytest.mark.parametrize(
    ("section", "names"),
    [
        ("States (", {s.value for s in ControlState}),
        ("Phases (", {p.value for p in CellPhase}),
        ("Event kinds (", {k.value for k in EventKind}),
        ("Alarm kinds (", {k.value for k in AlarmKind}),
        ("Severities (", {s.value for s in Severity}),
        ("Drop reasons (", set(MESSAGE_REASONS)),
    ],
)
def test_wire_formats_lists_every_enum_member_and_nothing_else(section, names):
    assert _documented(section) == names


def test_every_alarm_kind_the_cell_can_raise_is_documented_with_its_severity():
    from teleweld.wire import ALARM_SEVERITY

    text = (ROOT / "docs" / "wire-formats.md").read_text(encoding="utf-8")
    for kind, severity in ALARM_SEVERITY.items():
        assert f"- `{kind.value}` ({severity.value})" in text
    assert set(ALARM_SEVERITY) == set(AlarmKind)


def _modules_after(statement: str) -> set[str]:
    code = (
        f"import sys; {statement}; "
        "print(','.join(m for m in ('matplotlib', 'fastapi', 'pandas', 'scipy', 'numpy') "
        "if m in sys.modules))"
    )
    result = subprocess.run(
        [sys.executable, "-c", code], capture_output=True, text=True, check=True, timeout=120
    )
    return set(filter(None, result.stdout.strip().split(",")))


def test_importing_the_service_loads_no_matplotlib_fastapi_or_pandas():
    loaded = _modules_after("import teleweld.service")
    assert not loaded & {"matplotlib", "fastapi", "pandas"}, loaded


def test_the_wire_stands_alone_and_the_robot_needs_no_scipy():
    assert _modules_after("import teleweld.wire") == set()  # not even numpy
    assert "scipy" not in _modules_after("import teleweld.robot")
    assert not _modules_after("import teleweld.cell") & {"matplotlib", "fastapi", "pandas"}
