"""A stiffness morphospace: kappa(s) of many wings, group means, PCA of log kappa, and a
generator from PC scores back to kappa and to a margin through the forward solver.

>>> wings = wingopt.batch.infer_many("wings/", out="out/batch")       # doctest: +SKIP
>>> ms = wingopt.morphospace(wings, groups=lambda f: f.split("_")[0])  # doctest: +SKIP
>>> ms.explained[:3], ms.scores[:, 0]                                  # doctest: +SKIP
>>> shape = ms.margin([2 * ms.sd[0]])        # the wing two SD along PC 1   # doctest: +SKIP

PCA runs on log kappa (kappa floored at ``floor``): stiffness is positive and varies
over decades along a margin, and a PC score then scales kappa by a factor, not by an
offset.  ``kappa_at(scores) = exp(log_mean + scores @ components)``.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

__all__ = ["Morphospace", "morphospace"]


@dataclass(frozen=True)
class Morphospace:
    """kappa of ``n`` wings on a common grid of ``m`` points, and the PCA of log kappa.

    Attributes
    ----------
    s : ndarray (m,)
        The common grid s / L.
    files : tuple of str
        The wings (rows), in table order.
    groups : tuple of str
        Group label per wing.
    kappa : ndarray (n, m)
        kappa / (F L^2), floored at ``floor``.
    log_mean : ndarray (m,)
        Mean log kappa over all wings.
    components : ndarray (k, m)
        Principal axes of log kappa (unit vectors), k = min(n, m).
    scores : ndarray (n, k)
        PC scores of each wing.
    explained : ndarray (k,)
        Fraction of the log-kappa variance along each axis (sums to 1).
    sd : ndarray (k,)
        Standard deviation of the scores along each axis.
    floor : float
    """

    s: np.ndarray
    files: tuple
    groups: tuple
    kappa: np.ndarray
    log_mean: np.ndarray
    components: np.ndarray
    scores: np.ndarray
    explained: np.ndarray
    sd: np.ndarray
    floor: float = 1e-4

    @property
    def n(self) -> int:
        return self.kappa.shape[0]

    def group_summary(self, band=(10.0, 90.0)) -> dict:
        """Per group: ``n``, the geometric ``mean`` kappa and the pointwise percentile
        ``band`` (``lo``, ``hi``), each an array on ``s``."""
        out = {}
        for g in dict.fromkeys(self.groups):
            K = self.kappa[[i for i, q in enumerate(self.groups) if q == g]]
            out[g] = {"n": int(K.shape[0]), "mean": np.exp(np.mean(np.log(K), axis=0)),
                      "lo": np.percentile(K, band[0], axis=0), "hi": np.percentile(K, band[1], axis=0)}
        return out

    def kappa_at(self, scores) -> np.ndarray:
        """kappa on ``s`` for PC scores (the first ``len(scores)`` axes; the rest at 0)."""
        c = np.atleast_1d(np.asarray(scores, dtype=float))
        if c.ndim != 1 or c.size > self.components.shape[0]:
            raise ValueError(f"scores: expected at most {self.components.shape[0]} numbers, got {c.shape}")
        return np.exp(self.log_mean + c @ self.components[:c.size])

    def stiffness(self, scores):
        """The kappa of ``scores`` as a :class:`wingopt.Stiffness` (pchip on the grid)."""
        from wingopt.model import Stiffness
        return Stiffness.from_samples(self.s, self.kappa_at(scores), kind="pchip",
                                      name=f"morphospace {np.round(np.atleast_1d(scores), 3).tolist()}")

    def margin(self, scores, *, segments: int = 200, force: float = 1.0):
        """The margin of the kappa of ``scores``: ``wingopt.solve`` at ``force`` (pinned-pinned,
        load control, the stable wing).  Returns the :class:`wingopt.Shape` (check ``success``)."""
        from wingopt.forward import solve
        from wingopt.model import Scene
        return solve(Scene(stiffness=self.stiffness(scores), force=force), segments=segments)

    def pc_series(self, pc: int = 0, steps=(-2.0, -1.0, 0.0, 1.0, 2.0), *, segments: int = 200):
        """What axis ``pc`` (0-based) does: ``[(step, kappa, shape), ...]`` at
        ``step * sd[pc]`` along it, every other score 0."""
        out = []
        for t in steps:
            c = np.zeros(pc + 1)
            c[pc] = t * self.sd[pc]
            out.append((float(t), self.kappa_at(c), self.margin(c, segments=segments)))
        return out


def _group_fn(groups):
    if groups is None:
        return lambda f: "all"
    if callable(groups):
        return groups
    if isinstance(groups, dict):
        return lambda f: groups.get(f, "other")
    raise TypeError(f"groups must be None, a callable file -> group, a dict or a column name, "
                    f"got {type(groups).__name__}")


def morphospace(table, *, groups=None, s=None, floor: float = 1e-4, success_only: bool = True,
                files=None) -> Morphospace:
    """Build the stiffness morphospace of many wings.

    Parameters
    ----------
    table : BatchResult, DataFrame or array
        The :class:`~wingopt.batch.BatchResult` of :func:`wingopt.batch.infer_many` or
        ``read_batch`` (its ``kappa`` long table; with ``success_only`` only the wings of its
        ``wings`` table with ``success``), a long table with columns ``file, s, kappa``, or an
        array ``(n, m)`` of kappa on ``s`` (default ``linspace(0, 1, m)``).  The wings table
        alone has no kappa.
    groups : callable, dict, str or None
        Group of a wing: ``f(file) -> label``, a ``{file: label}`` dict, or a column name of
        the wings table.  None: one group ``"all"``.
    floor : float
        kappa below it (and NaN-free values only) is raised to it before the log.
    files : list of str, optional
        Names of the rows of an array ``table``.

    Returns
    -------
    Morphospace
    """
    floor = float(floor)
    if not floor > 0:
        raise ValueError(f"floor must be > 0, got {floor!r}")
    labels = None
    wings = None
    if hasattr(table, "wings") and hasattr(table, "kappa"):        # a BatchResult
        wings, table = table.wings, table.kappa
    if hasattr(table, "columns"):
        if "kappa" in table.columns and "s" in table.columns:
            long = table
        else:
            raise ValueError("table: a wings table has no kappa; pass the BatchResult of "
                             "wingopt.batch.infer_many or read_batch, or its long kappa table")
        if success_only:
            if wings is not None:
                keep = set(wings.loc[wings["success"].astype(bool), "file"])
                long = long[long["file"].isin(keep)]
            elif "success" in long.columns:
                long = long[long["success"].astype(bool)]
        names = list(dict.fromkeys(long["file"]))
        if not names:
            raise ValueError("table: no wings with a kappa (all failed?)")
        rows, grid = [], None
        for f in names:
            part = long[long["file"] == f].sort_values("s")
            g = part["s"].to_numpy(float)
            if grid is None:
                grid = g
            elif g.shape != grid.shape or np.max(np.abs(g - grid)) > 1e-9:
                raise ValueError(f"table: wing {f!r} is not on the common s grid of the others")
            rows.append(part["kappa"].to_numpy(float))
        K, s, files = np.vstack(rows), grid, names
        if isinstance(groups, str):
            if wings is None or groups not in wings.columns:
                raise ValueError(f"groups: no column {groups!r} in the wings table")
            m = dict(zip(wings["file"], wings[groups].astype(str)))
            labels = [m[f] for f in files]
    else:
        K = np.asarray(table, dtype=float)
        if K.ndim != 2:
            raise ValueError(f"table: expected an (n, m) array of kappa, got shape {K.shape}")
        s = np.linspace(0.0, 1.0, K.shape[1]) if s is None else np.asarray(s, float)
        files = list(files) if files is not None else [f"wing{i}" for i in range(K.shape[0])]
        if len(files) != K.shape[0]:
            raise ValueError(f"files: {len(files)} names for {K.shape[0]} rows")
    if K.shape[0] < 2:
        raise ValueError(f"table: a morphospace needs at least 2 wings, got {K.shape[0]}")
    bad = ~np.all(np.isfinite(K), axis=1)
    if np.any(bad):
        raise ValueError(f"table: non-finite kappa for {[files[i] for i in np.nonzero(bad)[0]]}")
    if labels is None:
        if isinstance(groups, str):
            raise ValueError("groups: a column name needs a wings table")
        fn = _group_fn(groups)
        labels = [str(fn(f)) for f in files]
    K = np.maximum(K, floor)
    X = np.log(K)
    mu = X.mean(axis=0)
    U, S, Vt = np.linalg.svd(X - mu, full_matrices=False)
    var = S**2
    total = var.sum()
    explained = var / total if total > 0 else np.zeros_like(var)
    scores = U * S
    sd = S / np.sqrt(max(K.shape[0] - 1, 1))
    # sign convention: each axis points where its largest loading is positive
    sign = np.sign(Vt[np.arange(Vt.shape[0]), np.argmax(np.abs(Vt), axis=1)])
    sign[sign == 0] = 1.0
    Vt, scores = Vt * sign[:, None], scores * sign[None, :]
    return Morphospace(s=s, files=tuple(files), groups=tuple(labels), kappa=K, log_mean=mu,
                       components=Vt, scores=scores, explained=explained, sd=sd, floor=floor)
