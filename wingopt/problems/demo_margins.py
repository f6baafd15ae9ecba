"""Demo: a few stable wing margins and every equilibrium of one profile.

A thin problem-script wrapper around :mod:`wingopt.forward.demo` (``run``, ``plot``,
``main``), so that ``wingopt reproduce`` draws it with the paper's figures.
"""
from wingopt.forward.demo import main

if __name__ == "__main__":
    import logging
    logging.basicConfig(level=logging.INFO, format="%(message)s")
    raise SystemExit(main())
