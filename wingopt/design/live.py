"""Live solves for the designer: a fast warm-started solve with fallbacks, and a
coalescing worker that only ever solves the latest state.

:func:`live_solve` tries ``wingopt.solve(scene, tolerance=1e-4, initial=previous)``
(about 1 ms warm; its finest level capped at the previous resolution) and accepts it only
when it stays on a good branch (a wing;
under load control a stable one); otherwise it runs the branch search
``solve(scene, tolerance=1e-4)`` and, if that fails too, the plain
``solve(scene)``.  A solve that still fails is reported with its reason and
the caller keeps the last good shape.

:class:`CoalescingSolver` runs those solves on one background thread.  Edits
arrive faster than solves finish; each :meth:`~CoalescingSolver.submit`
replaces the pending state, so at most one solve runs and at most one waits,
and the state solved is always the newest one.  Nothing queues up.
"""

from __future__ import annotations

import logging
import threading
import time
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np
from scipy.interpolate import CubicHermiteSpline

from wingopt.forward.accuracy import solve_to_tolerance
from wingopt.forward.lean import solve_to_tolerance_lean
from wingopt.forward.solve import solve
from wingopt.results import CONVERGED

__all__ = ["LIVE_TOLERANCE", "Outcome", "live_solve", "CoalescingSolver", "display_curve"]

log = logging.getLogger(__name__)

#: Target shape error (margin lengths) of the live solve.
LIVE_TOLERANCE = 1e-4
#: Cap on the finest level of a warm-started live solve: 4 x the previous shape's N (its own
#: finest Richardson level), at least 64.  A warm start that slides onto another branch (e.g. the
#: inverted rod) would otherwise refine to thousands of segments for seconds; capped, it fails
#: in a few ms and the branch search takes over.
WARM_MIN_CAP, WARM_MAX_CAP = 64, 1024


@dataclass(frozen=True)
class Outcome:
    """One live solve: the shape (None when it failed), how it was found, and why it failed."""

    state: object
    shape: object
    error: str | None
    method: str
    wall_time: float
    seq: int = 0
    submitted_at: float = 0.0

    @property
    def ok(self) -> bool:
        return self.shape is not None and self.error is None


def _usable(shape) -> bool:
    return (
        shape is not None
        and shape.status in CONVERGED
        and bool(np.all(np.isfinite(shape.x)) and np.all(np.isfinite(shape.y)))
    )


def _good_warm(shape, scene) -> bool:
    if not (_usable(shape) and shape.success and shape.branch == "wing"):
        return False
    return scene.control != "load" or shape.stable is True


def live_solve(scene, previous=None, tolerance: float = LIVE_TOLERANCE):
    """Solve ``scene`` for the designer.

    Returns
    -------
    (Shape or None, method, error)
        ``method`` is ``"warm"``, ``"search"`` or ``"plain"``; ``error`` is None
        or the reason every attempt failed (then the shape is None).

    Examples
    --------
    >>> import wingopt
    >>> from wingopt.design import live_solve
    >>> k = wingopt.Stiffness.gaussian_bumps(0.04, [(0.08, 0.25, 0.15), (0.04, 0.7, 0.1)])
    >>> scene = wingopt.Scene(stiffness=k, force=1.0)
    >>> shape, method, error = live_solve(scene)                 # first edit: the branch search
    >>> method, error, shape.branch
    ('search', None, 'wing')
    >>> shape2, method, error = live_solve(scene.replace(force=1.02), previous=shape)
    >>> method, bool(shape2.chord < shape.chord)                 # warm from the last shape
    ('warm', True)
    """
    reasons = []
    if previous is not None:
        try:
            cap = int(
                np.clip(4 * int(getattr(previous, "segments", 16)), WARM_MIN_CAP, WARM_MAX_CAP)
            )
            sh = solve_to_tolerance_lean(scene, tolerance, initial=previous, max_segments=cap)
            if sh is None:  # the lean Newton path declined: the general one
                sh = solve_to_tolerance(scene, tolerance, initial=previous, max_segments=cap)
            if _good_warm(sh, scene):
                return sh, "warm", None
        except Exception as exc:  # a warm start that breaks is only an optimisation lost
            log.debug("warm solve failed: %s", exc)
    try:
        sh = solve(scene, tolerance=tolerance)
        if _usable(sh):
            return sh, "search", None
        reasons.append(sh.message)
    except Exception as exc:
        reasons.append(f"{type(exc).__name__}: {exc}")
    try:
        sh = solve(scene)
        if _usable(sh):
            return sh, "plain", None
        reasons.append(sh.message)
    except Exception as exc:
        reasons.append(f"{type(exc).__name__}: {exc}")
    return None, "failed", "; ".join(dict.fromkeys(reasons)) or "the solve failed"


class CoalescingSolver:
    """Solve the newest submitted state on one background thread.

    Parameters
    ----------
    on_result : callable
        Called with an :class:`Outcome` on the worker thread after each solve.
    solve_state : callable, optional
        ``(state, previous_shape) -> (shape, method, error)``; default builds
        ``state.scene()`` and calls :func:`live_solve`.

    Attributes
    ----------
    submitted, solved, coalesced : int
        Edits received, solves run, and edits dropped because a newer one
        replaced them before their solve began.

    Examples
    --------
    Three quick edits: the newest is solved, and the ones a newer edit replaced are not.

    >>> from wingopt.design import CoalescingSolver, DesignState
    >>> outcomes = []
    >>> solver = CoalescingSolver(outcomes.append)
    >>> for force in (1.1, 1.2, 1.3):
    ...     _ = solver.submit(DesignState().replace(force=force))
    >>> solver.wait_idle(30)
    True
    >>> outcomes[-1].state.force, outcomes[-1].ok, solver.solved + solver.coalesced
    (1.3, True, 3)
    >>> solver.close()
    """

    def __init__(self, on_result: Callable, solve_state: Callable | None = None):
        self._on_result = on_result
        self._solve_state = solve_state or _solve_state
        self._cond = threading.Condition()
        self._pending = None
        self._busy = False
        self._closed = False
        self.previous = None
        self.submitted = self.solved = self.coalesced = 0
        self.max_pending = 0
        self._thread = threading.Thread(target=self._run, name="wingopt-design-solver", daemon=True)
        self._thread.start()

    def submit(self, state) -> int:
        """Queue ``state`` for solving, replacing any state still waiting; returns its number."""
        with self._cond:
            if self._closed:
                raise RuntimeError("the solver is closed")
            self.submitted += 1
            if self._pending is not None:
                self.coalesced += 1
            self._pending = (self.submitted, state, time.perf_counter())
            self.max_pending = max(self.max_pending, 1)
            self._cond.notify_all()
            return self.submitted

    def reset_previous(self):
        """Forget the warm start (e.g. after the end conditions changed)."""
        with self._cond:
            self.previous = None

    def wait_idle(self, timeout: float = 30.0) -> bool:
        """Block until nothing is pending or running; False on timeout."""
        deadline = time.monotonic() + timeout
        with self._cond:
            while self._pending is not None or self._busy:
                left = deadline - time.monotonic()
                if left <= 0:
                    return False
                self._cond.wait(left)
            return True

    def close(self):
        """Stop the worker thread (a running solve finishes first)."""
        with self._cond:
            self._closed = True
            self._pending = None
            self._cond.notify_all()

    @property
    def alive(self) -> bool:
        return self._thread.is_alive()

    def _run(self):
        while True:
            with self._cond:
                while self._pending is None and not self._closed:
                    self._cond.wait()
                if self._closed:
                    return
                seq, state, t_sub = self._pending
                self._pending = None
                self._busy = True
                previous = self.previous
            t0 = time.perf_counter()
            try:
                shape, method, error = self._solve_state(state, previous)
            except Exception as exc:  # a bad state must not kill the worker
                shape, method, error = None, "failed", f"{type(exc).__name__}: {exc}"
            out = Outcome(state, shape, error, method, time.perf_counter() - t0, seq, t_sub)
            with self._cond:
                self.solved += 1
                if out.ok:
                    self.previous = shape
            try:
                self._on_result(out)
            except Exception:  # pragma: no cover - the page's problem, logged
                log.exception("design: result callback failed")
            with self._cond:
                self._busy = False
                self._cond.notify_all()


def _solve_state(state, previous):
    scene = state.scene()
    if previous is not None and getattr(previous, "scene", None) is not None:
        old = previous.scene
        if (old.start, old.end, old.control, bool(old.pressure)) != (
            scene.start,
            scene.end,
            scene.control,
            bool(scene.pressure),
        ):
            previous = None
    return live_solve(scene, previous)


def display_curve(shape, points: int = 241):
    """The margin for drawing: cubic Hermite curves in s through the solved nodes.

    Accuracy-driven solves return few, accurate nodes (Richardson on N = 8 and up);
    each piece matches the node positions and tangents (cos phi, sin phi), so the
    drawn curve is smooth (within about 1e-3 L of the exact margin at N = 8).

    Examples
    --------
    >>> import wingopt
    >>> from wingopt.design import display_curve
    >>> shape = wingopt.solve(wingopt.Scene(stiffness=wingopt.profiles.two_bump()), 8)
    >>> x, y = display_curve(shape)
    >>> len(shape.x), len(x), bool(abs(x[-1] - shape.x[-1]) < 1e-12)
    (9, 241, True)
    """
    s, x, y = np.asarray(shape.s), np.asarray(shape.x), np.asarray(shape.y)
    if s.size >= points or s.size < 2:
        return x, y
    phi = np.asarray(shape.phi)
    q = np.linspace(s[0], s[-1], points)
    return CubicHermiteSpline(s, x, np.cos(phi))(q), CubicHermiteSpline(s, y, np.sin(phi))(q)
