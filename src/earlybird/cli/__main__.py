"""``python -m earlybird.cli``."""

from earlybird.cli import run

run()
