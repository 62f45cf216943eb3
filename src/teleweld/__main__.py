"""Allow ``python -m teleweld``."""

from teleweld.cli import main

main()
