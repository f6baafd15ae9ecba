"""Drawing a bifurcation diagram: stable branches solid, unstable dashed, special points marked.

:meth:`wingopt.Diagram.plot` prepares the numbers (one measure per traced
point, the special points, the inset shapes) and :func:`draw_diagram` draws
them; this module knows nothing of the tracer.
"""

from __future__ import annotations

import os

import matplotlib
import matplotlib.pyplot as plt  # the backend is chosen at the first figure (see _plot_axes)

__all__ = ["draw_diagram", "draw_inset", "branch_color", "LABELS"]

#: axis labels of the parameters and measures
LABELS = {
    "force": "F",
    "chord": "chord d",
    "pressure": "p",
    "stiffness_factor": "stiffness factor c",
    "phi0": r"$\phi(0)$ (deg)",
    "area": "area A",
    "action": "action S",
    "max_height": "max y",
    "bending_energy": "bending energy",
}

_MARKERS = {"fold": ("o", "k"), "bifurcation": ("s", "r")}


def draw_diagram(
    branches,
    points,
    insets,
    *,
    parameter: str,
    measure: str,
    ax=None,
    path=None,
    title=None,
    reverse: bool = False,
):
    """Draw a diagram's branches, special points and insets.

    Parameters
    ----------
    branches : list of (int, str, ndarray, ndarray, ndarray)
        (index, label, parameter values (n,), measure (n,), stable (n,) bool) per branch.
    points : dict
        kind (``"fold"``, ``"bifurcation"``) -> (parameter values, measures).
    insets : list of (Shape, float, float)
        (shape, parameter value, measure) of each inset, drawn along the top.
    parameter, measure : str
        Names for the axis labels (:data:`LABELS`).
    ax : matplotlib Axes, optional
        Draw there (else on a new figure).
    path : str or Path, optional
        Save the figure there (PNG; the Agg backend when only saving and none is set).
    title : str, optional
    reverse : bool
        Run the x axis from high to low (a diagram over a reversed range, start > stop).

    Returns
    -------
    matplotlib Axes

    Examples
    --------
    One stable and one unstable branch meeting at a fold, on arrays made on the spot:

    >>> import numpy as np
    >>> v = np.linspace(0.0, 1.0, 21)
    >>> branches = [(0, "wing", v, np.sqrt(v), np.ones(21, bool)), (1, "wing", v, -np.sqrt(v), np.zeros(21, bool))]
    >>> ax = draw_diagram(branches, {"fold": ([0.0], [0.0])}, [], parameter="force", measure="area")
    >>> ax.get_xlabel(), ax.get_ylabel()
    ('F', 'area A')
    >>> [line.get_linestyle() for line in ax.lines if len(line.get_xdata())]    # unstable dashed
    ['-', '--', 'None']
    >>> [t.get_text() for t in ax.get_legend().get_texts()]
    ['0: wing', '1: wing', 'folds', 'stable', 'unstable']
    >>> plt.close(ax.figure)
    """
    plt, fig, ax = _plot_axes(ax, path)
    for k, label, values, m, stable in branches:
        _plot_branch(ax, k, label, values, m, stable, branch_color(k, len(branches)))
    for kind, (values, m) in points.items():
        if len(values):
            mk, col = _MARKERS[kind]
            ax.plot(
                values, m, mk, color=col, mfc="none", ms=7, mew=1.5, label=kind + "s", ls="none"
            )
    _plot_labels(ax, parameter, measure, title, outside=fig is not None)
    if reverse:
        ax.set_xlim(max(ax.get_xlim()), min(ax.get_xlim()))
    for j, (sh, v, m) in enumerate(insets):
        _plot_inset(ax, sh, v, m, j, max(len(insets), 4), parameter)
    if path is not None:
        (fig or ax.figure).tight_layout()
        (fig or ax.figure).savefig(path, dpi=120)
        if fig is not None:
            plt.close(fig)
    return ax


def branch_color(k: int, n: int):
    """The colour of branch ``k`` of ``n``: tab10's ten, then (beyond ten branches) tab20's light
    shades, so that no two of up to twenty branches share a colour.

    Examples
    --------
    >>> from wingopt.plotting.diagram import branch_color
    >>> len({branch_color(k, 20) for k in range(20)})
    20
    >>> branch_color(12, 15) == branch_color(2, 15)     # beyond ten: a lighter shade, not a repeat
    False
    """
    if n <= 10:
        return plt.get_cmap("tab10")(k % 10)
    return plt.get_cmap("tab20")((2 * k + (k // 10) % 2) % 20)


def _plot_axes(ax, path):
    """(pyplot, the figure made here or None, axes): a new figure unless ``ax`` is given (Agg when only saving)."""
    if ax is None and path is not None and "MPLBACKEND" not in os.environ:
        matplotlib.use("Agg")
    fig = None
    if ax is None:
        fig, ax = plt.subplots(figsize=(8.5, 4.8))
    return plt, fig, ax


def _plot_branch(ax, k: int, label: str, v, m, st, col):
    """Draw branch ``k`` in colour ``col``: one line per run of equal stability (stable solid, unstable
    dashed); its legend entry is a solid line of its colour (the styles have entries of their own)."""
    ax.plot([], [], "-", color=col, lw=1.6, label=f"{k}: {label}")
    start = 0
    for i in range(1, len(v) + 1):
        if i == len(v) or st[i] != st[start]:
            j = min(i + 1, len(v))
            ax.plot(
                v[start:j],
                m[start:j],
                "-" if st[start] else "--",
                color=col,
                lw=1.6 if st[start] else 1.1,
            )
            start = i


def _plot_labels(ax, parameter: str, measure: str, title, outside: bool = False):
    """Axis labels, the stable / unstable legend entries, the legend and the title; the legend
    right of the axes when ``outside`` (a figure of its own: inside, it would cover branches)."""
    ax.set_xlabel(LABELS.get(parameter, parameter))
    ax.set_ylabel(LABELS.get(measure, measure))
    ax.plot([], [], "k-", label="stable")
    ax.plot([], [], "k--", lw=1.1, label="unstable")
    if outside:
        n = len(ax.get_legend_handles_labels()[1])
        ax.legend(
            fontsize=7,
            frameon=False,
            loc="upper left",
            bbox_to_anchor=(1.01, 1.0),
            borderaxespad=0.0,
            ncol=1 if n <= 22 else 2,
        )
    else:
        ax.legend(fontsize=7, frameon=False, loc="best", ncol=2)
    if title:
        ax.set_title(title, fontsize=10)


def _plot_inset(ax, sh, v: float, m: float, j: int, n: int, parameter: str):
    """Draw shape ``sh`` (at parameter ``v``, measure ``m``) as inset j of n along the top, linked to its point."""
    box = [0.02 + j * 0.96 / n, 0.74, 0.8 / n, 0.24]
    draw_inset(ax, sh, v, m, box, f"{LABELS.get(parameter, parameter)}={v:.3g}")


def draw_inset(ax, shape, value: float, measure: float, box, title: str, *, fontsize: float = 6):
    """Draw ``shape``'s margin in an inset of ``ax`` at ``box`` (axes fraction: left, bottom,
    width, height), to scale, solid if stable and dashed if not, with its chord dotted, and a
    thin line from the inset down to its point ``(value, measure)`` of the diagram.

    Returns
    -------
    matplotlib Axes
        The inset.

    Examples
    --------
    >>> import wingopt
    >>> from wingopt.plotting.diagram import draw_inset
    >>> import matplotlib.figure
    >>> ax = matplotlib.figure.Figure().add_subplot()
    >>> sh = wingopt.solve(wingopt.Scene(stiffness=wingopt.Stiffness.constant(0.1)), segments=40)
    >>> ia = draw_inset(ax, sh, 1.0, sh.area, [0.1, 0.6, 0.3, 0.3], "F = 1")
    >>> ia.get_title(), ia.get_aspect(), [line.get_linestyle() for line in ia.lines]
    ('F = 1', 1.0, ['-', ':'])
    """
    ia = ax.inset_axes(box)
    ia.plot(shape.x, shape.y, "-" if shape.stable else "--", color="k", lw=1.2)
    ia.plot([0, shape.chord], [0, 0], ":", color="0.5", lw=0.8)
    ia.set_aspect("equal", adjustable="datalim")
    ia.set_xticks([])
    ia.set_yticks([])
    ia.set_title(title, fontsize=fontsize, pad=1 if fontsize <= 6 else 2)
    ax.annotate(
        "",
        xy=(value, measure),
        xytext=(box[0] + box[2] / 2, box[1]),
        textcoords="axes fraction",
        arrowprops=dict(arrowstyle="-", color="0.6", lw=0.6),
    )
    return ia
