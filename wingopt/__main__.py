"""``python -m wingopt``: the wingopt command (see :mod:`wingopt.cli`)."""
from .cli import main

raise SystemExit(main())
