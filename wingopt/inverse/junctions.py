"""Vein junctions on the margin: where landmarks project onto an ordered margin.

A junction is the point of the margin nearest a landmark (a vein's distal end, which
lies on the vein a few pixels inside the traced outline).  Its position is the arc
length s/L from the margin's first point (the anterior hinge) to that nearest point,
measured along the polyline as given; its ``distance`` is the landmark's distance from
the margin, in the margin's units.

For the ml-morph *Drosophila* landmarks (the shared TPS file) :data:`MLMORPH_JUNCTIONS`
names the four vein ends: landmarks 1-4 are where veins L5, L4, L3 and L2 meet the
margin (checked against the images: 1 lies on the posterior margin, 3 at the wing tip,
4 on the anterior margin).

This module imports only numpy.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

__all__ = [
    "Junctions",
    "junctions",
    "project_onto_polyline",
    "MLMORPH_JUNCTIONS",
    "MLMORPH_VEINS",
    "parse_numbers",
    "junction_table",
]

#: 1-based ml-morph landmark numbers of the vein ends on the margin (L5, L4, L3, L2).
MLMORPH_JUNCTIONS = (1, 2, 3, 4)
#: The vein of each of :data:`MLMORPH_JUNCTIONS`.
MLMORPH_VEINS = {1: "L5", 2: "L4", 3: "L3", 4: "L2"}


@dataclass(frozen=True)
class Junctions:
    """Landmarks projected onto a margin.

    Attributes
    ----------
    landmark : ndarray of int, shape (k,)
        The landmarks' 1-based numbers (as the TPS file numbers them).
    s : ndarray, shape (k,)
        Arc position s/L of each landmark's nearest margin point, from the first point.
    distance : ndarray, shape (k,)
        Landmark-to-margin distance, in the margin's units.
    point : ndarray, shape (k, 2)
        The nearest margin points.
    length : float
        The margin's polyline length L, in its units.

    Examples
    --------
    >>> import numpy as np, wingopt
    >>> margin = np.array([[0.0, 0.0], [0.0, 2.0], [2.0, 2.0]])       # an L of length 4
    >>> j = wingopt.junctions(margin, [[-0.5, 1.0], [1.5, 2.5]])
    >>> j.length, j.rows()
    (4.0, [(1, 0.25, 0.5), (2, 0.875, 0.5)])
    >>> j.point.tolist()
    [[0.0, 1.0], [1.5, 2.0]]
    """

    landmark: np.ndarray
    s: np.ndarray
    distance: np.ndarray
    point: np.ndarray
    length: float

    def rows(self):
        """``(landmark, s, distance)`` tuples, in landmark order given."""
        return [
            (int(n), float(s), float(d)) for n, s, d in zip(self.landmark, self.s, self.distance)
        ]


def _polyline(margin, name="margin") -> np.ndarray:
    m = np.asarray(margin, dtype=float)
    if m.ndim != 2 or m.shape[1] != 2:
        raise ValueError(f"{name} must have shape (M, 2), got {m.shape}")
    if m.shape[0] < 2:
        raise ValueError(f"{name} needs at least 2 points, got {m.shape[0]}")
    if not np.all(np.isfinite(m)):
        raise ValueError(f"{name} has non-finite coordinates")
    return m


def project_onto_polyline(margin, points):
    """Nearest points of a polyline to some points.

    Parameters
    ----------
    margin : array_like, shape (M, 2)
    points : array_like, shape (k, 2)

    Returns
    -------
    arc : ndarray, shape (k,)
        Arc length (margin units) from the first vertex to each nearest point.
    distance : ndarray, shape (k,)
    nearest : ndarray, shape (k, 2)
    length : float
        Polyline length.

    Examples
    --------
    Each point's foot lies on the nearest segment, or at a vertex when the point is past a
    segment's end:

    >>> from wingopt.inverse.junctions import project_onto_polyline
    >>> arc, distance, nearest, length = project_onto_polyline(
    ...     [[0, 0], [1, 0], [1, 1]], [[0.5, 0.2], [1.3, 0.5], [2, 2]])
    >>> arc.tolist(), distance.round(4).tolist(), length
    ([0.5, 1.5, 2.0], [0.2, 0.3, 1.4142], 2.0)
    >>> nearest.tolist()
    [[0.5, 0.0], [1.0, 0.5], [1.0, 1.0]]
    """
    m = _polyline(margin)
    p = np.asarray(points, dtype=float).reshape(-1, 2)
    if not np.all(np.isfinite(p)):
        raise ValueError("points has non-finite coordinates")
    a, e = m[:-1], np.diff(m, axis=0)  # segment starts and vectors
    seg = np.hypot(e[:, 0], e[:, 1])
    cum = np.r_[0.0, np.cumsum(seg)]
    ee = np.maximum(seg**2, 1e-300)
    # (k, M-1): parameter of the foot on each segment, clipped to the segment
    t = np.clip(((p[:, None, :] - a[None]) * e[None]).sum(-1) / ee[None], 0.0, 1.0)
    foot = a[None] + t[..., None] * e[None]
    d2 = ((p[:, None, :] - foot) ** 2).sum(-1)
    j = np.argmin(d2, axis=1)
    k = np.arange(p.shape[0])
    arc = cum[j] + t[k, j] * seg[j]
    return arc, np.sqrt(d2[k, j]), foot[k, j], float(cum[-1])


def parse_numbers(numbers, n_landmarks: int | None = None, name: str = "numbers") -> tuple:
    """1-based landmark numbers from ``"1,2,3,4"`` or a sequence of integers (checked
    against ``n_landmarks`` when given).

    Examples
    --------
    >>> from wingopt.inverse.junctions import parse_numbers
    >>> parse_numbers("1, 3,4"), parse_numbers([2, 5], n_landmarks=6)
    ((1, 3, 4), (2, 5))
    >>> parse_numbers("1,9", n_landmarks=6)
    Traceback (most recent call last):
    ...
    ValueError: numbers: landmark 9 out of range 1..6 (1-based)
    """
    if isinstance(numbers, str):
        parts = [v for v in numbers.replace(" ", "").split(",") if v]
    else:
        try:
            parts = list(numbers)
        except TypeError:
            raise TypeError(
                f"{name} must be landmark numbers like '1,2,3,4', got {numbers!r}"
            ) from None
    try:
        out = tuple(int(v) for v in parts)
    except (TypeError, ValueError):
        raise ValueError(f"{name} must be integers like 1,2,3,4, got {numbers!r}") from None
    if not out:
        raise ValueError(f"{name}: no landmark numbers given")
    if len(set(out)) != len(out):
        raise ValueError(f"{name}: repeated landmark numbers in {numbers!r}")
    for q in out:
        if q < 1 or (n_landmarks is not None and q > n_landmarks):
            hi = "" if n_landmarks is None else f"..{n_landmarks}"
            raise ValueError(f"{name}: landmark {q} out of range 1{hi} (1-based)")
    return out


def junctions(margin, landmarks, numbers=None) -> Junctions:
    """Project landmarks onto an ordered margin.

    Parameters
    ----------
    margin : array_like, shape (M, 2)
        The margin from the anterior hinge to the posterior one (``margin.csv`` of
        ``wingopt infer``), in the landmarks' coordinates.
    landmarks : array_like, shape (n, 2)
        All landmarks of the specimen, in the margin's coordinates (for an image: pixel
        ``(column, row)``; see :func:`wingopt.io.tps.to_pixels`).
    numbers : str or sequence of int, optional
        1-based numbers of the landmarks to project (default: all, in order).

    Returns
    -------
    Junctions

    Examples
    --------
    >>> import numpy as np, wingopt
    >>> margin = np.c_[np.linspace(0, 1, 101), np.zeros(101)]      # a straight margin, length 1
    >>> j = wingopt.junctions(margin, [[0.25, 0.1], [0.9, 0.0], [0.5, -0.2]], "1,3")
    >>> j.landmark.tolist(), j.s.round(3).tolist(), j.distance.round(3).tolist()
    ([1, 3], [0.25, 0.5], [0.1, 0.2])
    """
    lm = np.asarray(landmarks, dtype=float)
    if lm.ndim != 2 or lm.shape[1] != 2:
        raise ValueError(f"landmarks must have shape (n, 2), got {lm.shape}")
    nums = (
        tuple(range(1, lm.shape[0] + 1)) if numbers is None else parse_numbers(numbers, lm.shape[0])
    )
    arc, dist, foot, length = project_onto_polyline(margin, lm[[q - 1 for q in nums]])
    if not length > 0:
        raise ValueError("margin has zero length")
    return Junctions(np.asarray(nums, dtype=int), arc / length, dist, foot, length)


def junction_table(margin, estimate, landmarks, numbers=None) -> list:
    """Rows ``(landmark, s, distance, s_kappa)`` for one inferred wing.

    ``s`` and ``distance`` are :func:`junctions` on ``margin`` (input units); ``s_kappa`` is the
    same landmark's position on the estimate's smoothed margin (``estimate.geometry``), the
    arc ``estimate.s`` and ``kappa.csv`` are given on (shorter than the input polyline where
    the smoothing cuts the outline's wiggles).

    Examples
    --------
    A landmark 0.1 above the tip of a symmetric margin (uniform kappa, ten units long) sits at
    s = 0.5 on the input polyline and on the smoothed margin of its estimate alike:

    >>> import numpy as np, wingopt
    >>> from wingopt.inverse.junctions import junction_table
    >>> shape = wingopt.solve(wingopt.Scene(stiffness=wingopt.Stiffness.constant(0.05)), 100)
    >>> margin = 10 * np.c_[shape.x, shape.y]
    >>> est = wingopt.infer_stiffness(margin, rebuild=False, samples=101)
    >>> [(n, round(s, 3), round(d, 3), round(sk, 3))
    ...  for n, s, d, sk in junction_table(margin, est, margin[[50]] + [0.0, 0.1])]
    [(1, 0.5, 0.1, 0.5)]
    """
    on_margin = junctions(margin, landmarks, numbers)
    g = estimate.geometry
    on_fit = junctions(np.column_stack([g.x, g.y]), g.normalised.from_input(landmarks), numbers)
    return [(n, s, d, float(sk)) for (n, s, d), sk in zip(on_margin.rows(), on_fit.s)]
