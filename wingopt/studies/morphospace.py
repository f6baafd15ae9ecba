"""A stiffness morphospace: kappa(s) of many wings, group means, PCA of log kappa, and a
generator from PC scores back to kappa and to a margin through the forward solver.

>>> wings = wingopt.batch.infer_many("wings/", out="out/batch")       # doctest: +SKIP
>>> ms = wingopt.morphospace(wings, groups=lambda f: f.split("_")[0])  # doctest: +SKIP
>>> ms.explained[:3], ms.scores[:, 0]                                  # doctest: +SKIP
>>> shape = ms.margin([2 * ms.sd[0]])        # the wing two SD along PC 1   # doctest: +SKIP

PCA runs on log kappa (kappa floored at ``floor``): stiffness is positive and varies
over decades along a margin, and a PC score then scales kappa by a factor, not by an
offset.  ``kappa_at(scores) = exp(log_mean + scores @ components)``.

On what the outlines determine: :func:`envelope_morphospace` takes a batch run with
``band="envelope"`` and runs the same PCA on log K_l, kappa's harmonic mean over the
envelope's stretches (:mod:`wingopt.inverse.envelope`), keeping only the stretches the
envelope identifies on every wing.  :func:`resample_pcs` then says which PCs survive the
envelope: it redraws every wing's K_l uniformly in log between its lower and upper bound on
each stretch, recomputes the PCA, and counts the draws whose PC k points along the
original's (``|cos| > 0.9``).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from wingopt.forward import solve
from wingopt.inverse.envelope import harmonic_mean
from wingopt.model import Scene, Stiffness

__all__ = [
    "Morphospace",
    "morphospace",
    "EnvelopeMorphospace",
    "envelope_morphospace",
    "resample_pcs",
    "PCResampling",
    "MATCH_COSINE",
    "SURVIVAL",
]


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

    Examples
    --------
    Three wings with log kappa = log 0.05 + a s, a = -1, 0, 1: one axis (along s) carries all
    the variance, the mean is kappa = 0.05, and a wing's score gives its kappa back:

    >>> import numpy as np, wingopt
    >>> s = np.linspace(0, 1, 11)
    >>> kappa = 0.05 * np.exp(np.outer([-1.0, 0.0, 1.0], s))
    >>> ms = wingopt.morphospace(kappa, s=s, groups={"wing0": "soft", "wing1": "soft", "wing2": "stiff"})
    >>> ms.n, round(float(ms.explained[0]), 6), ms.scores[:, 0].round(3).tolist()
    (3, 1.0, [-1.962, 0.0, 1.962])
    >>> ms.kappa_at([0.0]).round(6).tolist() == [0.05] * 11
    True
    >>> bool(np.allclose(ms.kappa_at(ms.scores[2, :1]), kappa[2]))
    True
    >>> summary = ms.group_summary()
    >>> summary["soft"]["n"], round(float(summary["soft"]["mean"][-1]), 4)    # 0.05 exp(-1/2)
    (2, 0.0303)
    >>> ms.margin([0.0], segments=40).success              # the mean wing's margin, solved
    True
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
            out[g] = {
                "n": int(K.shape[0]),
                "mean": np.exp(np.mean(np.log(K), axis=0)),
                "lo": np.percentile(K, band[0], axis=0),
                "hi": np.percentile(K, band[1], axis=0),
            }
        return out

    def kappa_at(self, scores) -> np.ndarray:
        """kappa on ``s`` for PC scores (the first ``len(scores)`` axes; the rest at 0)."""
        c = np.atleast_1d(np.asarray(scores, dtype=float))
        if c.ndim != 1 or c.size > self.components.shape[0]:
            raise ValueError(
                f"scores: expected at most {self.components.shape[0]} numbers, got {c.shape}"
            )
        return np.exp(self.log_mean + c @ self.components[: c.size])

    def stiffness(self, scores):
        """The kappa of ``scores`` as a :class:`wingopt.Stiffness` (pchip on the grid)."""
        return Stiffness.from_samples(
            self.s,
            self.kappa_at(scores),
            kind="pchip",
            name=f"morphospace {np.round(np.atleast_1d(scores), 3).tolist()}",
        )

    def margin(self, scores, *, segments: int = 200, force: float = 1.0):
        """The margin of the kappa of ``scores``: ``wingopt.solve`` at ``force`` (pinned-pinned,
        load control, the stable wing).  Returns the :class:`wingopt.Shape` (check ``success``)."""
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
    raise TypeError(
        f"groups must be None, a callable file -> group, a dict or a column name, "
        f"got {type(groups).__name__}"
    )


def morphospace(
    table, *, groups=None, s=None, floor: float = 1e-4, success_only: bool = True, files=None
) -> Morphospace:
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

    Examples
    --------
    >>> import numpy as np, wingopt
    >>> s = np.linspace(0, 1, 21)
    >>> rng = np.random.default_rng(0)
    >>> kappa = np.exp(-2 + rng.standard_normal((8, 1)) * np.sin(np.pi * s))  # one mode of variation
    >>> ms = wingopt.morphospace(kappa, s=s)
    >>> bool(ms.explained[0] > 0.99)
    True
    """
    floor = float(floor)
    if not floor > 0:
        raise ValueError(f"floor must be > 0, got {floor!r}")
    labels = None
    wings = None
    if hasattr(table, "wings") and hasattr(table, "kappa"):  # a BatchResult
        wings, table = table.wings, table.kappa
    if hasattr(table, "columns"):
        if "kappa" in table.columns and "s" in table.columns:
            long = table
        else:
            raise ValueError(
                "table: a wings table has no kappa; pass the BatchResult of "
                "wingopt.batch.infer_many or read_batch, or its long kappa table"
            )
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
    return Morphospace(
        s=s,
        files=tuple(files),
        groups=tuple(labels),
        kappa=K,
        log_mean=mu,
        components=Vt,
        scores=scores,
        explained=explained,
        sd=sd,
        floor=floor,
    )


#: A resampled PC matches the original's when |cos| of their directions exceeds this.
MATCH_COSINE = 0.9
#: A PC survives the envelope when at least this fraction of the resamples match it.
SURVIVAL = 0.9


def _pca(X):
    """Principal axes (rows, sign by the largest loading), scores and explained fractions of rows X."""
    mu = X.mean(axis=0)
    U, S, Vt = np.linalg.svd(X - mu, full_matrices=False)
    var = S**2
    total = var.sum()
    explained = var / total if total > 0 else np.zeros_like(var)
    sign = np.sign(Vt[np.arange(Vt.shape[0]), np.argmax(np.abs(Vt), axis=1)])
    sign[sign == 0] = 1.0
    return (
        mu,
        Vt * sign[:, None],
        (U * S) * sign[None, :],
        explained,
        S / np.sqrt(max(X.shape[0] - 1, 1)),
    )


@dataclass(frozen=True)
class EnvelopeMorphospace:
    """The PCA of log K_l on the stretches every wing's envelope identifies.

    Attributes
    ----------
    s : ndarray (m,)          centres of the kept stretches
    length : float            the stretches' length l
    files, groups : tuple of str
    K, lower, upper : ndarray (n, m)   K_l of each wing's estimate and its envelope's bounds
    log_mean : ndarray (m,)
    components : ndarray (k, m); scores : ndarray (n, k); explained, sd : ndarray (k,)
    centres : ndarray         every stretch centre; ``kept`` (bool, same length) the ones used
    identified : ndarray (n, len(centres)) bool

    Examples
    --------
    Four wings whose K_l differ along one axis, each within 10 % bounds, stretch 1 identified
    on none (made by :func:`envelope_morphospace`):

    >>> import numpy as np, pytest
    >>> pd = pytest.importorskip("pandas")
    >>> from wingopt.studies.morphospace import envelope_morphospace
    >>> s = np.linspace(0, 1, 101)
    >>> stretch = np.minimum((s * 5).astype(int), 4)                # five stretches of length 0.2
    >>> axis = np.cos(np.pi * (np.arange(5) + 0.5) / 5)             # the wings differ along this
    >>> def table(width):                                           # kappa within a factor width
    ...     return pd.concat([pd.DataFrame({
    ...         "file": f"w{i}", "s": s, "kappa": 0.1 * np.exp(a * axis[stretch]),
    ...         "band_lo": 0.1 / width * np.exp(a * axis[stretch]),
    ...         "band_hi": 0.1 * width * np.exp(a * axis[stretch]),
    ...         "identified": (stretch != 1).astype(float)})         # stretch 1 is not identified
    ...         for i, a in enumerate([-1.0, -0.3, 0.4, 1.2])])
    >>> ms = envelope_morphospace(table(1.1), length=0.2)
    >>> ms.n, ms.s.round(3).tolist(), ms.K.shape
    (4, [0.1, 0.5, 0.7, 0.9], (4, 4))
    >>> bool(np.all((ms.lower <= ms.K) & (ms.K <= ms.upper)))
    True
    """

    s: np.ndarray
    length: float
    files: tuple
    groups: tuple
    K: np.ndarray
    lower: np.ndarray
    upper: np.ndarray
    log_mean: np.ndarray
    components: np.ndarray
    scores: np.ndarray
    explained: np.ndarray
    sd: np.ndarray
    centres: np.ndarray
    kept: np.ndarray
    identified: np.ndarray

    @property
    def n(self) -> int:
        return self.K.shape[0]


def envelope_morphospace(
    table,
    *,
    groups=None,
    length: float = 0.1,
    min_identified: float = 1.0,
    success_only: bool = True,
) -> EnvelopeMorphospace:
    """The morphospace of K_l on identified stretches, from a batch run with ``band="envelope"``.

    Parameters
    ----------
    table : BatchResult or DataFrame
        :func:`wingopt.batch.infer_many` (or ``read_batch``) with ``band="envelope"``, or its
        long kappa table (columns ``file, s, kappa, band_lo, band_hi, identified``).
    groups : callable, dict or None
        As for :func:`morphospace`.
    length : float
        The envelope's resolution length l (the stretches are the n = round(1 / l) that tile
        the margin, as :func:`wingopt.inverse.envelope.stiffness_envelope` makes them).
    min_identified : float
        A stretch is kept when the envelope identifies it on at least this fraction of the
        wings (default 1: on every wing).

    Returns
    -------
    EnvelopeMorphospace

    Examples
    --------
    A long kappa table as a batch run with ``band="envelope"`` writes it (pandas needed):
    four wings whose K_l differ along one axis, stretch 1 identified on none of them.  PC 1
    finds the axis on the four kept stretches:

    >>> import numpy as np, pytest
    >>> pd = pytest.importorskip("pandas")
    >>> from wingopt.studies.morphospace import envelope_morphospace
    >>> s = np.linspace(0, 1, 101)
    >>> stretch = np.minimum((s * 5).astype(int), 4)                # five stretches of length 0.2
    >>> axis = np.cos(np.pi * (np.arange(5) + 0.5) / 5)             # the wings differ along this
    >>> def table(width):                                           # kappa within a factor width
    ...     return pd.concat([pd.DataFrame({
    ...         "file": f"w{i}", "s": s, "kappa": 0.1 * np.exp(a * axis[stretch]),
    ...         "band_lo": 0.1 / width * np.exp(a * axis[stretch]),
    ...         "band_hi": 0.1 * width * np.exp(a * axis[stretch]),
    ...         "identified": (stretch != 1).astype(float)})         # stretch 1 is not identified
    ...         for i, a in enumerate([-1.0, -0.3, 0.4, 1.2])])
    >>> ms = envelope_morphospace(table(1.1), length=0.2)
    >>> ms.kept.tolist(), round(float(ms.explained[0]), 3)
    ([True, False, True, True, True], 1.0)
    >>> kept_axis = np.delete(axis, 1)
    >>> bool(abs(ms.components[0] @ kept_axis) / np.linalg.norm(kept_axis) > 0.999)
    True
    """
    wings = None
    if hasattr(table, "wings") and hasattr(table, "kappa"):
        wings, table = table.wings, table.kappa
    if not hasattr(table, "columns"):
        raise TypeError(
            f"table must be a BatchResult or a long kappa table, got {type(table).__name__}"
        )
    need = {"file", "s", "kappa", "band_lo", "band_hi", "identified"}
    if not need <= set(table.columns):
        raise ValueError(
            f"table: needs the columns {sorted(need)} (a batch run with band='envelope'), "
            f"got {sorted(table.columns)}"
        )
    length = float(length)
    if not 0.0 < length <= 1.0:
        raise ValueError(f"length must be in (0, 1], got {length!r}")
    if not 0.0 < float(min_identified) <= 1.0:
        raise ValueError(f"min_identified must be in (0, 1], got {min_identified!r}")
    long = table
    if success_only:
        if wings is not None:
            long = long[long["file"].isin(set(wings.loc[wings["success"].astype(bool), "file"]))]
        elif "success" in long.columns:
            long = long[long["success"].astype(bool)]
    n_str = max(int(round(1.0 / length)), 1)
    length = 1.0 / n_str
    centres = (np.arange(n_str) + 0.5) / n_str
    files, K, lo, hi, ident = [], [], [], [], []
    for f in dict.fromkeys(long["file"]):
        part = long[long["file"] == f].sort_values("s")
        s = part["s"].to_numpy(float)
        b_lo, b_hi, idf = (part[c].to_numpy(float) for c in ("band_lo", "band_hi", "identified"))
        if not (np.all(np.isfinite(b_lo)) and np.all(np.isfinite(idf))):
            continue  # no envelope for this wing
        at = np.argmin(
            np.abs(s[None, :] - centres[:, None]), axis=1
        )  # the grid point at each centre
        files.append(f)
        K.append(
            harmonic_mean(s, np.maximum(part["kappa"].to_numpy(float), 1e-300), centres, length)
        )
        lo.append(b_lo[at])
        hi.append(b_hi[at])
        ident.append(idf[at] > 0.5)
    if len(files) < 2:
        raise ValueError(
            f"table: an envelope morphospace needs at least 2 wings with an envelope, got {len(files)}"
        )
    K, lo, hi, ident = (np.vstack(v) for v in (K, lo, hi, ident))
    K = np.clip(K, lo, hi)  # the estimate's K_l on the table's grid, inside its own envelope
    kept = ident.mean(axis=0) >= float(min_identified) - 1e-12
    if kept.sum() < 2:
        raise ValueError(
            f"table: fewer than 2 stretches identified on {min_identified:.0%} of the wings "
            f"(per stretch: {np.round(ident.mean(axis=0), 2).tolist()})"
        )
    fn = _group_fn(groups)
    labels = tuple(str(fn(f)) for f in files)
    mu, Vt, scores, explained, sd = _pca(np.log(K[:, kept]))
    return EnvelopeMorphospace(
        s=centres[kept],
        length=length,
        files=tuple(files),
        groups=labels,
        K=K[:, kept],
        lower=lo[:, kept],
        upper=hi[:, kept],
        log_mean=mu,
        components=Vt,
        scores=scores,
        explained=explained,
        sd=sd,
        centres=centres,
        kept=kept,
        identified=ident,
    )


@dataclass(frozen=True)
class PCResampling:
    """How often each PC of an :class:`EnvelopeMorphospace` comes back when the wings are redrawn
    inside their envelopes.

    Attributes
    ----------
    match : ndarray (k,)       fraction of the draws whose PC k has ``|cos| > cosine`` with the original's
    cosine_median : ndarray (k,)
    survives : ndarray (k,) bool   ``match >= SURVIVAL``
    draws : int; seed : int; cosine : float
    explained_lo, explained_hi : ndarray (k,)   5-95 % range of the explained fractions over the draws

    Examples
    --------
    PC 1 of four wings within 10 % bounds survives the redraws; within a factor of ten it
    does not (the data are made as in :func:`envelope_morphospace`):

    >>> import numpy as np, pytest
    >>> pd = pytest.importorskip("pandas")
    >>> from wingopt.studies.morphospace import envelope_morphospace, resample_pcs
    >>> s = np.linspace(0, 1, 101)
    >>> stretch = np.minimum((s * 5).astype(int), 4)                # five stretches of length 0.2
    >>> axis = np.cos(np.pi * (np.arange(5) + 0.5) / 5)             # the wings differ along this
    >>> def table(width):                                           # kappa within a factor width
    ...     return pd.concat([pd.DataFrame({
    ...         "file": f"w{i}", "s": s, "kappa": 0.1 * np.exp(a * axis[stretch]),
    ...         "band_lo": 0.1 / width * np.exp(a * axis[stretch]),
    ...         "band_hi": 0.1 * width * np.exp(a * axis[stretch]),
    ...         "identified": (stretch != 1).astype(float)})         # stretch 1 is not identified
    ...         for i, a in enumerate([-1.0, -0.3, 0.4, 1.2])])
    >>> tight = resample_pcs(envelope_morphospace(table(1.1), length=0.2), draws=200)
    >>> tight.surviving, float(tight.match[0]), bool(tight.explained_lo[0] > 0.9)
    ([1], 1.0, True)
    >>> wide = resample_pcs(envelope_morphospace(table(10.0), length=0.2), draws=200)
    >>> wide.surviving, bool(wide.match[0] < 0.5)
    ([], True)
    """

    match: np.ndarray
    cosine_median: np.ndarray
    survives: np.ndarray
    draws: int
    seed: int
    cosine: float
    explained_lo: np.ndarray
    explained_hi: np.ndarray

    @property
    def surviving(self) -> list[int]:
        """1-based numbers of the PCs that survive."""
        return [int(i) + 1 for i in np.nonzero(self.survives)[0]]


def resample_pcs(
    ms: EnvelopeMorphospace,
    *,
    draws: int = 500,
    seed: int = 0,
    cosine: float = MATCH_COSINE,
    survival: float = SURVIVAL,
) -> PCResampling:
    """Redraw each wing's K_l uniformly in log between its envelope's bounds (each stretch on its own),
    recompute the PCA, and compare each PC's direction with the original's (module docstring).

    Returns
    -------
    PCResampling

    Examples
    --------
    Four wings whose K_l vary along one axis within 10 % bounds: PC 1 comes back in every
    draw; the other PCs are noise and do not:

    >>> import numpy as np, pytest
    >>> pd = pytest.importorskip("pandas")
    >>> from wingopt.studies.morphospace import envelope_morphospace, resample_pcs
    >>> s = np.linspace(0, 1, 101)
    >>> stretch = np.minimum((s * 5).astype(int), 4)                # five stretches of length 0.2
    >>> axis = np.cos(np.pi * (np.arange(5) + 0.5) / 5)             # the wings differ along this
    >>> def table(width):                                           # kappa within a factor width
    ...     return pd.concat([pd.DataFrame({
    ...         "file": f"w{i}", "s": s, "kappa": 0.1 * np.exp(a * axis[stretch]),
    ...         "band_lo": 0.1 / width * np.exp(a * axis[stretch]),
    ...         "band_hi": 0.1 * width * np.exp(a * axis[stretch]),
    ...         "identified": (stretch != 1).astype(float)})         # stretch 1 is not identified
    ...         for i, a in enumerate([-1.0, -0.3, 0.4, 1.2])])
    >>> result = resample_pcs(envelope_morphospace(table(1.1), length=0.2), draws=200, seed=0)
    >>> result.surviving, result.draws
    ([1], 200)
    >>> bool(result.match[0] >= 0.99 and result.match[1:].max() < 0.5)
    True
    """
    if not isinstance(ms, EnvelopeMorphospace):
        raise TypeError(f"ms must be an EnvelopeMorphospace, got {type(ms).__name__}")
    draws = int(draws)
    if draws < 1:
        raise ValueError(f"draws must be >= 1, got {draws}")
    rng = np.random.default_rng(seed)
    llo, lhi = np.log(ms.lower), np.log(ms.upper)
    k = ms.components.shape[0]
    cos = np.empty((draws, k))
    expl = np.empty((draws, k))
    for d in range(draws):
        X = rng.uniform(llo, lhi)
        _, Vt, _, ex, _ = _pca(X)
        cos[d] = np.abs(np.sum(Vt[:k] * ms.components, axis=1))
        expl[d] = ex[:k]
    match = np.mean(cos > cosine, axis=0)
    return PCResampling(
        match=match,
        cosine_median=np.median(cos, axis=0),
        survives=match >= survival,
        draws=draws,
        seed=int(seed),
        cosine=float(cosine),
        explained_lo=np.percentile(expl, 5, axis=0),
        explained_hi=np.percentile(expl, 95, axis=0),
    )
