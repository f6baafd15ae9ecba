"""Energy of the hybrid model: vertex-model tissue plus bending-stiff margin.

The functional (paper Sec. 4, Eq. (10))::

    E = sum_cells K/2 (A - A0)^2 + sum_cells Gamma/2 P^2 + sum_edges Lambda_e l_e
        + sum_{i in margin, 0 < i < n-1} kappa_i (1 - t_{i-1} . t_i)

where ``t_{i-1}`` and ``t_i`` are the unit vectors of the margin edges entering
and leaving margin vertex i, so that ``kappa_i (1 - t_{i-1}.t_i) =
2 kappa_i sin^2(theta_i / 2)`` with theta_i the turning angle.  The two end
vertices (the hinges) carry no bending term: they are pinned, their angles free.
Each edge appears once in the line-tension sum: an interior edge's tension
Lambda is shared by its two cells (Lambda/2 each, as in Farhadifar et al. 2007),
a boundary edge belongs to one cell and carries all of it
(``boundary_tension_factor`` scales it if another convention is wanted).

Nondimensionalisation
---------------------
Lengths in sqrt(A0), energies in K A0^2, forces in K A0^(3/2).  Then K = A0 = 1,
and Farhadifar's case I is ``line_tension = 0.12``, ``contractility = 0.04``
(the defaults).  The paper used the parameters of Fig. 10 of Ishimoto &
Morishita (2014), which we could not obtain, so case I stands in for them.

Margin stiffness.  The discrete bending term approximates ``B/2 int phi'^2 ds``
with ``kappa_i = B / l`` (l the margin edge length).  The pure-margin model
measures stiffness as ``kappa(s) / (F L^2)``; the vertex model has no imposed F,
so we take a reference force ``margin_force`` (units K A0^(3/2)) and set::

    kappa_i = profile(s_i) * margin_force * L_ref * (n_margin - 1)

where ``profile`` is the nondimensional pure-margin stiffness (e.g.
:func:`wingopt.profiles.fig5_symmetric`), ``L_ref`` the margin length of the
initial tissue and ``n_margin - 1`` its number of edges; this makes
``B / (margin_force L_ref^2) = profile(s)``.
"""

from __future__ import annotations

import logging
from dataclasses import dataclass, field

import casadi as ca
import numpy as np
from scipy.sparse import coo_matrix

from .mesh import Tissue

__all__ = ["VertexParameters", "margin_stiffness", "Energy", "check_gradient"]

log = logging.getLogger(__name__)


@dataclass(frozen=True)
class VertexParameters:
    """Parameters of the vertex model (nondimensional: K A0^2, sqrt(A0)).

    Parameters
    ----------
    area_elasticity : float
        K (1 in the nondimensional units).
    preferred_area : float
        A0 (1 in the nondimensional units).
    contractility : float
        Gamma / (K A0); Farhadifar case I: 0.04.
    line_tension : float
        Lambda / (K A0^(3/2)); Farhadifar case I: 0.12.
    boundary_tension_factor : float
        Multiplies Lambda on boundary edges (1: the boundary edge carries all of its tension).
    length_epsilon : float
        Numerical regularisation of the tissue edge lengths,
        ``l = sqrt(|d|^2 + eps^2)`` in the perimeter and line-tension terms, so
        that an edge that cannot undergo a T1 (it touches the boundary) may
        shrink to zero without a singular gradient.  The energy changes by at
        most about ``Lambda eps`` per such edge.  0 disables it.

    Examples
    --------
    >>> from wingopt.vertex import VertexParameters
    >>> p = VertexParameters()                  # Farhadifar et al. (2007), case I
    >>> p.line_tension, p.contractility, p.preferred_area
    (0.12, 0.04, 1.0)
    >>> VertexParameters(contractility=-0.1)
    Traceback (most recent call last):
    ...
    ValueError: contractility must be >= 0, got -0.1
    """

    area_elasticity: float = 1.0
    preferred_area: float = 1.0
    contractility: float = 0.04
    line_tension: float = 0.12
    boundary_tension_factor: float = 1.0
    length_epsilon: float = 1e-3

    def __post_init__(self):
        for name in (
            "area_elasticity",
            "preferred_area",
            "contractility",
            "line_tension",
            "boundary_tension_factor",
            "length_epsilon",
        ):
            v = getattr(self, name)
            if isinstance(v, bool) or not isinstance(v, (int, float, np.floating, np.integer)):
                raise TypeError(f"{name} must be a real number, got {type(v).__name__}")
            if not np.isfinite(v):
                raise ValueError(f"{name} must be finite, got {v}")
        if self.area_elasticity <= 0 or self.preferred_area <= 0:
            raise ValueError("area_elasticity and preferred_area must be > 0")
        if self.contractility < 0:
            raise ValueError(f"contractility must be >= 0, got {self.contractility}")
        if self.length_epsilon < 0:
            raise ValueError(f"length_epsilon must be >= 0, got {self.length_epsilon}")


def margin_stiffness(
    tissue: Tissue, stiffness, *, scale: float = 1.0, assignment: str = "numbering"
) -> np.ndarray:
    """Bending stiffness kappa_i of every margin vertex.

    Parameters
    ----------
    tissue : Tissue
    stiffness : float, array_like of shape (n,), or callable
        A constant, samples on equally spaced s in [0, 1] (linearly
        interpolated when n differs from the number of margin vertices, as in
        the paper), or a callable ``s (m,) -> kappa (m,)`` such as a
        :class:`wingopt.Stiffness` on [0, 1].
    scale : float
        Multiplies the result (units K A0^2): see the module docstring.
    assignment : {"numbering", "arclength"}
        ``"numbering"``: s_i = i / (n_margin - 1), i counted from the s = 0
        hinge (the paper's choice); ``"arclength"``: s_i the normalised arc
        length of vertex i in the current tissue.

    Returns
    -------
    ndarray, shape (n_margin,)

    Examples
    --------
    A single unit square whose margin runs (0, 0), (0, 1), (1, 1), (1, 0): samples at s = 0
    and 1 are interpolated at the margin vertices' s = i / 3.

    >>> import numpy as np
    >>> from wingopt.vertex import Tissue, margin_stiffness
    >>> square = Tissue(positions=np.array([[0., 0.], [1., 0.], [1., 1.], [0., 1.]]),
    ...                 face_offsets=np.array([0, 4]), face_vertices=np.array([0, 1, 2, 3]),
    ...                 margin=np.array([0, 3, 2, 1]), proximal=np.array([True, True, False, False]))
    >>> margin_stiffness(square, [0.0, 3.0]).round(6).tolist()
    [0.0, 1.0, 2.0, 3.0]
    >>> margin_stiffness(square, lambda s: 1 + s, scale=3.0).round(6).tolist()
    [3.0, 4.0, 5.0, 6.0]
    >>> margin_stiffness(square, -1.0)
    Traceback (most recent call last):
    ...
    ValueError: stiffness must be finite and >= 0 along the margin
    """
    m = tissue.margin.size
    if assignment == "numbering":
        s = np.linspace(0.0, 1.0, m)
    elif assignment == "arclength":
        s = tissue.margin_arclength
    else:
        raise ValueError(f"assignment must be 'numbering' or 'arclength', got {assignment!r}")
    if not (np.isfinite(scale) and scale > 0):
        raise ValueError(f"scale must be finite and > 0, got {scale}")
    if callable(stiffness):
        if hasattr(stiffness, "on_unit_interval"):
            stiffness = stiffness.on_unit_interval()
        k = np.asarray(stiffness(s), dtype=float)
        k = np.broadcast_to(k, s.shape).copy()
    else:
        arr = np.asarray(stiffness, dtype=float)
        if arr.ndim == 0:
            k = np.full(m, float(arr))
        elif arr.ndim == 1 and arr.size >= 2:
            k = np.interp(s, np.linspace(0.0, 1.0, arr.size), arr)
        else:
            raise ValueError(
                f"stiffness must be a scalar, a 1-D array of >= 2 samples or a callable; "
                f"got shape {arr.shape}"
            )
    if not np.all(np.isfinite(k)) or np.any(k < 0):
        raise ValueError("stiffness must be finite and >= 0 along the margin")
    return scale * k


@dataclass
class Energy:
    """The hybrid-model energy for a fixed tissue topology (numpy kernel).

    Parameters
    ----------
    tissue : Tissue
        Topology (positions are passed separately to the methods).
    params : VertexParameters
    kappa : ndarray, shape (n_margin,)
        Bending stiffness at the margin vertices (units K A0^2); the entries at
        the two hinges are ignored (pinned ends).

    Notes
    -----
    The state is the positions array of shape (n_vertices, 2).

    Examples
    --------
    One unit square cell (A = A0, so no area term): contractility 0.04/2 P^2 = 0.32 and line
    tension 0.12 on its four unit edges, 0.48.  With kappa = 1 the margin
    (0, 0), (0, 1), (1, 1), (1, 0) turns by 90 degrees at its two interior vertices and adds
    1 - cos(90) = 1 at each:

    >>> import numpy as np
    >>> from wingopt.vertex import Energy, Tissue, VertexParameters
    >>> square = Tissue(positions=np.array([[0., 0.], [1., 0.], [1., 1.], [0., 1.]]),
    ...                 face_offsets=np.array([0, 4]), face_vertices=np.array([0, 1, 2, 3]),
    ...                 margin=np.array([0, 3, 2, 1]), proximal=np.array([True, True, False, False]))
    >>> params = VertexParameters(length_epsilon=0.0)
    >>> round(Energy(square, params).energy(square.positions), 6)
    0.8
    >>> energy = Energy(square, params, kappa=np.ones(4))
    >>> round(energy.margin_energy(square.positions, gradient=False), 6)
    2.0
    >>> e, g = energy(square.positions)
    >>> round(float(e), 6), g.shape
    (2.8, (4, 2))
    """

    tissue: Tissue
    params: VertexParameters = field(default_factory=VertexParameters)
    kappa: np.ndarray | None = None

    def __post_init__(self):
        t = self.tissue
        if not isinstance(t, Tissue):
            raise TypeError(f"tissue must be a Tissue, got {type(t).__name__}")
        if not isinstance(self.params, VertexParameters):
            raise TypeError(f"params must be VertexParameters, got {type(self.params).__name__}")
        if self.kappa is None:
            self.kappa = np.zeros(t.margin.size)
        self.kappa = np.asarray(self.kappa, dtype=float)
        if self.kappa.shape != (t.margin.size,):
            raise ValueError(
                f"kappa must have shape ({t.margin.size},) (one per margin vertex), "
                f"got {self.kappa.shape}"
            )
        self.src, self.dst, self.face = t.half_edges
        e, counts = t.edges()
        self.edge = e
        pr = self.params
        self.edge_tension = np.where(
            counts == 1, pr.line_tension * pr.boundary_tension_factor, pr.line_tension
        )
        self.n_faces = t.n_faces
        self.n_vertices = t.n_vertices
        self.margin = t.margin
        self._idx = np.concatenate([self.src, self.dst])
        self._eidx = np.concatenate([e[:, 0], e[:, 1]])

    # ------------------------------------------------------------- tissue part
    def tissue_energy(self, positions: np.ndarray, gradient: bool = True):
        """Vertex-model energy and gradient.

        Parameters
        ----------
        positions : ndarray, shape (n_vertices, 2)

        Returns
        -------
        energy : float
        grad : ndarray, shape (n_vertices, 2) (only if ``gradient``)
        """
        pr = self.params
        p = positions
        s, d = self.src, self.dst
        xs, ys, xd, yd = p[s, 0], p[s, 1], p[d, 0], p[d, 1]
        A = 0.5 * np.bincount(self.face, xs * yd - xd * ys, minlength=self.n_faces)
        dx, dy = xd - xs, yd - ys
        eps2 = pr.length_epsilon**2
        l = np.sqrt(dx * dx + dy * dy + eps2)
        P = np.bincount(self.face, l, minlength=self.n_faces)
        ev = p[self.edge[:, 1]] - p[self.edge[:, 0]]
        le = np.sqrt(np.einsum("ij,ij->i", ev, ev) + eps2)
        dA = A - pr.preferred_area
        E = (
            0.5 * pr.area_elasticity * dA @ dA
            + 0.5 * pr.contractility * P @ P
            + self.edge_tension @ le
        )
        if not gradient:
            return E
        cA = 0.5 * pr.area_elasticity * dA[self.face]
        cP = pr.contractility * P[self.face] / l
        gx = np.concatenate([cA * yd - cP * dx, -cA * ys + cP * dx])
        gy = np.concatenate([-cA * xd - cP * dy, cA * xs + cP * dy])
        ce = self.edge_tension / le
        n = self.n_vertices
        g = np.empty((n, 2))
        g[:, 0] = np.bincount(self._idx, gx, minlength=n) + np.bincount(
            self._eidx, np.concatenate([-ce * ev[:, 0], ce * ev[:, 0]]), minlength=n
        )
        g[:, 1] = np.bincount(self._idx, gy, minlength=n) + np.bincount(
            self._eidx, np.concatenate([-ce * ev[:, 1], ce * ev[:, 1]]), minlength=n
        )
        return E, g

    # ------------------------------------------------------------- margin part
    def margin_energy(self, positions: np.ndarray, gradient: bool = True):
        """Margin bending energy ``sum kappa_i (1 - t_{i-1}.t_i)`` and its gradient.

        Parameters
        ----------
        positions : ndarray, shape (n_vertices, 2)

        Returns
        -------
        energy : float
        grad : ndarray, shape (n_vertices, 2) (only if ``gradient``)
        """
        m = self.margin
        r = positions[m]
        dvec = np.diff(r, axis=0)  # (M, 2)
        L = np.sqrt(np.einsum("ij,ij->i", dvec, dvec))
        t = dvec / L[:, None]
        c = np.einsum("ij,ij->i", t[:-1], t[1:])  # (M-1,) at interior margin vertices
        k = self.kappa[1:-1]
        E = float(k @ (1.0 - c))
        if not gradient:
            return E
        # dE/d dvec_j (j = 0..M-1)
        gd = np.zeros_like(dvec)
        gd[:-1] -= (k / L[:-1])[:, None] * (t[1:] - c[:, None] * t[:-1])
        gd[1:] -= (k / L[1:])[:, None] * (t[:-1] - c[:, None] * t[1:])
        gm = np.zeros_like(r)
        gm[1:] += gd
        gm[:-1] -= gd
        g = np.zeros_like(positions)
        np.add.at(g, m, gm)
        return E, g

    def __call__(self, positions: np.ndarray):
        """Total energy and gradient: ``(float, ndarray (n_vertices, 2))``."""
        e1, g1 = self.tissue_energy(positions)
        e2, g2 = self.margin_energy(positions)
        return e1 + e2, g1 + g2

    def energy(self, positions: np.ndarray) -> float:
        """Total energy only."""
        return float(self.tissue_energy(positions, False) + self.margin_energy(positions, False))

    # ------------------------------------------------------------- casadi
    def casadi_energy(self, x, positions_template: np.ndarray, free_mask: np.ndarray):
        """The same energy as a CasADi expression.

        Parameters
        ----------
        x : casadi.SX or MX, shape (n_free, 1)
            Free coordinates, in the order of ``np.nonzero(free_mask.ravel())``.
        positions_template : ndarray, shape (n_vertices, 2)
            Values of the fixed coordinates.
        free_mask : ndarray of bool, shape (n_vertices, 2)

        Returns
        -------
        casadi expression, scalar
        """
        pr = self.params
        n = self.n_vertices
        flat = positions_template.ravel().copy()
        free = np.nonzero(free_mask.ravel())[0]
        fixed = np.nonzero(~free_mask.ravel())[0]
        # all coordinates q = S_free x + q_fixed
        q = ca.SX.zeros(2 * n, 1) if isinstance(x, ca.SX) else ca.MX.zeros(2 * n, 1)
        q[free.tolist()] = x
        qf = np.zeros(2 * n)
        qf[fixed] = flat[fixed]
        q = q + ca.DM(qf)
        X = q[0::2]
        Y = q[1::2]

        def sel(idx):
            return ca.DM(
                coo_matrix((np.ones(idx.size), (np.arange(idx.size), idx)), shape=(idx.size, n))
            )

        Ss, Sd = sel(self.src), sel(self.dst)
        xs, ys, xd, yd = ca.mtimes(Ss, X), ca.mtimes(Ss, Y), ca.mtimes(Sd, X), ca.mtimes(Sd, Y)
        Fm = ca.DM(
            coo_matrix(
                (np.ones(self.face.size), (self.face, np.arange(self.face.size))),
                shape=(self.n_faces, self.face.size),
            )
        )
        A = 0.5 * ca.mtimes(Fm, xs * yd - xd * ys)
        eps2 = pr.length_epsilon**2
        l = ca.sqrt((xd - xs) ** 2 + (yd - ys) ** 2 + eps2)
        P = ca.mtimes(Fm, l)
        E0, E1 = sel(self.edge[:, 0]), sel(self.edge[:, 1])
        ex = ca.mtimes(E1, X) - ca.mtimes(E0, X)
        ey = ca.mtimes(E1, Y) - ca.mtimes(E0, Y)
        le = ca.sqrt(ex**2 + ey**2 + eps2)
        dA = A - pr.preferred_area
        E = (
            0.5 * pr.area_elasticity * ca.sumsqr(dA)
            + 0.5 * pr.contractility * ca.sumsqr(P)
            + ca.dot(ca.DM(self.edge_tension), le)
        )
        m = self.margin
        Mx, My = ca.mtimes(sel(m), X), ca.mtimes(sel(m), Y)
        dx = Mx[1:] - Mx[:-1]
        dy = My[1:] - My[:-1]
        L = ca.sqrt(dx**2 + dy**2)
        c = (dx[:-1] * dx[1:] + dy[:-1] * dy[1:]) / (L[:-1] * L[1:])
        E = E + ca.dot(ca.DM(self.kappa[1:-1]), 1 - c)
        return E


def check_gradient(
    fun,
    positions: np.ndarray,
    *,
    step: float = 1e-6,
    mask: np.ndarray | None = None,
    rng=None,
    n_dirs: int = 0,
) -> float:
    """Largest absolute difference between an analytic gradient and central differences.

    Parameters
    ----------
    fun : callable
        ``positions (n, 2) -> (energy, gradient (n, 2))``.
    positions : ndarray, shape (n, 2)
    step : float
        Finite-difference step.
    mask : ndarray of bool, shape (n, 2), optional
        Coordinates to check (default all).
    n_dirs : int
        If > 0, check that many random directional derivatives instead of every
        coordinate (cheaper for big tissues).

    Returns
    -------
    float
        max |analytic - finite difference|.

    Examples
    --------
    The hybrid energy's analytic gradient against central differences, and a gradient that
    is off by a factor of two:

    >>> import numpy as np
    >>> from wingopt.vertex import Energy, build_tissue, check_gradient, semicircle_outline
    >>> tissue = build_tissue(semicircle_outline(), cells=12, lloyd_iterations=5)
    >>> energy = Energy(tissue, kappa=np.full(tissue.margin.size, 2.0))
    >>> bool(check_gradient(energy, tissue.positions) < 1e-6)
    True
    >>> wrong = lambda p: (float(np.sum(p ** 2)), p)          # the gradient is 2 p
    >>> round(check_gradient(wrong, np.array([[1.0, -3.0]])), 6)
    3.0
    """
    p = np.asarray(positions, dtype=float)
    _, g = fun(p)
    if n_dirs > 0:
        rng = np.random.default_rng(rng)
        err = 0.0
        for _ in range(n_dirs):
            v = rng.standard_normal(p.shape)
            if mask is not None:
                v = v * mask
            fd = (fun(p + step * v)[0] - fun(p - step * v)[0]) / (2 * step)
            err = max(err, abs(fd - float(np.sum(g * v))))
        return float(err)
    idx = np.argwhere(np.ones(p.shape, bool) if mask is None else mask)
    err = 0.0
    for i, j in idx:
        q = p.copy()
        q[i, j] += step
        ep = fun(q)[0]
        q[i, j] -= 2 * step
        em = fun(q)[0]
        err = max(err, abs((ep - em) / (2 * step) - g[i, j]))
    return float(err)
