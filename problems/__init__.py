"""Problem scripts: the paper's figures as importable modules (``run``, ``plot``, ``main``).

:func:`wings_dir` is where the scripts (and the tests) look for the shared wing images.
"""

from ._problem_tools import wings_dir

__all__ = ["wings_dir"]
