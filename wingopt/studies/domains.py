"""Per wing, what its envelope certifies about the paper's domain structure: :func:`domain_structure`.

The paper (Sec. 3.3, Summary): "the bending stiffness exhibits asymmetric peak profiles in the
anterior and posterior domains and takes small values in the distal domain".  From a wing's
envelope (bounds on K_l per stretch) the structure is

- **certified** when some distal stretch j has an anterior stretch i and a posterior stretch k
  with lower_i > upper_j and lower_k > upper_j (every profile that fits the outline is
  stiffer on both flanks than there);
- **refuted** when no choice inside the envelope can make it hold: for every distal stretch j,
  every anterior upper bound or every posterior upper bound is at most lower_j (over every
  stretch of the domains, identified or not: a wide bound is still a bound);
- **undetermined** otherwise.

A certificate uses identified stretches only (the hinge stretches are outside the default
domains).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from wingopt.studies.envelopes import envelope_set

__all__ = ["domain_structure", "DomainStructure", "DOMAINS"]

#: Default domains (stretch centres, margin lengths from the anterior hinge).
DOMAINS = {"anterior": (0.1, 0.4), "distal": (0.4, 0.6), "posterior": (0.6, 0.9)}


@dataclass(frozen=True)
class DomainStructure:
    """Per wing: ``verdicts`` ("certified", "refuted", "undetermined"), the stretch pair that
    certifies (``anterior_s``, ``distal_s``, ``posterior_s``, NaN otherwise), and the counts.

    Examples
    --------
    >>> import numpy as np
    >>> from wingopt.studies import EnvelopeSet, domain_structure
    >>> lo = np.array([[2.0, 1.0, 3.0]])
    >>> es = EnvelopeSet(["w"], [0.25, 0.5, 0.75], 0.25, lo, lo * 1.5, np.ones((1, 3), bool))
    >>> ds = domain_structure(es)
    >>> ds.count("certified"), ds.rows()[0]["posterior_s"]
    (1, 0.75)
    """

    names: tuple
    verdicts: tuple
    anterior_s: np.ndarray
    distal_s: np.ndarray
    posterior_s: np.ndarray
    domains: dict
    message: str

    def count(self, verdict: str) -> int:
        """Wings with this verdict."""
        return sum(v == verdict for v in self.verdicts)

    def rows(self) -> list[dict]:
        """One dict per wing."""
        return [
            {
                "wing": n,
                "verdict": v,
                "anterior_s": float(a),
                "distal_s": float(d),
                "posterior_s": float(p),
            }
            for n, v, a, d, p in zip(
                self.names, self.verdicts, self.anterior_s, self.distal_s, self.posterior_s
            )
        ]


def domain_structure(estimates, *, domains=None, names=None) -> DomainStructure:
    """Whether each wing's envelope certifies stiff anterior and posterior flanks around a soft
    distal stretch (module docstring).

    Examples
    --------
    >>> import numpy as np
    >>> from wingopt.studies import EnvelopeSet, domain_structure
    >>> s = np.array([0.25, 0.5, 0.75])
    >>> lo = np.array([[2.0, 1.0, 3.0], [1.0, 1.0, 1.0], [1.0, 5.0, 1.0]])
    >>> es = EnvelopeSet(["peaks", "flat", "inverted"], s, 0.25, lo, lo * 1.5, np.ones((3, 3), bool))
    >>> ds = domain_structure(es)
    >>> ds.verdicts, ds.distal_s.tolist()[0]
    (('certified', 'undetermined', 'refuted'), 0.5)
    """
    es = envelope_set(estimates, names=names)
    dom = dict(DOMAINS if domains is None else domains)
    for key in ("anterior", "distal", "posterior"):
        if key not in dom or len(dom[key]) != 2:
            raise ValueError(f"domains must give (start, stop) for {key!r}, got {domains!r}")
    inside = {
        k: (es.s >= v[0] - 1e-9)
        & (es.s <= v[1] + 1e-9)
        & ~((k != "distal") & (es.s >= dom["distal"][0] + 1e-9) & (es.s <= dom["distal"][1] - 1e-9))
        for k, v in dom.items()
    }
    verdicts, sa, sd, sp = [], [], [], []
    for i in range(es.n):
        ok = es.identified[i]
        lo, hi = es.lower[i], es.upper[i]
        bounded = np.isfinite(lo) & np.isfinite(hi)
        a, d, p = (np.nonzero(inside[k] & ok)[0] for k in ("anterior", "distal", "posterior"))
        best = None
        for j in d:  # certified: on identified stretches only
            ia = a[lo[a] > hi[j]]
            ip = p[lo[p] > hi[j]]
            if ia.size and ip.size:
                best = (ia[np.argmax(lo[ia])], j, ip[np.argmax(lo[ip])])
                break
        # refuted: no choice inside any stretch's bounds (identified or not: a wide bound is
        # still a bound) makes both flanks stiffer than some distal stretch
        A, D, P = (np.nonzero(inside[k] & bounded)[0] for k in ("anterior", "distal", "posterior"))
        refuted = bool(A.size and D.size and P.size) and not any(
            np.any(hi[A] > lo[j]) and np.any(hi[P] > lo[j]) for j in D
        )
        if best is not None:
            verdicts.append("certified")
            sa.append(es.s[best[0]]), sd.append(es.s[best[1]]), sp.append(es.s[best[2]])
        else:
            verdicts.append("refuted" if refuted else "undetermined")
            sa.append(np.nan), sd.append(np.nan), sp.append(np.nan)
    counts = {v: verdicts.count(v) for v in ("certified", "refuted", "undetermined")}
    msg = (
        f"domain structure (anterior {dom['anterior']}, distal {dom['distal']}, posterior "
        f"{dom['posterior']}): certified on {counts['certified']} of {es.n} wings, refuted on "
        f"{counts['refuted']}, undetermined on {counts['undetermined']}"
    )
    return DomainStructure(
        es.names, tuple(verdicts), np.array(sa), np.array(sd), np.array(sp), dom, msg
    )
