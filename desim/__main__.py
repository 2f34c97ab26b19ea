"""``python -m desim`` runs the command line."""

import sys

from desim.cli import main

sys.exit(main())
