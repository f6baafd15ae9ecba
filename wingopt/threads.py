"""Thread pools of the numeric libraries, limited where the work starts (threadpoolctl).

wingopt's linear algebra is small (tridiagonal systems, N <= a few thousand), so
BLAS threads buy nothing, while two processes on two cores, each with numpy's,
scipy's and CasADi's own OpenBLAS pools, oversubscribe the cores.  The command line
and the batch workers therefore run their work inside :func:`limit_threads`;
``import wingopt`` changes nothing (neither the environment nor a pool).

:func:`limit_threads` loads the libraries whose pools matter first -- numpy,
scipy's LAPACK and CasADi's IPOPT plugin, which brings CasADi's own OpenBLAS --
so that threadpoolctl finds them, and teaches threadpoolctl CasADi's OpenBLAS
(``libcasadi-tp-openblas``, a name it does not know).  ``WINGOPT_THREADS=N``
chooses N (default 1); ``WINGOPT_THREADS=0`` leaves the pools alone.  Scripts
that run many solves in parallel processes do the same: ``with limit_threads():``
in each worker, or :func:`limited` on its entry function.
"""

from __future__ import annotations

import contextlib
import functools
import logging
import os

import casadi
import scipy.linalg  # noqa: F401  (loads scipy's LAPACK, so that its pool is limited too)
import threadpoolctl

__all__ = ["limit_threads", "limited", "thread_count"]

log = logging.getLogger(__name__)


class _CasadiOpenBLAS(threadpoolctl.OpenBLASController):
    """CasADi's bundled OpenBLAS (used by IPOPT's MUMPS), which threadpoolctl does not know by name."""

    filename_prefixes = ("libcasadi-tp-openblas",)


threadpoolctl.register(_CasadiOpenBLAS)


def thread_count(n: int | None = None) -> int:
    """The thread limit: ``n``, else ``$WINGOPT_THREADS``, else 1 (0: no limit).

    A ``WINGOPT_THREADS`` that is not an integer is logged and read as 1.

    Raises
    ------
    TypeError, ValueError
        ``n`` not an integer, or negative.

    Examples
    --------
    >>> import os
    >>> from unittest import mock
    >>> from wingopt.threads import thread_count
    >>> thread_count(4), thread_count(0)
    (4, 0)
    >>> with mock.patch.dict(os.environ, {"WINGOPT_THREADS": "2"}):
    ...     thread_count()
    2
    >>> with mock.patch.dict(os.environ):
    ...     _ = os.environ.pop("WINGOPT_THREADS", None)
    ...     thread_count()                                   # the default
    1
    >>> thread_count(-1)
    Traceback (most recent call last):
    ...
    ValueError: n must be >= 0 (0: no limit), got -1
    """
    if n is None:
        raw = os.environ.get("WINGOPT_THREADS", "1")
        try:
            n = int(raw)
        except ValueError:
            log.warning("WINGOPT_THREADS=%r is not an integer; using 1 thread", raw)
            n = 1
    if isinstance(n, bool) or not isinstance(n, int):
        raise TypeError(f"n must be an integer, got {type(n).__name__}")
    if n < 0:
        raise ValueError(f"n must be >= 0 (0: no limit), got {n}")
    return n


def limit_threads(n: int | None = None):
    """A context manager limiting the BLAS and OpenMP pools to ``n`` threads (see :func:`thread_count`).

    The pools are restored on leaving.  ``n = 0`` (or ``WINGOPT_THREADS=0``) gives a
    context that changes nothing.

    Examples
    --------
    Inside, every pool threadpoolctl finds (numpy's and scipy's OpenBLAS, and CasADi's,
    which the context loads) runs one thread:

    >>> import threadpoolctl
    >>> from wingopt.threads import limit_threads
    >>> with limit_threads(1):
    ...     {pool["num_threads"] for pool in threadpoolctl.threadpool_info()}
    {1}
    >>> limit_threads(0)
    <contextlib.nullcontext object at 0x...>
    """
    n = thread_count(n)
    if n == 0:
        return contextlib.nullcontext()
    if not casadi.has_nlpsol("ipopt"):  # loads the IPOPT plugin, and with it CasADi's OpenBLAS
        log.debug("no IPOPT plugin: CasADi's OpenBLAS pool is not limited")
    return threadpoolctl.threadpool_limits(limits=n)


def limited(fn):
    """Decorator: run ``fn`` inside :func:`limit_threads` (for entry points: the CLI, batch workers).

    The limit is read from ``WINGOPT_THREADS`` at each call.

    Examples
    --------
    >>> import os, threadpoolctl
    >>> from unittest import mock
    >>> from wingopt.threads import limited
    >>> @limited
    ... def pool_sizes():
    ...     return {pool["num_threads"] for pool in threadpoolctl.threadpool_info()}
    >>> with mock.patch.dict(os.environ, {"WINGOPT_THREADS": "1"}):
    ...     pool_sizes(), pool_sizes.__name__
    ({1}, 'pool_sizes')
    """

    @functools.wraps(fn)
    def run(*args, **kwargs):
        with limit_threads():
            return fn(*args, **kwargs)

    return run
