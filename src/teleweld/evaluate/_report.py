"""The suite's report: results.csv, summary.json and report.md.

``results.csv`` has one row per case × method; ``report.md`` a table per metric with the
median and the worst case of each method. The real-motion track (:mod:`._real`) has its own
report, :func:`write_real_report`: the same files, scored against each case's continuation.
"""

from __future__ import annotations

import csv
import dataclasses
import json
import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from teleweld.evaluate._paired import paired_comparison

__all__ = [
    "METRICS",
    "MetricSpec",
    "default_per_source",
    "summarise",
    "summarise_real",
    "write_real_report",
    "write_report",
]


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
        "activation_step_ratio",
        "Per-step velocity change after activation, against the hand's own",
        "ratio",
        "Largest |second difference| of the command (x, y, z, raw 4 ms steps, the last two "
        "measured samples included) over the first 0.1 s, over the hand's p99 of the same over "
        "its last second; at most 1 asks no more of the robot than the hand did.",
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


def _write_csv(rows: Sequence[Mapping[str, Any]], path: Path) -> None:
    path.parent.mkdir(parents=True, exist_ok=True)
    columns = list(dict.fromkeys(key for r in rows for key in r))
    with path.open("w", newline="") as fh:
        writer = csv.DictWriter(fh, fieldnames=columns)
        writer.writeheader()
        for r in rows:
            writer.writerow({key: _csv_value(r.get(key, "")) for key in columns})


def _write_outputs(
    rows: Sequence[Mapping[str, Any]], out_dir: str | Path, summary: Mapping[str, Any]
) -> Path:
    """``results.csv`` and ``summary.json`` into ``out_dir`` (created if missing)."""
    if not rows:
        raise ValueError("rows must hold at least one result")
    out = Path(out_dir)
    _write_csv(rows, out / "results.csv")
    (out / "summary.json").write_text(json.dumps(summary, indent=2) + "\n")
    return out


def _heading_lines(title: str, notes: Sequence[str]) -> list[str]:
    """The report's first heading and its paragraphs of notes."""
    return [f"# {title}", "", *(f"{n}\n" for n in notes)]


def _write_markdown(out: Path, lines: Sequence[str]) -> None:
    """``report.md`` in ``out``: the lines joined, ending with a newline."""
    (out / "report.md").write_text("\n".join(lines) + "\n")


def _decision_lines(decisions: Mapping[str, Mapping[str, Any]], heading: str) -> list[str]:
    """The line-or-pattern decision table and the wrong cases, one list item each."""
    lines = [f"## {heading}", "", "| method | wrong | cases |", "|---|---:|---:|"]
    lines += [f"| {m} | {d['wrong']} | {d['total']} |" for m, d in decisions.items()]
    for m, d in decisions.items():
        lines += [f"\n- {m}: {case}" for case in d["wrong_cases"]]
    return lines


def _figure_lines(figures: Sequence[tuple[str, str]]) -> list[str]:
    """The figures section (nothing without figures)."""
    if not figures:
        return []
    lines = ["", "## Figures", ""]
    for name, caption in figures:
        lines += [f"![{caption}]({name})", "", f"*{caption}*", ""]
    return lines


def _median_of(rows: Sequence[Mapping[str, Any]], method: str, key: str, **where: Any) -> float:
    values = [
        abs(float(r[key]))
        for r in rows
        if r.get("method") == method
        and all(r.get(k) == v for k, v in where.items())
        and r.get(key) is not None
        and np.isfinite(float(r[key]))
    ]
    return float(np.median(values)) if values else math.nan


def _targets(rows: Sequence[Mapping[str, Any]], methods: Sequence[str]) -> list[str]:
    """The "beyond the paper" targets: the paper's method against the default, side by side."""
    if "paper" not in methods or "teleweld" not in methods:
        return []
    wobbles = sorted({float(r["wobble_mm"]) for r in rows if "wobble_mm" in r})
    top = wobbles[-1] if wobbles else 2.5
    lines = ["## Beyond the paper: targets (paper method vs the default)", ""]
    lines += ["| target | paper | teleweld | met |", "|---|---:|---:|---|"]

    def verdict(ok: bool) -> str:
        return "yes" if ok else "**no**"

    period = {m: _median_of(rows, m, "period_error_pct") for m in ("paper", "teleweld")}
    lines.append(
        rf"| period error ≤ 0.1 % (median \|error\|, %) | {_fmt(period['paper'])} | "
        f"{_fmt(period['teleweld'])} | {verdict(period['teleweld'] <= 0.1)} |"
    )
    shape = {
        m: _median_of(rows, m, "shape_error_pct", wobble_mm=top) for m in ("paper", "teleweld")
    }
    lines.append(
        f"| shape error at {top:g} mm wobble ≤ half the paper's (median, % of width) | "
        f"{_fmt(shape['paper'])} | {_fmt(shape['teleweld'])} | "
        f"{verdict(shape['teleweld'] <= 0.5 * shape['paper'])} |"
    )
    jump = {m: _median_of(rows, m, "velocity_jump_excess_pct") for m in ("paper", "teleweld")}
    raw = {m: _median_of(rows, m, "velocity_jump_pct") for m in ("paper", "teleweld")}
    floor = _median_of(rows, "teleweld", "measured_velocity_change_mm_s")
    path = _median_of(rows, "teleweld", "true_path_speed_mm_s")
    lines.append(
        f"| velocity jump at activation beyond the hand's own acceleration ≤ 10 % of the mean "
        f"path speed (median, %) | {_fmt(jump['paper'])} | {_fmt(jump['teleweld'])} | "
        f"{verdict(jump['teleweld'] <= 10)} |"
    )
    lines.append(
        f"| the same by plain one-sided differences (median, %) | {_fmt(raw['paper'])} | "
        f"{_fmt(raw['teleweld'])} | (see below) |"
    )
    refused = sum(1 for r in rows if r.get("method") == "teleweld" and r.get("error"))
    lines += [
        "",
        f"By plain one-sided differences a hand-over is charged with the hand's own velocity "
        f"change over one cycle: {_fmt(floor)} mm/s at the median (tremor included), "
        f"{_fmt(100 * floor / path if path else math.nan)} % of the median path speed "
        f"({_fmt(path)} mm/s), so even a perfectly smooth continuation misses 10 % there; the "
        f"target row therefore carries the measured velocity on by the measured acceleration "
        f"first (`excess_velocity_jump`). The period target needs a truth the window can "
        f"know: the `steady` suite "
        f"(no drift of the operator's rhythm) measures it; on drifting operators the default "
        f"reads a linear drift of the rhythm at activation where its forecasts show one, but "
        f"what the drift does beyond a straight trend no window can know. Refused fits of "
        f"the default method: {refused}.",
        "",
    ]
    return lines


PLAUSIBLE_PERIOD_S = (0.25, 6.0)
"""The default method's plausible weave periods (``TeleweldParams``), checked in the report."""


def _default_targets(rows: Sequence[Mapping[str, Any]], summary: Mapping[str, Any]) -> list[str]:
    """The default against the sine template and the former default; its hard guarantees."""
    methods = summary["methods"]
    if "teleweld" not in methods:
        return []
    rivals = [m for m in ("sine", "acf-spline") if m in methods]
    lines = ["## The default against the sine template and the former default", ""]
    if rivals:
        lines += [
            "Shape error, median per pattern × wobble cell (% of width): the default at or "
            "below the better of the sine template and the former default (`acf-spline`).",
            "",
            "| pattern / wobble | " + " | ".join([*rivals, "teleweld"]) + " | met |",
            "|---|" + "---:|" * (len(rivals) + 1) + "---|",
        ]
        met = 0
        grid = summary["shape_by_pattern_wobble"]
        for cell, per in grid.items():
            better = min((per[m] for m in rivals if per[m] is not None), default=None)
            ok = per["teleweld"] is not None and (better is None or per["teleweld"] <= better)
            met += ok
            cells = " | ".join(_fmt(per[m]) for m in [*rivals, "teleweld"])
            lines.append(f"| {cell} | {cells} | {'yes' if ok else '**no**'} |")
        lines += ["", f"Cells met: {met} of {len(grid)}.", ""]
    wobbles = sorted({float(r["wobble_mm"]) for r in rows if "wobble_mm" in r})
    if "paper" in methods and wobbles:
        top = wobbles[-1]
        tree = {
            m: _median_of(rows, m, "shape_error_pct", pattern="christmas-tree", wobble_mm=top)
            for m in ("paper", "teleweld")
        }
        ok = tree["teleweld"] <= 0.35 * tree["paper"]
        lines += [
            f"Christmas tree at {top:g} mm wobble: default {_fmt(tree['teleweld'])} % against "
            f"0.35 × paper = {_fmt(0.35 * tree['paper'])} % ({'met' if ok else '**not met**'}).",
            "",
        ]
    mine = [r for r in rows if r["method"] == "teleweld" and not r.get("error")]
    periods = _finite([r.get("model_period_s") for r in mine])
    low, high = PLAUSIBLE_PERIOD_S
    outside = int(np.sum((periods < low) | (periods > high)))
    ratios = _finite([r.get("activation_step_ratio") for r in mine])
    worst = float(ratios.max()) if ratios.size else math.nan
    shortest = float(periods.min()) if periods.size else None
    longest = float(periods.max()) if periods.size else None
    lines += [
        f"Periods returned by the default: {periods.size}, from {_fmt(shortest)} to "
        f"{_fmt(longest)} s; outside [{low:g}, {high:g}] s: {outside}.",
        "",
        f"Largest per-step velocity change of the command in the first 0.1 s over the hand's "
        f"own p99 of the last second (raw 4 ms steps, x-y-z): worst {_fmt(worst)} over "
        f"{ratios.size} cases, {int(np.sum(ratios > 1.0 + 1e-9))} above 1.",
        "",
        "| method | fit median (ms) | fit p99 (ms) |",
        "|---|---:|---:|",
    ]
    for m in methods:
        fits = _finite([r.get("fit_ms") for r in rows if r["method"] == m])
        if fits.size:
            lines.append(f"| {m} | {_fmt(np.median(fits))} | {_fmt(np.percentile(fits, 99))} |")
    lines += [
        "",
        "Fit times here are wall time inside the suite (other work on the machine included); "
        "`benchmarks/bench_extrapolation.py` measures them interleaved.",
        "",
    ]
    return lines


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
    summary = summarise(rows) if rows else {}
    out = _write_outputs(rows, out_dir, summary)
    methods = summary["methods"]
    lines = _heading_lines(title, notes)
    lines += _targets(rows, methods)
    lines += _default_targets(rows, summary)
    lines += _decision_lines(summary["decisions"], "Line-or-pattern decision (overall mode)")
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
    _write_markdown(out, [*lines, *_figure_lines(figures)])
    return summary


_REAL_METRICS = (
    ("period_abs_error_pct", "period_error_pct", "|period error| (%)"),
    ("shape_error_pct", "shape_error_pct", "shape error (% of width)"),
)


def summarise_real(rows: Sequence[Mapping[str, Any]]) -> dict[str, Any]:
    """Per method on the real track: median and worst period and shape error, failures.

    Parameters
    ----------
    rows : sequence of mapping
        Results of :func:`~teleweld.evaluate.run_real_suite`.

    Returns
    -------
    dict
        ``{"methods": [...], "metrics": {key: {method: {"median", "worst", "n"}}},
        "pattern_cases": int, "failures": {method: [case, ...]},
        "decisions": {method: {"wrong", "total", "wrong_cases"}}, "best": {key: method}}``.
        The period's median is of the magnitude, its worst the signed error of largest
        magnitude; a fit that fails on a pattern case counts as a failure, not in the medians.
    """
    methods = list(dict.fromkeys(r["method"] for r in rows))
    summary: dict[str, Any] = {
        "methods": methods,
        "pattern_cases": len({r["case"] for r in rows if r["kind"] == "pattern"}),
    }
    metrics: dict[str, Any] = {}
    for key, worst_key, _ in _REAL_METRICS:
        per: dict[str, Any] = {}
        for m in methods:
            mine = [r for r in rows if r["method"] == m and r["kind"] == "pattern"]
            x = _finite([r.get(key) for r in mine])
            w = _finite([r.get(worst_key) for r in mine])
            per[m] = (
                {
                    "median": float(np.median(x)),
                    "worst": _worst(w, key != worst_key),
                    "n": int(x.size),
                }
                if x.size
                else {"median": None, "worst": None, "n": 0}
            )
        metrics[key] = per
    summary["metrics"] = metrics
    summary["failures"] = {
        m: [r["case"] for r in rows if r["method"] == m and r.get("error")] for m in methods
    }
    summary["refusals"] = {
        m: [f"{r['case']}: {r['error']}" for r in rows if r["method"] == m and r.get("error")]
        for m in methods
    }
    sources = list(dict.fromkeys(r["source"] for r in rows if r["kind"] == "pattern"))
    summary["per_source"] = {
        source: {
            key: {
                m: _median_or_none(
                    [
                        r.get(key)
                        for r in rows
                        if r["source"] == source and r["method"] == m and r["kind"] == "pattern"
                    ]
                )
                for m in methods
            }
            for key, _, _ in _REAL_METRICS
        }
        for source in sources
    }
    summary["default_per_source"] = default_per_source(summary["per_source"])
    summary["paired"] = _paired_per_source(rows, summary["default_per_source"])
    summary["decisions"] = {
        m: {
            "wrong": sum(1 for r in rows if r["method"] == m and not r.get("decision_correct")),
            "total": sum(1 for r in rows if r["method"] == m),
            "wrong_cases": [
                f"{r['case']}: {r.get('mode') or 'failed'}"
                for r in rows
                if r["method"] == m and not r.get("decision_correct")
            ],
        }
        for m in methods
    }
    best: dict[str, str | None] = {}
    for key, _, _ in _REAL_METRICS:
        ranked = [(v["median"], m) for m, v in metrics[key].items() if v["median"] is not None]
        best[key] = min(ranked)[1] if ranked else None
    summary["best"] = best
    return summary


def default_per_source(
    per_source: Mapping[str, Mapping[str, Mapping[str, float | None]]], default: str = "teleweld"
) -> dict[str, dict[str, dict[str, Any]]]:
    """Per source and metric: the default's median against the best peer's, and the verdict.

    Parameters
    ----------
    per_source : mapping
        ``{source: {metric: {method: median or None}}}`` (``summarise_real``'s
        ``per_source``).
    default : str
        The method judged.

    Returns
    -------
    dict
        ``{source: {metric: {"default", "peer", "peer_value", "met"}}}``; ``met`` is True
        when the default's median is below every peer's (a peer without a value does not
        count), False when it is not or the default has none.
    """
    out: dict[str, dict[str, dict[str, Any]]] = {}
    for source, metrics in per_source.items():
        out[source] = {}
        for key, values in metrics.items():
            mine = values.get(default)
            peers = [(v, m) for m, v in values.items() if m != default and v is not None]
            best = min(peers) if peers else (None, None)
            met = mine is not None and all(mine < v for v, _ in peers)
            out[source][key] = {
                "default": mine,
                "peer": best[1],
                "peer_value": best[0],
                "met": met,
            }
    return out


def _paired_per_source(
    rows: Sequence[Mapping[str, Any]],
    verdicts: Mapping[str, Mapping[str, Mapping[str, Any]]],
    default: str = "teleweld",
) -> dict[str, dict[str, dict[str, Any]]]:
    """Per source and metric: the default against the best peer, case by case.

    :func:`~teleweld.evaluate.paired_comparison` over the source's pattern cases, resampling
    the recordings they were cut from (the rows' ``recording``).

    Returns
    -------
    dict
        ``{source: {metric: {"peer", "n", "recordings", "wins", "difference", "low",
        "high", "confidence", "verdict"}}}`` (nan as None).
    """
    out: dict[str, dict[str, dict[str, Any]]] = {}
    for source, per in verdicts.items():
        cases = list(
            dict.fromkeys(
                r["case"] for r in rows if r["source"] == source and r["kind"] == "pattern"
            )
        )
        recording = {r["case"]: r.get("recording") or r["case"] for r in rows}
        out[source] = {}
        for key, verdict in per.items():
            peer = verdict["peer"]
            if peer is None:
                continue
            c = paired_comparison(
                _case_errors(rows, default, key, cases),
                _case_errors(rows, peer, key, cases),
                groups=[recording.get(case, case) for case in cases],
            )
            out[source][key] = {
                "peer": peer,
                **{
                    k: (None if isinstance(v, float) and math.isnan(v) else v)
                    for k, v in dataclasses.asdict(c).items()
                },
                "verdict": c.verdict,
            }
    return out


def _case_errors(
    rows: Sequence[Mapping[str, Any]], method: str, key: str, cases: Sequence[str]
) -> list[float]:
    """One method's ``key`` on each of ``cases``, in their order (nan where it has none)."""
    found = {r["case"]: r.get(key) for r in rows if r["method"] == method}
    return [_as_float(found.get(case)) for case in cases]


def _as_float(value: Any) -> float:
    try:
        return float(value)
    except (TypeError, ValueError):
        return math.nan


def _paired_lines(summary: Mapping[str, Any]) -> list[str]:
    """How sure each per-source verdict is: wins and the bootstrap interval, per metric."""
    paired = summary.get("paired", {})
    if not paired:
        return []
    labels = {key: label.replace("|", "\\|") for key, _, label in _REAL_METRICS}
    words = {
        "ahead": "ahead",
        "behind": "**behind**",
        "open": "not settled by these cases",
    }
    lines = [
        "### How sure: the default against the best peer, case by case",
        "",
        "Over the cases both scored: on how many the default's error was the lower, the "
        "difference of the two medians (default − peer; negative: the default ahead) and its "
        "90 % percentile-bootstrap interval over recordings (each recording resampled with "
        "all its cases and both results on them: windows cut from one walk are one piece of "
        "evidence, not many), given from six recordings on. Ahead or behind only where the "
        "whole interval is on one side of 0. "
        "The best peer is the one of lowest median, chosen on these same cases, which "
        "leans a little towards 'behind'.",
        "",
        "| source | metric | best peer | wins / n | recordings | difference | 90 % interval "
        "| verdict |",
        "|---|---|---|---:|---:|---:|---|---|",
    ]
    for source, per in paired.items():
        for key, c in per.items():
            interval = "too few recordings"
            if c["low"] is not None:
                interval = f"{_fmt(c['low'])} … {_fmt(c['high'])}"
            lines.append(
                f"| {source} | {labels[key]} | {c['peer']} | {c['wins']} / {c['n']} | "
                f"{c['recordings']} | {_fmt(c['difference'])} | {interval} | "
                f"{words[c['verdict']]} |"
            )
    return [*lines, ""]


def _verdict_lines(summary: Mapping[str, Any]) -> list[str]:
    """The default against the best peer per source, period and shape."""
    verdicts = summary.get("default_per_source", {})
    if not verdicts:
        return []
    labels = {key: label.replace("|", "\\|") for key, _, label in _REAL_METRICS}
    lines = [
        "### The default against every peer",
        "",
        "Per source, the default's median against the best other method's; met when it is "
        "below every peer's.",
        "",
        "| source | "
        + " | ".join(f"{labels[k]}: default / best peer | met" for k in labels)
        + " |",
        "|---|" + "---|---|" * len(labels),
    ]
    met = total = 0
    for source, per in verdicts.items():
        cells = []
        for key in labels:
            v = per[key]
            cells.append(
                f"{_fmt(v['default'])} / {_fmt(v['peer_value'])} ({v['peer']}) | "
                + ("yes" if v["met"] else "**no**")
            )
            met, total = met + v["met"], total + 1
        lines.append(f"| {source} | " + " | ".join(cells) + " |")
    return [*lines, "", f"Met: {met} of {total}.", ""]


def _per_source_lines(summary: Mapping[str, Any]) -> list[str]:
    """Per source: each method's median period and shape error, the best in bold; refusals."""
    methods = summary["methods"]
    lines = ["## Per source (medians over its pattern cases)", ""]
    for key, _, label in _REAL_METRICS:
        lines += [f"### {label}", "", "| source | " + " | ".join(methods) + " |"]
        lines.append("|---|" + "---:|" * len(methods))
        for source, per in summary["per_source"].items():
            values = per[key]
            finite = [v for v in values.values() if v is not None]
            best = min(finite) if finite else None
            cells = [
                f"**{_fmt(values[m])}**"
                if values[m] is not None and values[m] == best
                else _fmt(values[m])
                for m in methods
            ]
            lines.append(f"| {source} | " + " | ".join(cells) + " |")
        lines.append("")
    lines += _verdict_lines(summary)
    lines += _paired_lines(summary)
    lines += ["### Refusals, with their reasons", ""]
    refusals = [(m, text) for m, items in summary["refusals"].items() for text in items]
    lines += [f"- {m}: {text}" for m, text in refusals] or ["- none"]
    return lines


def write_real_report(
    rows: Sequence[Mapping[str, Any]],
    out_dir: str | Path,
    *,
    title: str,
    notes: Sequence[str] = (),
    sections: Sequence[str] = (),
    figures: Sequence[tuple[str, str]] = (),
) -> dict[str, Any]:
    """Write ``results.csv``, ``summary.json`` and ``report.md`` of the real-motion track.

    Parameters
    ----------
    rows : sequence of mapping
        Results of :func:`~teleweld.evaluate.run_real_suite`.
    out_dir : str or Path
        Directory (created if missing).
    title : str
        First heading.
    notes : sequence of str
        Paragraphs after the heading (sources, shaping, truth).
    sections : sequence of str
        Further Markdown sections, appended after the tables (studies, tremor floor).
    figures : sequence of (file name, caption)
        Figures already written into ``out_dir``.

    Returns
    -------
    dict
        The summary (as written to summary.json).
    """
    summary = summarise_real(rows) if rows else {}
    out = _write_outputs(rows, out_dir, summary)
    methods = summary["methods"]
    per = summary["metrics"]
    lines = _heading_lines(title, notes)
    lines += [
        f"## Per method, {summary['pattern_cases']} pattern cases",
        "",
        "Median and worst over the pattern cases; the period's worst is the signed error of "
        "largest magnitude. A failed fit is listed, not counted in the medians.",
        "",
        "| method | median \\|period error\\| (%) | worst period error (%) | "
        "median shape error (% of width) | worst shape error (% of width) | n | failed |",
        "|---|---:|---:|---:|---:|---:|---:|",
    ]
    for m in methods:
        p, s = per["period_abs_error_pct"][m], per["shape_error_pct"][m]
        lines.append(
            f"| {m} | {_fmt(p['median'])} | {_fmt(p['worst'])} | {_fmt(s['median'])} | "
            f"{_fmt(s['worst'])} | {s['n']} | {len(summary['failures'][m])} |"
        )
    best = summary["best"]
    lines += [
        "",
        f"Best median period error: **{best['period_abs_error_pct']}**; best median shape "
        f"error: **{best['shape_error_pct']}**.",
        "",
        *_per_source_lines(summary),
        "",
        "## Per case",
        "",
        "| case | method | true period (s) | output period (s) | period error (%) | "
        "shape error (%) | mode |",
        "|---|---|---:|---:|---:|---:|---|",
    ]
    for r in rows:
        lines.append(
            f"| {r['case']} | {r['method']} | {_fmt(r.get('true_period_s'), 4)} | "
            f"{_fmt(r.get('output_period_s'), 4)} | {_fmt(r.get('period_error_pct'))} | "
            f"{_fmt(r.get('shape_error_pct'))} | {r.get('mode') or 'failed: ' + r['error']} |"
        )
    lines += ["", *_decision_lines(summary["decisions"], "Line-or-pattern decision")]
    for section in sections:
        lines += ["", section]
    _write_markdown(out, [*lines, *_figure_lines(figures)])
    return summary
