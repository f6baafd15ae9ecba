"""Thread pools of the numeric libraries: one thread each, unless the user says otherwise.

wingopt's linear algebra is small (tridiagonal systems, N <= a few thousand), so
BLAS threads buy nothing, while two processes on two cores, each with numpy's,
scipy's and CasADi's own OpenBLAS pools, oversubscribe the cores (measured: two
concurrent ``wingopt infer`` runs took 75 s instead of 11 s).  :func:`limit_threads`
sets ``OPENBLAS_NUM_THREADS``, ``OMP_NUM_THREADS``, ``MKL_NUM_THREADS`` and
``NUMEXPR_NUM_THREADS`` -- only those the user has not set, and only before the
libraries load (``import wingopt`` calls it first).  ``WINGOPT_THREADS=N`` chooses N;
``WINGOPT_THREADS=0`` leaves the environment alone.
"""
from __future__ import annotations

import os

VARIABLES = ("OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS", "MKL_NUM_THREADS", "NUMEXPR_NUM_THREADS")


def limit_threads(n: int | None = None) -> None:
    """Default the numeric libraries' thread pools to ``n`` threads (``$WINGOPT_THREADS`` or 1)."""
    if n is None:
        try:
            n = int(os.environ.get("WINGOPT_THREADS", "1"))
        except ValueError:
            n = 1
    if n <= 0:
        return
    for var in VARIABLES:
        os.environ.setdefault(var, str(int(n)))
