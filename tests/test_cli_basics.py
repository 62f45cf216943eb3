"""The command line's own behaviour: version, help, output paths that cannot be written."""

from __future__ import annotations

from importlib.metadata import version
from pathlib import Path

from typer.testing import CliRunner

from teleweld.cli import app

runner = CliRunner()


def test_version_is_the_installed_distribution_version() -> None:
    result = runner.invoke(app, ["--version"])
    assert result.exit_code == 0
    assert result.stdout.strip() == f"teleweld {version('teleweld')}"


def test_a_file_in_a_missing_folder_is_refused_and_creates_nothing(tmp_path: Path) -> None:
    target = tmp_path / "no" / "such" / "dir" / "rec.csv"
    result = runner.invoke(app, ["simulate", "--duration", "1", "-o", str(target)])
    assert result.exit_code == 2
    assert f"the folder {target.parent} does not exist" in result.stderr
    assert not (tmp_path / "no").exists()


def test_a_file_in_an_existing_folder_is_written(tmp_path: Path) -> None:
    target = tmp_path / "a" / "b" / "rec.csv"
    target.parent.mkdir(parents=True)
    result = runner.invoke(app, ["simulate", "--duration", "1", "-o", str(target)])
    assert result.exit_code == 0, result.output
    assert target.is_file()
