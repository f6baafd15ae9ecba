"""``python -m wingopt``: the wingopt command (see :mod:`wingopt.cli`)."""

from wingopt.cli.commands import main

raise SystemExit(main())
