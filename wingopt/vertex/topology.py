"""Topology operations on a tissue: T1 transitions and the edges eligible for them.

T1s never touch the boundary: the margin vertices, their order and numbering, and the
proximal vertices are invariant under them (see :func:`t1_eligible_edges`).
"""

from __future__ import annotations

import numpy as np

from .mesh import Tissue

__all__ = ["t1_eligible_edges", "find_short_edges", "t1_transition"]


def t1_eligible_edges(tissue: Tissue) -> np.ndarray:
    """Edges that may undergo a T1 transition, shape (k, 2).

    Eligible: edges shared by two cells, both end vertices interior (not on the
    margin or the proximal line) and of degree three, and neither of the two
    cells a triangle.  T1s therefore never touch the boundary: the margin
    vertices, their order and numbering, and the proximal vertices are
    invariant under T1s.

    Examples
    --------
    >>> import numpy as np
    >>> from wingopt.vertex import build_tissue, semicircle_outline, t1_eligible_edges
    >>> tissue = build_tissue(semicircle_outline(), cells=30, lloyd_iterations=5)
    >>> edges = t1_eligible_edges(tissue)
    >>> edges.shape[1], 0 < edges.shape[0] < tissue.edges()[0].shape[0]
    (2, True)
    >>> bool(np.isin(edges, tissue.margin).any() or tissue.proximal[edges].any())   # all interior
    False
    """
    e, counts = tissue.edges()
    src, dst, _ = tissue.half_edges
    bnd_v = np.zeros(tissue.n_vertices, bool)
    bnd_v[e[counts == 1].ravel()] = True
    degree = np.bincount(e.ravel(), minlength=tissue.n_vertices)
    ok = (
        (counts == 2)
        & ~bnd_v[e[:, 0]]
        & ~bnd_v[e[:, 1]]
        & (degree[e[:, 0]] == 3)
        & (degree[e[:, 1]] == 3)
    )
    # the two cells sharing the edge must keep >= 3 vertices
    nv = np.diff(tissue.face_offsets)[tissue.half_edge_face]
    key = np.minimum(src, dst).astype(np.int64) * tissue.n_vertices + np.maximum(src, dst)
    ekey = e[:, 0].astype(np.int64) * tissue.n_vertices + e[:, 1]
    smallest = np.full(e.shape[0], np.iinfo(np.int64).max)
    pos = np.searchsorted(ekey, key)  # ekey is sorted (np.unique)
    np.minimum.at(smallest, pos, nv)
    ok &= smallest > 3
    return e[ok]


def find_short_edges(
    tissue: Tissue, threshold: float, positions: np.ndarray | None = None
) -> np.ndarray:
    """Eligible edges (see :func:`t1_eligible_edges`) shorter than ``threshold``, shortest first.

    Returns
    -------
    ndarray of int, shape (k, 2)

    Examples
    --------
    >>> import numpy as np
    >>> from wingopt.vertex import build_tissue, find_short_edges, semicircle_outline
    >>> tissue = build_tissue(semicircle_outline(), cells=30, lloyd_iterations=5)
    >>> short = find_short_edges(tissue, 0.5)
    >>> p = tissue.positions
    >>> lengths = np.linalg.norm(p[short[:, 1]] - p[short[:, 0]], axis=1)
    >>> bool(short.shape[0] > 0 and lengths.max() < 0.5 and np.all(np.diff(lengths) >= 0))
    True
    >>> find_short_edges(tissue, 0.0).shape
    (0, 2)
    """
    p = tissue.positions if positions is None else positions
    e = t1_eligible_edges(tissue)
    l = np.linalg.norm(p[e[:, 1]] - p[e[:, 0]], axis=1)
    sel = np.nonzero(l < threshold)[0]
    return e[sel[np.argsort(l[sel])]]


def t1_transition(tissue: Tissue, edge, new_length: float) -> Tissue:
    """Perform a T1 transition on the interior edge ``edge = (a, b)``.

    Cells f1 (left of a->b) and f2 (right) lose their shared edge; the two
    cells at the ends (f3 at a, f4 at b) gain a new edge of length
    ``new_length``, centred on the old one and perpendicular to it.

    Parameters
    ----------
    tissue : Tissue
    edge : tuple of int
        The two vertex ids of an edge shared by two cells, both vertices
        interior and of degree three (see :func:`find_short_edges`).
    new_length : float
        Length of the new edge in sqrt(A0).

    Returns
    -------
    Tissue
        A new tissue (the input is not modified).

    Examples
    --------
    The two cells beside the edge lose a side, the two at its ends gain one, and the edge
    comes back perpendicular to the old one with the new length:

    >>> import numpy as np
    >>> from wingopt.vertex import build_tissue, find_short_edges, semicircle_outline, t1_transition
    >>> tissue = build_tissue(semicircle_outline(), cells=30, lloyd_iterations=5)
    >>> a, b = find_short_edges(tissue, 1.0)[0]
    >>> after = t1_transition(tissue, (a, b), 0.3)
    >>> sides = np.diff(after.face_offsets) - np.diff(tissue.face_offsets)
    >>> sorted(sides[sides != 0].tolist())
    [-1, -1, 1, 1]
    >>> old = tissue.positions[b] - tissue.positions[a]
    >>> new = after.positions[b] - after.positions[a]
    >>> round(float(np.linalg.norm(new)), 6), round(float(abs(old @ new)), 6)
    (0.3, 0.0)
    >>> after.validate()["n_faces"]
    30
    """
    a, b = int(edge[0]), int(edge[1])
    if not (np.isfinite(new_length) and new_length > 0):
        raise ValueError(f"new_length must be finite and > 0, got {new_length}")
    loops = [list(map(int, l)) for l in tissue.face_loops()]

    def has(loop, u, v):  # directed half-edge u->v in loop
        n = len(loop)
        return any(loop[i] == u and loop[(i + 1) % n] == v for i in range(n))

    faces_a = [f for f, l in enumerate(loops) if a in l]
    faces_b = [f for f, l in enumerate(loops) if b in l]
    f1 = [f for f in faces_a if has(loops[f], a, b)]
    f2 = [f for f in faces_a if has(loops[f], b, a)]
    if len(f1) != 1 or len(f2) != 1:
        raise ValueError(f"edge ({a}, {b}) is not an interior edge shared by two cells")
    f1, f2 = f1[0], f2[0]
    f3 = [f for f in faces_a if f not in (f1, f2)]
    f4 = [f for f in faces_b if f not in (f1, f2)]
    if len(f3) != 1 or len(f4) != 1:
        raise ValueError(f"edge ({a}, {b}) has an end vertex on the boundary or of degree != 3")
    f3, f4 = f3[0], f4[0]
    if len(loops[f1]) <= 3 or len(loops[f2]) <= 3:
        raise ValueError(f"T1 on edge ({a}, {b}) would leave a cell with fewer than three vertices")
    loops[f1].remove(b)
    loops[f2].remove(a)
    l3 = loops[f3]
    l3.insert(l3.index(a), b)  # f3: ... s, a, p ...  ->  ... s, b, a, p ...
    l4 = loops[f4]
    l4.insert(l4.index(b), a)  # f4: ... q, b, r ...  ->  ... q, a, b, r ...
    pos = tissue.positions.copy()
    mid = 0.5 * (pos[a] + pos[b])
    d = pos[b] - pos[a]
    nrm = np.array([-d[1], d[0]])
    nn = np.linalg.norm(nrm)
    nrm = nrm / nn if nn > 0 else np.array([1.0, 0.0])
    pos[a] = mid + 0.5 * new_length * nrm  # towards f1 (left of a->b)
    pos[b] = mid - 0.5 * new_length * nrm
    offsets = np.concatenate([[0], np.cumsum([len(l) for l in loops])])
    fv = np.concatenate([np.array(l) for l in loops])
    return Tissue(pos, offsets, fv, tissue.margin.copy(), tissue.proximal.copy())
