"""``python -m chekhov_run`` runs the ``qcp-run`` command line."""

from chekhov_run.cli import main

main()
