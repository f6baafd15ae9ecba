"""Building a tissue: Lloyd-relaxed Voronoi cells clipped to the margin outline.

:func:`build_tissue` fills the region between a margin curve and the proximal line y = 0
with the Voronoi cells of Lloyd-relaxed random seeds, each cell clipped to the outline so
that every boundary vertex lies on it; edges shorter than a fraction of the cell size are
collapsed.  Units: lengths in sqrt(A0).
"""

from __future__ import annotations

import logging

import numpy as np
from matplotlib.path import Path
from scipy.spatial import Voronoi

from .mesh import Tissue
from .outlines import outline_from_solution, semicircle_outline

__all__ = ["build_tissue"]

log = logging.getLogger(__name__)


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
