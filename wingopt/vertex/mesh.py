"""The tissue data structure: a planar polygonal cell mesh stored as plain numpy arrays.

A :class:`Tissue` holds

- ``positions`` (n_vertices, 2): vertex coordinates;
- ``face_offsets`` (n_faces + 1,) and ``face_vertices`` (n_half_edges,): the
  counter-clockwise vertex loop of face ``f`` is
  ``face_vertices[face_offsets[f]:face_offsets[f + 1]]``.  Half-edge ``h`` runs
  from ``face_vertices[h]`` to the next vertex of the same loop and belongs to
  the face ``half_edge_face[h]``;
- ``margin`` (n_margin,): the vertex ids of the margin, an ordered boundary path
  from the hinge at margin coordinate s = 0 to the hinge at s = 1;
- ``proximal`` (n_vertices,) bool: vertices constrained to the proximal line
  y = 0 (the straight proximal boundary, both hinges included).

Units: lengths in sqrt(A0) (A0 the preferred cell area).  Tissues are built by
:func:`wingopt.vertex.construction.build_tissue` and changed by the T1 transitions
of :mod:`wingopt.vertex.topology`.
"""

from __future__ import annotations

from dataclasses import dataclass, replace

import numpy as np

__all__ = ["Tissue"]


@dataclass(frozen=True)
class Tissue:
    """A polygonal cell tissue bounded by a margin and a straight proximal line.

    Parameters
    ----------
    positions : ndarray, shape (n_vertices, 2)
        Vertex coordinates in units of sqrt(A0).
    face_offsets : ndarray of int, shape (n_faces + 1,)
        Start of each face's vertex loop in ``face_vertices``.
    face_vertices : ndarray of int, shape (n_half_edges,)
        Concatenated counter-clockwise vertex loops.
    margin : ndarray of int, shape (n_margin,)
        Margin vertex ids in order from the s = 0 hinge to the s = 1 hinge.
    proximal : ndarray of bool, shape (n_vertices,)
        True for vertices constrained to y = 0.

    Examples
    --------
    Two unit squares side by side on the proximal line; the margin runs from the hinge at
    (0, 0) up, over the top and down to the hinge at (2, 0):

    >>> import numpy as np
    >>> from wingopt.vertex import Tissue
    >>> tissue = Tissue(positions=np.array([[0., 0.], [1., 0.], [2., 0.], [2., 1.], [1., 1.], [0., 1.]]),
    ...                 face_offsets=np.array([0, 4, 8]),
    ...                 face_vertices=np.array([0, 1, 4, 5, 1, 2, 3, 4]),
    ...                 margin=np.array([0, 5, 4, 3, 2]),
    ...                 proximal=np.array([True, True, True, False, False, False]))
    >>> tissue.areas(), tissue.perimeters()
    (array([1., 1.]), array([4., 4.]))
    >>> tissue.edges()[1].tolist()          # faces per edge: only (1, 4) is shared
    [1, 1, 1, 2, 1, 1, 1]
    >>> tissue.margin_arclength.tolist()
    [0.0, 0.25, 0.5, 0.75, 1.0]
    >>> info = tissue.validate()            # a disc: V - E + F = 6 - 7 + 2
    >>> info["euler"], info["n_edges"]
    (1, 7)
    """

    positions: np.ndarray
    face_offsets: np.ndarray
    face_vertices: np.ndarray
    margin: np.ndarray
    proximal: np.ndarray

    # ---------------------------------------------------------------- derived
    @property
    def n_vertices(self) -> int:
        return int(self.positions.shape[0])

    @property
    def n_faces(self) -> int:
        return int(self.face_offsets.size - 1)

    @property
    def half_edge_face(self) -> np.ndarray:
        """Face of each half-edge, shape (n_half_edges,)."""
        return np.repeat(np.arange(self.n_faces), np.diff(self.face_offsets))

    @property
    def half_edge_next(self) -> np.ndarray:
        """Index of the next half-edge in the same face loop, shape (n_half_edges,)."""
        h = np.arange(self.face_vertices.size)
        face = self.half_edge_face
        nxt = h + 1
        last = self.face_offsets[1:] - 1
        nxt[last] = self.face_offsets[:-1]
        del face
        return nxt

    @property
    def half_edges(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """``(src, dst, face)`` of every half-edge, each shape (n_half_edges,)."""
        src = self.face_vertices
        return src, src[self.half_edge_next], self.half_edge_face

    def edges(self) -> tuple[np.ndarray, np.ndarray]:
        """Unique undirected edges.

        Returns
        -------
        edges : ndarray of int, shape (n_edges, 2)
            Vertex pairs with ``edges[:, 0] < edges[:, 1]``.
        n_faces_per_edge : ndarray of int, shape (n_edges,)
            1 for boundary edges, 2 for interior edges (more means a broken mesh).
        """
        src, dst, _ = self.half_edges
        pairs = np.sort(np.stack([src, dst], axis=1), axis=1)
        uniq, counts = np.unique(pairs, axis=0, return_counts=True)
        return uniq, counts

    def face_loops(self) -> list[np.ndarray]:
        """List of the n_faces vertex loops (each an int array)."""
        o = self.face_offsets
        return [self.face_vertices[o[f] : o[f + 1]] for f in range(self.n_faces)]

    def areas(self, positions: np.ndarray | None = None) -> np.ndarray:
        """Signed cell areas (positive for counter-clockwise loops), shape (n_faces,)."""
        p = self.positions if positions is None else positions
        src, dst, face = self.half_edges
        cross = p[src, 0] * p[dst, 1] - p[dst, 0] * p[src, 1]
        return 0.5 * np.bincount(face, cross, minlength=self.n_faces)

    def perimeters(self, positions: np.ndarray | None = None) -> np.ndarray:
        """Cell perimeters, shape (n_faces,)."""
        p = self.positions if positions is None else positions
        src, dst, face = self.half_edges
        return np.bincount(face, np.linalg.norm(p[dst] - p[src], axis=1), minlength=self.n_faces)

    def boundary_loop(self) -> np.ndarray:
        """Vertex ids of the outer boundary, in clockwise order (as seen by the outside)."""
        src, dst, _ = self.half_edges
        key = src.astype(np.int64) * self.n_vertices + dst
        rev = dst.astype(np.int64) * self.n_vertices + src
        is_bnd = ~np.isin(key, rev)
        nxt = {}
        for a, b in zip(src[is_bnd], dst[is_bnd]):
            if int(b) in nxt:
                raise ValueError(
                    "boundary is not a simple loop (a vertex has two outgoing boundary half-edges)"
                )
            nxt[int(b)] = int(a)  # walk the outer face: reversed boundary half-edges
        start = int(src[is_bnd][0])
        loop = [start]
        while True:
            v = nxt[loop[-1]]
            if v == start:
                break
            loop.append(v)
            if len(loop) > len(nxt):
                raise ValueError("boundary walk did not close")
        if len(loop) != len(nxt):
            raise ValueError(
                f"tissue has {len(nxt)} boundary vertices but the boundary loop has {len(loop)}:"
                " more than one boundary component"
            )
        return np.array(loop)

    def euler_characteristic(self) -> int:
        """V - E + F (1 for a tissue that is a topological disc)."""
        e, _ = self.edges()
        used = np.unique(self.face_vertices).size
        return int(used - e.shape[0] + self.n_faces)

    @property
    def margin_arclength(self) -> np.ndarray:
        """Normalised arc length s_i in [0, 1] of the margin vertices, shape (n_margin,)."""
        d = np.linalg.norm(np.diff(self.positions[self.margin], axis=0), axis=1)
        s = np.concatenate([[0.0], np.cumsum(d)])
        return s / s[-1]

    def with_positions(self, positions: np.ndarray) -> Tissue:
        """Return a copy with new vertex positions (same topology)."""
        positions = np.asarray(positions, dtype=float)
        if positions.shape != self.positions.shape:
            raise ValueError(
                f"positions must have shape {self.positions.shape}, got {positions.shape}"
            )
        return replace(self, positions=positions.copy())

    def validate(self) -> dict:
        """Check the mesh and return diagnostics; raise ValueError if it is broken.

        Checks: every edge has one or two faces; Euler characteristic 1; the
        boundary is one loop; all areas > 0; the margin is a boundary path
        between two proximal vertices; proximal vertices have y = 0.
        """
        e, counts = self.edges()
        if np.any(counts > 2):
            raise ValueError(f"{int(np.sum(counts > 2))} edges have more than two faces")
        chi = self.euler_characteristic()
        if chi != 1:
            raise ValueError(f"Euler characteristic is {chi}, expected 1 (a disc)")
        a = self.areas()
        if np.any(a <= 0):
            raise ValueError(
                f"{int(np.sum(a <= 0))} cells have non-positive area (min {a.min():.3g})"
            )
        loop = self.boundary_loop()
        m = self.margin
        if not (self.proximal[m[0]] and self.proximal[m[-1]]):
            raise ValueError("margin must start and end on proximal (y = 0) vertices")
        if np.any(self.proximal[m[1:-1]]):
            raise ValueError("interior margin vertices must not be proximal")
        pos_in_loop = {int(v): i for i, v in enumerate(loop)}
        idx = np.array([pos_in_loop.get(int(v), -1) for v in m])
        if np.any(idx < 0):
            raise ValueError("margin contains vertices that are not on the boundary")
        step = np.diff(idx) % loop.size
        if not (np.all(step == 1) or np.all(step == loop.size - 1)):
            raise ValueError("margin is not a contiguous boundary path")
        if np.any(np.abs(self.positions[self.proximal, 1]) > 1e-9):
            raise ValueError("proximal vertices must lie on y = 0")
        el = np.linalg.norm(self.positions[e[:, 1]] - self.positions[e[:, 0]], axis=1)
        return {
            "n_faces": self.n_faces,
            "n_vertices": self.n_vertices,
            "n_edges": int(e.shape[0]),
            "euler": chi,
            "min_area": float(a.min()),
            "max_area": float(a.max()),
            "min_edge": float(el.min()),
            "n_margin": int(m.size),
        }
