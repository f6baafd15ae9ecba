"""``wingopt infer``: stiffness inference from a wing image or a contour CSV.

Writes into ``--out`` (default ``out/infer/<input stem>``):

- ``kappa.csv``       -- s, kappa/(F L^2), band_lo, band_hi, identified, kappa/F in input units^2
  (``identified`` 1/0 on the envelope's stretches, computed by default with the shape method;
  the band columns NaN with ``--band none``, ``identified`` NaN with a bootstrap band);
- ``margin.csv``      -- the extracted margin in input coordinates, hinge to hinge (x, y);
- ``rebuilt.csv``     -- the rebuilt margin in input coordinates (x, y);
- ``contour.png``     -- the image (or points) with outline, margin, hinge points and chord;
- ``kappa.png``       -- kappa(s) with its band, if asked for (``--band``; the envelope as a shaded
  bound per stretch, the identified stretches marked);
- ``rebuilt.png``     -- the rebuilt margin over the input;
- ``junctions.csv``   -- with ``--tps`` and ``--junctions``: landmark, s (s/L in ``margin.csv``
  of the landmark's nearest margin point), distance (landmark to margin, input units) and
  s_kappa (the same point's s/L on the smoothed margin ``kappa.csv`` is given on);
- ``tension.csv``     -- the total-pressure sweep, and ``summary.json`` with ``success``,
  ``status``, ``message``, ``rebuild_error``, ``equilibrium_error`` and the intervals.

When the estimate fails its own check the command prints ``FAILED: <reason>``,
titles every PNG with it, and exits 1.
"""

from __future__ import annotations

import argparse
import logging
import os
import sys
import textwrap
import warnings

import numpy as np
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure

from wingopt.imaging.frame import with_frame_check
from wingopt.imaging.margin import load_margin
from wingopt.imaging.smoothing import IMAGE_MIN_WIDTH
from wingopt.inverse import infer_stiffness, tension_study
from wingopt.inverse.envelope import RESOLUTION_LENGTH
from wingopt.inverse.features import band_columns
from wingopt.inverse.junctions import junction_table, parse_numbers
from wingopt.io.tps import LandmarkHinge, find_record, read_tps, to_pixels
from wingopt.plotting.envelope import draw_envelope

from .. import _json
from .._lazy import LazyModule
from .args import (
    BAND_LIMIT,
    add_landmark_options,
    add_out_option,
    band_request,
    command_logging,
    command_parser,
    error,
    index_pair,
    point,
    resolve_landmark_options,
    say,
)

__all__ = [
    "infer_main",
    "build_parser",
    "run_inference",
    "write_table",
    "interval_json",
    "interval_text",
]

#: the batch QC helpers, for the kappa axis of a figure without an envelope (:func:`_log_axis`)
_qc = LazyModule("wingopt.batch.qc")
log = logging.getLogger(__name__)


def build_parser() -> argparse.ArgumentParser:
    p = command_parser(
        "infer",
        "Infer the margin bending stiffness kappa(s)/(F L^2) from one wing image "
        "(PNG/JPEG/TIFF) or a CSV of x, y points.  For a folder of wings use wingopt batch.",
    )
    p.add_argument("input", help="image or CSV (open margin hinge to hinge, or a closed outline)")
    p.add_argument(
        "--hinge",
        nargs=2,
        type=point,
        metavar=("X0,Y0", "X1,Y1"),
        help="anterior and posterior hinge points in pixel/input coordinates "
        "(default: the narrowest section near the base)",
    )
    add_landmark_options(p)
    p.add_argument(
        "--max-rebuild-error",
        type=float,
        default=0.02,
        help="rebuild distance (fraction of L) above which the estimate fails (default 0.02)",
    )
    p.add_argument(
        "--pressure",
        type=float,
        default=0.0,
        help="blade pressure p L / F (p > 0 pushes outward; p < 0 is tension)",
    )
    p.add_argument(
        "--method",
        choices=("shape", "output", "lsq", "paper", "closed"),
        default="shape",
        help="inference method (default: shape, the shape-space fit)",
    )
    p.add_argument(
        "--smoothing",
        default="gcv",
        help="'gcv', 'noise' or a window in margin lengths (default gcv; for "
        "images the automatic window is at least 0.08 L)",
    )
    p.add_argument(
        "--band",
        type=band_request,
        default="auto",
        help="a band on kappa: 'auto' (default: the envelope with method shape, none with "
        "the others), 'envelope' (bounds on kappa's harmonic mean over stretches of "
        "--resolution-length, over every profile that fits; the identified stretches), "
        "'none' (or 0), or N bootstrap replicates of the estimate's own method "
        "(2 .. 10000; 'bootstrap' for the default count)",
    )
    p.add_argument(
        "--resolution-length",
        type=float,
        default=None,
        metavar="L",
        help="the envelope's resolution length (margin lengths, default 0.1)",
    )
    p.add_argument(
        "--mask",
        default="auto",
        choices=("auto", "binary", "texture", "mask", "dark", "bright"),
        help="segmentation method for images (default auto)",
    )
    add_out_option(p, "out/infer/<input stem>")
    p.epilog = BAND_LIMIT
    return p


def _hinge(hinge, tps, numbers):
    if tps is None:
        return hinge
    if hinge is not None:
        raise ValueError("give either --hinge or --tps, not both")
    try:
        pair = index_pair(numbers)
    except argparse.ArgumentTypeError as exc:
        raise ValueError(f"hinge landmarks: {exc}") from None
    return LandmarkHinge(tps, pair)


def _landmark_pixels(tps, path, info):
    """The TPS record of ``path``, its landmarks in the margin's coordinates (images: pixel
    column, row; tpsDig's y runs up from the image bottom)."""
    rec = find_record(read_tps(tps), path)
    if info.get("image") is not None:
        return to_pixels(rec.landmarks, np.shape(info["image"])[0], y_up=True)
    return np.asarray(rec.landmarks, float)


def run_inference(
    path,
    *,
    hinge=None,
    tps=None,
    hinge_landmarks=(6, 12),
    junctions=None,
    pressure=0.0,
    method="shape",
    smoothing="gcv",
    band="auto",
    mask="auto",
    out=None,
    max_rebuild_error=0.02,
    landmarks=None,
    landmark_numbers=None,
    resolution_length=None,
):
    """Run the whole pipeline and write the outputs; returns a summary dict.

    ``tps`` is the TPS landmarks file (the hinge cut from ``hinge_landmarks``; with
    ``junctions``, e.g. ``"1,2,3,4"``, those landmarks go to ``junctions.csv``).
    ``landmarks`` and ``landmark_numbers`` are the deprecated names of ``tps`` and
    ``hinge_landmarks``.
    """
    if landmarks is not None:
        warnings.warn(
            "run_inference(landmarks=FILE) is deprecated; use tps=FILE",
            DeprecationWarning,
            stacklevel=2,
        )
        if tps is not None and tps != landmarks:
            raise ValueError("landmarks and tps name different files; give tps only")
        tps = landmarks
    if landmark_numbers is not None:
        warnings.warn(
            "run_inference(landmark_numbers=...) is deprecated; use hinge_landmarks=",
            DeprecationWarning,
            stacklevel=2,
        )
        hinge_landmarks = landmark_numbers
    if junctions is not None:
        if tps is None:
            raise ValueError("junctions needs tps (the TPS file holding the landmarks)")
        junctions = parse_numbers(junctions, name="junctions")
    pts, info = load_margin(path, _hinge(hinge, tps, hinge_landmarks), mask_method=mask)
    try:
        sm = float(smoothing)
    except (TypeError, ValueError):
        sm = smoothing
    floor = IMAGE_MIN_WIDTH if info["kind"] == "image" else 0.0
    est = infer_stiffness(
        pts,
        pressure=pressure,
        method=method,
        smoothing=sm,
        band=band,
        min_width=floor,
        max_rebuild_error=max_rebuild_error,
        resolution_length=RESOLUTION_LENGTH if resolution_length is None else resolution_length,
    )
    est = with_frame_check(est, info)  # TRUNCATED when the frame cuts the wing
    study = tension_study(est.geometry, np.linspace(-0.4, 0.4, 41))
    if out is None:
        out = os.path.join("out", "infer", os.path.splitext(os.path.basename(path))[0])
    os.makedirs(out, exist_ok=True)
    k_in = est.kappa_in_input_units()
    band_lo, band_hi, ident = band_columns(est, est.s)
    write_table(
        os.path.join(out, "kappa.csv"),
        {
            "s": est.s,
            "kappa": est.kappa,
            "band_lo": band_lo,
            "band_hi": band_hi,
            "identified": ident,
            "kappa_input": k_in,
        },
    )
    write_table(os.path.join(out, "margin.csv"), {"x": pts[:, 0], "y": pts[:, 1]})
    if est.rebuilt is not None:
        write_table(
            os.path.join(out, "rebuilt.csv"), {"x": est.rebuilt[:, 0], "y": est.rebuilt[:, 1]}
        )
    write_table(
        os.path.join(out, "tension.csv"),
        {
            "total_pressure": study.totals,
            "violation": study.violation,
            "min_kappa_closed": study.min_kappa,
            "lsq_misfit": study.lsq_misfit,
        },
    )
    jrows = None
    if junctions is not None:
        jrows = junction_table(pts, est, _landmark_pixels(tps, path, info), junctions)
        with open(os.path.join(out, "junctions.csv"), "w", encoding="utf-8") as fh:
            fh.write("landmark,s,distance,s_kappa\n")
            fh.writelines(f"{n},{s:.6f},{d:.4f},{sk:.6f}\n" for n, s, d, sk in jrows)
    summary = {
        "input": os.path.abspath(path),
        "kind": info["kind"],
        "method": est.method,
        "success": bool(est.success),
        "status": est.status.name,
        "message": est.message,
        "rebuild_error": est.rebuild_error,
        "max_rebuild_error": est.max_rebuild_error,
        "equilibrium_error": est.equilibrium_error,
        "moment_residual": est.residual,
        "branch": est.branch,
        "stable": est.stable,
        "band_kind": est.band_kind,
        "envelope": _envelope_summary(est.envelope),
        "pressure": est.pressure,
        "total_pressure": est.total_pressure,
        "margin_length_input_units": est.length,
        "chord": est.chord,
        "smoothing_window": est.geometry.width,
        "smoothing_rule": est.geometry.rule,
        "noise": est.geometry.noise,
        "wall_time_fit": est.wall_time,
        "tension_interval": interval_json(study.interval),
        "tension_interval_strict": interval_json(study.strict_interval),
        "tension_interval_lsq_check": interval_json(study.lsq_interval),
        "tension_tolerance": study.tolerance,
        "violation_at_zero": study.floor,
        "mask_method": info.get("mask_method"),
        "hinge_rule": info.get("rule"),
        "truncated": info.get("truncated"),
        "hinge": None if info.get("hinge") is None else np.asarray(info["hinge"]).tolist(),
        "junctions": None
        if jrows is None
        else [{"landmark": n, "s": s, "distance": d, "s_kappa": sk} for n, s, d, sk in jrows],
    }
    _json.write(os.path.join(out, "summary.json"), summary)  # strict: NaN null, inf "Infinity"
    _plots(out, pts, info, est, study, jrows)
    return summary


def write_table(path, columns: dict) -> str:
    """A CSV of equal-length numeric columns: a header line, numbers as ``repr`` writes them,
    and a missing value (NaN) as an empty field -- as ``wingopt batch`` writes its tables
    (pandas and numpy read an empty field as NaN).

    Examples
    --------
    >>> import os, tempfile
    >>> path = write_table(os.path.join(tempfile.mkdtemp(), "t.csv"), {"s": [0.0, 0.5],
    ...                    "band_lo": [float("nan"), 1.25]})
    >>> print(open(path).read(), end="")
    s,band_lo
    0.0,
    0.5,1.25
    """
    names = list(columns)
    data = np.column_stack([np.asarray(columns[n], dtype=float) for n in names])
    with open(path, "w", encoding="utf-8") as fh:
        fh.write(",".join(names) + "\n")
        for row in data.tolist():
            fh.write(",".join("" if v != v else repr(v) for v in row) + "\n")
    return path


def interval_json(interval):
    """An interval as ``summary.json`` writes it: ``[lo, hi]`` numbers, ``null`` for an unbounded
    end (-inf or inf), and ``null`` for the whole interval when it is empty (NaN ends).

    Examples
    --------
    >>> interval_json((float("-inf"), 0.25)), interval_json((float("nan"),) * 2)
    ([None, 0.25], None)
    """
    lo, hi = (float(v) for v in interval)
    if np.isnan(lo) or np.isnan(hi):
        return None
    return [None if np.isinf(v) else v for v in (lo, hi)]


def interval_text(interval) -> str:
    """An interval for a person: ``[-inf, 0.25]``, or ``empty``.

    Examples
    --------
    >>> interval_text((float("-inf"), 0.25)), interval_text((float("nan"),) * 2)
    ('[-inf, 0.25]', 'empty')
    """
    lo, hi = (float(v) for v in interval)
    if np.isnan(lo) or np.isnan(hi):
        return "empty"
    return f"[{lo:.4g}, {hi:.4g}]"


def _envelope_summary(env):
    """The envelope in ``summary.json`` (None without one): its stretches, bounds and checks."""
    if env is None:
        return None
    return {
        "length": env.length,
        "s": env.s,
        "lower": env.lower,
        "upper": env.upper,
        "estimate": env.estimate,
        "identified": env.identified,
        "width_decades": env.width,
        "identified_fraction": float(np.mean(env.identified)),
        "misfit_admissible": env.misfit_admissible,
        "misfit_floor": env.misfit_floor,
        "kappa_max": env.kappa_max,
        "kappa_min": env.kappa_min,
        "success": bool(env.success),
        "status": env.status,
        "message": env.message,
    }


def _verdict(est) -> str:
    """The title line every figure carries: the outcome, first."""
    if est.success:
        return f"{est.status.name}: rebuild {est.rebuild_error:.2%} of L"
    return f"FAILED ({est.status.name}): {est.message}"


#: PNG settings of the three figures: 110 dpi; zlib level 1 (lossless like the default 6,
#: several times faster to encode, files about as large: the figures are mostly flat colour).
_DPI = 110
_PNG = {"compress_level": 1}
#: The titles' height in axes fraction, given (the top of the axes, where matplotlib's automatic
#: placement puts them on these figures: no tick labels or offset text above the axes), so
#: that a draw does not lay out the axes' ticks once more to place them.
_TITLE_Y = 1.0


class _Shown:
    """The grey image as it is drawn.

    The same 256 grey levels as ``cmap="gray"`` (min -> black, max -> white), as RGB so that
    matplotlib does not colour-map it at every draw, and -- once the axes are laid out --
    block-averaged by the largest integer factor that keeps it at least as fine as the device
    pixels it covers (matplotlib would resample it to that size anyway; the drawn extent is the
    full image's, in pixel coordinates).
    """

    def __init__(self, image):
        g = np.asarray(image, dtype=float)
        self.shape = g.shape
        lo, span = float(g.min()), float(np.ptp(g))
        self.grey = (g - lo) / span if span > 0 else np.zeros_like(g)
        H, W = g.shape
        self.extent = (-0.5, W - 0.5, H - 0.5, -0.5)
        self._cache = {}

    def rgb(self, k=1):
        if k not in self._cache:
            g = self.grey
            if k > 1:
                H, W = self.shape
                g = g[: H // k * k, : W // k * k].reshape(H // k, k, W // k, k).mean(axis=(1, 3))
            q = np.clip((g * 256).astype(np.int16), 0, 255).astype(np.uint8)
            self._cache[k] = np.repeat(q[:, :, None], 3, axis=2)
        return self._cache[k]

    def draw(self, ax, **kwargs):
        return ax.imshow(self.rgb(1), extent=self.extent, **kwargs)

    def coarsen(self, ax, artist):
        """After the layout: swap in the coarsest copy still finer than the axes' pixels."""
        ax.apply_aspect()
        bb = ax.get_window_extent()
        H, W = self.shape
        k = int(max(1, min(H / max(bb.height, 1), W / max(bb.width, 1))))
        if k > 1:
            H2, W2 = H // k * k, W // k * k
            artist.set_data(self.rgb(k))
            artist.set_extent((-0.5, W2 - 0.5, H2 - 0.5, -0.5))


def _frame(fig, ax, labels: bool = False) -> None:
    """Fixed margins for one axes (instead of ``tight_layout``, which lays the text out once
    more per figure): room at the top for the title's lines, at the left and bottom for the
    tick labels, and for axis labels when ``labels``."""
    w, h = fig.get_size_inches()
    lines = ax.get_title().count("\n") + 1
    top = 1.0 - (lines * 8 / 72 * 1.3 + 0.12) / h
    left, bottom = (0.75 if labels else 0.5) / w, (0.5 if labels else 0.32) / h
    fig.subplots_adjust(left=left, right=1.0 - 0.12 / w, bottom=bottom, top=max(top, bottom + 0.3))


#: inches of the picture figures (contour.png, rebuilt.png) around the axes: title line, ticks
#: and axis label, one legend row
_TITLE_LINE, _BELOW, _LEGEND_ROW = 8 / 72 * 1.3, 0.45, 0.22


def _picture_size(info, pts, width: float = 7.0, title_lines: int = 2, legend_rows: int = 1):
    """(width, height) in inches of a figure that shows the image (or the points) to scale:
    the axes' height follows the picture's aspect, so no empty bands above and below it."""
    if info.get("image") is not None:
        H, W = np.shape(info["image"])[:2]
    else:
        span = np.ptp(np.asarray(pts, float), axis=0)
        W, H = max(float(span[0]), 1e-12), max(float(span[1]), 1e-12)
    axh = float(np.clip((width - 0.95) * H / W, 1.6, 7.0))
    return width, axh + title_lines * _TITLE_LINE + 0.2 + _BELOW + legend_rows * _LEGEND_ROW + 0.1


def _picture_frame(fig, ax, ncol: int = 5) -> None:
    """Margins for one picture axes and its legend in rows under the axis label (a legend
    inside would cover the wing or the image)."""
    w, h = fig.get_size_inches()
    handles, labels = ax.get_legend_handles_labels()
    ncol = max(1, min(ncol, len(labels)))
    rows = int(np.ceil(len(labels) / ncol))
    lines = ax.get_title().count("\n") + 1
    top = 1.0 - (lines * _TITLE_LINE + 0.2) / h
    bottom = (_BELOW + rows * _LEGEND_ROW + 0.1) / h
    fig.subplots_adjust(
        left=0.75 / w, right=1.0 - 0.2 / w, bottom=bottom, top=max(top, bottom + 0.3)
    )
    if labels:
        ax.legend(
            handles,
            labels,
            fontsize=7,
            ncol=ncol,
            loc="upper center",
            frameon=False,
            bbox_to_anchor=(0.5, (rows * _LEGEND_ROW + 0.1) / h),
            bbox_transform=fig.transFigure,
        )


def _picture_axes(ax, info, shown) -> None:
    """Axis labels, and the limits of the image (nothing outside it) when it is shown."""
    unit = " (px)" if info.get("kind") == "image" else ""
    ax.set_xlabel("x" + unit, fontsize=8)
    ax.set_ylabel("y" + unit, fontsize=8)
    ax.tick_params(labelsize=7)
    if shown is not None:
        x0, x1, y0, y1 = shown.extent
        ax.set_xlim(x0, x1)
        ax.set_ylim(y0, y1)


def _plots(out, pts, info, est, study, jrows=None):
    # a bare Agg figure: no pyplot and no GUI backend, whatever the session's matplotlib
    # backend is
    shown = _Shown(info["image"]) if info.get("image") is not None else None
    fig = Figure(
        figsize=_picture_size(info, pts, legend_rows=2 if jrows else 1), dpi=_DPI
    )  # one figure,
    FigureCanvasAgg(fig)  # cleared for each PNG

    ax = fig.add_subplot()
    if shown is not None:
        art = shown.draw(ax)
    if info.get("outline") is not None:
        o = info["outline"]
        ax.plot(
            np.r_[o[:, 0], o[:1, 0]],
            np.r_[o[:, 1], o[:1, 1]],
            "-",
            color="tab:orange",
            lw=0.8,
            label="outline",
        )
    ax.plot(pts[:, 0], pts[:, 1], "-", color="tab:red", lw=1.4, label="margin")
    ax.plot(pts[[0, -1], 0], pts[[0, -1], 1], "--", color="tab:cyan", lw=1.2, label="chord")
    ax.plot(*pts[0], "o", color="lime", label="anterior hinge")
    ax.plot(*pts[-1], "s", color="magenta", label="posterior hinge")
    if jrows:
        jp = _junction_points(pts, jrows)
        ax.plot(jp[:, 0], jp[:, 1], "D", color="yellow", mec="k", ms=5, label="junctions")
        for (n, *_), (x, y) in zip(jrows, jp):
            ax.annotate(
                str(n),
                (x, y),
                xytext=(4, 4),
                textcoords="offset points",
                fontsize=7,
                color="yellow",
            )
    if info.get("image") is None:
        ax.set_aspect("equal")
        ax.invert_yaxis() if info.get("kind") == "image" else None
    _picture_axes(ax, info, shown)
    ax.set_title(
        _wrap(
            f"{_verdict(est)}\n{os.path.basename(out)}: margin ({info.get('rule', 'given points')})"
        ),
        fontsize=8,
        color="k" if est.success else "tab:red",
        y=_TITLE_Y,
    )
    _picture_frame(fig, ax)
    if shown is not None:
        shown.coarsen(ax, art)
    fig.savefig(os.path.join(out, "contour.png"), dpi=_DPI, pil_kwargs=_PNG)

    fig.clf()
    fig.set_size_inches(6.5, 4)
    ax = fig.add_subplot()
    env = est.envelope if est.band_kind == "envelope" else None
    if env is not None:
        draw_envelope(ax, env)
    elif est.band is not None:
        ax.fill_between(
            est.s,
            est.band[0],
            est.band[1],
            color="tab:orange",
            alpha=0.25,
            label=f"90% {est.band_kind} band ({est.method})",
        )
    ax.plot(est.s, est.kappa, color="tab:blue", label=f"kappa ({est.method})")
    ax.axhline(0, color="k", lw=0.5)
    for k, (n, _s, _d, sk) in enumerate(jrows or ()):
        ax.axvline(sk, color="tab:green", lw=0.8, ls=":", label="junctions" if k == 0 else None)
        ax.annotate(
            str(n),
            (sk, 1.0),
            xycoords=("data", "axes fraction"),
            xytext=(2, -10),
            textcoords="offset points",
            fontsize=7,
            color="tab:green",
        )
    ax.set_xlabel("s / L (anterior -> posterior hinge)")
    ax.set_ylabel("kappa / (F L^2)")
    title = f"{_verdict(est)}\ninferred stiffness, total pressure {est.total_pressure:.3g} F"
    if env is not None:
        title += (
            f"; envelope of kappa's harmonic mean over stretches of {env.length:.2g} L: "
            f"identified on {int(env.identified.sum())} of {env.s.size} stretches"
        )
    ax.set_title(_wrap(title), fontsize=8, color="k" if est.success else "tab:red", y=_TITLE_Y)
    lo = np.nanpercentile(est.kappa, 1)
    hi = np.nanpercentile(est.kappa if est.band is None else np.r_[est.kappa, est.band[1]], 99)
    kpos = est.kappa[np.isfinite(est.kappa) & (est.kappa > 0)]
    if env is not None:  # bounds spanning decades: log, cap and floor in view
        ax.set_yscale("log")
        both = np.r_[kpos, env.lower, env.upper]
        ax.set_ylim(both.min() / 3, both.max() * 60)  # headroom for the legend
    elif _log_axis(est.kappa if est.band is None else np.r_[est.kappa, est.band[0]]):
        ax.set_yscale("log")  # a positive kappa: log, as the batch figures
        both = kpos if est.band is None else np.r_[kpos, np.ravel(est.band)]
        both = both[np.isfinite(both) & (both > 0)]
        ax.set_ylim(both.min() / 3, both.max() * 6)  # not down to the kappa = 0 line; legend room
    elif np.isfinite(lo) and np.isfinite(hi) and hi > lo:
        ax.set_ylim(min(0, lo) - 0.05 * (hi - lo), hi + 0.1 * (hi - lo))
    ax.legend(
        fontsize=7 if env is not None else 8,
        loc="upper right" if env is not None else "best",
        ncol=2 if env is not None else 1,
    )
    _frame(fig, ax, labels=True)
    fig.savefig(os.path.join(out, "kappa.png"), dpi=_DPI, pil_kwargs=_PNG)

    fig.clf()
    fig.set_size_inches(*_picture_size(info, pts))
    ax = fig.add_subplot()
    if shown is not None:
        art = shown.draw(ax, alpha=0.6)
    ax.plot(pts[:, 0], pts[:, 1], "-", color="tab:red", lw=2.5, alpha=0.7, label="input margin")
    if est.rebuilt is not None:
        ax.plot(
            est.rebuilt[:, 0],
            est.rebuilt[:, 1],
            "-",
            color="tab:blue",
            lw=1.2,
            label=f"rebuilt (max distance {100 * est.rebuild_error:.2f}% L)"
            + ("" if est.success else f" -- FAILED: {est.status.name}"),
        )
    if info.get("image") is None:
        ax.set_aspect("equal")
        ax.invert_yaxis() if info.get("kind") == "image" else None
    _picture_axes(ax, info, shown)
    ax.set_title(
        _wrap(
            f"{_verdict(est)}\nrebuilt margin; kappa >= 0 for total pressure in "
            f"{interval_text(study.interval)} F"
        ),
        fontsize=8,
        color="k" if est.success else "tab:red",
        y=_TITLE_Y,
    )
    _picture_frame(fig, ax, ncol=2)
    if shown is not None:
        shown.coarsen(ax, art)
    fig.savefig(os.path.join(out, "rebuilt.png"), dpi=_DPI, pil_kwargs=_PNG)


def _log_axis(values) -> bool:
    """:func:`wingopt.batch.qc.log_axis`, imported on first use (with the envelope, the
    default, the kappa figure does not ask, and ``wingopt infer`` loads no batch module)."""
    return _qc.log_axis(values)


def _junction_points(pts, jrows) -> np.ndarray:
    """The margin points at the junctions' s (arc fractions of ``pts``)."""
    arc = np.r_[0.0, np.cumsum(np.hypot(*np.diff(pts, axis=0).T))]
    s = np.array([r[1] for r in jrows]) * arc[-1]
    return np.column_stack([np.interp(s, arc, pts[:, 0]), np.interp(s, arc, pts[:, 1])])


def _wrap(text: str, width: int = 90) -> str:
    return "\n".join(textwrap.fill(line, width) for line in text.split("\n"))


def infer_main(argv=None) -> int:
    """Entry point for ``wingopt infer``; returns the exit code."""
    parser = build_parser()
    args = parser.parse_args(argv)
    with command_logging(args):
        return _infer(args)


def _infer(args) -> int:
    if os.path.isdir(args.input):
        return error(
            "infer",
            f"{args.input} is a folder; wingopt infer takes one image or CSV "
            f"(wingopt batch {args.input} --out DIR infers every wing in it)",
        )
    try:
        resolve_landmark_options(args, "wingopt infer", sys.stderr)
        summary = run_inference(
            args.input,
            hinge=args.hinge,
            tps=args.tps,
            hinge_landmarks=args.hinge_landmarks,
            junctions=args.junctions,
            pressure=args.pressure,
            method=args.method,
            smoothing=args.smoothing,
            band=args.band,
            mask=args.mask,
            out=args.out,
            max_rebuild_error=args.max_rebuild_error,
            resolution_length=args.resolution_length,
        )
    except (ValueError, TypeError, OSError) as exc:
        return error("infer", exc)
    out = args.out or os.path.join(
        "out", "infer", os.path.splitext(os.path.basename(args.input))[0]
    )
    name = os.path.basename(args.input)
    if not summary["success"]:
        say(
            f"{name}: FAILED: {summary['status']}: {summary['message']} (outputs for inspection in {out})"
        )
        return 1
    if args.quiet:
        return 0
    iv = summary["tension_interval"]
    iv = (
        (np.nan, np.nan)
        if iv is None
        else [(-np.inf, np.inf)[i] if v is None else v for i, v in enumerate(iv)]
    )
    say(
        f"{name}: {summary['status']}, method {summary['method']}, "
        f"rebuild error {100 * summary['rebuild_error']:.2f}% of L, "
        f"kappa >= 0 for total pressure p|r(L)|/F in {interval_text(iv)} "
        f"(violation at 0: {float(summary['violation_at_zero']):.2e} L); outputs in {out}"
    )
    return 0


if __name__ == "__main__":  # pragma: no cover
    sys.exit(infer_main())
