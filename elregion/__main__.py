"""``python -m elregion``: the command line, as the ``elregion`` script runs it."""

import sys

from elregion.cli import main

sys.exit(main())
