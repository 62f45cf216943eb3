"""The suite's report: results.csv, summary.json and report.md.

``results.csv`` has one row per case × method; ``report.md`` a table per metric with the
median and the worst case of each method.
"""

from __future__ import annotations

import csv
import json
import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

__all__ = ["METRICS", "MetricSpec", "summarise", "write_report"]


@dataclass(frozen=True)
class MetricSpec:
    """How one metric is tabled.

    Attributes
    ----------
    key : str
        Column of the results.
    title : str
        Heading in the report.
    unit : str
        Unit shown in the table.
    description : str
        One sentence on what it measures.
    signed : bool
        Whether the worst case is the largest magnitude of a signed error (else the maximum).
    """

    key: str
    title: str
    unit: str
    description: str
    signed: bool = False


METRICS: tuple[MetricSpec, ...] = (
    MetricSpec(
        "shape_error_pct",
        "Shape error",
        "% of width",
        "RMS distance between one extrapolated period (travel removed) and the true figure at "
        "activation after the best cyclic phase alignment, in the y-z plane, over the width.",
    ),
    MetricSpec(
        "speed_profile_error_pct",
        "Path-speed profile error",
        "%",
        "Relative RMS of |v| over one period (travel included) against the true |v|, aligned "
        "with the shape's phase.",
    ),
    MetricSpec(
        "period_error_pct",
        "Period error",
        "%",
        "Output period (overlap-normalised ACF of the output, sub-sample) against the true "
        "period at activation.",
        signed=True,
    ),
    MetricSpec(
        "period_error_window_pct",
        "Period error against the fit-window mean",
        "%",
        "The same against the true period averaged over the fit window (operator drift inside "
        "the window taken out).",
        signed=True,
    ),
    MetricSpec(
        "width_error_pct",
        "Weave width error",
        "%",
        "Lateral peak-to-peak of one output period (across the output's own travel direction) "
        "against the true width at activation.",
        signed=True,
    ),
    MetricSpec(
        "speed_error_pct",
        "Travel-speed error",
        "%",
        "|mean velocity| of the output (least squares over whole periods) against the true "
        "travel speed at activation.",
        signed=True,
    ),
    MetricSpec(
        "speed_error_window_pct",
        "Travel-speed error against the fit-window mean",
        "%",
        "The same against the true speed averaged over the fit window.",
        signed=True,
    ),
    MetricSpec(
        "position_jump_mm",
        "Position jump at activation",
        "mm",
        "|out(0) − last measured sample| in x, y, z.",
    ),
    MetricSpec(
        "velocity_jump_mm_s",
        "Velocity jump at activation",
        "mm/s",
        "|(out(1) − out(0))/T − (meas(N−1) − meas(N−2))/T|: forward difference of the "
        "extrapolation against the backward difference of the measurement.",
    ),
    MetricSpec(
        "tremor_ratio",
        "Tremor passed",
        "ratio",
        "Power above 4 Hz in the output's y, z over the power above 4 Hz in the fit window "
        "(Welch, 2 s segments, linear detrend); 0 removes all, 1 passes all.",
    ),
    MetricSpec("fit_ms", "Fit time", "ms", "Wall time of one fit (informative only)."),
)
"""The metrics of the report, in order."""


def _finite(values: Sequence[Any]) -> np.ndarray:
    out = np.array([float(v) for v in values if v is not None and v != ""], dtype=float)
    return out[np.isfinite(out)]


def _worst(x: np.ndarray, signed: bool) -> float:
    return float(x[np.argmax(np.abs(x))]) if signed else float(x.max())


def summarise(rows: Sequence[Mapping[str, Any]]) -> dict[str, Any]:
    """Median, worst case and count per metric and method, and the decision scores.

    Parameters
    ----------
    rows : sequence of mapping
        Results of :func:`~teleweld.evaluate.run_suite`.

    Returns
    -------
    dict
        ``{"methods": [...], "metrics": {key: {method: {"median", "worst", "n"}}},
        "decisions": {method: {"wrong", "total", "wrong_cases": [...]}},
        "shape_by_pattern": {pattern: {method: median}}, "axis_modes": {...},
        "failures": {method: count}}``.
    """
    methods = list(dict.fromkeys(r["method"] for r in rows))
    patterns = list(dict.fromkeys(r["pattern"] for r in rows))
    summary: dict[str, Any] = {"methods": methods, "cases": len(rows) // max(1, len(methods))}
    metrics: dict[str, Any] = {}
    for spec in METRICS:
        per: dict[str, Any] = {}
        for m in methods:
            x = _finite([r.get(spec.key) for r in rows if r["method"] == m])
            per[m] = (
                {"median": float(np.median(x)), "worst": _worst(x, spec.signed), "n": int(x.size)}
                if x.size
                else {"median": None, "worst": None, "n": 0}
            )
        metrics[spec.key] = per
    summary["metrics"] = metrics
    decisions: dict[str, Any] = {}
    for m in methods:
        mine = [r for r in rows if r["method"] == m]
        wrong = [r for r in mine if not r.get("decision_correct", False)]
        decisions[m] = {
            "wrong": len(wrong),
            "total": len(mine),
            "wrong_cases": [
                f"{r['pattern']} wobble {r['wobble_mm']:g} seed {r['seed']}: "
                f"{r.get('mode') or 'failed'}" + (f" ({r['error']})" if r.get("error") else "")
                for r in wrong
            ],
        }
    summary["decisions"] = decisions
    summary["shape_by_pattern"] = {
        p: {
            m: _median_or_none(
                [r.get("shape_error_pct") for r in rows if r["pattern"] == p and r["method"] == m]
            )
            for m in methods
        }
        for p in patterns
        if p != "line"
    }
    shape_grid: dict[str, Any] = {}
    for p in patterns:
        if p == "line":
            continue
        for w in dict.fromkeys(r["wobble_mm"] for r in rows):
            shape_grid[f"{p} / {w:g} mm"] = {
                m: _median_or_none(
                    [
                        r.get("shape_error_pct")
                        for r in rows
                        if r["pattern"] == p and r["wobble_mm"] == w and r["method"] == m
                    ]
                )
                for m in methods
            }
    summary["shape_by_pattern_wobble"] = shape_grid
    axis_modes: dict[str, Any] = {}
    for m in methods:
        counts: dict[str, dict[str, int]] = {}
        for r in rows:
            if r["method"] != m:
                continue
            key = r["pattern"]
            combo = "/".join(str(r.get(f"mode_{a}", "-")) for a in ("y", "z"))
            counts.setdefault(key, {})
            counts[key][combo] = counts[key].get(combo, 0) + 1
        axis_modes[m] = counts
    summary["axis_modes"] = axis_modes
    summary["failures"] = {
        m: sum(1 for r in rows if r["method"] == m and r["error"]) for m in methods
    }
    return summary


def _median_or_none(values: Sequence[Any]) -> float | None:
    x = _finite(values)
    return float(np.median(x)) if x.size else None


def _fmt(value: float | None, digits: int = 3) -> str:
    if value is None or (isinstance(value, float) and not math.isfinite(value)):
        return "–"
    if value != 0 and (abs(value) >= 1e4 or abs(value) < 1e-3):
        return f"{value:.2e}"
    return f"{value:.{digits}g}"


def _csv_value(value: Any) -> Any:
    if isinstance(value, np.generic):
        value = value.item()
    if isinstance(value, float):
        return "" if not math.isfinite(value) else repr(value)
    if isinstance(value, bool):
        return int(value)
    return value


def write_report(
    rows: Sequence[Mapping[str, Any]],
    out_dir: str | Path,
    *,
    title: str,
    notes: Sequence[str] = (),
    figures: Sequence[tuple[str, str]] = (),
) -> dict[str, Any]:
    """Write ``results.csv``, ``summary.json`` and ``report.md`` into a directory.

    Parameters
    ----------
    rows : sequence of mapping
        Results of the suite.
    out_dir : str or Path
        Directory (created if missing).
    title : str
        First heading of the report.
    notes : sequence of str
        Paragraphs after the heading (suite, seeds, parameters).
    figures : sequence of (file name, caption)
        Figures already written into ``out_dir``.

    Returns
    -------
    dict
        The summary (as written to summary.json).
    """
    if not rows:
        raise ValueError("rows must hold at least one result")
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    columns = list(dict.fromkeys(key for r in rows for key in r))
    with (out / "results.csv").open("w", newline="") as fh:
        writer = csv.DictWriter(fh, fieldnames=columns)
        writer.writeheader()
        for r in rows:
            writer.writerow({key: _csv_value(r.get(key, "")) for key in columns})
    summary = summarise(rows)
    (out / "summary.json").write_text(json.dumps(summary, indent=2) + "\n")

    methods = summary["methods"]
    lines = [f"# {title}", ""]
    lines += [*(f"{n}\n" for n in notes)]
    lines += ["## Line-or-pattern decision (overall mode)", ""]
    lines += ["| method | wrong | cases |", "|---|---:|---:|"]
    for m in methods:
        d = summary["decisions"][m]
        lines.append(f"| {m} | {d['wrong']} | {d['total']} |")
    for m in methods:
        for case in summary["decisions"][m]["wrong_cases"]:
            lines.append(f"\n- {m}: {case}")
    lines += ["", "### Per-axis decisions (y/z), cases per pattern", ""]
    lines += ["| method | pattern | y/z modes |", "|---|---|---|"]
    for m in methods:
        for p, counts in summary["axis_modes"][m].items():
            text = ", ".join(f"{k}: {v}" for k, v in sorted(counts.items()))
            lines.append(f"| {m} | {p} | {text} |")
    lines += ["", "## Shape error by pattern (median, % of width)", ""]
    lines += ["| pattern | " + " | ".join(methods) + " |", "|---|" + "---:|" * len(methods)]
    for p, per in summary["shape_by_pattern"].items():
        lines.append(f"| {p} | " + " | ".join(_fmt(per[m]) for m in methods) + " |")
    lines += ["", "### Shape error by pattern and wobble (median, % of width)", ""]
    lines += [
        "| pattern / wobble | " + " | ".join(methods) + " |",
        "|---|" + "---:|" * len(methods),
    ]
    for p, per in summary["shape_by_pattern_wobble"].items():
        lines.append(f"| {p} | " + " | ".join(_fmt(per[m]) for m in methods) + " |")
    for spec in METRICS:
        per = summary["metrics"][spec.key]
        worst = "worst (largest magnitude)" if spec.signed else "worst"
        lines += ["", f"## {spec.title} ({spec.unit})", "", spec.description, ""]
        lines += [f"| method | median | {worst} | n |", "|---|---:|---:|---:|"]
        for m in methods:
            s = per[m]
            lines.append(f"| {m} | {_fmt(s['median'])} | {_fmt(s['worst'])} | {s['n']} |")
    failures = {m: n for m, n in summary["failures"].items() if n}
    if failures:
        lines += ["", "## Fits that failed", ""]
        lines += [f"- {m}: {n} case(s)" for m, n in failures.items()]
    if figures:
        lines += ["", "## Figures", ""]
        for name, caption in figures:
            lines += [f"![{caption}]({name})", "", f"*{caption}*", ""]
    (out / "report.md").write_text("\n".join(lines) + "\n")
    return summary
