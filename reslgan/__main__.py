"""``python -m reslgan`` runs the command-line interface."""

from reslgan.cli import main

raise SystemExit(main())
