"""Figures of the population studies: :func:`plot_comparison` and :func:`plot_common`.

Matplotlib's object interface (no pyplot): the figures are drawn off screen and saved as PNG.
This module is imported by :mod:`wingopt.studies`, never by ``import wingopt`` itself.
"""

from __future__ import annotations

import numpy as np
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure

__all__ = ["plot_comparison", "plot_common", "save"]

COLORS = ("tab:blue", "tab:orange", "tab:green", "tab:red", "tab:purple", "tab:brown")


def save(fig, path, dpi: int = 110):
    """Save ``fig`` as PNG at ``path`` (when given) and return it."""
    if path is not None:
        FigureCanvasAgg(fig)
        fig.savefig(path, dpi=dpi)
    return fig


def _wings(ax, s, lo, hi, present, in_b, labels, length):
    """Each wing's interval per stretch (small horizontal offsets), and each group's mean."""
    half = 0.42 * length
    for g, (mask, color) in enumerate(((~in_b, COLORS[0]), (in_b, COLORS[1]))):
        idx = np.nonzero(mask)[0]
        offs = (
            np.linspace(-half, 0, max(idx.size, 1))
            if g == 0
            else np.linspace(0, half, max(idx.size, 1))
        )
        for j, i in enumerate(idx):
            ok = present[i]
            ax.vlines(s[ok] + offs[j], lo[i, ok], hi[i, ok], color=color, lw=1.0, alpha=0.55)
        m = present[idx]
        cnt = m.sum(axis=0)
        first = True
        for k in np.nonzero(cnt > 0)[0]:
            mlo = float(np.mean(lo[idx, k][m[:, k]]))
            mhi = float(np.mean(hi[idx, k][m[:, k]]))
            ax.fill_between(
                [s[k] - length / 2, s[k] + length / 2],
                [mlo, mlo],
                [mhi, mhi],
                color=color,
                alpha=0.18,
                lw=0,
                label=f"{labels[g]} ({idx.size} wings): each wing; group mean (band)"
                if first
                else None,
            )
            first = False


def plot_comparison(comparisons, path=None, *, title=None):
    """One row per comparison: left the difference per stretch (thick: over every choice inside
    the envelopes; thin: the simultaneous interval; red stars: significant), right each group's
    log10 K_l (or its profile) with every wing's envelope."""
    comps = comparisons if isinstance(comparisons, (list, tuple)) else [comparisons]
    fig = Figure(figsize=(11, 3.6 * len(comps)), layout="constrained")
    axes = fig.subplots(len(comps), 2, squeeze=False)
    for row, c in zip(axes, comps):
        ax, bx = row
        t = c.tested
        ax.axhline(0, color="0.5", lw=0.8)
        ax.vlines(
            c.s[t],
            c.lower[t],
            c.upper[t],
            color="k",
            lw=1.0,
            label=f"simultaneous {1 - c.alpha:.0%} interval",
        )
        ax.vlines(
            c.s[t],
            c.difference_range[0, t],
            c.difference_range[1, t],
            color="tab:blue",
            lw=5,
            alpha=0.6,
            label="difference over the envelopes",
        )
        sig = c.significant
        if sig.any():
            top = np.nanmax(np.abs(np.r_[c.lower[t], c.upper[t]]))
            ax.plot(
                c.s[sig],
                np.full(sig.sum(), 1.08 * top),
                "*",
                color="tab:red",
                ms=10,
                label="significant",
            )
        for k in np.nonzero(~t)[0]:
            ax.axvspan(c.s[k] - c.length / 2, c.s[k] + c.length / 2, color="0.9", lw=0)
        ax.set_xlim(0, 1)
        ax.set_xlabel("s / L")
        ax.set_ylabel(f"log10 K_l: {c.labels[1]} / {c.labels[0]} [decades]")
        ax.set_title(
            f"{c.labels[1]} vs {c.labels[0]} ({'profile' if c.profile else 'level'}): "
            f"{int(sig.sum())} of {int(t.sum())} stretches differ\n(family-wise alpha {c.alpha:g}; "
            "grey: untested)",
            fontsize=9,
        )
        ax.legend(fontsize=7, loc="lower left", frameon=False)
        d = c.data
        _wings(bx, c.s, d["lo"], d["hi"], d["present"], d["in_b"], c.labels, c.length)
        bx.set_xlim(0, 1)
        bx.set_xlabel("s / L")
        bx.set_ylabel("log10 K_l minus the wing's level" if c.profile else "log10 K_l / (F L^2)")
        bx.set_title(
            f"each wing's envelope on the tested stretches\n(l = {c.length:.2g} L; identified only)",
            fontsize=9,
        )
        bx.legend(fontsize=7, loc="best", frameon=False)
    if title:
        fig.suptitle(title, fontsize=10)
    return save(fig, path)


def plot_common(cp, path=None, *, title=None):
    """The wings' envelopes (members blue, the others orange, each shifted by its offset when
    ``profile``), the band of shared profiles and the min-max profile; departures marked."""
    fig = Figure(figsize=(8, 4.2), layout="constrained")
    ax = fig.add_subplot()
    lo, hi, present = cp.data["lo"], cp.data["hi"], cp.data["present"]
    off = cp.data.get("plot_offsets", cp.offsets) if cp.profile else np.zeros(lo.shape[0])
    members = set(cp.members)
    n = lo.shape[0]
    w = 0.4 * cp.length
    shifts = np.linspace(-w, w, max(n, 1))
    for i, name in enumerate(cp.names):
        ok = present[i]
        color = COLORS[0] if name in members else COLORS[1]
        ax.vlines(
            cp.s[ok] + shifts[i],
            lo[i, ok] - off[i],
            hi[i, ok] - off[i],
            color=color,
            lw=1.0,
            alpha=0.6,
        )
    ax.plot(
        [],
        [],
        color=COLORS[0],
        label=f"members ({len(members)} of {n}): envelope" + (" - offset" if cp.profile else ""),
    )
    ax.plot([], [], color=COLORS[1], label="the others")
    b = cp.band
    ok = np.isfinite(b[0])
    for j, k in enumerate(np.nonzero(ok)[0]):  # one box per stretch (NaN neighbours elsewhere)
        ax.fill_between(
            [cp.s[k] - cp.length / 2, cp.s[k] + cp.length / 2],
            [b[0][k]] * 2,
            [b[1][k]] * 2,
            color="tab:green",
            alpha=0.25,
            lw=0,
            label="band of profiles shared by the members" if j == 0 else None,
        )
    g = cp.shared - (
        np.nanmean(cp.shared[ok])  # the band's gauge: mean over the members' stretches 0
        if cp.profile and ok.any()
        else 0.0
    )
    ax.step(
        np.r_[cp.s - cp.length / 2, cp.s[-1] + cp.length / 2],
        np.r_[g, g[-1]],
        where="post",
        color="k",
        lw=1.0,
        label=f"min-max profile of all wings (spread {cp.spread:.3f} dec)",
    )
    for d in cp.departures:
        ax.axvline(d["s"], color=COLORS[1], lw=0.5, ls=":")
    ax.set_xlim(0, 1)
    ax.set_xlabel("s / L")
    ax.set_ylabel("log10 K_l" + (" (wing offsets removed)" if cp.profile else " / (F L^2)"))
    ax.set_title(
        title
        or f"common profile: {len(members)} of {n} wings share one with no widening; "
        f"all share one within {cp.spread:.3f} decade",
        fontsize=9,
    )
    ax.legend(fontsize=7, frameon=False, loc="best")
    return save(fig, path)
