"""``python -m tensdrake``: the command line (same as the ``tensdrake`` script)."""

import sys

from .cli import main

sys.exit(main())
