"""Many wings' envelopes on one stretch grid: :class:`EnvelopeSet` and :func:`envelope_set`.

A population question starts from each wing's envelope (:mod:`wingopt.inverse.envelope`):
strict bounds on K_l, kappa's harmonic mean over stretches of the resolution length l, and
the mask of the stretches the outline identifies.  :func:`envelope_set` collects them from

- a sequence of :class:`~wingopt.StiffnessEstimate` made with ``band="envelope"``
  (their ``envelope`` field), or of :class:`~wingopt.inverse.envelope.Envelope`;
- a :class:`~wingopt.batch.BatchResult` of ``infer_many(band="envelope")`` (its kappa table:
  each s carries its stretch's bounds and mask);
- a batch output folder (``wingopt batch ... --band envelope --out DIR``);

onto the stretch centres of the first wing.  Every wing must have the same resolution length
(stretches of different lengths bound different averages).  A wing whose own estimate failed
is kept with no identified stretch (missing, not a value), and named in ``excluded``.
"""

from __future__ import annotations

import json
import os
from dataclasses import dataclass, field

import numpy as np

from wingopt.batch.result import read_batch
from wingopt.inverse.envelope import RESOLUTION_LENGTH, Envelope

__all__ = ["EnvelopeSet", "envelope_set", "NO_ENVELOPE"]

#: What to do when a source has no envelopes (the refusal's advice).
NO_ENVELOPE = (
    "rerun the inference with the envelope: infer_stiffness(..., band='envelope'), "
    "infer_many(..., band='envelope') or `wingopt batch ... --band envelope --out DIR`"
)


@dataclass(frozen=True)
class EnvelopeSet:
    """The envelopes of n wings on K common stretches.

    Attributes
    ----------
    names : tuple of str
        One per wing.
    s : ndarray (K,)
        Stretch centres (margin lengths from the first input point).
    length : float
        The resolution length l.
    lower, upper : ndarray (n, K)
        Bounds on K_l (kappa / (F L^2)); NaN where a wing has no bound.
    identified : ndarray (n, K) of bool
        Where the wing's envelope identifies the stretch (narrower than one decade, off the cap
        and floor) and the wing's estimate succeeded: only these are data.
    excluded : tuple of str
        Wings whose estimate failed (no stretch of theirs is used).

    Examples
    --------
    >>> import numpy as np
    >>> from wingopt.studies import EnvelopeSet
    >>> es = EnvelopeSet(("a", "b"), np.array([0.25, 0.75]), 0.5,
    ...                  np.array([[1.0, 2.0], [1.0, np.nan]]), np.array([[2.0, 4.0], [3.0, np.nan]]),
    ...                  np.array([[True, True], [True, False]]))
    >>> es.n, es.log_bounds()[0].round(3).tolist()
    (2, [[0.0, 0.301], [0.0, nan]])
    >>> es.subset([1]).names, es.counts().tolist()
    (('b',), [2, 1])
    """

    names: tuple
    s: np.ndarray
    length: float
    lower: np.ndarray
    upper: np.ndarray
    identified: np.ndarray
    excluded: tuple = ()
    info: dict = field(default_factory=dict, compare=False, repr=False)

    def __post_init__(self):
        lo, hi = np.asarray(self.lower, float), np.asarray(self.upper, float)
        ident = np.asarray(self.identified, bool)
        n, K = len(self.names), np.size(self.s)
        if lo.shape != (n, K) or hi.shape != (n, K) or ident.shape != (n, K):
            raise ValueError(
                f"lower, upper and identified must have shape ({n}, {K}) (wings, stretches), got "
                f"{lo.shape}, {hi.shape} and {ident.shape}"
            )
        ok = np.isfinite(lo) & np.isfinite(hi) & (lo > 0) & (hi >= lo)
        object.__setattr__(self, "names", tuple(str(v) for v in self.names))
        object.__setattr__(self, "s", np.asarray(self.s, float))
        object.__setattr__(self, "lower", lo)
        object.__setattr__(self, "upper", hi)
        object.__setattr__(self, "identified", ident & ok)

    @property
    def n(self) -> int:
        """Number of wings."""
        return len(self.names)

    def log_bounds(self) -> tuple[np.ndarray, np.ndarray]:
        """(lo, hi): log10 of the bounds on identified stretches, NaN elsewhere (missing)."""
        with np.errstate(divide="ignore", invalid="ignore"):
            lo = np.where(self.identified, np.log10(self.lower), np.nan)
            hi = np.where(self.identified, np.log10(self.upper), np.nan)
        return lo, hi

    def counts(self) -> np.ndarray:
        """Wings identifying each stretch, shape (K,)."""
        return self.identified.sum(axis=0)

    def subset(self, index) -> EnvelopeSet:
        """The wings at ``index`` (integer positions or a boolean mask)."""
        index = np.asarray(index)
        idx = np.arange(self.n)[index if index.dtype == bool else index.astype(int)]
        names = tuple(self.names[i] for i in idx)
        return EnvelopeSet(
            names,
            self.s,
            self.length,
            self.lower[idx],
            self.upper[idx],
            self.identified[idx],
            tuple(e for e in self.excluded if e in names),
            self.info,
        )


def _envelope_of(item):
    """(Envelope, usable) of an estimate or an envelope; TypeError/ValueError otherwise."""
    if isinstance(item, Envelope):
        return item, True
    if not hasattr(item, "band_kind"):
        raise TypeError(
            f"estimates must hold StiffnessEstimate or Envelope objects, got {type(item).__name__}"
        )
    env = getattr(item, "envelope", None)
    if env is None:
        raise ValueError(
            f"estimates: an estimate has no envelope (band {item.band_kind!r}); {NO_ENVELOPE}"
        )
    return env, bool(item.success)


def _from_envelopes(items, names) -> EnvelopeSet:
    envs, usable = zip(*(_envelope_of(it) for it in items)) if items else ((), ())
    if not envs:
        raise ValueError("estimates: no wings given")
    names = [str(i) for i in range(len(envs))] if names is None else [str(v) for v in names]
    if len(names) != len(envs):
        raise ValueError(f"names must have one name per wing ({len(envs)}), got {len(names)}")
    ref = envs[0]
    L = float(ref.length)
    lo, hi, ident = (np.full((len(envs), ref.s.size), np.nan) for _ in range(3))
    for i, env in enumerate(envs):
        if not np.isclose(float(env.length), L, rtol=1e-6):
            raise ValueError(
                f"estimates: wing {names[i]!r} has envelopes of length {env.length:g} L, the first "
                f"{L:g} L; compare envelopes of one resolution length"
            )
        lo[i], hi[i], ident[i] = env.on(ref.s)
    excluded = tuple(n for n, ok in zip(names, usable) if not ok)
    ident = ident.astype(bool) & np.array(usable)[:, None]
    return EnvelopeSet(tuple(names), ref.s.copy(), L, lo, hi, ident, excluded)


def _batch_length(out) -> float:
    """The resolution length a batch folder's envelopes were made at (its batch.json)."""
    if out is None:
        return RESOLUTION_LENGTH
    path = os.path.join(out, "batch.json")
    if os.path.isfile(path):
        with open(path, encoding="utf-8") as fh:
            params = json.load(fh).get("params", {})
        for key in ("resolution_length", "envelope_length", "length"):
            if params.get(key) is not None:
                return float(params[key])
    return RESOLUTION_LENGTH


def _from_batch(result, length=None) -> EnvelopeSet:
    """The envelope columns of a batch's kappa table (each s carries its stretch's bounds)."""
    wings, kappa = result.wings, result.kappa
    if "band_kind" not in wings.columns or not (wings["band_kind"] == "envelope").any():
        where = f" {result.out}" if result.out else ""
        raise ValueError(f"the batch{where} has no envelopes; {NO_ENVELOPE}")
    L = float(length) if length is not None else _batch_length(result.out)
    n_st = max(int(round(1.0 / L)), 1)
    L = 1.0 / n_st
    centres = (np.arange(n_st) + 0.5) / n_st
    names, rows_lo, rows_hi, rows_id, excluded = [], [], [], [], []
    for _, w in wings.iterrows():
        name = str(w["file"])
        block = kappa[kappa["file"].astype(str) == name]
        names.append(name)
        ok = bool(w["success"]) and w.get("band_kind") == "envelope" and len(block) > 1
        if not ok:
            excluded.append(name)
            nan = np.full(n_st, np.nan)
            rows_lo.append(nan), rows_hi.append(nan), rows_id.append(np.zeros(n_st, bool))
            continue
        s = block["s"].to_numpy(float)
        # the grid point nearest each centre (each s carries its stretch's bounds)
        j = np.abs(s[None, :] - centres[:, None]).argmin(axis=1)
        if np.any(np.abs(s[j] - centres) >= L / 2):
            raise ValueError(
                f"the batch's s grid ({s.size} points) is too coarse for stretches of {L:g} L: "
                "rerun with a finer --grid"
            )
        rows_lo.append(block["band_lo"].to_numpy(float)[j])
        rows_hi.append(block["band_hi"].to_numpy(float)[j])
        rows_id.append(block["identified"].to_numpy(float)[j] > 0.5)
    info = {"source": result.out}
    return EnvelopeSet(
        tuple(names),
        centres,
        L,
        np.array(rows_lo),
        np.array(rows_hi),
        np.array(rows_id),
        tuple(excluded),
        info,
    )


def envelope_set(source, *, names=None, length=None) -> EnvelopeSet:
    """Collect the wings' envelopes of ``source`` on one stretch grid (module docstring).

    Parameters
    ----------
    source : EnvelopeSet, sequence of StiffnessEstimate or Envelope, BatchResult, or path
        A path is a batch output folder (``wings.csv``, ``kappa.csv``, ``batch.json``).
    names : sequence of str, optional
        Wing names for a sequence (default "0", "1", ...); a batch names them by ``file``.
    length : float, optional
        A batch's resolution length (default: its batch.json, else
        :data:`~wingopt.inverse.envelope.RESOLUTION_LENGTH`).

    Returns
    -------
    EnvelopeSet

    Raises
    ------
    ValueError
        No envelope in the source (the message says how to rerun), or mixed resolution lengths.

    Examples
    --------
    >>> import numpy as np
    >>> from wingopt.inverse.envelope import Envelope
    >>> from wingopt.results import Status
    >>> from wingopt.studies import envelope_set
    >>> s = np.array([0.25, 0.75])
    >>> env = Envelope(s, np.array([1.0, 2.0]), np.array([2.0, 30.0]), np.array([1.5, 5.0]), 0.5,
    ...                1e-3, 1e-3, 100.0, 1e-3, np.array([True, False]), True, Status.SUCCESS, "")
    >>> es = envelope_set([env, env], names=["w1", "w2"])
    >>> es.names, es.s.tolist(), es.identified.tolist()
    (('w1', 'w2'), [0.25, 0.75], [[True, False], [True, False]])
    >>> envelope_set([object()])
    Traceback (most recent call last):
    ...
    TypeError: estimates must hold StiffnessEstimate or Envelope objects, got object
    """
    if isinstance(source, EnvelopeSet):
        return source
    if isinstance(source, (str, os.PathLike)):
        folder = os.fspath(source)
        if not os.path.isfile(os.path.join(folder, "wings.csv")):
            raise ValueError(f"source: {folder!r} is not a batch output folder (no wings.csv)")
        return _from_batch(read_batch(folder), length)
    if hasattr(source, "wings") and hasattr(source, "kappa"):
        return _from_batch(source, length)
    if isinstance(source, (list, tuple)):
        return _from_envelopes(list(source), names)
    raise TypeError(
        "source must be a sequence of StiffnessEstimate/Envelope, a BatchResult, an EnvelopeSet "
        f"or a batch folder, got {type(source).__name__}"
    )
