"""The forward problem: kappa(s) in, equilibrium margin out.

:func:`solve` is the one public entry point, a dispatcher:

- ``solve(scene, segments=N)``: the second-order midpoint scheme on N segments
  (:mod:`.single`);
- ``solve(scene, segments=N, scheme="richardson")``: sixth-order Richardson
  extrapolation of the midpoint scheme on N, 2N and 4N (:mod:`.richardson`);
- ``solve(scene, tolerance=e)``: scheme and resolution chosen for a target
  shape error e (:mod:`.accuracy`; pressure and clamped scenes first try the
  lean Newton path of :mod:`.lean`, falling back to it).

It returns a :class:`~wingopt.results.Shape` in the scene's units.
"""

from __future__ import annotations

import dataclasses
import logging

from .. import caches
from ..model.scene import Scene, as_scene
from ..results.shape import Shape
from ..results.status import Status
from ..solvers.options import SolverOptions
from .accuracy import solve_richardson, solve_to_tolerance
from .assemble import DEFAULT_SEGMENTS, SolveError, check_segments
from .lean import solve_to_tolerance_lean
from .single import solve_midpoint

#: Load-control outcomes that are converged equilibria but not the stable wing (success False).
NOT_A_STABLE_WING = frozenset({Status.NO_STABLE_WING, Status.NO_WING})  # kept for old imports

__all__ = ["solve", "DEFAULT_SEGMENTS", "SolveError", "clear_caches"]

log = logging.getLogger(__name__)

SCHEMES = ("midpoint", "richardson")


def clear_caches() -> None:
    """Empty every cache of :mod:`wingopt.caches`: built IPOPT problems, KKT functions, Newton band
    structures, stiffness samples and tables (the next solve builds them again; its result is the same).

    Examples
    --------
    >>> import wingopt
    >>> scene = wingopt.Scene(stiffness=wingopt.Stiffness.constant(0.05), force=1.0)
    >>> first = wingopt.solve(scene, 100)
    >>> wingopt.clear_caches()               # the next solve starts from nothing
    >>> bool((wingopt.solve(scene, 100).x == first.x).all())
    True
    """
    caches.clear()


def solve(
    scene: Scene,
    segments: int | None = None,
    *,
    tolerance: float | None = None,
    scheme: str | None = None,
    initial=None,
    strict: bool = False,
    options: SolverOptions | None = None,
    stability: bool | None = None,
) -> Shape:
    """Equilibrium margin of ``scene``.

    Parameters
    ----------
    scene : Scene
        Stiffness, loads and boundary conditions (any units).
    segments : int, optional
        Resolution: the number of straight segments N (>= 4, default 400); the
        result has N+1 nodes.  The midpoint scheme's shape error is O(N^-2).
        Not allowed together with ``tolerance``, which chooses N itself.
    tolerance : float, optional
        Target shape error: the max node distance to the exact margin, relative
        to L, in [1e-13, 1).  Scheme and resolution are chosen for it (see
        :func:`wingopt.forward.accuracy.solve_to_tolerance`), and the result
        carries its ``error_estimate``.
    initial : Shape, callable or array, optional
        Start for IPOPT.  Without it, load-control solves search for the stable
        wing branch (:func:`wingopt.equilibria` lists all equilibria found);
        displacement control starts from a plain arc of the right chord.
    strict : bool
        Raise :class:`SolveError` instead of returning ``success=False``, or a
        load-control result that is not a wing.
    options : SolverOptions, optional
        IPOPT tolerance, iteration limit, verbosity.
    stability : bool, optional
        Classify the solution by the reduced-Hessian inertia (default True).
        Accuracy-driven and Richardson solves always classify their finest level.
    scheme : {"midpoint", "richardson"}, optional
        Discretisation for a given ``segments``: the second-order midpoint rule
        (default), or Richardson extrapolation of it on N, 2N and 4N (sixth
        order for smooth kappa, with an ``error_estimate``).

    Returns
    -------
    Shape
        ``success`` is True only when the equations are solved and, for a load-control
        branch search, the result is a stable wing.  ``status`` NO_STABLE_WING (the best
        wing saddle) and NO_WING (below buckling: the straight rod) are converged
        equilibria returned with ``success=False``; ``message`` says what was found.

    Examples
    --------
    >>> import wingopt
    >>> k = wingopt.Stiffness.gaussian_bumps(0.04, [(0.08, 0.25, 0.15), (0.04, 0.7, 0.1)])
    >>> scene = wingopt.Scene(stiffness=k, force=1.0)
    >>> shape = wingopt.solve(scene, 200)
    >>> shape
    Shape(wing, stable, N=200, F=1, chord=0.26..., area=0.112..., phi(0)=91.3... deg)
    >>> shape.success, shape.status.name, shape.branch
    (True, 'SUCCESS', 'wing')

    A target shape error instead of a resolution: the scheme and N are chosen for it, and the
    estimate it was met with is returned.

    >>> fine = wingopt.solve(scene, tolerance=1e-6)
    >>> bool(fine.error_estimate < 1e-6), round(fine.chord, 4)
    (True, 0.2621)

    Below the buckling load there is no wing: a converged straight rod, ``success`` False.

    >>> stiff = wingopt.Scene(stiffness=wingopt.Stiffness.constant(1.0), force=1.0)
    >>> rod = wingopt.solve(stiff, 50)
    >>> rod.success, rod.status.name, rod.branch
    (False, 'NO_WING', 'straight')
    """
    scene = as_scene("scene", scene)
    if scheme is not None and scheme not in SCHEMES:
        raise ValueError(f"scheme must be one of {SCHEMES}, got {scheme!r}")
    if tolerance is not None:
        given = [
            name
            for name, v in (("segments", segments), ("scheme", scheme), ("stability", stability))
            if v is not None
        ]
        if given:
            raise ValueError(
                f"tolerance chooses the scheme and resolution itself: do not pass "
                f"{' or '.join(given)} with it"
            )
        # pressure and clamped scenes: Newton on the first-integral equations, IPOPT as the safety net;
        # the scene is nondimensionalised once, here, and travels down to every path
        nd = scene.nondimensional()
        # (the pinned-pinned p = 0 model without veins has its own lean path in solve_to_tolerance,
        # which lean_applies refuses: it goes there directly)
        shape = (
            None
            if nd.pinned_pinned and nd.pressure == 0 and not nd.veins
            else solve_to_tolerance_lean(scene, tolerance, initial=initial, options=options, nd=nd)
        )
        if shape is None:
            shape = solve_to_tolerance(scene, tolerance, initial=initial, options=options, nd=nd)
    else:
        n = check_segments(DEFAULT_SEGMENTS if segments is None else segments)
        if scheme == "richardson":
            if stability is not None:
                raise ValueError(
                    "scheme='richardson' always classifies its finest level: do not pass stability"
                )
            shape = solve_richardson(
                scene, n, initial=initial, options=options, nd=scene.nondimensional()
            )
        else:
            shape = solve_midpoint(
                scene,
                n,
                initial=initial,
                options=options,
                nd=scene.nondimensional(),
                stability=True if stability is None else bool(stability),
            )
    if shape.success and shape.control == "displacement" and shape.force < 0:
        # the chord is held, but by pulling: a margin in tension (for a chord < 0 with the
        # ends crossed, often the pinched wing turned by 180 degrees), not a pinched wing
        log.warning(
            "chord %.6g: the end force F = %.6g < 0 pulls the ends apart (tensile branch)",
            shape.chord,
            shape.force,
        )
        shape = dataclasses.replace(
            shape,
            message=(
                f"{shape.message}; tensile branch: the end force F = {shape.force:.6g} < 0 pulls the "
                f"ends apart (a pinched wing has F > 0"
                + ("; with chord < 0 the ends are crossed)" if shape.chord < 0 else ")")
            ),
        )
    if strict and not shape.success:
        raise SolveError(shape.message)
    if (
        strict
        and initial is None
        and shape.control == "load"
        and shape.status is not Status.SUCCESS
    ):
        raise SolveError(shape.message)
    return shape
