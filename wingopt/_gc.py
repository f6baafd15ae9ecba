"""The cyclic garbage collector in the ``wingopt`` command's process: :func:`loading`.

Importing the command's stack (numpy, scipy, CasADi, matplotlib, scikit-image and wingopt)
creates a few hundred thousand objects that live as long as the process.  Left to the
collector, its full passes over them during the imports, the young generations' passes after
them and the interpreter's shutdown (which traces the heap several times) cost about half a
second of a ``wingopt infer`` run and free nothing.  In the command's own process
(:data:`COMMAND`: ``python -m wingopt ...`` or the ``wingopt`` console script) the package's,
the command line's and the subcommand's imports run inside :func:`loading`: the collector
paused, and what they created moved to its permanent generation (:func:`gc.freeze`) before it
resumes; :func:`wingopt.cli.main` freezes the run's objects before the process ends.  Where
wingopt is imported as a library, :func:`loading` does nothing.  Nothing is computed
differently either way.
"""

from __future__ import annotations

import contextlib
import gc
import os
import sys

__all__ = ["COMMAND", "command_process", "loading"]

#: Python options that take the next argument as their value
_VALUED = ("-X", "-W", "--check-hash-based-pycs")


def command_process(argv=None) -> bool:
    """Whether ``argv`` (default ``sys.orig_argv``, the interpreter's own command line) starts
    the wingopt command: ``python [options] -m wingopt ...`` or the ``wingopt`` script.

    Examples
    --------
    >>> from wingopt._gc import command_process
    >>> command_process(["python", "-X", "importtime", "-m", "wingopt", "infer", "a.png"])
    True
    >>> command_process(["/venv/bin/python", "/venv/bin/wingopt", "infer", "a.png"])
    True
    >>> command_process(["python", "-m", "pytest"]), command_process(["python", "-c", "pass"])
    (False, False)
    """
    argv = list(getattr(sys, "orig_argv", []) if argv is None else argv)
    i = 1
    while i < len(argv):
        a = argv[i]
        if a == "-m":
            return argv[i + 1 : i + 2] == ["wingopt"]
        if a.startswith("-m"):
            return a[2:] == "wingopt"
        if a.startswith("-c") or a == "-":
            return False
        if a in _VALUED:
            i += 2
            continue
        if a.startswith("-"):
            i += 1
            continue
        return os.path.basename(a).lower() in ("wingopt", "wingopt.exe", "wingopt-script.py")
    return False


#: True in the process of the ``wingopt`` command (:func:`command_process`)
COMMAND = command_process()


@contextlib.contextmanager
def loading(command: bool | None = None):
    """Imports of the ``wingopt`` command's process (``command``, default :data:`COMMAND`):
    the collector paused inside the block, the objects it created frozen (:func:`gc.freeze`)
    at its end and the collector back to its previous state; elsewhere a no-op.

    Examples
    --------
    >>> import gc
    >>> from wingopt._gc import loading
    >>> with loading(command=False):
    ...     gc.isenabled()
    True
    """
    if not (COMMAND if command is None else command):
        yield
        return
    was = gc.isenabled()
    gc.disable()
    try:
        yield
    finally:
        gc.freeze()
        if was:
            gc.enable()
