"""Command-line interface: ``teleweld COMMAND``.

Each command lives in its own module and registers itself with :data:`app`.
"""

from teleweld.cli import (
    _demo,  # noqa: F401
    _evaluate,  # noqa: F401
    _export,  # noqa: F401
    _extrapolate,  # noqa: F401  (registers the command)
    _gui,  # noqa: F401
    _pose_sim,  # noqa: F401
    _replay,  # noqa: F401
    _robot_sim,  # noqa: F401
    _serve,  # noqa: F401
    _session,  # noqa: F401
    _simulate,  # noqa: F401
    _track,  # noqa: F401  (track, calibrate-camera; OpenCV is imported when they run)
)
from teleweld.cli._app import app

__all__ = ["app", "main"]


def main() -> None:
    """Run the ``teleweld`` command line."""
    app()
