"""The envelope's convex QCQP (wingopt.inverse.qcqp) against IPOPT on the same problem."""

from __future__ import annotations

import casadi as ca
import numpy as np
import pytest

from wingopt.inverse.qcqp import TubeQCQP


def _instance(seed, d=14, n=9):
    """Two ellipsoids (a rank-deficient one and a roughness-like one) and a tube of n nodes."""
    rng = np.random.default_rng(seed)
    R = rng.standard_normal((d - 4, d))
    D = np.diff(np.eye(d), 2, axis=0)
    Q = np.stack([R.T @ R / d, 5.0 * D.T @ D])
    q = 0.05 * rng.standard_normal((2, d))
    G = rng.standard_normal((n, 2, d)) / np.sqrt(d)
    dk = 0.3 * rng.standard_normal((n, 2))
    h = np.sum(dk**2, axis=1) + rng.uniform(0.05, 0.5, n)
    return Q, q, G, dk, h


def _ipopt(Q, q, G, dk, h, c):
    d = c.size
    x = ca.SX.sym("x", d)
    g = [ca.bilin(ca.DM(Q[i]), x, x) + 2 * ca.dot(ca.DM(q[i]), x) for i in range(2)]
    for k in range(G.shape[0]):
        r = ca.mtimes(ca.DM(G[k]), x) + ca.DM(dk[k])
        g.append(ca.dot(r, r) - h[k])
    S = ca.nlpsol(
        "q",
        "ipopt",
        {"x": x, "f": -ca.dot(ca.DM(c), x), "g": ca.vertcat(*g)},
        {"ipopt.print_level": 0, "print_time": 0, "ipopt.tol": 1e-12},
    )
    ub = np.r_[1.0, 1.0, np.zeros(G.shape[0])]
    sol = S(x0=np.zeros(d), lbg=-np.inf, ubg=ub)
    assert S.stats()["success"]
    return np.asarray(sol["x"]).ravel()


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_tube_qcqp_matches_ipopt(seed):
    Q, q, G, dk, h = _instance(seed)
    rng = np.random.default_rng(100 + seed)
    C = rng.standard_normal((4, Q.shape[1]))
    X, ok, it = TubeQCQP(Q, q, G, dk, h).solve(C)
    assert ok.all() and (it > 0).all()
    for c, x in zip(C, X):
        xi = _ipopt(Q, q, G, dk, h, c)
        assert c @ x == pytest.approx(c @ xi, rel=1e-6, abs=1e-9)
        assert np.max(np.abs(x - xi)) < 1e-4 * max(1.0, np.max(np.abs(xi)))
        # feasible, and some constraint binds at the maximum
        f = np.r_[
            [x @ Q[i] @ x + 2 * q[i] @ x - 1.0 for i in range(2)],
            np.sum((np.einsum("kcd,d->kc", G, x) + dk) ** 2, axis=1) - h,
        ]
        assert f.max() < 1e-8 and f.max() > -1e-6


def test_tube_qcqp_rejects_bad_input():
    Q, q, G, dk, h = _instance(0)
    with pytest.raises(ValueError, match="shapes"):
        TubeQCQP(Q[:1], q, G, dk, h)
    with pytest.raises(ValueError, match="strictly inside"):
        TubeQCQP(Q, q, G, dk, np.sum(dk**2, axis=1) * 0.5)
    with pytest.raises(ValueError, match="columns"):
        TubeQCQP(Q, q, G, dk, h).solve(np.ones((2, 3)))
