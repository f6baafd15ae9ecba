"""The envelope of kappa's local harmonic mean (:class:`wingopt.inverse.envelope.Envelope`) on axes."""

from __future__ import annotations

import numpy as np

__all__ = ["draw_envelope"]


def draw_envelope(
    ax, env, *, label: bool = True, color="tab:green", grey="0.6", estimate: bool = True
) -> None:
    """An :class:`~wingopt.inverse.envelope.Envelope` on kappa axes: one shaded box per stretch
    (its lower to upper bound over the stretch), identified stretches in ``color`` and with a
    bar along the bottom, the others grey and hatched (undetermined)."""
    half = env.length / 2
    seen = set()
    for c, lo, hi, ok in zip(env.s, env.lower, env.upper, env.identified):
        kind = "identified" if ok else "undetermined"
        lab = None
        if label and kind not in seen:
            seen.add(kind)
            lab = (
                f"envelope of K_l, l = {env.length:.2g} L: identified"
                if ok
                else "envelope: undetermined (> 1 decade, or at the cap/floor)"
            )
        ax.fill_between(
            [c - half, c + half],
            [lo, lo],
            [hi, hi],
            step=None,
            lw=0.6,
            facecolor=color if ok else grey,
            alpha=0.3 if ok else 0.22,
            edgecolor=color if ok else grey,
            hatch=None if ok else "//",
            label=lab,
        )
        if ok:
            ax.plot(
                [c - half * 0.9, c + half * 0.9],
                [0.015, 0.015],
                color=color,
                lw=3,
                transform=ax.get_xaxis_transform(),
                solid_capstyle="butt",
            )
    if estimate:
        ax.step(
            np.r_[env.s - half, env.s[-1] + half],
            np.r_[env.estimate, env.estimate[-1]],
            where="post",
            color="k",
            lw=0.8,
            ls="--",
            label="K_l of the estimate" if label else None,
        )
