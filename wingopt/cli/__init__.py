"""Command line: ``wingopt solve | reproduce | diagram | infer | batch | design``.  Only this
layer prints.

:func:`main` is the ``wingopt`` console script (its subcommands in :data:`SUBCOMMANDS`, their
shared grammar in :mod:`wingopt.cli.args`); :func:`problems_dir` and :func:`find_problems`
find the problem scripts ``wingopt reproduce`` runs.
"""

from .._gc import loading

with loading():  # the command line's imports (wingopt._gc)
    from .commands import (
        PROBLEMS_ENV,
        REPRODUCE_OUT,
        SKIPPED,
        SUBCOMMANDS,
        CLIError,
        find_problems,
        main,
        problems_dir,
    )

del loading

__all__ = [
    "main",
    "problems_dir",
    "find_problems",
    "CLIError",
    "PROBLEMS_ENV",
    "SKIPPED",
    "SUBCOMMANDS",
    "REPRODUCE_OUT",
]
