"""``teleweld evaluate`` end to end on the smoke suite: files, and every method in the table."""

import csv
import json

from typer.testing import CliRunner

from teleweld.cli import app
from teleweld.evaluate import all_methods

runner = CliRunner()


def test_smoke_suite_writes_report_csv_json_and_figures(tmp_path):
    out = tmp_path / "report"
    result = runner.invoke(app, ["evaluate", "--suite", "smoke", "--seed", "3", "-o", str(out)])
    assert result.exit_code == 0, result.output
    for name in (
        "report.md",
        "results.csv",
        "summary.json",
        "fig3_measured.png",
        "fig4_acf.png",
        "fig5_spline.png",
        "fig_shapes.png",
    ):
        assert (out / name).is_file(), name
    methods = list(all_methods())
    assert {"paper", "sine", "seasonal-naive"} <= set(methods)
    rows = list(csv.DictReader((out / "results.csv").open()))
    assert len(rows) == 2 * len(methods)  # smoke: 2 cases
    assert {r["seed"] for r in rows} == {"3"}
    for r in rows:  # plain numbers, readable by any CSV reader
        for key in ("position_jump_mm", "tremor_ratio", "speed_error_pct"):
            float(r[key])
    report = (out / "report.md").read_text()
    table = report.split("## Shape error (")[1].split("\n## ")[0]
    for m in methods:
        assert f"| {m} |" in table
    summary = json.loads((out / "summary.json").read_text())
    assert summary["methods"] == methods
    # A straight line wobbling 2.5 mm RMS is not a pattern; a 12 mm Christmas tree is.
    line = [r for r in rows if r["pattern"] == "line"]
    tree = [r for r in rows if r["pattern"] == "christmas-tree"]
    assert all(r["mode"] == "line" for r in line)
    assert all(r["mode"] == "pattern" for r in tree)


def test_unknown_suite_is_a_clear_error(tmp_path):
    result = runner.invoke(app, ["evaluate", "--suite", "huge", "-o", str(tmp_path / "r")])
    assert result.exit_code == 2
    assert "--suite 'huge' is unknown" in result.output
