"""Cell tissue of the wing blade: construction, topology and T1 transitions.

A :class:`Tissue` is a planar polygonal cell mesh stored as plain numpy arrays:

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

Units: lengths in sqrt(A0) (A0 the preferred cell area).  The tissue is built
by :func:`build_tissue` from a margin curve: Voronoi cells of Lloyd-relaxed
seeds, clipped to the region between the margin and the proximal line so that
every boundary vertex lies on the outline.
"""

from __future__ import annotations

import logging
from dataclasses import dataclass, replace

import numpy as np
from matplotlib.path import Path
from scipy.spatial import Voronoi
from scipy.special import ellipeinc, ellipj, ellipk

__all__ = [
    "Tissue",
    "build_tissue",
    "semicircle_outline",
    "elastica_outline",
    "outline_from_solution",
    "t1_transition",
    "find_short_edges",
    "t1_eligible_edges",
]

log = logging.getLogger(__name__)


# --------------------------------------------------------------------------- data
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


# --------------------------------------------------------------------------- outlines
def semicircle_outline(n: int = 200) -> np.ndarray:
    """A half circle of unit radius from (-1, 0) over the top to (1, 0), shape (n, 2).

    Examples
    --------
    >>> import numpy as np
    >>> from wingopt.vertex import semicircle_outline
    >>> semicircle_outline(5).round(3).tolist()
    [[-1.0, 0.0], [-0.707, 0.707], [0.0, 1.0], [0.707, 0.707], [1.0, 0.0]]
    >>> c = semicircle_outline(2001)           # its length is pi
    >>> round(float(np.sum(np.linalg.norm(np.diff(c, axis=0), axis=1))), 5)
    3.14159
    """
    t = np.linspace(np.pi, 0.0, int(n))
    return np.stack([np.cos(t), np.sin(t)], axis=1)


def elastica_outline(alpha_deg: float = 90.0, n: int = 401) -> np.ndarray:
    """The uniform pinned-pinned elastica (first mode) with end angle ``alpha_deg``.

    Closed form with Jacobi elliptic functions (unit length); the curve runs
    from (0, 0) up, over and down to (x(1), 0).  Shape (n, 2).

    Examples
    --------
    The chord of the elastica is ``2 E(m) / K(m) - 1`` with ``m = sin^2(alpha / 2)``, 0.457 at
    90 degrees; the curve leaves the hinge at the end angle and has unit length:

    >>> import numpy as np
    >>> from scipy.special import ellipe, ellipk
    >>> from wingopt.vertex import elastica_outline
    >>> c = elastica_outline(90.0, n=2001)
    >>> round(float(c[-1, 0]), 4), round(float(2 * ellipe(0.5) / ellipk(0.5) - 1), 4)
    (0.4569, 0.4569)
    >>> round(float(np.degrees(np.arctan2(c[1, 1] - c[0, 1], c[1, 0] - c[0, 0]))), 2)
    90.0
    >>> round(float(np.sum(np.linalg.norm(np.diff(c, axis=0), axis=1))), 5)
    1.0
    """
    a = np.deg2rad(float(alpha_deg))
    if not (0 < a < np.pi):
        raise ValueError(f"alpha_deg must lie in (0, 180), got {alpha_deg}")
    m = np.sin(a / 2) ** 2
    K = ellipk(m)
    s = np.linspace(0.0, 1.0, int(n))
    u = K * (1 - 2 * s)  # sin(phi/2) = sqrt(m) sn(u): phi(0) = alpha, phi(1) = -alpha
    sn, cn, dn, am = ellipj(u, m)
    x = s + ((u - ellipeinc(am, m)) - (K - ellipeinc(np.pi / 2, m))) / K
    y = np.sqrt(m) / K * cn
    y[0] = y[-1] = 0.0
    return np.stack([x, np.maximum(y, 0.0)], axis=1)


def outline_from_solution(solution) -> np.ndarray:
    """Margin points from a pure-margin solution object with ``.x`` and ``.y``, shape (n, 2).

    Examples
    --------
    The margin of a uniform stiffness, solved by :func:`wingopt.solve`, as the outline a
    tissue is built in:

    >>> import wingopt
    >>> from wingopt.vertex import outline_from_solution
    >>> shape = wingopt.solve(wingopt.Scene(stiffness=wingopt.Stiffness.constant(0.05)), 40)
    >>> outline = outline_from_solution(shape)
    >>> outline.shape, outline[0].tolist()
    ((41, 2), [0.0, 0.0])
    >>> bool(abs(outline[-1, 1]) < 1e-9 and outline[1:-1, 1].min() > 0)   # both hinges on y = 0
    True
    >>> outline_from_solution([1.0, 2.0])
    Traceback (most recent call last):
    ...
    TypeError: solution must have attributes .x and .y (a wingopt solution)
    """
    try:
        x = np.asarray(solution.x, dtype=float).ravel()
        y = np.asarray(solution.y, dtype=float).ravel()
    except AttributeError:
        raise TypeError("solution must have attributes .x and .y (a wingopt solution)") from None
    return np.stack([x, y], axis=1)


def _check_outline(margin_curve) -> np.ndarray:
    c = np.asarray(margin_curve, dtype=float)
    if c.ndim != 2 or c.shape[1] != 2 or c.shape[0] < 3:
        raise ValueError(f"margin_curve must be an array of shape (n >= 3, 2), got {c.shape}")
    if not np.all(np.isfinite(c)):
        raise ValueError("margin_curve must be finite")
    scale = np.ptp(c, axis=0).max()
    if scale <= 0:
        raise ValueError("margin_curve is degenerate (all points equal)")
    if abs(c[0, 1]) > 1e-6 * scale or abs(c[-1, 1]) > 1e-6 * scale:
        raise ValueError(
            f"margin_curve must start and end on the proximal line y = 0; "
            f"got y = {c[0, 1]:.3g} and {c[-1, 1]:.3g}"
        )
    if np.any(c[1:-1, 1] <= 0):
        raise ValueError("margin_curve must lie above the proximal line (y > 0 between the hinges)")
    if abs(c[0, 0] - c[-1, 0]) <= 1e-6 * scale:
        raise ValueError("margin_curve hinges coincide: the proximal line has zero length")
    c = c.copy()
    c[0, 1] = c[-1, 1] = 0.0
    keep = np.concatenate([[True], np.linalg.norm(np.diff(c, axis=0), axis=1) > 1e-12 * scale])
    return c[keep]


# --------------------------------------------------------------------------- construction
def _polygon_area(p: np.ndarray) -> float:
    x, y = p[:, 0], p[:, 1]
    return 0.5 * float(np.sum(x * np.roll(y, -1) - np.roll(x, -1) * y))


def _polygon_centroid(p: np.ndarray) -> tuple[float, np.ndarray]:
    x, y = p[:, 0], p[:, 1]
    xn, yn = np.roll(x, -1), np.roll(y, -1)
    cr = x * yn - xn * y
    a = 0.5 * cr.sum()
    cx = np.sum((x + xn) * cr) / (6 * a)
    cy = np.sum((y + yn) * cr) / (6 * a)
    return a, np.array([cx, cy])


class _Region:
    """The closed CCW outline polygon with arc-length parameter and corner ids."""

    def __init__(self, margin_curve: np.ndarray):
        c = margin_curve
        # CCW loop: proximal line hinge->hinge then the margin back, or reversed
        loop = c[::-1].copy()  # from the s = 1 hinge back to the s = 0 hinge
        if _polygon_area(loop) < 0:
            loop = c.copy()
            self.margin_reversed = False  # loop runs along the margin from s = 0
        else:
            self.margin_reversed = True
        # loop is CCW: margin points (in loop order), closing edge along y = 0
        self.points = loop
        self.n = loop.shape[0]
        self.seg_a = loop
        self.seg_b = np.roll(loop, -1, axis=0)
        seglen = np.linalg.norm(self.seg_b - self.seg_a, axis=1)
        self.t0 = np.concatenate([[0.0], np.cumsum(seglen)[:-1]])
        self.seglen = seglen
        self.perimeter = float(seglen.sum())
        self.corners = [0, self.n - 1]  # the two hinges (closing segment n-1 -> 0 is proximal)
        self.path = Path(loop)

    def inside(self, pts: np.ndarray) -> np.ndarray:
        return self.path.contains_points(pts)

    def crossing(self, a: np.ndarray, b: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """First crossing of each segment a->b (a inside, b outside) with the outline.

        a, b shape (m, 2).  Returns points (m, 2) and outline parameters t (m,).
        """
        d = b - a  # (m, 2)
        e = self.seg_b - self.seg_a  # (n, 2)
        w = self.seg_a[None, :, :] - a[:, None, :]  # (m, n, 2)
        den = d[:, None, 0] * e[None, :, 1] - d[:, None, 1] * e[None, :, 0]
        with np.errstate(divide="ignore", invalid="ignore"):
            u = (w[..., 0] * e[None, :, 1] - w[..., 1] * e[None, :, 0]) / den
            v = (w[..., 0] * d[:, None, 1] - w[..., 1] * d[:, None, 0]) / den
        ok = (np.abs(den) > 1e-300) & (u >= 0) & (u <= 1) & (v >= 0) & (v <= 1)
        u = np.where(ok, u, np.inf)
        j = np.argmin(u, axis=1)
        uu = u[np.arange(a.shape[0]), j]
        if np.any(~np.isfinite(uu)):
            raise ValueError(
                "internal error: a Voronoi edge leaving the region does not cross the outline"
            )
        vv = v[np.arange(a.shape[0]), j]
        pts = a + uu[:, None] * d
        t = self.t0[j] + vv * self.seglen[j]
        return pts, t


def _voronoi(seeds: np.ndarray) -> Voronoi:
    lo, hi = seeds.min(0), seeds.max(0)
    span = (hi - lo).max()
    ang = np.linspace(0, 2 * np.pi, 32, endpoint=False)
    ring = (lo + hi) / 2 + 4 * span * np.stack([np.cos(ang), np.sin(ang)], axis=1)
    return Voronoi(np.vstack([seeds, ring]))


def _clip_cells(
    seeds: np.ndarray, region: _Region, full_outline: bool, vor: Voronoi | None = None, subset=None
):
    """Voronoi cells of ``seeds`` clipped to the region.

    Returns (cells, keys, coords): cells is a list of lists of vertex keys, and
    coords maps each key to a point.  Keys are ('v', i) for Voronoi vertices,
    ('x', i, j) for crossings of Voronoi edge (i, j) with the outline and
    ('c', k) for outline points k (only the hinges unless ``full_outline``).
    """
    if vor is None:
        vor = _voronoi(seeds)
    V = vor.vertices
    subset = range(seeds.shape[0]) if subset is None else subset
    inside = region.inside(V)
    # all edges leaving the region (one end inside)
    edge_set = {}
    for i in subset:
        reg = vor.regions[vor.point_region[i]]
        if -1 in reg:
            raise ValueError("internal error: unbounded Voronoi cell for a seed")
        for k in range(len(reg)):
            a, b = reg[k], reg[(k + 1) % len(reg)]
            if inside[a] != inside[b]:
                edge_set[(min(a, b), max(a, b))] = None
    keys = list(edge_set)
    coords = {}
    tpar = {}
    if keys:
        ins = np.array([a if inside[a] else b for a, b in keys])
        out = np.array([b if inside[a] else a for a, b in keys])
        pts, t = region.crossing(V[ins], V[out])
        for kk, p, tt in zip(keys, pts, t):
            coords[("x",) + kk] = p
            tpar[("x",) + kk] = tt
    corner_ids = range(region.n) if full_outline else region.corners
    corner_t = np.array([region.t0[k] for k in corner_ids])
    corner_ids = list(corner_ids)
    for k in corner_ids:
        coords[("c", k)] = region.points[k]
    cells = []
    P = region.perimeter
    for i in subset:
        reg = vor.regions[vor.point_region[i]]
        if _polygon_area(V[reg]) < 0:
            reg = reg[::-1]
        seq = []  # (key, kind) kind: 0 vertex, 1 exit, 2 entry
        for k in range(len(reg)):
            a, b = reg[k], reg[(k + 1) % len(reg)]
            if inside[a]:
                seq.append((("v", a), 0))
                coords[("v", a)] = V[a]
            if inside[a] != inside[b]:
                seq.append((("x", min(a, b), max(a, b)), 1 if inside[a] else 2))
        if not seq:
            continue  # cell entirely outside the region (seed outside)
        out_seq = []
        n = len(seq)
        for k in range(n):
            key, kind = seq[k]
            out_seq.append(key)
            if kind == 1:  # exit: walk the outline CCW to the next entry
                nk, nkind = seq[(k + 1) % n]
                if nkind != 2:
                    raise ValueError("internal error: exit not followed by entry")
                t1, t2 = tpar[key], tpar[nk]
                span_t = (t2 - t1) % P
                rel = (corner_t - t1) % P
                sel = np.nonzero((rel > 0) & (rel < span_t))[0]
                for q in sel[np.argsort(rel[sel])]:
                    out_seq.append(("c", corner_ids[q]))
        cells.append(out_seq)
    return cells, coords


def _lloyd(seeds: np.ndarray, region: _Region, iterations: int) -> np.ndarray:
    n = seeds.shape[0]
    for _ in range(iterations):
        vor = _voronoi(seeds)
        V = vor.vertices
        regions = [vor.regions[r] for r in vor.point_region[:n]]
        lens = np.array([len(r) for r in regions])
        flat = np.concatenate(regions)
        if np.any(flat < 0):
            raise ValueError("internal error: unbounded Voronoi cell for a seed")
        start = np.concatenate([[0], np.cumsum(lens)[:-1]])
        inside_v = region.inside(V)
        all_in = np.minimum.reduceat(inside_v[flat].astype(int), start).astype(bool)
        nxt = np.arange(flat.size) + 1
        nxt[start + lens - 1] = start
        x, y = V[flat, 0], V[flat, 1]
        xn, yn = x[nxt], y[nxt]
        cr = x * yn - xn * y
        owner = np.repeat(np.arange(n), lens)
        a = 0.5 * np.bincount(owner, cr, minlength=n)
        cx = np.bincount(owner, (x + xn) * cr, minlength=n) / (6 * a)
        cy = np.bincount(owner, (y + yn) * cr, minlength=n) / (6 * a)
        new = np.where(all_in[:, None], np.stack([cx, cy], axis=1), seeds)
        bidx = np.nonzero(~all_in)[0]
        cells, coords = _clip_cells(seeds, region, True, vor, bidx)
        if len(cells) != bidx.size:
            raise ValueError("internal error: lost a cell in Lloyd relaxation")
        for i, cell in zip(bidx, cells):
            poly = np.array([coords[k] for k in cell])
            ar, c = _polygon_centroid(poly)
            if ar > 0:
                new[i] = c
        seeds = new
    return seeds


def _collapse_short_edges(cells, coords, boundary_keys, min_length):
    """Merge the two ends of edges shorter than ``min_length`` (never shrink a triangle)."""
    for _ in range(1000):
        short = None
        for cell in cells:
            n = len(cell)
            for k in range(n):
                a, b = cell[k], cell[(k + 1) % n]
                if np.linalg.norm(coords[a] - coords[b]) < min_length:
                    short = (a, b)
                    break
            if short:
                break
        if short is None:
            return cells
        a, b = short
        faces = [c for c in cells if a in c and b in c]
        if any(len(c) <= 3 for c in faces):
            min_length *= 0.9  # cannot collapse this one; accept shorter edges
            continue
        # keep the more constrained end: corners > boundary crossings > interior
        rank = {"c": 2, "x": 1, "v": 0}
        if rank[b[0]] > rank[a[0]]:
            a, b = b, a
        if rank[b[0]] == 0 or rank[a[0]] == 0 and rank[b[0]] == 0:
            coords[a] = 0.5 * (coords[a] + coords[b]) if rank[a[0]] == 0 else coords[a]
        elif rank[a[0]] == 1 and rank[b[0]] == 1:
            coords[a] = 0.5 * (coords[a] + coords[b])
        new_cells = []
        for c in cells:
            c2 = [a if k == b else k for k in c]
            c3 = [k for i, k in enumerate(c2) if k != c2[i - 1]] if len(c2) > 1 else c2
            new_cells.append(c3)
        cells = new_cells
        if b in boundary_keys:
            boundary_keys.add(a)
    log.warning("edge collapse did not finish after 1000 merges")
    return cells


def build_tissue(
    margin_curve=None,
    cells: int = 2107,
    *,
    lloyd_iterations: int = 40,
    cell_area: float = 1.0,
    seed: int = 0,
    min_edge_fraction: float = 0.15,
) -> Tissue:
    """Build a tissue filling the region between a margin curve and the proximal line y = 0.

    Parameters
    ----------
    margin_curve : array_like, shape (n, 2), or object with ``.x`` and ``.y``, optional
        The margin from the hinge at s = 0 to the hinge at s = 1, both on
        y = 0, the curve in y > 0 between them.  It is rescaled (about its
        s = 0 hinge) so that the enclosed area is ``cells * cell_area``.
        Default: a half circle.
    cells : int
        Number of cells (fixed thereafter: the model has no division or removal).
    lloyd_iterations : int
        Lloyd relaxation sweeps of the Voronoi seeds, each clipped to the outline.
    cell_area : float
        Mean initial cell area in units of A0.
    seed : int
        Seed for the random initial Voronoi seeds.
    min_edge_fraction : float
        Edges shorter than this fraction of sqrt(mean cell area) are collapsed.

    Returns
    -------
    Tissue
        Counter-clockwise cells; boundary vertices lie on the (rescaled) outline.

    Examples
    --------
    >>> from wingopt.vertex import build_tissue, elastica_outline
    >>> tissue = build_tissue(elastica_outline(90.0), cells=40, lloyd_iterations=5)
    >>> tissue.n_faces
    40
    >>> bool(abs(tissue.areas().sum() - 40.0) < 1.0)     # cells of unit area fill the outline
    True
    """
    if margin_curve is None:
        margin_curve = semicircle_outline()
    elif hasattr(margin_curve, "x") and hasattr(margin_curve, "y"):
        margin_curve = outline_from_solution(margin_curve)
    if isinstance(cells, bool) or not isinstance(cells, (int, np.integer)):
        raise TypeError(f"cells must be an int, got {type(cells).__name__}")
    if cells < 3:
        raise ValueError(f"cells must be >= 3, got {cells}")
    if not (np.isfinite(cell_area) and cell_area > 0):
        raise ValueError(f"cell_area must be finite and > 0, got {cell_area}")
    if lloyd_iterations < 0:
        raise ValueError(f"lloyd_iterations must be >= 0, got {lloyd_iterations}")
    c = _check_outline(margin_curve)
    c = c - c[0] * np.array([1.0, 0.0])
    area = abs(_polygon_area(c))
    c = c * np.sqrt(cells * cell_area / area)
    region = _Region(c)
    rng = np.random.default_rng(seed)
    lo, hi = c.min(0), c.max(0)
    pts = []
    while sum(p.shape[0] for p in pts) < cells:
        cand = lo + rng.random((4 * cells, 2)) * (hi - lo)
        pts.append(cand[region.inside(cand)])
    seeds = np.vstack(pts)[:cells]
    seeds = _lloyd(seeds, region, lloyd_iterations)
    cell_keys, coords = _clip_cells(seeds, region, full_outline=False)
    if len(cell_keys) != cells:
        raise ValueError(
            f"built {len(cell_keys)} cells, expected {cells}; try more lloyd_iterations"
        )
    boundary_keys = {k for k in coords if k[0] in "xc"}
    cell_keys = _collapse_short_edges(
        cell_keys, coords, boundary_keys, min_edge_fraction * np.sqrt(cell_area)
    )
    used = sorted({k for cell in cell_keys for k in cell}, key=str)
    index = {k: i for i, k in enumerate(used)}
    positions = np.array([coords[k] for k in used], dtype=float)
    loops = [np.array([index[k] for k in cell]) for cell in cell_keys]
    offsets = np.concatenate([[0], np.cumsum([len(l) for l in loops])])
    fv = np.concatenate(loops)
    # boundary classification
    hinge_a = index[("c", region.n - 1 if region.margin_reversed else 0)]  # s = 0
    hinge_b = index[("c", 0 if region.margin_reversed else region.n - 1)]  # s = 1
    proto = Tissue(positions, offsets, fv, np.array([hinge_a, hinge_b]), np.zeros(len(used), bool))
    loop = proto.boundary_loop()
    # split the loop at the hinges: one side lies on y = 0 (proximal), the other is the margin
    ia, ib = int(np.nonzero(loop == hinge_a)[0][0]), int(np.nonzero(loop == hinge_b)[0][0])
    path1 = np.roll(loop, -ia)[: (ib - ia) % loop.size + 1]  # a -> b one way
    path2 = np.roll(loop, -ib)[: (ia - ib) % loop.size + 1][::-1]  # a -> b the other way
    y1 = np.abs(positions[path1, 1]).max()
    y2 = np.abs(positions[path2, 1]).max()
    margin, prox = (path2, path1) if y1 < y2 else (path1, path2)
    proximal = np.zeros(len(used), bool)
    proximal[prox] = True
    positions[prox, 1] = 0.0
    tissue = Tissue(positions, offsets, fv, margin.astype(int), proximal)
    info = tissue.validate()
    log.info("built tissue: %s", info)
    return tissue


# --------------------------------------------------------------------------- T1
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
