"""``python -m chekhov_compile`` runs the ``qsp-compile`` command line."""

from chekhov_compile.cli import main

main()
