"""``python -m sea_hri``: the ``sea-hri`` command."""

import sys

from .app.cli import main

sys.exit(main())
