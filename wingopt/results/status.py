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

Two layers report a finer outcome beside their ``Status``, each with its own small enum here
(no result carries an outcome as a free string):

- :class:`SolverStatus`, the ``"solver"`` domain: what one discrete solve reported
  (:attr:`wingopt.solvers.RawSolution.status`, :attr:`wingopt.results.Shape.solver_status`):
  IPOPT's return statuses and wingopt's own Newton and shooting outcomes.  It is a
  :class:`enum.StrEnum` whose values are the solvers' own names (``"Solve_Succeeded"``,
  ``"Newton_KKT_Converged"``), so messages print them unchanged; code branches on the members
  (:attr:`SolverStatus.converged`, :data:`EXACT_ROOTS`), never on the text.  The text IPOPT
  returned is kept as ``solver_message`` (informational).
- :class:`RelaxStop`, the ``"vertex"`` domain: why a vertex-model relaxation stopped
  (:attr:`wingopt.vertex.RelaxResult.stop`); its ``status`` is ``SUCCESS`` for ``CONVERGED``
  and ``NOT_CONVERGED`` otherwise.
"""

from __future__ import annotations

import enum

__all__ = [
    "Status",
    "FAILURES",
    "SUCCEEDS",
    "CONVERGED",
    "DOMAINS",
    "DESCRIPTIONS",
    "succeeded",
    "SolverStatus",
    "SOLVER_CONVERGED",
    "EXACT_ROOTS",
    "RelaxStop",
]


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


class SolverStatus(enum.StrEnum):
    """What one discrete solve reported (the ``"solver"`` domain; see the module docstring).

    The values are the solvers' own names: IPOPT's return statuses as CasADi reports them, and
    the Newton and shooting outcomes of :mod:`wingopt.solvers`.  :meth:`parse` reads a
    solver's text; a text that is not listed is ``UNKNOWN`` (the text itself stays in the
    result's ``solver_message``).

    Examples
    --------
    >>> from wingopt.results.status import SolverStatus
    >>> st = SolverStatus.parse("Maximum_Iterations_Exceeded")
    >>> st is SolverStatus.MAXIMUM_ITERATIONS_EXCEEDED, st.converged, f"{st}"
    (True, False, 'Maximum_Iterations_Exceeded')
    >>> SolverStatus.NEWTON_KKT_CONVERGED.converged, SolverStatus.NEWTON_KKT_CONVERGED.exact_root
    (True, True)
    >>> SolverStatus.parse("no such status")
    <SolverStatus.UNKNOWN: 'unknown'>
    """

    # ---- wingopt's own solvers (wingopt.solvers.newton, scene_newton; forward shooting/tracing)
    #: The analytic-KKT Newton iteration converged (:mod:`wingopt.solvers.newton`).
    NEWTON_KKT_CONVERGED = "Newton_KKT_Converged"
    #: The first-integral Newton iteration converged on every level (:mod:`wingopt.solvers.scene_newton`).
    SCENE_NEWTON_CONVERGED = "Scene_Newton_Converged"
    #: A root of the exact discrete shooting (:mod:`wingopt.forward.branches`).
    DISCRETE_SHOOTING_ROOT = "Discrete_Shooting_Root"
    #: A point of the arclength continuation (:mod:`wingopt.forward.tracer`).
    ARCLENGTH_CONTINUATION = "Arclength_Continuation"
    #: Newton: the iteration limit was reached.
    NEWTON_MAXIMUM_ITERATIONS = "Newton_Maximum_Iterations"
    #: Newton: the (tridiagonal) Hessian was singular.
    NEWTON_SINGULAR_HESSIAN = "Newton_Singular_Hessian"
    #: Newton: the KKT matrix (Schur complement of the constraints) was singular.
    NEWTON_SINGULAR_KKT = "Newton_Singular_KKT"
    #: Newton on the first-integral equations: the Jacobian was singular.
    NEWTON_SINGULAR_JACOBIAN = "Newton_Singular_Jacobian"
    #: Newton: a step was not finite, or the iteration ran away.
    NEWTON_DIVERGED = "Newton_Diverged"
    #: Newton: the steps stopped shrinking with the residual still too large.
    NEWTON_RESIDUAL_TOO_LARGE = "Newton_Residual_Too_Large"
    # ---- IPOPT (its ApplicationReturnStatus, as CasADi names it)
    SOLVE_SUCCEEDED = "Solve_Succeeded"
    SOLVED_TO_ACCEPTABLE_LEVEL = "Solved_To_Acceptable_Level"
    FEASIBLE_POINT_FOUND = "Feasible_Point_Found"
    INFEASIBLE_PROBLEM_DETECTED = "Infeasible_Problem_Detected"
    SEARCH_DIRECTION_BECOMES_TOO_SMALL = "Search_Direction_Becomes_Too_Small"
    DIVERGING_ITERATES = "Diverging_Iterates"
    USER_REQUESTED_STOP = "User_Requested_Stop"
    MAXIMUM_ITERATIONS_EXCEEDED = "Maximum_Iterations_Exceeded"
    MAXIMUM_CPUTIME_EXCEEDED = "Maximum_CpuTime_Exceeded"
    MAXIMUM_WALLTIME_EXCEEDED = "Maximum_WallTime_Exceeded"
    RESTORATION_FAILED = "Restoration_Failed"
    ERROR_IN_STEP_COMPUTATION = "Error_In_Step_Computation"
    NOT_ENOUGH_DEGREES_OF_FREEDOM = "Not_Enough_Degrees_Of_Freedom"
    INVALID_PROBLEM_DEFINITION = "Invalid_Problem_Definition"
    INVALID_OPTION = "Invalid_Option"
    INVALID_NUMBER_DETECTED = "Invalid_Number_Detected"
    UNRECOVERABLE_EXCEPTION = "Unrecoverable_Exception"
    NONIPOPT_EXCEPTION_THROWN = "NonIpopt_Exception_Thrown"
    INSUFFICIENT_MEMORY = "Insufficient_Memory"
    INTERNAL_ERROR = "Internal_Error"
    #: The solver reported nothing, or a text not listed here.
    UNKNOWN = "unknown"

    @classmethod
    def parse(cls, text) -> SolverStatus:
        """The member named by a solver's own text (``UNKNOWN`` for a text not listed)."""
        if isinstance(text, cls):
            return text
        if not isinstance(text, str):
            raise TypeError(f"text must be a str, got {type(text).__name__}")
        try:
            return cls(text)
        except ValueError:
            return cls.UNKNOWN

    @property
    def converged(self) -> bool:
        """The solver reports convergence (:data:`SOLVER_CONVERGED`); whether the result
        passes its own check is the result's ``success``."""
        return self in SOLVER_CONVERGED

    @property
    def exact_root(self) -> bool:
        """A root of the discrete equations to round-off, from Newton on the KKT system or
        the exact discrete shooting (:data:`EXACT_ROOTS`), rather than an IPOPT optimum."""
        return self in EXACT_ROOTS


#: The solver statuses that report convergence.
SOLVER_CONVERGED = frozenset(
    {
        SolverStatus.NEWTON_KKT_CONVERGED,
        SolverStatus.SCENE_NEWTON_CONVERGED,
        SolverStatus.DISCRETE_SHOOTING_ROOT,
        SolverStatus.ARCLENGTH_CONTINUATION,
        SolverStatus.SOLVE_SUCCEEDED,
        SolverStatus.SOLVED_TO_ACCEPTABLE_LEVEL,
    }
)

#: The solver statuses of an exact root of the angle formulation's discrete equations (the
#: Newton-polished levels a Richardson extrapolation can trust to round-off).
EXACT_ROOTS = (SolverStatus.NEWTON_KKT_CONVERGED, SolverStatus.DISCRETE_SHOOTING_ROOT)


class RelaxStop(enum.Enum):
    """Why a vertex-model relaxation stopped (the ``"vertex"`` domain; see the module docstring).

    Examples
    --------
    >>> from wingopt.results.status import RelaxStop
    >>> RelaxStop.CONVERGED.status.name, RelaxStop.STALLED.status.name
    ('SUCCESS', 'NOT_CONVERGED')
    >>> RelaxStop.MAX_ROUNDS.description
    'the IPOPT relaxation used its max_rounds minimise-then-T1 rounds'
    """

    #: ``max|F| < tol`` with no pending T1.
    CONVERGED = "converged"
    #: The dynamics used its ``max_steps`` time steps.
    MAX_STEPS = "max_steps"
    #: The IPOPT relaxation used its ``max_rounds`` rounds (or its last T1s left ``max|F| >= tol``).
    MAX_ROUNDS = "max_rounds"
    #: The dynamics reached its wall-clock ``time_limit``.
    TIME_LIMIT = "time_limit"
    #: An IPOPT round lowered the energy by no more than round-off.
    STALLED = "stalled"
    #: IPOPT failed in a round that needed no T1.
    SOLVER_FAILED = "solver_failed"

    @property
    def status(self) -> Status:
        """``Status.SUCCESS`` for ``CONVERGED``, else ``Status.NOT_CONVERGED``."""
        return Status.SUCCESS if self is RelaxStop.CONVERGED else Status.NOT_CONVERGED

    @property
    def description(self) -> str:
        """What this stop means, in one line."""
        return _RELAX_DESCRIPTIONS[self]


_RELAX_DESCRIPTIONS = {
    RelaxStop.CONVERGED: "max|F| fell below tol with no pending T1",
    RelaxStop.MAX_STEPS: "the dynamics used its max_steps time steps",
    RelaxStop.MAX_ROUNDS: "the IPOPT relaxation used its max_rounds minimise-then-T1 rounds",
    RelaxStop.TIME_LIMIT: "the dynamics reached its wall-clock time_limit",
    RelaxStop.STALLED: "an IPOPT round lowered the energy by no more than round-off",
    RelaxStop.SOLVER_FAILED: "IPOPT failed in a round that needed no T1",
}
