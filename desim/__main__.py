"""``python -m desim`` runs the command line."""

from desim.cli import entry

entry()
