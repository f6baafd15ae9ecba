"""The one classification of an equilibrium margin, and what a load-control search found.

Every forward path labels its results here: :func:`classify` (a shape's nodes) and
:func:`branch_label` (its extremes, area and crossing, for callers that have them in
bulk).  Only a ``"wing"`` is a wing: a margin on one side of its chord, above it (blade
area A > 0 in the README's convention), that does not cross itself.  A one-sided margin with
A <= 0 is ``"below"`` (the margin traced below the chord, the mirror side: there a
tension p < 0 acts as outward pressure), one that crosses itself is ``"looped"``.

:func:`search_status` is the status of a load-control branch search from the branch label
and stability of its result, and :func:`described` names what a label is, for messages.
"""

from __future__ import annotations

import math

import numpy as np

from ..results.shape import segments_cross
from ..results.status import Status

__all__ = [
    "WOUND_TURNING",
    "FLAT_HEIGHT",
    "CLOSED_CHORD",
    "LABELS",
    "one_sided",
    "node_area",
    "branch_label",
    "classify",
    "crosses_itself",
    "upright",
    "search_status",
    "described",
]

_max, _min = np.maximum.reduce, np.minimum.reduce

#: a margin whose tangent turns by more than this (radians) is wound
WOUND_TURNING = 2 * math.pi + 1e-6
#: a margin lower than this (nondimensional) is straight or inverted
FLAT_HEIGHT = 1e-6

#: a margin whose ends are closer than this (nondimensional) closes on itself at the hinge:
#: with pinned ends that meet, the end-moment condition holds for any reaction, so the
#: discrete equations have a family of such closed curves under pressure; none is a wing
CLOSED_CHORD = 1e-9
#: every branch label, with what it is (for messages)
LABELS = {
    "wing": "a wing (above the chord, not crossing itself)",
    "straight": "the straight rod",
    "inverted": "the inverted rod (folded back over its hinge)",
    "below": "the margin traced below the chord (blade area A <= 0: the mirror side, where the "
    "pressure acts with the opposite sign)",
    "looped": "a margin that crosses itself (or closes on itself, its ends meeting)",
    "buckled": "a margin that crosses its chord",
    "wound": "a margin wound by more than a full turn",
}


def one_sided(ymax, ymin):
    """Whether a margin with these extreme heights stays on one side of its chord (scalars or arrays).

    The side test of :func:`branch_label`, with the tolerance 1e-9 + 1e-6 x height.

    Examples
    --------
    >>> bool(one_sided(0.3, -1e-12)), bool(one_sided(0.3, -0.01))
    (True, False)
    """
    if type(ymax) is float and type(ymin) is float:  # plain floats: no numpy scalars, the same test
        a, b = abs(ymax), abs(ymin)
        if a != a or b != b:  # np.maximum's NaN: a NaN tolerance, so both comparisons fail
            return False
        tol = 1e-9 + 1e-6 * (a if a >= b else b)
        return ymin >= -tol or ymax <= tol
    height = np.maximum(np.abs(ymax), np.abs(ymin))
    tol = 1e-9 + 1e-6 * height
    return (ymin >= -tol) | (ymax <= tol)


def node_area(x, y) -> float:
    """Blade area of a polyline from r(0) = 0 to its end on the chord: 1/2 sum (y_j dx_j - x_j dy_j).

    The midpoint scheme's discrete area (the README's A = 1/2 int (cos phi y - sin phi x) ds),
    positive for a margin running clockwise above the chord.

    Examples
    --------
    >>> import numpy as np
    >>> node_area(np.array([0.0, 0.5, 1.0]), np.array([0.0, 0.5, 0.0]))   # a tent above the chord
    0.25
    """
    x, y = np.asarray(x, float), np.asarray(y, float)
    return float(0.5 * (np.dot(y[:-1], np.diff(x)) - np.dot(x[:-1], np.diff(y))))


def branch_label(
    ymax: float,
    ymin: float,
    turning: float,
    chord: float,
    max_cos: float,
    area: float,
    crossing: bool,
) -> str:
    """The branch label of a nondimensional shape (see :attr:`wingopt.results.Shape.branch`).

    Parameters
    ----------
    ymax, ymin : float
        Largest and smallest node height.
    turning : float
        max phi - min phi over the nodes (radians).
    chord : float
        x(1).
    max_cos : float
        max cos(phi) over the nodes (negative: the rod points backwards throughout).
    area : float
        The blade area A (:func:`node_area`).
    crossing : bool
        The margin crosses itself (:func:`crosses_itself`).

    Returns
    -------
    str
        ``"wound"``, ``"straight"``, ``"inverted"``, ``"looped"``, ``"buckled"``, ``"below"``
        or ``"wing"`` (:data:`LABELS`).

    Examples
    --------
    >>> branch_label(0.3, 0.0, 2.0, 0.6, 0.5, 0.12, False)
    'wing'
    >>> branch_label(0.0, -0.3, 2.0, 0.6, 0.5, -0.12, False)     # the same margin below the chord
    'below'
    >>> branch_label(0.5, 0.0, 4.0, -0.1, 1.0, 0.2, True)        # ends crossed, a loop
    'looped'
    """
    if turning > WOUND_TURNING:
        return "wound"
    if max(abs(ymax), abs(ymin)) < FLAT_HEIGHT:
        return "straight" if chord > 0 else "inverted"
    if crossing or abs(chord) < CLOSED_CHORD:
        return "looped"
    if not one_sided(ymax, ymin):
        return "buckled"
    if turning < math.pi and max_cos < 0:
        return "inverted"
    return "wing" if area > 0 else "below"


def crosses_itself(x: np.ndarray, y: np.ndarray, phi: np.ndarray) -> bool:
    """The self-intersection test, run only on candidate loops.

    A polyline whose tangent angles span less than pi moves monotonically along
    the bisecting direction and cannot cross itself, so only shapes turning by
    pi or more pay for the pair test (:func:`~wingopt.results.shape.segments_cross`;
    the convex-arc shortcut of :func:`~wingopt.results.shape.self_intersects`
    applies only to arcs turning by at most pi, so it is skipped).
    """
    phi = np.asarray(phi)
    # (ndarray.max and .min's reductions, without their Python-level wrappers)
    if float(_max(phi, axis=None) - _min(phi, axis=None)) < math.pi - 1e-12:
        return False
    return segments_cross(x, y)


def classify(x: np.ndarray, y: np.ndarray, phi: np.ndarray) -> str:
    """Branch label of a nondimensional shape from its nodes (:func:`branch_label`).

    Examples
    --------
    >>> import numpy as np
    >>> t = np.linspace(np.pi, 0.0, 41)                  # a half circle on the chord [0, 1]
    >>> x, y, phi = 0.5 + 0.5 * np.cos(t), 0.5 * np.sin(t), t - np.pi / 2
    >>> classify(x, y, phi), classify(x, -y, -phi)
    ('wing', 'below')
    """
    x, y, phi = np.asarray(x), np.asarray(y), np.asarray(phi)
    return branch_label(
        float(y.max()),
        float(y.min()),
        float(phi.max() - phi.min()),
        float(x[-1]),
        float(np.cos(phi).max()),
        node_area(x, y),
        crosses_itself(x, y, phi),
    )


def upright(shape) -> bool:
    """A converged equilibrium with the margin above its chord (A > 0) that is not looped or wound.

    The wings, and the upright margins that cross the chord (``"buckled"`` with A > 0).
    """
    return (
        shape.converged
        and shape.area > 0
        and shape.branch in ("wing", "buckled")
        and not shape.self_intersecting
    )


def search_status(shape) -> Status:
    """What a load-control branch search found, judged from its result: a stable wing
    (``SUCCESS``), only saddle wings (``NO_STABLE_WING``) or no wing (``NO_WING``).

    Examples
    --------
    >>> import wingopt
    >>> rod = wingopt.solve(wingopt.Scene(stiffness=wingopt.Stiffness.constant(1.0)), 20)
    >>> search_status(rod).name
    'NO_WING'
    """
    if not shape.converged:
        return shape.status
    if shape.branch != "wing":
        return Status.NO_WING
    return Status.SUCCESS if shape.stable else Status.NO_STABLE_WING


def described(branch: str) -> str:
    """What a branch label is, for a message (:data:`LABELS`)."""
    return LABELS.get(branch, branch)
