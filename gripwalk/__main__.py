"""``python -m gripwalk`` runs the command line."""

import sys

from gripwalk.cli import main

sys.exit(main())
