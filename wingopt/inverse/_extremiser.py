"""The envelope's extremisation NLP and its IPOPT solvers (:mod:`wingopt.inverse.envelope`).

The NLP of the shape fit (:func:`wingopt.inverse.fit_problem.shape_nlp`) with a stretch's
compliance as the objective and the admissible set's constraints (misfit, tube, roughness),
its constraint Jacobian by blocks of rows, and the IPOPT solvers of a first solve and its two
retries, each built once per N and settings.
"""

from __future__ import annotations

import functools

import casadi as ca

from wingopt.inverse.fit_problem import shape_nlp
from wingopt.solvers.options import SolverOptions

__all__ = ["extremiser", "extremiser_problem"]


def _tube(dx, dy, hw):
    """<= 1 inside the tube of half-width hw (a length-scaled form: gradient O(1))."""
    return (dx**2 + dy**2) / hw + 1 - hw


#: IPOPT settings every extremisation shares: the stopping rule and the barrier strategy.
_STOPPING = dict(
    acceptable_tol=1e-4,
    acceptable_iter=5,
    constr_viol_tol=1e-7,
    mu_strategy="adaptive",
    bound_relax_factor=0.0,
)
#: IPOPT settings of the extremisations: from the fit's primal point, pushed into the interior of
#: its bounds (IPOPT's own initialisation, a barrier parameter of 0.1), at most the settings' iterations
#: (:data:`wingopt.inverse.envelope.MAX_ITERATIONS` by default)
#: iterations.  On the shared photographs this takes about 30 % fewer iterations than a primal-dual
#: warm start with a small barrier parameter, which starts on the tube's edge and creeps along it.
#: A feasible last iterate is an admissible member either way.
_IPOPT_SETTINGS = dict(
    _STOPPING,
    warm_start_init_point="no",
    mu_init=0.1,
    bound_push=1e-3,
    bound_frac=1e-3,
    slack_bound_push=1e-3,
    slack_bound_frac=1e-3,
)
#: The retries' settings, in turn (:func:`extremiser`): primal-dual warm from the fit with a small
#: barrier parameter, then IPOPT's own start from the fit with twice the iterations.
_RETRY_SETTINGS = (
    dict(
        _STOPPING,
        warm_start_init_point="yes",
        mu_init=1e-4,
        warm_start_bound_push=1e-6,
        warm_start_slack_bound_push=1e-6,
        warm_start_mult_bound_push=1e-6,
    ),
    dict(_STOPPING, warm_start_init_point="no", mu_init=0.1),
)


@functools.lru_cache(maxsize=8)
def extremiser_problem(N: int):
    """The extremisation NLP (extremise sum_j c_j exp(-u_j) over the fit's NLP with the misfit,
    the tube and the roughness bounded), its (misfit, constraints) function and its constraint
    Jacobian, built once per N."""
    v = shape_nlp(N, ca.SX)
    x, y = v["x"], v["y"]
    cw = ca.SX.sym("cw", N - 1)  # signed, scaled window weights
    rx = ca.SX.sym("rx", N - 1)  # the tube: reference curve at the interior nodes
    ry = ca.SX.sym("ry", N - 1)
    hw = ca.SX.sym("hw", N - 1)  # half-widths of the tube
    mscale, rscale = ca.SX.sym("mscale"), ca.SX.sym("rscale")
    P = ca.vertcat(v["data"], cw, rx, ry, hw, v["c0"], mscale, v["p"], rscale)
    w, mis = v["w"], v["misfit"]
    f = ca.dot(cw, ca.exp(-v["u"]))
    g = ca.vertcat(
        v["g"], mis * mscale, _tube(x[1:-1] - rx, y[1:-1] - ry, hw), rscale * v["roughness"]
    )
    prob = {"x": w, "p": P, "f": f, "g": g}
    # The constraint Jacobian by blocks of rows.  Whole, it has a dense row (the misfit, in every
    # node) and dense columns (the chord's end, in every moment), so CasADi's one-direction colouring
    # needs about N sweeps in either direction (0.3 s at N = 120); by blocks, the local rows
    # (equalities, tube) take a few forward sweeps and each dense row one reverse sweep.  Same
    # sparsity, the same values to rounding.
    ng = v["g"].numel()
    rows = (g[:ng], g[ng], g[ng + 1 : ng + N], g[ng + N])
    jac = ca.Function(
        "envelope_jac_g",
        [w, P],
        [g, ca.vertcat(*(ca.jacobian(r, w) for r in rows))],
        ["x", "p"],
        ["g", "jac_g_x"],
    )
    return prob, ca.Function("envelope_aux", [w, P], [mis, g]), jac


@functools.lru_cache(maxsize=16)
def extremiser(N: int, settings: SolverOptions, attempt: int = 0):
    """The IPOPT extremiser of :func:`extremiser_problem` for a first solve (``attempt`` 0: from
    the fit pushed into the interior of its bounds) or a retry (1: primal-dual warm from the fit;
    2: IPOPT's own start from the fit with twice the iterations).  Each is built on first use,
    once per N and settings: a process whose first solves all succeed never builds the retries."""
    prob, _, jac = extremiser_problem(N)
    if attempt == 0:
        opts = settings.ipopt(**_IPOPT_SETTINGS)
    else:
        opts = settings.ipopt(**_RETRY_SETTINGS[attempt - 1])
    if attempt == 2:
        opts["ipopt.max_iter"] = 2 * int(settings.max_iterations)
    name = "envelope" if attempt == 0 else f"envelope_retry{attempt}"
    return ca.nlpsol(name, "ipopt", prob, dict(opts, jac_g=jac))
