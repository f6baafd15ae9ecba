"""The cyclic garbage collector paused while modules load: :func:`paused`.

Importing wingopt's stack (numpy, scipy, CasADi, matplotlib, scikit-image) creates a few
hundred thousand objects that live as long as the process; the collector's full passes over
them during the imports find nothing to free and cost about a tenth of the import time.  The
package's ``__init__``, the command line's and each subcommand's imports run inside
:func:`paused`.  Nothing is computed differently: collection resumes, in its previous state,
when the block ends.
"""

from __future__ import annotations

import contextlib
import gc

__all__ = ["paused"]


@contextlib.contextmanager
def paused():
    """The collector off inside the block, back to its previous state (on or off) after.

    Examples
    --------
    >>> import gc
    >>> from wingopt._gc import paused
    >>> with paused():
    ...     gc.isenabled()
    False
    >>> gc.isenabled()
    True
    """
    was = gc.isenabled()
    gc.disable()
    try:
        yield
    finally:
        if was:
            gc.enable()
