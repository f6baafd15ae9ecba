"""One result contract for every wingopt result: ``success``, an enumerated ``status``, a ``message``.

Every result object (:class:`~wingopt.results.Shape`,
:class:`~wingopt.inverse.StiffnessEstimate`, the vertex model's
:class:`~wingopt.vertex.RelaxResult`, :class:`~wingopt.references.ReferenceSolution`)
is a frozen dataclass, changed with :func:`dataclasses.replace`, and carries

- ``success`` (bool): the answer is right by the result's own check (a residual,
  a rebuild distance, an error estimate);
- ``status`` (:class:`Status`): what happened, for code to branch on;
- ``message`` (str): the same for a person, with numbers.  No code decides
  anything from ``message``;
- ``nit`` (iterations) and ``wall_time`` (seconds), where they apply.

``success`` is a function of ``status`` (as in scipy): :func:`succeeded` reads it from one
table, :data:`SUCCEEDS`.  Two statuses succeed: ``SUCCESS`` and ``UNSTABLE_FIT`` (an inference
whose rebuild is right, on a saddle of its own kappa: the estimate is usable, and its message
says it is a saddle).  Every other status is in :data:`FAILURES`, including the load-control
outcomes ``NO_STABLE_WING`` and ``NO_WING``: a solved equilibrium, but not the stable wing
that was asked for.  :data:`CONVERGED` adds those two to the successes: the result is an
equilibrium a sweep or a warm start may continue from (:attr:`wingopt.results.Shape.converged`).
"""

from __future__ import annotations

import enum

__all__ = ["Status", "FAILURES", "SUCCEEDS", "CONVERGED", "DOMAINS", "DESCRIPTIONS", "succeeded"]


class Status(enum.IntEnum):
    """The outcome of a solve, a fit or a relaxation.

    Examples
    --------
    >>> import wingopt
    >>> wingopt.Status.SUCCESS.value, wingopt.Status["NO_WING"].name
    (0, 'NO_WING')
    """

    #: Solved, and the result passes its own checks (for a load-control branch
    #: search: a stable wing was found).
    SUCCESS = 0
    #: Load control: the only wing equilibria are saddles; the result is the best one (stable=False).
    NO_STABLE_WING = 1
    #: Load control: no wing branch at this load (below buckling); the result is the straight rod.
    NO_WING = 2
    #: The solver did not converge (iteration limit, restoration failure, ...).
    NOT_CONVERGED = 3
    #: An accuracy-driven solve did not reach its target shape error.
    TOLERANCE_NOT_MET = 4
    #: Richardson levels landed on different branches.
    LEVELS_DISAGREE = 5
    #: Inference: the rebuilt margin misses the input by more than the allowed distance.
    REBUILD_MISS = 10
    #: Inference: the rebuild is not an equilibrium of the returned kappa at another resolution.
    NOT_AN_EQUILIBRIUM = 11
    #: Inference: the fit did not converge.
    FIT_NOT_CONVERGED = 12
    #: Inference: the data cannot determine kappa (a straight or nearly straight margin).
    UNDETERMINED = 13
    #: Inference: the fitted equilibrium is a saddle of its own kappa, or not its stable wing.
    UNSTABLE_FIT = 14
    #: Inference: the image frame cuts the wing beyond what a hinge cut explains (its tip,
    #: base, anterior or posterior part is outside the image); given hinge points override it.
    TRUNCATED = 15
    #: Batch: the input could not be read or was malformed.
    INVALID_INPUT = 20
    #: Batch: an unexpected error in one item (the batch went on).
    ERROR = 21
    #: Batch: some items failed (each row of the table has its own status and message).
    ITEMS_FAILED = 22
    #: Inference from an image: segmentation found no wing-like object in it.
    NO_WING_FOUND = 23

    @property
    def domain(self) -> str:
        """The layer that reports this status: ``"forward"``, ``"inference"``, ``"imaging"``,
        ``"batch"`` or ``"any"`` (:data:`DOMAINS`).

        Examples
        --------
        >>> import wingopt
        >>> wingopt.Status.NO_WING.domain, wingopt.Status.NO_WING_FOUND.domain
        ('forward', 'imaging')
        """
        return next(d for d, members in DOMAINS.items() if self in members)

    @property
    def description(self) -> str:
        """What this status means, in one line (:data:`DESCRIPTIONS`).

        Examples
        --------
        >>> import wingopt
        >>> wingopt.Status.REBUILD_MISS.description
        'the rebuilt margin misses the input by more than the allowed distance'
        """
        return DESCRIPTIONS[self]

    def __str__(self) -> str:
        return self.name

    def __format__(self, spec: str) -> str:  # print and f-strings show the name, not the int
        return format(self.name, spec)


#: ``success`` of every status: the one table (a status not listed does not succeed).
SUCCEEDS = {status: status in (Status.SUCCESS, Status.UNSTABLE_FIT) for status in Status}

#: Statuses whose result is not what was asked for (``success`` is False): every status but
#: ``SUCCESS`` and ``UNSTABLE_FIT``.
FAILURES = frozenset(status for status, ok in SUCCEEDS.items() if not ok)

#: Statuses whose result is an equilibrium (or fit) to continue from: the successes, and the
#: load-control ``NO_STABLE_WING`` (a solved saddle wing) and ``NO_WING`` (a solved non-wing).
CONVERGED = frozenset({Status.SUCCESS, Status.UNSTABLE_FIT, Status.NO_STABLE_WING, Status.NO_WING})


def succeeded(status: Status) -> bool:
    """``success`` of a result with this ``status`` (from :data:`SUCCEEDS`).

    Examples
    --------
    >>> from wingopt.results.status import Status, succeeded
    >>> succeeded(Status.SUCCESS), succeeded(Status.NO_STABLE_WING), succeeded(Status.UNSTABLE_FIT)
    (True, False, True)
    """
    if not isinstance(status, Status):
        raise TypeError(f"status must be a wingopt.Status, got {type(status).__name__}")
    return SUCCEEDS[status]


#: The layer that reports each status (``Status.domain``): one enum, documented domains.
DOMAINS = {
    "any": frozenset({Status.SUCCESS, Status.NOT_CONVERGED}),
    "forward": frozenset(
        {Status.NO_STABLE_WING, Status.NO_WING, Status.TOLERANCE_NOT_MET, Status.LEVELS_DISAGREE}
    ),
    "inference": frozenset(
        {
            Status.REBUILD_MISS,
            Status.NOT_AN_EQUILIBRIUM,
            Status.FIT_NOT_CONVERGED,
            Status.UNDETERMINED,
            Status.UNSTABLE_FIT,
        }
    ),
    "imaging": frozenset({Status.TRUNCATED, Status.NO_WING_FOUND}),
    "batch": frozenset({Status.INVALID_INPUT, Status.ERROR, Status.ITEMS_FAILED}),
}

#: One line per status (``Status.description``); a result's ``message`` adds its numbers.
DESCRIPTIONS = {
    Status.SUCCESS: "solved, and the result passes its own check",
    Status.NO_STABLE_WING: "the only upright wing equilibria are saddles",
    Status.NO_WING: "no upright, simple wing equilibrium at this load",
    Status.NOT_CONVERGED: "the solver did not converge",
    Status.TOLERANCE_NOT_MET: "the accuracy-driven solve did not reach its target shape error",
    Status.LEVELS_DISAGREE: "the resolution levels landed on different branches",
    Status.REBUILD_MISS: "the rebuilt margin misses the input by more than the allowed distance",
    Status.NOT_AN_EQUILIBRIUM: "the rebuild is not an equilibrium of kappa at another resolution",
    Status.FIT_NOT_CONVERGED: "the fit did not converge",
    Status.UNDETERMINED: "the data cannot determine the answer",
    Status.UNSTABLE_FIT: "the fitted equilibrium is a saddle of its own kappa",
    Status.TRUNCATED: "the image frame cuts the wing beyond what a hinge cut explains",
    Status.INVALID_INPUT: "the input could not be read or was malformed",
    Status.ERROR: "an unexpected error in one item (the batch went on)",
    Status.ITEMS_FAILED: "some items failed (each row has its own status and message)",
    Status.NO_WING_FOUND: "segmentation found no wing-like object in the image",
}
