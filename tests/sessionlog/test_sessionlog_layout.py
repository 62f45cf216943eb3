"""The Foxglove layout in docs/ only names topics and fields that a session log has."""

from __future__ import annotations

import json
import re
from pathlib import Path

from teleweld.sessionlog import TOPICS
from teleweld.sessionlog._schemas import definition

LAYOUT = Path(__file__).resolve().parents[2] / "docs" / "foxglove" / "teleweld-session.json"
_PRIMITIVES = {
    "bool", "byte", "char", "float32", "float64", "int8", "uint8", "int16", "uint16",
    "int32", "uint32", "int64", "uint64", "string",
}  # fmt: skip


def _field_type(datatype: str, name: str) -> str:
    for line in definition(datatype).splitlines():
        match = re.match(r"^\s*([\w/]+)(\[[^\]]*\])?\s+(\w+)(\s+[^#=]+)?\s*(#.*)?$", line)
        if match and match.group(3) == name:
            return match.group(1)
    raise AssertionError(f"{datatype} has no field {name!r}")


def _check_path(path: str) -> None:
    topic, _, fields = path.partition(".")
    assert topic in TOPICS, f"layout names unknown topic {topic}"
    datatype = TOPICS[topic].datatype
    for name in fields.split(".") if fields else []:
        assert datatype not in _PRIMITIVES, f"{path}: {datatype} has no fields"
        datatype = _field_type(datatype, name)


def _panels(node):
    if isinstance(node, str):
        yield node
    else:
        yield from _panels(node["first"])
        yield from _panels(node["second"])


def test_layout_names_only_what_the_log_has():
    layout = json.loads(LAYOUT.read_text())
    assert set(_panels(layout["layout"])) == set(layout["configById"])
    checked = 0
    for panel, config in layout["configById"].items():
        for entry in config.get("paths", []):
            _check_path(entry["value"])
            checked += 1
        for key in ("topicPath", "topicToRender"):
            if key in config:
                _check_path(config[key])
                checked += 1
        for topic in config.get("topics", {}):
            _check_path(topic)
            checked += 1
        assert panel.split("!")[0] in {"Plot", "StateTransitions", "3D", "RawMessages",
                                       "DiagnosticSummary"}  # fmt: skip
    assert checked >= 10
