"""Shared helpers of the problem scripts (``problems``).

The scripts in ``problems/`` are importable modules with ``run``, ``plot`` and
``main``; they import this module as ``from problems import _problem_tools as pt``.
Contents: the command-line skeleton (``run_main``, ``say``), CSV writing, shape
measurements the tests assert (inflections, tip, bulge, mirror error), and the
independent references they compare against (from :mod:`wingopt.references`).
"""

from __future__ import annotations

import argparse
import csv
import logging
import os
import sys
from pathlib import Path

import numpy as np
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure
from matplotlib.ticker import FixedFormatter, FixedLocator, NullLocator

from wingopt import _json
from wingopt.references import elliptic_alpha_for_force, elliptic_uniform, shoot

log = logging.getLogger("wingopt.problems")

REPO = Path(__file__).resolve().parents[1]


def wings_dir() -> Path:
    """The shared wing images: ``$WINGOPT_WINGS``, else the first ``shared/wings`` folder above
    the working directory or this package (a checkout next to ``../shared``), else that path
    even if absent -- callers skip cleanly when it does not exist."""
    env = os.environ.get("WINGOPT_WINGS")
    if env:
        return Path(env)
    for start in (Path.cwd(), REPO):
        for parent in (start, *start.parents):
            if (parent / "shared" / "wings").is_dir():
                return parent / "shared" / "wings"
    return REPO.parent / "shared" / "wings"


# ---------------------------------------------------------------------------- CLI skeleton
def parser(name: str, doc: str, segments: int) -> argparse.ArgumentParser:
    """The common ``--out`` / ``--segments`` / ``--quiet`` parser of a problem script."""
    p = argparse.ArgumentParser(prog=name, description=(doc or "").strip().splitlines()[0])
    p.add_argument(
        "--out", default=str(Path("out") / name), help=f"output folder (default out/{name})"
    )
    p.add_argument(
        "--segments", type=int, default=segments, help=f"segments per solve (default {segments})"
    )
    p.add_argument("--progress", action="store_true", help="show a progress bar for series")
    return p


def run_main(name: str, doc: str, segments: int, argv, run, save, plot, report=None) -> int:
    """The whole ``main(argv)`` of a problem script: parse, ``run(args)``, write, report.

    A result with a true ``"skipped"`` (what is missing, e.g. the wing images) writes nothing
    and raises :class:`Skipped` (exit code :data:`SKIPPED`).

    Parameters
    ----------
    run : callable
        ``run(args) -> result`` (args from :func:`parser`).
    save, plot : callable
        ``save(result, out) -> list of paths`` and ``plot(result, out) -> path``.
    report : callable, optional
        ``report(result) -> list of str``: lines printed before the file list.
    """
    args = parser(name, doc, segments).parse_args(argv)
    res = run(args)
    if isinstance(res, dict) and res.get("skipped"):
        reason = res.get("skip_reason") or NEED_IMAGES
        sys.stderr.write(
            f"{name}: skipped: {reason} ({res['skipped']}); the README's "
            "'Wing images' section says where to get them\n"
        )
        raise Skipped(reason, res["skipped"])
    paths = save(res, args.out) + [plot(res, args.out)]
    for line in report(res) if report else []:
        say(line)
    say(f"{name}: wrote {', '.join(str(p) for p in paths)}")
    return 0


#: The exit code of a problem script that could not run for want of its inputs.
SKIPPED = 3
NEED_IMAGES = "need wing images"


class Skipped(SystemExit):
    """A problem script's inputs are missing (the shared wing images): no figure is written.

    A ``SystemExit`` with code :data:`SKIPPED` (3), so ``python -m problems.<name>`` exits
    with it; ``wingopt reproduce`` reports the script as skipped, with ``reason`` (short,
    shared by the scripts that need the same inputs) and ``detail`` (where it looked).
    """

    def __init__(self, reason: str, detail: str = ""):
        super().__init__(SKIPPED)
        self.reason = reason
        self.detail = detail


def say(line: str) -> None:
    """A problem script's command-line report (its ``main`` is a command, not library code)."""
    sys.stdout.write(line + "\n")


def figure(**kwargs) -> Figure:
    """A bare Agg figure (``matplotlib.figure.Figure(**kwargs)``): the object API, so no pyplot
    state and no GUI backend, whatever the session's backend is."""
    fig = Figure(**kwargs)
    FigureCanvasAgg(fig)
    return fig


def subplots(nrows: int = 1, ncols: int = 1, *, figsize=None, layout=None, **kwargs):
    """``(fig, axes)`` as ``pyplot.subplots`` gives them, on a :func:`figure`."""
    fig = figure(figsize=figsize, layout=layout)
    return fig, fig.subplots(nrows, ncols, **kwargs)


def save_figure(fig, out, name: str, dpi: int = 110, **layout) -> Path:
    """Lay out (``tight_layout(**layout)``), write ``out/<name>.png``; returns the path."""
    fig.tight_layout(**layout)
    path = Path(out) / f"{name}.png"
    fig.savefig(path, dpi=dpi)
    return path


def symlog_ticks(ax, linthresh: float) -> None:
    """Readable ticks on a symlog y axis: 0 and +-10^k one step apart (a step of about a quarter
    of the decades shown), starting a step above ``linthresh``: a tick at +-linthresh would put
    its label on top of 0's."""
    lo, hi = ax.get_ylim()
    kmin = int(round(np.log10(linthresh)))
    top = int(np.ceil(np.log10(max(abs(lo), abs(hi), 10.0 * linthresh))))
    step = max(1, int(np.ceil((top - kmin) / 4)))
    ks = list(range(kmin + step, top + 1, step)) or [top]
    ticks = [-(10.0**k) for k in reversed(ks)] + [0.0] + [10.0**k for k in ks]
    ticks = [v for v in ticks if lo <= v <= hi]
    ax.yaxis.set_major_locator(FixedLocator(ticks))
    ax.yaxis.set_major_formatter(
        FixedFormatter(
            [
                "0" if v == 0 else f"${'-' if v < 0 else ''}10^{{{int(round(np.log10(abs(v))))}}}$"
                for v in ticks
            ]
        )
    )
    ax.yaxis.set_minor_locator(NullLocator())
    ax.set_ylim(lo, hi)


def out_dir(out) -> Path:
    path = Path(out)
    path.mkdir(parents=True, exist_ok=True)
    return path


# ---------------------------------------------------------------------------- CSV
def write_shapes_csv(path, shapes, labels: dict[str, list]) -> Path:
    """One long CSV: a row per node of every shape, with per-shape label columns.

    Parameters
    ----------
    path : path-like
    shapes : list of Shape
    labels : dict of str -> list
        Columns constant within a shape (e.g. ``{"force": [...]}``), one entry per shape.
    """
    path = Path(path)
    keys = list(labels)
    with path.open("w", newline="") as fh:
        w = csv.writer(fh)
        w.writerow(["member", *keys, "s", "x", "y", "phi", "kappa"])
        for i, sh in enumerate(shapes):
            lab = [labels[k][i] for k in keys]
            for row in zip(sh.s, sh.x, sh.y, sh.phi, sh.kappa):
                w.writerow([i, *lab, *(f"{v:.10g}" for v in row)])
    return path


def write_table_csv(path, rows: list[dict]) -> Path:
    """A CSV with one row per dict (keys of the first row as the header)."""
    path = Path(path)
    with path.open("w", newline="") as fh:
        w = csv.DictWriter(fh, fieldnames=list(rows[0]))
        w.writeheader()
        for r in rows:
            w.writerow({k: (f"{v:.10g}" if isinstance(v, float) else v) for k, v in r.items()})
    return path


def write_json(path, obj) -> Path:
    """Strict JSON (NaN as null, infinities as strings; see :mod:`wingopt._json`)."""
    return _json.write(path, obj)


# ---------------------------------------------------------------------------- measurements
def curvature(shape) -> np.ndarray:
    """phi'(s) at the segment midpoints, shape (N,)."""
    return np.diff(shape.phi) / np.diff(shape.s)


def inflections(shape, rel_tol: float = 1e-3) -> int:
    """Number of interior sign changes of phi' (ignoring |phi'| below rel_tol * max)."""
    c = curvature(shape)
    c = c[np.abs(c) > rel_tol * np.max(np.abs(c))]
    return int(np.count_nonzero(np.diff(np.sign(c))))


def tip(shape) -> dict:
    """The distal tip: the node farthest from the chord midpoint."""
    d = np.hypot(shape.x - shape.chord / 2, shape.y)
    i = int(np.argmax(d))
    return {"index": i, "s": float(shape.s[i]), "x": float(shape.x[i]), "y": float(shape.y[i])}


def mirror_error(shape) -> float:
    """max |r(s) - M r(L - s)|, M the reflection about the perpendicular bisector of the chord."""
    xr, yr = shape.chord - shape.x[::-1], shape.y[::-1]
    return float(np.max(np.hypot(shape.x - xr, shape.y - yr)))


def posterior_bulge(shape, after_s: float) -> dict:
    """The posterior bulge: the strongest local maximum of the curvature |phi'| for s > after_s.

    With pinned ends and no pressure the margin turns one way only
    (kappa phi' = -F y), so a bulge is a stretch that bends much more sharply than
    its neighbours: an interior local maximum of |phi'|.  Its ``prominence`` is
    the peak |phi'| minus the smallest |phi'| between the distal tip and the peak
    (0 when there is no local maximum behind ``after_s``).

    Returns
    -------
    dict
        ``s`` (arc length of the peak, NaN if none), ``curvature`` and ``prominence``.
    """
    c = np.abs(curvature(shape))
    sm = 0.5 * (shape.s[1:] + shape.s[:-1])
    L = shape.s[-1]
    best = {
        "s": float("nan"),
        "curvature": 0.0,
        "prominence": 0.0,
        "x": float("nan"),
        "y": float("nan"),
    }
    i_tip = min(tip(shape)["index"], c.size - 1)
    inner = np.arange(1, c.size - 1)
    peaks = inner[
        (c[inner] > c[inner - 1])
        & (c[inner] >= c[inner + 1])
        & (sm[inner] > after_s * L)
        & (inner > i_tip)
    ]
    for i in peaks:
        prom = float(c[i] - np.min(c[i_tip : i + 1]))
        if prom > best["prominence"]:
            xm, ym = 0.5 * (shape.x[i] + shape.x[i + 1]), 0.5 * (shape.y[i] + shape.y[i + 1])
            best = {
                "s": float(sm[i]),
                "curvature": float(c[i]),
                "prominence": prom,
                "x": float(xm),
                "y": float(ym),
            }
    return best


def soft_after(stiffness, s_from: float, frac: float = 0.5) -> float:
    """First s > s_from where kappa drops below ``frac`` of its max on [s_from, 1]: the end
    of a peak that starts before s_from."""
    s = np.linspace(s_from, 1.0, 2001)
    k = np.asarray(stiffness(s))
    below = np.nonzero(k < frac * k.max())[0]
    return float(s[below[0]]) if below.size else 1.0


# ---------------------------------------------------------------------------- reference
def reference_pinned(kappa, force: float = 1.0, phi0_hint: float | None = None):
    """Independent pinned-pinned, p = 0 reference via :func:`wingopt.references.shoot`.

    Returns
    -------
    callable
        ``sample(s) -> (x, y, phi)``.
    """
    ref = shoot(kappa, force=force, phi0_hint=phi0_hint)
    if not ref.success:
        raise RuntimeError(f"reference shooting failed: {ref.message}")
    return ref.sample


def max_distance(shape, sample) -> float:
    """max over the nodes of |r(s) - r_ref(s)| (shape on [0, 1])."""
    xr, yr, _ = sample(shape.s / shape.s[-1])
    return float(np.max(np.hypot(shape.x - xr, shape.y - yr)))


def first_integral_residual(shape) -> float:
    return float(shape.residuals.get("first_integral", float("nan")))


# ---------------------------------------------------------------------------- elliptic oracle
def elliptic(force_ratio: float, n: int = 401) -> dict:
    """Closed-form pinned-pinned uniform elastica (first mode) at F/F_cr = ``force_ratio``.

    ``F/F_cr = (2K(m)/pi)^2``, ``x(L) = 2E(m)/K(m) - 1``, ``y_max = sqrt(m)/K(m)``,
    ``m = sin^2(phi0/2)``, all from :mod:`wingopt.reference` (kappa = 1/pi^2, so F_cr = 1).

    Returns
    -------
    dict
        ``m``, ``phi0``, ``chord``, ``y_max`` and arrays ``s, x, y`` of length n (L = 1).
    """
    if not force_ratio > 1.0:
        raise ValueError(f"force_ratio must be > 1 (above buckling), got {force_ratio}")
    kappa = 1.0 / np.pi**2
    phi0 = elliptic_alpha_for_force(force_ratio, kappa)
    sol = elliptic_uniform(phi0, kappa=kappa, n=n)
    return {
        "m": float(sol.m),
        "phi0": float(phi0),
        "chord": float(sol.chord),
        "y_max": float(sol.y_max),
        "s": sol.s,
        "x": sol.x,
        "y": sol.y,
        "source": "wingopt.references.elliptic_uniform",
    }
