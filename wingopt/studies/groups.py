"""Where do groups of wings differ in kappa?  :func:`compare_groups` and :class:`GroupComparison`.

The test is :func:`wingopt.studies.permutation.interval_test`: each wing's K_l is known only
inside its envelope, a stretch its envelope leaves unidentified is missing for that wing, and
the noise is between wings (a max-T permutation test over the stretches, whole wings
relabelled).  Groups are given per wing (labels), as a mapping from wing name to label, or as
a CSV file (:func:`read_groups`).
"""

from __future__ import annotations

import csv
import os
import time
from dataclasses import dataclass, field

import numpy as np

from wingopt.results.status import Status
from wingopt.studies.envelopes import EnvelopeSet, envelope_set
from wingopt.studies.permutation import CENTRES, RULES, interval_test
from wingopt.studies.plot import plot_comparison

__all__ = [
    "compare_groups",
    "GroupComparison",
    "GroupComparisons",
    "read_groups",
    "labels_for",
    "label_batch_tables",
]

#: Default number of random relabellings (fewer when all splits can be enumerated).
PERMUTATIONS = 4999
#: Stretches whose centres lie outside are not compared: the envelope's bounds carry no
#: guarantee on the two stretches at the hinges (:mod:`wingopt.inverse.envelope`).
WINDOW = (0.1, 0.9)
#: A stretch is tested only where both groups have at least this many identified wings.
MIN_COUNT = 3


@dataclass(frozen=True)
class GroupComparison:
    """Group B against group A, per stretch (see :func:`compare_groups`).

    Attributes
    ----------
    s : ndarray (K,)
        Stretch centres; ``length`` the resolution length l.
    labels : (str, str)
        (A, B): ``difference`` is log10 of B's typical K_l over A's.
    counts : ndarray (2, K) of int
        Wings of A and of B whose envelope identifies each stretch (only they count).
    difference : ndarray (K,)
        Midpoint of ``difference_range``: mean log10 K_l of B minus that of A (decades).
    difference_range : ndarray (2, K)
        Every value the difference of the group means takes over all choices of the wings'
        K_l inside their envelopes.
    lower, upper : ndarray (K,)
        The simultaneous (1 - alpha) interval over the tested stretches.
    p : ndarray (K,)
        Family-wise adjusted p-values (max-T over the tested stretches); NaN where untested.
    significant : ndarray (K,) of bool
        ``p <= alpha``: the interval excludes 0.
    tested : ndarray (K,) of bool
        Both groups have at least ``min_count`` identified wings there.
    profile, rule, alpha, permutations, exact
        The settings; ``exact`` when every split was enumerated.
    success, status, message
        ``success`` when at least one stretch was tested (``UNDETERMINED`` otherwise).

    Examples
    --------
    Missing is missing: the second stretch is identified on two wings of B only, so it is not
    tested (``min_count`` 3):

    >>> import numpy as np, wingopt
    >>> from wingopt.studies import EnvelopeSet
    >>> rng = np.random.default_rng(2)
    >>> logk = rng.normal(-1.0, 0.05, (10, 2))
    >>> ident = np.ones((10, 2), bool); ident[5:8, 1] = False
    >>> es = EnvelopeSet([f"w{i}" for i in range(10)], [0.25, 0.75], 0.5, 10 ** (logk - 0.02),
    ...                  10 ** (logk + 0.02), ident)
    >>> cmp = wingopt.compare_groups(es, ["A"] * 5 + ["B"] * 5, profile=False)
    >>> cmp.counts.tolist(), cmp.tested.tolist(), bool(np.isnan(cmp.p[1]))
    ([[5, 5], [5, 2]], [True, False], True)
    >>> cmp.rows()[0]["n_b"], cmp.significant.tolist()
    (5, [False, False])
    """

    s: np.ndarray
    length: float
    labels: tuple
    counts: np.ndarray
    difference: np.ndarray
    difference_range: np.ndarray
    lower: np.ndarray
    upper: np.ndarray
    p: np.ndarray
    significant: np.ndarray
    tested: np.ndarray
    statistic: np.ndarray
    critical: float
    alpha: float
    profile: bool
    rule: str
    permutations: int
    exact: bool
    success: bool
    status: Status
    message: str
    time: float = float("nan")
    data: dict = field(default_factory=dict, compare=False, repr=False)

    def rows(self) -> list[dict]:
        """One dict per stretch (the columns of ``compare.csv``)."""
        out = []
        for k in range(self.s.size):
            out.append(
                {
                    "group_a": self.labels[0],
                    "group_b": self.labels[1],
                    "s": float(self.s[k]),
                    "n_a": int(self.counts[0, k]),
                    "n_b": int(self.counts[1, k]),
                    "tested": bool(self.tested[k]),
                    "difference": float(self.difference[k]),
                    "difference_lo": float(self.difference_range[0, k]),
                    "difference_hi": float(self.difference_range[1, k]),
                    "lower": float(self.lower[k]),
                    "upper": float(self.upper[k]),
                    "p": float(self.p[k]),
                    "significant": bool(self.significant[k]),
                }
            )
        return out

    def plot(self, path=None, *, title=None):
        """The figure: the difference and its interval per stretch (significant ones marked)
        and each group's K_l with the wings' envelopes.  Saved as PNG when ``path`` is given."""
        return plot_comparison(self, path=path, title=title)


@dataclass(frozen=True)
class GroupComparisons:
    """Every group against ``reference``: ``comparisons[label]`` is a :class:`GroupComparison`
    (the family-wise error is controlled over the stretches of each comparison).

    Examples
    --------
    >>> import numpy as np, wingopt
    >>> from wingopt.studies import EnvelopeSet
    >>> logk = np.random.default_rng(3).normal(-1.0, 0.05, (12, 2)); logk[8:, 0] += 0.5
    >>> es = EnvelopeSet([f"w{i}" for i in range(12)], [0.25, 0.75], 0.5, 10 ** (logk - 0.02),
    ...                  10 ** (logk + 0.02), np.ones((12, 2), bool))
    >>> res = wingopt.compare_groups(es, ["a"] * 4 + ["b"] * 4 + ["c"] * 4, reference="a",
    ...                              profile=False)
    >>> sorted(res.comparisons), res.comparisons["c"].significant.tolist(), len(res.rows())
    (['b', 'c'], [True, False], 4)
    """

    reference: str
    comparisons: dict
    success: bool
    status: Status
    message: str

    def rows(self) -> list[dict]:
        """The stretches of every comparison, one dict each."""
        return [r for c in self.comparisons.values() for r in c.rows()]

    def table(self):
        """:meth:`rows` as a pandas DataFrame."""
        import pandas as pd

        return pd.DataFrame(self.rows())

    def plot(self, path=None, *, title=None):
        """One row of panels per comparison."""
        return plot_comparison(list(self.comparisons.values()), path=path, title=title)


def read_groups(path, column=None, key=None) -> dict:
    """``{wing name: label}`` from a CSV file with a header.

    The key column is ``key``, else the first of ``file``, ``id``, ``image``, ``name`` present,
    else the first column; the label column is ``column``, else ``group``, else the second.
    Rows with an empty label are left out.

    Examples
    --------
    >>> import os, tempfile
    >>> from wingopt.studies import read_groups
    >>> path = os.path.join(tempfile.mkdtemp(), "groups.csv")
    >>> _ = open(path, "w").write("file,genotype\\na.png,wt\\nb.png,mut\\nc.png,\\n")
    >>> read_groups(path)
    {'a.png': 'wt', 'b.png': 'mut'}
    """
    path = os.fspath(path)
    if not os.path.isfile(path):
        raise ValueError(f"groups: no such file {path!r}")
    with open(path, newline="", encoding="utf-8-sig") as fh:
        rows = list(csv.DictReader(fh))
    cols = list(rows[0].keys()) if rows else []
    if len(cols) < 2:
        raise ValueError(f"groups: {path!r} needs a header and two columns (wing, label)")
    if key is None:
        key = next((c for c in ("file", "id", "image", "name") if c in cols), cols[0])
    if column is None:
        column = "group" if "group" in cols else next(c for c in cols if c != key)
    for c, what in ((key, "key"), (column, "column")):
        if c not in cols:
            raise ValueError(f"{what}: {path!r} has no column {c!r} (columns: {', '.join(cols)})")
    out = {}
    for r in rows:
        lab = (r.get(column) or "").strip()
        if lab:
            out[str(r[key]).strip()] = lab
    if not out:
        raise ValueError(f"groups: {path!r} has no labels in column {column!r}")
    return out


def _match(name: str, table: dict):
    """A label for a wing name: exact, then by base name, then by stem."""
    if name in table:
        return table[name]
    base = os.path.basename(name)
    stem = os.path.splitext(base)[0]
    for k, v in table.items():
        kb = os.path.basename(k)
        if kb == base or os.path.splitext(kb)[0] == stem:
            return v
    return None


def labels_for(names, groups) -> list:
    """The label of each wing (None for a wing without one) from labels, a mapping or a CSV path."""
    if isinstance(groups, (str, os.PathLike)):
        groups = read_groups(groups)
    if isinstance(groups, dict):
        return [_match(n, {str(k): str(v) for k, v in groups.items()}) for n in names]
    if hasattr(groups, "tolist"):
        groups = groups.tolist()
    groups = list(groups)
    if len(groups) != len(names):
        raise ValueError(
            f"groups must give one label per wing ({len(names)}), got {len(groups)} labels"
        )
    return [None if g is None or (isinstance(g, float) and np.isnan(g)) else str(g) for g in groups]


def label_batch_tables(out, groups, column: str = "group") -> int:
    """Add a ``column`` of group labels to a batch folder's ``wings.csv`` and ``kappa.csv``
    (empty for a wing without one); returns how many wings got a label.

    Examples
    --------
    >>> import os, tempfile
    >>> import pytest
    >>> pd = pytest.importorskip("pandas")
    >>> from wingopt.studies import label_batch_tables
    >>> out = tempfile.mkdtemp()
    >>> pd.DataFrame({"file": ["a.png", "b.png"], "success": [True, True]}).to_csv(
    ...     os.path.join(out, "wings.csv"), index=False)
    >>> pd.DataFrame({"file": ["a.png", "a.png", "b.png"], "s": [0, 1, 0]}).to_csv(
    ...     os.path.join(out, "kappa.csv"), index=False)
    >>> label_batch_tables(out, {"a": "wt"})
    1
    >>> pd.read_csv(os.path.join(out, "kappa.csv"))["group"].tolist()
    ['wt', 'wt', nan]
    """
    import pandas as pd

    if not isinstance(groups, (dict, str, os.PathLike)):
        raise TypeError(f"groups must be a mapping or a CSV path, got {type(groups).__name__}")
    labelled = 0
    for table in ("wings.csv", "kappa.csv"):
        path = os.path.join(out, table)
        if not os.path.isfile(path):
            continue
        df = pd.read_csv(path)
        names = df["file"].astype(str).tolist()
        df[column] = labels_for(names, groups)
        df.to_csv(path, index=False)
        if table == "wings.csv":
            labelled = int(df[column].notna().sum())
    return labelled


def _one(
    es: EnvelopeSet,
    labels,
    a,
    b,
    *,
    alpha,
    profile,
    rule,
    permutations,
    seed,
    min_count,
    centre,
    window,
):
    t0 = time.perf_counter()
    idx = np.array([i for i, g in enumerate(labels) if g in (a, b)], int)
    sub = es.subset(idx)
    in_b = np.array([labels[i] == b for i in idx])
    lo, hi = sub.log_bounds()
    r = interval_test(
        lo,
        hi,
        sub.identified,
        in_b,
        alpha=alpha,
        permutations=permutations,
        rule=rule,
        seed=seed,
        min_count=min_count,
        profile=profile,
        centre=centre,
        use=(es.s >= window[0]) & (es.s <= window[1]),
    )
    tested = r["tested"]
    sig = np.where(tested, r["p"] <= alpha, False)
    diff = 0.5 * (r["d_lo"] + r["d_hi"])
    n_t = int(tested.sum())
    what = "shape (profile=True)" if profile else "level and shape (profile=False)"
    if n_t == 0:
        status, success = Status.UNDETERMINED, False
        msg = (
            f"{b} vs {a}: no stretch has {min_count} identified wings in both groups "
            f"(identified counts {a}: {r['counts'][0].tolist()}, {b}: {r['counts'][1].tolist()})"
        )
    else:
        status, success = Status.SUCCESS, True
        where = ", ".join(
            f"{es.s[k]:.2f} ({'+' if diff[k] > 0 else ''}{diff[k]:.2f} dec, p {r['p'][k]:.3g})"
            for k in np.nonzero(sig)[0]
        )
        msg = (
            f"{b} ({int(in_b.sum())} wings) vs {a} ({int((~in_b).sum())}), {what}: "
            f"{int(sig.sum())} of {n_t} tested stretches differ at family-wise alpha {alpha:g}"
            + (f": s = {where}" if where else "")
            + f"; {r['permutations']} {'(all) ' if r['exact'] else ''}relabellings, rule {rule!r}"
        )
        if n_t < tested.size:
            msg += (
                f"; {tested.size - n_t} stretches untested (outside {window[0]:g}-{window[1]:g} L "
                f"or < {min_count} identified wings in a group)"
            )
    vlo, vhi, vpres = r["values"]
    return GroupComparison(
        s=es.s.copy(),
        length=es.length,
        labels=(a, b),
        counts=r["counts"],
        difference=diff,
        difference_range=np.array([r["d_lo"], r["d_hi"]]),
        lower=r["lower"],
        upper=r["upper"],
        p=r["p"],
        significant=sig,
        tested=tested,
        statistic=r["statistic"],
        critical=r["critical"],
        alpha=float(alpha),
        profile=bool(profile),
        rule=rule,
        permutations=r["permutations"],
        exact=r["exact"],
        success=success,
        status=status,
        message=msg,
        time=time.perf_counter() - t0,
        data={"names": sub.names, "in_b": in_b, "lo": vlo, "hi": vhi, "present": vpres},
    )


def compare_groups(
    estimates,
    groups,
    *,
    alpha: float = 0.05,
    profile: bool = True,
    reference=None,
    rule: str = "interval",
    permutations: int = PERMUTATIONS,
    min_count: int = MIN_COUNT,
    seed: int = 0,
    centre: str = "midpoint",
    window=WINDOW,
    names=None,
):
    """Where along the margin do groups of wings differ in kappa, by how much, and how sure?

    Parameters
    ----------
    estimates : sequence of StiffnessEstimate or Envelope, BatchResult, batch folder or EnvelopeSet
        Wings with envelopes (``band="envelope"``), see :func:`~wingopt.studies.envelope_set`.
    groups : sequence of labels, mapping {wing name: label}, or CSV path
        Wings without a label are left out.
    alpha : float
        Family-wise error rate over the stretches.
    profile : bool
        True (default) compares the *shape* of the profiles: each wing's log10 K_l minus a
        per-wing level (``centre``).  It is the default because only kappa / F is identified
        and the pinching force F differs between wings and is unknown: the level of
        kappa / (F L^2) carries F as much as stiffness, so a level difference between groups
        may be a difference of force; a per-wing constant removes F from every wing whatever
        its value.  False compares the levels too: a difference is then one of kappa / F.
        Measured on 12 vs 12 synthetic wings (``benchmarks/populations_results.md``): False
        is calibrated (any-stretch false-positive rate 0.045 at alpha 0.05) and finds a 1.5x
        change over 0.2 L in every repeat; True (default centre) finds it in every repeat too,
        never flags a stretch farther than one resolution length from it, and its
        false-positive rate is at most alpha: 0 where the between-wing spread of the shape is
        below the envelopes' half-width (a stretch is flagged only when every choice inside
        the envelopes is one-signed, which a random split then almost never gives), 0.017 to
        0.059 once that spread is 1.65 to 3.15 times the half-width.
    reference : str, optional
        The group every other group is compared with (required with more than two groups; with
        two, the reference is group A, default the first label met).
    rule : "interval" or "strict"
        How the null treats the envelopes (:mod:`wingopt.studies.permutation`).  The statistic
        is always U = distance of the interval of differences [D_lo, D_hi] from 0 over the
        pooled standard error of the envelope midpoints: U > 0 only when every choice of the
        wings' K_l inside their envelopes gives a difference of one sign, and U is then the
        least favourable |difference| / se.  ``"interval"`` (default): the null is U itself
        over random relabellings of whole wings, the envelopes taken as the data (exact for
        exchangeable wings; measured false-positive rate 0.045 with levels; with shapes 0.000
        on envelopes wider than the shapes' spread, 0.017-0.059 on narrower ones).  It does
        not bound the p-value of every single choice of values; that is
        ``"strict"``: the null takes the *largest* |difference| / se over the choices in each
        relabelling, so its p-value is at least that of every choice (the least favourable
        choice rule, bounded from above), at a price in power (a 1.5x change over 0.2 L is
        found in none of the repeats, a 2x change in 89 %).
    permutations : int
        Random relabellings (all splits are enumerated when there are fewer).
    min_count : int
        A stretch is tested where both groups have at least this many identified wings.
    seed : int
        Seed of the relabellings.
    centre : "midpoint", "weighted", "mean" or "median"
        With ``profile``, the level removed from each wing
        (:func:`~wingopt.studies.permutation.profile_intervals`).  ``"midpoint"`` (default): a
        fixed per-wing constant, the mean of the envelope's midpoints over the compared stretches
        it identifies, weighted by 1 / envelope width; the envelope keeps its width, and the
        least favourable rule applies to log10 K_l - constant.  ``"weighted"``, ``"mean"``,
        ``"median"``: the (weighted) mean or median *of the chosen values* themselves, an
        interval handled exactly; the mean's own ambiguity then widens every stretch, and a
        1.5x change over 0.2 L is found in 14 % (weighted) or 0 % (mean) of the repeats.
    window : (float, float)
        Only stretches with centres in this range are compared (and centred on); default
        (0.1, 0.9): the envelope carries no guarantee on the hinge stretches.
    names : sequence of str, optional
        Wing names for a sequence of estimates (for a mapping ``groups``).

    Returns
    -------
    GroupComparison, or GroupComparisons with more than two groups

    Examples
    --------
    Six wings per group; group B is 0.3 decade stiffer on the first of four stretches:

    >>> import numpy as np, wingopt
    >>> from wingopt.studies import EnvelopeSet
    >>> rng = np.random.default_rng(1)
    >>> logk = rng.normal(-1.3, 0.05, (12, 4)); logk[6:, 0] += 0.3
    >>> es = EnvelopeSet([f"w{i}" for i in range(12)], [0.125, 0.375, 0.625, 0.875], 0.25,
    ...                  10 ** (logk - 0.03), 10 ** (logk + 0.03), np.ones((12, 4), bool))
    >>> cmp = wingopt.compare_groups(es, ["wt"] * 6 + ["mut"] * 6, profile=False)
    >>> cmp.labels, cmp.significant.tolist(), cmp.counts[1].tolist()
    (('wt', 'mut'), [True, False, False, False], [6, 6, 6, 6])
    >>> bool(cmp.lower[0] > 0 and cmp.lower[0] < 0.3 < cmp.upper[0]), cmp.status.name
    (True, 'SUCCESS')
    """
    if rule not in RULES:
        raise ValueError(f"rule must be one of {RULES}, got {rule!r}")
    if centre not in CENTRES:
        raise ValueError(f"centre must be one of {CENTRES}, got {centre!r}")
    if not (0.0 < float(alpha) < 1.0):
        raise ValueError(f"alpha must be in (0, 1), got {alpha!r}")
    if int(permutations) < 19:
        raise ValueError(f"permutations must be at least 19, got {permutations!r}")
    if int(min_count) < 2:
        raise ValueError(f"min_count must be at least 2, got {min_count!r}")
    es = envelope_set(estimates, names=names)
    labels = labels_for(es.names, groups)
    found = list(dict.fromkeys(g for g in labels if g is not None))
    if len(found) < 2:
        raise ValueError(f"groups must name at least two groups among the wings, got {found}")
    if reference is not None and str(reference) not in found:
        raise ValueError(f"reference {reference!r} is not a group (groups: {', '.join(found)})")
    kw = dict(
        alpha=float(alpha),
        profile=bool(profile),
        rule=rule,
        permutations=int(permutations),
        seed=seed,
        min_count=int(min_count),
        centre=centre,
        window=tuple(float(v) for v in window),
    )
    if len(found) == 2:
        a = str(reference) if reference is not None else found[0]
        b = found[1] if a == found[0] else found[0]
        return _one(es, labels, a, b, **kw)
    if reference is None:
        raise ValueError(
            f"reference: {len(found)} groups ({', '.join(found)}); name the group every other "
            "is compared with"
        )
    ref = str(reference)
    comps = {g: _one(es, labels, ref, g, **kw) for g in found if g != ref}
    ok = all(c.success for c in comps.values())
    msg = "; ".join(c.message for c in comps.values())
    return GroupComparisons(
        ref,
        comps,
        ok,
        Status.SUCCESS if ok else Status.UNDETERMINED,
        f"{len(comps)} comparisons with {ref} (family-wise over the stretches of each): {msg}",
    )
