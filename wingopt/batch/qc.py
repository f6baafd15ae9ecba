"""QC figures of a batch run: one overlay per wing and a one-page overview.

Both use matplotlib's object API (``Figure`` + Agg canvas: no pyplot state, safe in
dask workers).  A failed wing's figure title starts with ``FAILED: <STATUS>: <reason>``.
"""

from __future__ import annotations

import hashlib
import os
import re
import textwrap

import numpy as np
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure

from wingopt.plotting.envelope import draw_envelope

__all__ = ["qc_figure", "overview_figure", "qc_name", "safe_name", "verdict", "log_axis"]

_PNG = {"compress_level": 1}


def safe_name(name: str) -> str:
    """A file name for a wing: its name's safe characters and a hash of the whole name.

    Two names that differ only in unsafe characters still get two files.

    Examples
    --------
    >>> from wingopt.batch.qc import safe_name
    >>> safe_name("wings/63001.png#2")
    'wings_63001.png_2-...'
    >>> safe_name("a b") == safe_name("a_b")
    False
    """
    h = hashlib.sha1(name.encode()).hexdigest()[:8]
    return re.sub(r"[^A-Za-z0-9._-]+", "_", name)[-80:].lstrip("._") + "-" + h


def qc_name(file: str) -> str:
    """The QC figure's file name (in ``out/qc/``) of the wing named ``file``.

    Examples
    --------
    >>> from wingopt.batch.qc import qc_name
    >>> qc_name("tps/wings.tps#3")
    'tps_wings.tps_3-....png'
    """
    return safe_name(file) + ".png"


def verdict(row) -> str:
    """A figure's headline for a wings-table row: the status and rebuild error, or
    ``FAILED: <STATUS>: <reason>``.

    Examples
    --------
    >>> from wingopt.batch.qc import verdict
    >>> verdict({"success": True, "status": "SUCCESS", "rebuild_error": 0.0123})
    'SUCCESS: rebuild 1.23% of L'
    >>> verdict({"success": False, "status": "INVALID_INPUT", "message": "cannot read the image"})
    'FAILED: INVALID_INPUT: cannot read the image'
    """
    if row.get("success"):
        err = row.get("rebuild_error")
        return f"{row['status']}: rebuild {err:.2%} of L" if err is not None else str(row["status"])
    return f"FAILED: {row.get('status')}: {row.get('message')}"


def _wrap(text, width=70, lines=3):
    out = textwrap.wrap(str(text), width)
    return "\n".join(out[:lines] + (["..."] if len(out) > lines else []))


def _figure(w, h, dpi):
    fig = Figure(figsize=(w, h), dpi=dpi)
    FigureCanvasAgg(fig)
    return fig


def _thumb(image, max_side=320):
    g = np.asarray(image, float)
    if g.ndim == 3:
        g = g[..., :3].mean(axis=2)
    k = int(max(1, np.ceil(max(g.shape[:2]) / max_side)))
    return g[::k, ::k], k


def log_axis(k) -> bool:
    """Whether kappa goes on a log axis: whenever it is positive (as ``kappa.png`` of
    ``wingopt infer``); on a linear one the stiffness cap dominates and the soft stretches
    flatten to zero.  Both figures of this module follow it.

    Examples
    --------
    >>> from wingopt.batch.qc import log_axis
    >>> log_axis([0.01, 5.0, 0.3]), log_axis([0.0, 1.0]), log_axis([float("nan"), 2.0]), log_axis([])
    (True, False, True, False)
    """
    k = np.asarray(k, float)
    k = k[np.isfinite(k)]
    return bool(k.size) and bool(np.all(k > 0))


def qc_figure(out, res, image=None, est=None, dpi=130) -> str:
    """``out/qc/<wing>.png``: the image (if any) with outline, hinge, margin and rebuilt
    margin, and kappa(s) beside it.  Returns the path.

    ``res`` is a wing's result as :func:`~wingopt.batch.run_job` returns it (``row``, and
    the arrays ``margin``, ``rebuilt``, ``outline``, ``kappa``, ``band_lo``/``band_hi`` that it has).

    Examples
    --------
    >>> import os, tempfile
    >>> import numpy as np
    >>> from matplotlib.image import imread
    >>> from wingopt.batch.qc import qc_figure
    >>> t = np.linspace(0.0, np.pi, 60)
    >>> arc = np.c_[np.cos(t), np.sin(t)]
    >>> res = {"row": {"file": "arc.csv", "kind": "csv", "success": True, "status": "SUCCESS",
    ...                "rebuild_error": 0.004}, "margin": arc, "rebuilt": arc, "kappa": np.full(11, 0.1)}
    >>> out = tempfile.mkdtemp()
    >>> path = qc_figure(out, res)
    >>> os.path.relpath(path, out)
    'qc/arc.csv-....png'
    >>> imread(path).shape[:2]          # rows, columns: a legend that reads
    (507, 1040)
    """
    row = res["row"]
    folder = os.path.join(out, "qc")
    os.makedirs(folder, exist_ok=True)
    path = os.path.join(folder, qc_name(row["file"]))
    fig = _figure(8.0, 3.9, dpi)
    ax, ak = fig.add_axes([0.02, 0.2, 0.5, 0.64]), fig.add_axes([0.61, 0.15, 0.36, 0.66])
    extent = None
    if image is not None:
        t, k = _thumb(image)
        H, W = np.shape(image)[:2]
        extent = (-0.5, W - 0.5, H - 0.5, -0.5)
        ax.imshow(t, cmap="gray", extent=extent, interpolation="nearest")
    if res.get("outline") is not None:
        o = res["outline"]
        ax.plot(
            np.r_[o[:, 0], o[:1, 0]],
            np.r_[o[:, 1], o[:1, 1]],
            "-",
            color="tab:orange",
            lw=0.7,
            label="outline",
        )
    m = res.get("margin")
    if m is not None:
        ax.plot(m[:, 0], m[:, 1], "-", color="tab:red", lw=1.6, alpha=0.8, label="margin")
        ax.plot(*m[0], "o", color="lime", ms=5, label="anterior hinge")
        ax.plot(*m[-1], "s", color="magenta", ms=5, label="posterior hinge")
        ax.plot(m[[0, -1], 0], m[[0, -1], 1], "--", color="tab:cyan", lw=0.8)
    if res.get("rebuilt") is not None:
        r = res["rebuilt"]
        ax.plot(r[:, 0], r[:, 1], "-", color="tab:blue", lw=1.0, label="rebuilt")
    ax.set_aspect("equal")
    if extent is not None:  # the image's frame, nothing outside it
        ax.set_xlim(extent[0], extent[1])
        ax.set_ylim(extent[2], extent[3])
    if image is None and row.get("kind") == "image":
        ax.invert_yaxis()
    ax.set_xticks([])
    ax.set_yticks([])
    if m is not None:  # under the picture: inside, it would cover the wing
        ax.legend(
            fontsize=7.5,
            loc="upper center",
            bbox_to_anchor=(0.5, -0.01),
            ncol=3,
            frameon=False,
            handlelength=1.5,
            columnspacing=1.2,
        )
    elif image is None:
        ax.text(0.5, 0.5, "no margin", ha="center", va="center", transform=ax.transAxes, fontsize=9)
    k = res.get("kappa")
    if k is not None:
        s = np.linspace(0, 1, len(k))
        env = est.envelope if est is not None and est.band_kind == "envelope" else None
        if env is not None:
            draw_envelope(ak, env, label=False, estimate=False)
            ak.set_yscale("log")
        elif res.get("band_lo") is not None:
            ak.fill_between(
                s, res["band_lo"], res["band_hi"], color="tab:orange", alpha=0.3, label="band"
            )
        ak.plot(s, k, color="tab:blue" if row.get("success") else "tab:red")
        if log_axis(k):
            ak.set_yscale("log")
    else:
        ak.text(0.5, 0.5, "no kappa", ha="center", va="center", transform=ak.transAxes)
    ak.set_xlabel("s / L (anterior -> posterior)", fontsize=9)
    ak.set_ylabel("kappa / (F L^2)", fontsize=9)
    ak.tick_params(labelsize=8)
    ok = bool(row.get("success"))
    extra = ""
    if row.get("pressure_hi") is not None:
        extra = (
            f"; kappa >= 0 for p|r(L)|/F in [{row['pressure_lo']:.3g}, {row['pressure_hi']:.3g}]"
        )
    where = (
        f"{row['file']} ({row.get('hinge_rule') or '-'}"
        f"{', ' + str(row['side']) + (' -> mirrored' if row.get('mirrored') else '') if row.get('side') else ''})"
        f"{extra}"
    )
    fig.suptitle(
        _wrap(verdict(row), 120) + "\n" + _wrap(where, 120, 2),
        fontsize=8,
        color="k" if ok else "tab:red",
        x=0.02,
        ha="left",
        y=0.99,
    )
    fig.savefig(path, dpi=dpi, pil_kwargs=_PNG)
    return path


def _cell_label(name: str, chars: int) -> str:
    """A wing's name in at most two lines of ``chars`` characters (the middle elided when even
    that is too short: the start and the end tell wings apart)."""
    if len(name) <= chars:
        return name
    if len(name) <= 2 * chars:
        return name[:chars] + "\n" + name[chars:]
    return name[:chars] + "\n..." + name[-(chars - 3) :]


def overview_figure(path, ordered, params=None, max_panels: int = 48, dpi=90) -> str:
    """One page for the whole batch: every kappa(s) with the median, the status counts, the
    failed wings named, and a contact sheet of margins (input red, rebuilt blue; failures
    first when there are more wings than panels).  ``ordered`` are the wings' results, as
    :func:`~wingopt.batch.run_job` returns them; returns ``path``.

    Examples
    --------
    >>> import os, tempfile
    >>> import numpy as np
    >>> from matplotlib.image import imread
    >>> from wingopt.batch.qc import overview_figure
    >>> t = np.linspace(0.0, np.pi, 60)
    >>> ok = {"row": {"file": "arc.csv", "success": True, "status": "SUCCESS"},
    ...       "margin": np.c_[np.cos(t), np.sin(t)], "kappa": np.linspace(0.05, 0.2, 11)}
    >>> bad = {"row": {"file": "fake.png", "success": False, "status": "INVALID_INPUT",
    ...                "message": "cannot read the image"}}
    >>> path = overview_figure(os.path.join(tempfile.mkdtemp(), "overview.png"), [ok, bad])
    >>> imread(path).shape[:2]
    (594, 1080)
    """
    rows = [r["row"] for r in ordered]
    n, nok = len(rows), sum(bool(r.get("success")) for r in rows)
    fails = [r for r in rows if not r.get("success")]
    order = [i for i, r in enumerate(rows) if not r.get("success")] + [
        i for i, r in enumerate(rows) if r.get("success")
    ]
    shown = sorted(order[:max_panels]) if n > max_panels else list(range(n))
    cols = min(8, max(1, len(shown)))  # a few wings: fewer, larger panels across the page
    nrow = max(1, int(np.ceil(len(shown) / cols)))
    head = 3.4  # inches: the kappa/summary strip
    cell = float(np.clip(0.6 * 12 / cols, 1.45, 3.0))  # a contact-sheet row
    chars = int(12 / cols * 14)  # the characters of a 7.5 pt name that fit a panel's width
    H = head + cell * nrow + 0.2
    fig = _figure(12, H, dpi)
    top = (cell * nrow + 0.2) / H  # figure fraction where the contact sheet ends
    ak = fig.add_axes([0.07, top + 0.75 / H, 0.42, (head - 1.25) / H])
    ks = [
        np.asarray(r["kappa"])
        for r in ordered
        if r.get("kappa") is not None and r["row"].get("success")
    ]
    if ks:
        K = np.vstack(ks)
        s = np.linspace(0, 1, K.shape[1])
        for k in K:
            ak.plot(s, k, color="0.6", lw=0.6)
        ak.plot(s, np.nanmedian(K, axis=0), color="tab:blue", lw=2, label=f"median of {len(ks)}")
        if log_axis(K):
            ak.set_yscale("log")
        ak.legend(fontsize=9)
    ak.set_xlabel("s / L", fontsize=10)
    ak.set_ylabel("kappa / (F L^2)", fontsize=10)
    ak.set_title("kappa(s) of the successful wings", fontsize=11)
    ak.tick_params(labelsize=9)
    at = fig.add_axes([0.53, top + 0.3 / H, 0.45, (head - 0.7) / H])
    at.axis("off")
    counts = {}
    for r in rows:
        counts[r.get("status")] = counts.get(r.get("status"), 0) + 1
    lines = [
        f"{nok} of {n} wings succeeded" + (f"; {len(fails)} FAILED" if fails else ""),
        "status: "
        + ", ".join(f"{k} {v}" for k, v in sorted(counts.items(), key=lambda kv: str(kv[0]))),
    ]
    if params is not None:
        lines.append(
            f"method {params.method}, pressure {params.pressure}, max rebuild "
            f"{params.max_rebuild_error}, mirror {params.mirror}"
        )
    lines.append("")
    for r in fails[:5]:  # up to three lines of 64 characters each: what fits the panel
        lines += _wrap(
            f"FAILED {os.path.basename(str(r['file']))}: {r.get('status')}: {r.get('message')}",
            64,
            3,
        ).split("\n")
    if len(fails) > 5:
        lines.append(f"... and {len(fails) - 5} more (wings.csv)")
    at.text(
        0,
        1,
        "\n".join(lines),
        va="top",
        ha="left",
        fontsize=8.5,
        family="monospace",
        color="k",
        transform=at.transAxes,
    )
    h = cell / H
    for j, i in enumerate(shown):
        r, row = ordered[i], rows[i]
        a = fig.add_axes(
            [0.005 + (j % cols) / cols, top - (j // cols + 1) * h, 1 / cols - 0.01, h - 0.35 / H]
        )
        m = r.get("margin")
        if m is not None:
            a.plot(m[:, 0], m[:, 1], "-", color="tab:red", lw=1.2)
        else:
            a.text(
                0.5,
                0.5,
                "no margin",
                ha="center",
                va="center",
                transform=a.transAxes,
                fontsize=7.5,
                color="0.4",
            )
        if r.get("rebuilt") is not None:
            rb = r["rebuilt"]
            a.plot(rb[:, 0], rb[:, 1], "-", color="tab:blue", lw=0.8)
        if row.get("kind") in ("image", "tps_image"):
            a.invert_yaxis()
        a.set_aspect("equal", adjustable="datalim")
        a.set_xticks([])
        a.set_yticks([])
        ok = bool(row.get("success"))
        label = _cell_label(os.path.basename(str(row["file"])), chars)
        a.set_title(
            label + ("" if ok else f"\nFAILED: {row.get('status')}"),
            fontsize=7.5,
            color="k" if ok else "tab:red",
        )
        if not ok:
            for sp in a.spines.values():
                sp.set_color("tab:red")
    if n > len(shown):
        fig.text(
            0.5,
            0.002,
            f"contact sheet: {len(shown)} of {n} wings (all failures first)",
            ha="center",
            fontsize=8,
        )
    fig.suptitle(f"wingopt batch: {nok}/{n} wings succeeded", fontsize=12, y=0.995)
    fig.savefig(path, dpi=dpi, pil_kwargs=_PNG)
    return path
