"""The KKT system of a discrete margin model as CasADi functions, for continuation.

For one :class:`~wingopt.discretisation.kinematics.ModelSpec` the action f(w; P)
and the constraints g(w; P) are the same expressions the IPOPT problem of
:mod:`wingopt.solvers.ipopt` is built from (the energy terms of
:func:`wingopt.discretisation.energy.model_terms` on the midpoint kinematics).  With the
Lagrangian L = f + lam . g (IPOPT's sign convention) the equilibria are the
zeros of

    R(z; P) = [grad_w L(w, lam; P), g(w; P)],    z = (w, lam),

and :class:`KKTSystem` returns R, its sparse Jacobian dR/dz and the derivative
dR/dP with respect to the packed parameter vector P (kappa_j, F, p, d, clamp
angles).  A continuation in any parameter that enters P linearly needs exactly
these.  Stability uses the project's reduced-Hessian inertia
(:func:`wingopt.solvers.stability.reduced_inertia` via ``classify_kkt``) on the
Hessian block of dR/dz.
"""

from __future__ import annotations

import casadi as ca
import numpy as np
import scipy.sparse
import scipy.sparse.linalg

from wingopt.caches import cached
from wingopt.discretisation.energy import model_terms
from wingopt.discretisation.kinematics import Kinematics, ModelSpec, Parameters

from .stability import classify_kkt, upper_csc

__all__ = ["KKTSystem", "get_kkt"]


class KKTSystem:
    """R(z; P), dR/dz and dR/dP for one model spec (built once, see :func:`get_kkt`).

    Attributes
    ----------
    spec : ModelSpec
    n_w : int
        Number of primal unknowns (N angles, or 3N for the lifted formulation).
    n_g : int
        Number of constraints (lifting rows, y_N = 0, and x_N = d under displacement control).
    n_lifting : int
        Lifting rows among them (0 for the angle formulation).
    """

    def __init__(self, spec: ModelSpec):
        self.spec = spec
        n = spec.segments
        kin, par = Kinematics(spec), Parameters(n, len(spec.veins))
        f = sum(term.expression(kin, par) for term in model_terms(spec))
        g = [kin.lifting, kin.y[n]]
        if spec.control == "displacement":
            g.append(kin.x[n] - par.chord)
        g = ca.vertcat(*g)
        self.n_w, self.n_g, self.n_lifting = kin.w.numel(), g.numel(), kin.lifting.numel()
        lam = ca.SX.sym("lam", self.n_g)
        lag = f + ca.dot(lam, g)
        R = ca.vertcat(ca.gradient(lag, kin.w), g)
        z = ca.vertcat(kin.w, lam)
        self._fun = ca.Function(
            "kkt", [z, par.vector], [R, ca.jacobian(R, z), ca.jacobian(R, par.vector)]
        )
        self._res = ca.Function("kkt_residual", [z, par.vector], [R])
        self._f = ca.Function("action", [kin.w, par.vector], [f])

    @property
    def n_z(self) -> int:
        return self.n_w + self.n_g

    def lift(self, theta: np.ndarray) -> np.ndarray:
        """Primal unknowns w for segment angles ``theta`` (N,)."""
        theta = np.asarray(theta, dtype=float)
        if self.spec.formulation == "angles":
            return theta.copy()
        h = 1.0 / self.spec.segments
        return np.concatenate([theta, np.cumsum(h * np.cos(theta)), np.cumsum(h * np.sin(theta))])

    def residual(self, z: np.ndarray, params: np.ndarray) -> np.ndarray:
        """R(z; P), shape (n_z,)."""
        return np.asarray(self._res(z, params)).ravel()

    def evaluate(self, z: np.ndarray, params: np.ndarray):
        """(R (n_z,), dR/dz (scipy CSC, n_z x n_z), dR/dP (scipy CSC, n_z x len(P)))."""
        R, Jz, Jp = self._fun(z, params)
        return np.asarray(R).ravel(), upper_csc(Jz), upper_csc(Jp)

    def multipliers(self, w: np.ndarray, params: np.ndarray) -> np.ndarray:
        """Least-squares multipliers for primal unknowns ``w``: min |grad f + J^T lam|."""
        z = np.concatenate([w, np.zeros(self.n_g)])
        R, Jz, _ = self.evaluate(z, params)
        JT = Jz[: self.n_w, self.n_w :]
        gram = (JT.T @ JT).tocsc()
        rhs = -(JT.T @ R[: self.n_w])
        try:
            return scipy.sparse.linalg.spsolve(gram, rhs)
        except (RuntimeError, ValueError):  # pragma: no cover - a degenerate constraint Jacobian
            return np.linalg.lstsq(JT.toarray(), -R[: self.n_w], rcond=None)[0]

    def inertia(self, z: np.ndarray, params: np.ndarray, jacobian=None) -> tuple[int, float]:
        """Reduced-Hessian inertia at z: (number of unstable directions, smallest eigenvalue / h or NaN)."""
        if jacobian is None:
            _, jacobian, _ = self.evaluate(z, params)
        J = jacobian.tocsr()
        H = J[: self.n_w, : self.n_w]
        G = J[self.n_w :, : self.n_w]
        return classify_kkt(
            self.spec, self.n_lifting, H, G, np.asarray(z[: self.spec.segments], float)
        )

    def action(self, w: np.ndarray, params: np.ndarray) -> float:
        return float(self._f(w, params))


@cached(maxsize=32)
def get_kkt(spec: ModelSpec) -> KKTSystem:
    """The KKT functions for ``spec`` (cached per spec)."""
    return KKTSystem(spec)
