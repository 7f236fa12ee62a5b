"""``python -m elregion.cli``: the command line."""

import sys

from elregion.cli import main

sys.exit(main())
