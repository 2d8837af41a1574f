"""``python -m earlybird.cli``."""

import sys

from earlybird.cli import main

sys.exit(main())
