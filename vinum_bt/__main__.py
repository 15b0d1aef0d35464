"""``python -m vinum_bt`` runs the ``vinum`` command line."""

import sys

from vinum_bt.cli import main

sys.exit(main())
