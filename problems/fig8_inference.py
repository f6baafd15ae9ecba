"""Fig. 8: kappa(s) inferred from real wing images, and a numerical test of the paper's common profile.

Every image in ``../shared/wings`` (``$WINGOPT_WINGS`` overrides; the script
skips cleanly, with a message, when the folder is absent; no image is copied
into the repository) is cut to its margin by ``load_margin`` (automatic hinge
rule), and kappa(s) / (F L^2) is inferred twice:

- **paper**: the paper's difference scheme, Eq. (8), integrated from
  kappa(0) = 1 px^2 (kappa0 = 1 / L_px^2 nondimensionally) and dkappa/ds(0) = 0;
- **shape**: the project's default method (shape-space fit, exact discrete
  equilibria; its default settings).

Both are sampled on a common grid s / L in [0, 1]; each estimate is rebuilt by
the forward solver and the rebuilt margin is drawn over its image.

The paper's claim (Sec. 3.2): "in all cases, the bending stiffness exhibits
asymmetric peak profiles in the anterior and posterior domains and takes small
values in the distal domain".  Measured on the shape-method kappa (the paper
scheme's kappa is not usable, see below), per wing: the distal tip s_tip (the
point farthest from the chord midpoint); the anterior peak (largest kappa on
[0.02, s_tip]) and the posterior peak (on [s_tip, 0.98]), their positions and
heights (relative to the median kappa); the distal minimum (smallest kappa
between the peaks), its position and its depth 1 - k_min / min(peak heights).
A wing *has the profile* when both peaks are interior (not at the window edge),
the minimum lies between them, and the depth is at least 0.5.

Certified features.  The shape estimate is one member of a family of profiles that fit
the outline equally well, so the script also asks for its envelope (``band="envelope"``,
l = 0.1 L: bounds on kappa's harmonic mean K_l over each of the 10 stretches, over every
admissible profile; ``fig8_inference_envelopes.png``) and counts only what the envelope
certifies (:func:`wingopt.inverse.features.certified_peaks`): **a peak is certified at
stretch i when some stretch j < i and some k > i have upper[j] < lower[i] and upper[k] <
lower[i]** (then every admissible profile's K_l has a local maximum between j and k), and
**distinct certified peaks must be separated by a certified valley** (a stretch whose
upper bound is below both peaks' lower bounds).  A peak at a hinge is never certified (no
stretch beyond it).  These counts are the figure's claim; the estimate's own peaks (the
markers, the ``profile`` column) are what one member shows.

What we find (default run; numbers in ``fig8_inference_table.csv`` and the
summary CSV):

- **Certified.**  On the 14 *Drosophila* the envelope certifies exactly one peak on 10
  (at s = 0.65, the stretch 0.6-0.7 L) and none on 4 (63001, 63006, 63036, 63064); two
  peaks on none: the stiff anterior stretch runs into the hinge (a hinge stretch is never
  a certified peak), and the posterior hinge stretch is undetermined on most wings.  The
  three mosquitoes: one peak each (s = 0.65-0.75).  The three masks of other orders: two
  certified peaks each (s = 0.15-0.25 and 0.65-0.75), with a certified valley at s = 0.45.
  The counts are the same at N = 120 and N = 240 on all 17 Drosophila and mosquito wings
  (tests/test_envelope_downstream.py), while the estimate's own two-peak count moves from
  5 to 8 of 14 *Drosophila* between them.
- **Where the claim holds.**  A soft distal region between two stiffer flanks
  is the norm: the distal minimum is deep (depth >= 0.5) on every wing but a
  few, and it sits near the distal tip.  The *Drosophila* photographs and the
  two processed mosquito images show it on most wings.
- **Where it does not.**  The peaks are not at common positions: their s
  spreads over tenths of the margin length within one genus, and the heights
  relative to the median spread by an order of magnitude; several wings have a
  peak at the window edge (the stiffness keeps rising into the hinge) rather
  than an interior anterior or posterior peak.  The three masks of other orders
  (mayfly, bee, scorpionfly) give three different profiles.  So "two peaks and a
  soft distal region" is a qualitative pattern of most of these margins, not a
  common profile with shared positions or heights.
- **The paper's scheme itself** does not give a usable kappa on any of these
  outlines: real outlines have concave stretches (phi' changes sign), where
  Eq. (8) divides by phi' + (Delta s / 2) phi'' ~ 0; kappa jumps by orders of
  magnitude and changes sign, and no rebuild from it comes near the image.  The
  common-profile test therefore uses the shape method only.
"""

from __future__ import annotations

import multiprocessing
import os
import time
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path

import numpy as np
from matplotlib import colormaps
from matplotlib.colors import ListedColormap

from problems import _problem_tools as pt
from wingopt.imaging.margin import load_margin
from wingopt.imaging.smoothing import IMAGE_MIN_WIDTH
from wingopt.inverse import PaperScheme, ShapeSpace, infer_stiffness
from wingopt.inverse.features import certified_peaks, certified_valleys
from wingopt.plotting.envelope import draw_envelope

NAME = "fig8_inference"
SEGMENTS = 200  # unused by the inference (shape method defaults); CLI symmetry
GRID = 101
IMAGE_SUFFIXES = (".jpg", ".jpeg", ".png", ".tif", ".tiff")
EDGE = 0.02  # peaks are searched on [EDGE, 1 - EDGE]
DEPTH = 0.5  # a "soft distal region": k_min <= (1 - DEPTH) * min(peaks)


wings_dir = pt.wings_dir


def group_of(name: str) -> str:
    """'drosophila', 'mosquito' or 'other' (the masks of other orders) from the file name."""
    n = name.lower()
    if n.startswith("drosophila"):
        return "drosophila"
    if n.startswith("mosquito"):
        return "mosquito"
    return "other"


def wing_files(folder=None, limit: int | None = None, names=None) -> list[Path]:
    folder = wings_dir() if folder is None else Path(folder)
    if not folder.is_dir():
        return []
    files = sorted(p for p in folder.iterdir() if p.suffix.lower() in IMAGE_SUFFIXES)
    if names is not None:
        files = [p for p in files if any(n in p.name for n in names)]
    return files[:limit] if limit else files


def _thumbnail(image, max_side=360):
    k = int(max(1, np.ceil(max(image.shape[:2]) / max_side)))
    return image[::k, ::k], k


def short_name(name: str) -> str:
    """A legend label: the file name without the collection prefix and the extension."""
    stem = Path(name).stem
    for prefix in ("drosophila_mlmorph_", "mosquito_balrog_", "mask_salcedo_"):
        stem = stem.removeprefix(prefix)
    return stem[:16]


def tip_s(geom) -> float:
    """Arc length of the point farthest from the chord midpoint."""
    d = geom.x[-1]
    return float(geom.s[int(np.argmax(np.hypot(geom.x - d / 2, geom.y)))])


def profile_features(s, kappa, s_tip, kappa_cap=float("inf")) -> dict:
    """Peaks, distal minimum and depth of one kappa(s) on the grid s (see the module docstring)."""
    k = np.asarray(kappa, float)
    med = float(np.nanmedian(k))
    inside = (s >= EDGE) & (s <= 1 - EDGE)
    ant = inside & (s <= s_tip)
    post = inside & (s >= s_tip)
    nan = float("nan")
    if not (np.any(ant) and np.any(post)) or not np.all(np.isfinite(k[inside])):
        return dict(
            s_tip=s_tip,
            s_ant=nan,
            k_ant=nan,
            s_post=nan,
            k_post=nan,
            s_min=nan,
            k_min=nan,
            depth=nan,
            ant_interior=False,
            post_interior=False,
            ant_capped=False,
            post_capped=False,
            k_distal=nan,
            min_distal=False,
            profile=False,
        )
    ia = np.nonzero(ant)[0][int(np.argmax(k[ant]))]
    ip = np.nonzero(post)[0][int(np.argmax(k[post]))]
    between = np.arange(ia, ip + 1)
    im = between[int(np.argmin(k[between]))]
    depth = 1.0 - k[im] / min(k[ia], k[ip])
    k_distal = float(np.mean(k[np.abs(s - s_tip) <= 0.1]) / med)
    ant_int = bool(s[ia] > EDGE + 1e-9 and ia < np.nonzero(ant)[0][-1])
    post_int = bool(s[ip] < 1 - EDGE - 1e-9 and ip > np.nonzero(post)[0][0])
    return dict(
        s_tip=s_tip,
        s_ant=float(s[ia]),
        k_ant=float(k[ia] / med),
        s_post=float(s[ip]),
        k_post=float(k[ip] / med),
        s_min=float(s[im]),
        k_min=float(k[im] / med),
        depth=float(depth),
        ant_interior=ant_int,
        post_interior=post_int,
        ant_capped=bool(k[ia] >= 0.99 * kappa_cap),
        post_capped=bool(k[ip] >= 0.99 * kappa_cap),
        k_distal=k_distal,
        min_distal=bool(abs(s[im] - s_tip) <= 0.15),
        profile=bool(ant_int and post_int and ia < im < ip and depth >= DEPTH and k_distal < 1.0),
    )


def certified_features(env) -> dict:
    """The peaks and valleys every admissible profile has (:mod:`wingopt.inverse.features`)."""
    if env is None:
        return dict(
            peaks_certified=0,
            s_peaks="",
            s_valleys="",
            identified_fraction=float("nan"),
            two_peaks_certified=False,
            envelope_length=float("nan"),
        )
    peaks, valleys = certified_peaks(env), certified_valleys(env)
    return dict(
        peaks_certified=len(peaks),
        s_peaks=" ".join(f"{env.s[i]:.2f}" for i in peaks),
        s_valleys=" ".join(f"{env.s[i]:.2f}" for i in valleys),
        identified_fraction=float(np.mean(env.identified)),
        two_peaks_certified=len(peaks) >= 2,
        envelope_length=float(env.length),
    )


def infer_wing(path, segments: int | None = None) -> dict:
    """Both estimates for one image, on the common grid, with the image thumbnail; the shape
    estimate with its envelope (``segments``: the shape fit's N, default its own)."""
    t0 = time.perf_counter()
    pts, info = load_margin(path)
    mw = IMAGE_MIN_WIDTH if info["kind"] == "image" else 0.0
    method = "shape" if segments is None else ShapeSpace(segments=int(segments))
    shape = infer_stiffness(pts, min_width=mw, method=method, band="envelope")
    env = shape.envelope
    L = shape.length
    paper = infer_stiffness(pts, method=PaperScheme(kappa0=1.0 / L**2, dkappa0=0.0), min_width=mw)
    s = np.linspace(0.0, 1.0, GRID)
    ks = np.interp(s, shape.s, shape.kappa)
    kp = np.interp(s, paper.s, paper.kappa)
    thumb, step = _thumbnail(info["image"]) if "image" in info else (None, 1)
    return {
        "name": Path(path).name,
        "group": group_of(Path(path).name),
        "points": pts,
        "thumb": thumb,
        "step": step,
        "image_shape": None if thumb is None else info["image"].shape,
        "estimates": {"shape": shape, "paper": paper},
        "s": s,
        "kappa": {"shape": ks, "paper": kp},
        "features": profile_features(
            s, ks, tip_s(shape.geometry), shape.info.get("kappa_max", float("inf"))
        ),
        "envelope": env,
        "certified": certified_features(env),
        "length_px": L,
        "seconds": time.perf_counter() - t0,
    }


def spread(values) -> dict:
    v = np.asarray([x for x in values if np.isfinite(x)], float)
    if v.size == 0:
        return {"n": 0, "median": float("nan"), "min": float("nan"), "max": float("nan")}
    return {
        "n": int(v.size),
        "median": float(np.median(v)),
        "min": float(v.min()),
        "max": float(v.max()),
    }


def summarise(wings) -> list[dict]:
    """Per group: how many wings have the profile, and the spread of each feature."""
    out = []
    for group in ("drosophila", "mosquito", "other"):
        ws = [w for w in wings if w["group"] == group and w["estimates"]["shape"].success]
        if not ws:
            continue
        row = {
            "group": group,
            "wings": len(ws),
            "with_profile": sum(w["features"]["profile"] for w in ws),
        }
        cert = [w["certified"]["peaks_certified"] for w in ws]
        row.update(
            two_peaks_certified=sum(c >= 2 for c in cert),
            one_peak_certified=sum(c == 1 for c in cert),
            no_peak_certified=sum(c == 0 for c in cert),
            identified_fraction_median=float(
                np.nanmedian([w["certified"]["identified_fraction"] for w in ws])
            ),
        )
        row["min_distal"] = sum(w["features"]["min_distal"] for w in ws)
        row["ant_capped"] = sum(w["features"]["ant_capped"] for w in ws)
        row["post_capped"] = sum(w["features"]["post_capped"] for w in ws)
        for key in ("s_ant", "k_ant", "s_post", "k_post", "s_min", "depth", "k_distal"):
            sp = spread([w["features"][key] for w in ws])
            row.update(
                {f"{key}_median": sp["median"], f"{key}_min": sp["min"], f"{key}_max": sp["max"]}
            )
        out.append(row)
    return out


def _infer_or_none(path, segments=None):
    try:
        return infer_wing(path, segments)
    except ValueError as exc:  # an unreadable image or no margin: reported, not fatal
        pt.log.warning("fig8: %s skipped: %s", Path(path).name, exc)
        return None


def run(
    folder=None, limit: int | None = None, names=None, workers: int = 2, segments: int | None = None
) -> dict:
    """Infer kappa(s) from every wing image with both methods.

    Parameters
    ----------
    folder : path-like, optional
        Wing folder (default :func:`wings_dir`).
    limit : int, optional
        Use only the first ``limit`` images (sorted by name).
    names : sequence of str, optional
        Use only images whose name contains one of these.
    workers : int
        Processes (spawned) over which the images are shared; 1 runs in this process.
    segments : int, optional
        The shape fit's N (default the method's own); the certified counts do not depend on it.

    Returns
    -------
    dict
        ``wings`` (one dict per image: estimates, kappa on the grid, features),
        ``summary`` (per group), ``folder``, ``skipped`` (a reason, or None).
    """
    folder = wings_dir() if folder is None else Path(folder)
    files = wing_files(folder, limit, names)
    if not files:
        return {
            "wings": [],
            "summary": [],
            "folder": str(folder),
            "skipped": f"no wing images at {folder} (set WINGOPT_WINGS)",
        }
    workers = max(1, min(int(workers), len(files), os.cpu_count() or 1))
    if workers > 1:
        with ProcessPoolExecutor(workers, mp_context=multiprocessing.get_context("spawn")) as pool:
            found = list(pool.map(_infer_or_none, files, [segments] * len(files)))
    else:
        found = [_infer_or_none(f, segments) for f in files]
    wings = [w for w in found if w is not None]
    return {"wings": wings, "summary": summarise(wings), "folder": str(folder), "skipped": None}


def rows(result) -> list[dict]:
    out = []
    for w in result["wings"]:
        for method, est in w["estimates"].items():
            k = w["kappa"][method]
            row = {
                "image": w["name"],
                "group": w["group"],
                "method": method,
                "success": est.success,
                "status": est.status.name,
                "rebuild_error": est.rebuild_error,
                "chord": est.chord,
                "length_px": w["length_px"],
                "kappa_min": float(np.nanmin(k)),
                "kappa_max": float(np.nanmax(k)),
                "negative_fraction": float(np.mean(k < 0)),
            }
            f = w["features"] if method == "shape" else {}
            for key in (
                "s_tip",
                "s_ant",
                "k_ant",
                "ant_capped",
                "s_post",
                "k_post",
                "post_capped",
                "s_min",
                "k_min",
                "depth",
                "k_distal",
                "min_distal",
                "profile",
            ):
                row[key] = f.get(key, "")
            c = w["certified"] if method == "shape" else {}
            for key in (
                "peaks_certified",
                "s_peaks",
                "s_valleys",
                "two_peaks_certified",
                "identified_fraction",
                "envelope_length",
            ):
                row[key] = c.get(key, "")
            out.append(row)
    return out


def save(result, out):
    out = pt.out_dir(out)
    if not result["wings"]:
        return []
    paths = [pt.write_table_csv(out / f"{NAME}_table.csv", rows(result))]
    if result["summary"]:
        paths.append(pt.write_table_csv(out / f"{NAME}_summary.csv", result["summary"]))
    kap = []
    for w in result["wings"]:
        for method in ("shape", "paper"):
            for s, k in zip(w["s"], w["kappa"][method]):
                kap.append({"image": w["name"], "method": method, "s": float(s), "kappa": float(k)})
    paths.append(pt.write_table_csv(out / f"{NAME}_kappa.csv", kap))
    return paths


def _plot_margins(result, out):
    wings = result["wings"]
    ncol = 5
    nrow = int(np.ceil(len(wings) / ncol))
    fig, axes = pt.subplots(nrow, ncol, figsize=(2.6 * ncol, 2.2 * nrow), squeeze=False)
    for ax in axes.ravel():
        ax.axis("off")
    for ax, w in zip(axes.ravel(), wings):
        sh = w["estimates"]["shape"]
        if w["thumb"] is not None:
            H, W = w["image_shape"][:2]
            ax.imshow(w["thumb"], cmap="gray", extent=(-0.5, W - 0.5, H - 0.5, -0.5))
        p = w["points"]
        ax.plot(p[:, 0], p[:, 1], color="C1", lw=1.6, label="margin (data)")
        if sh.rebuilt is not None:
            ax.plot(
                sh.rebuilt[:, 0],
                sh.rebuilt[:, 1],
                color="C0",
                lw=1.0,
                ls="--",
                label="rebuilt (shape)",
            )
        ax.plot(p[[0, -1], 0], p[[0, -1], 1], "^", color="C3", ms=4)
        ax.set_title(
            f"{short_name(w['name'])}: {'ok' if sh.success else sh.status.name}, "
            f"rebuild {sh.rebuild_error:.1%}",
            fontsize=7.5,
        )
        ax.set_aspect("equal")  # the colours are named in the title (a legend covered a wing)
    fig.suptitle(
        "Fig. 8: margins (orange) and the shape-method rebuild (blue dashed); "
        "triangles: hinge ends",
        fontsize=9,
    )
    return pt.save_figure(fig, out, f"{NAME}_margins", dpi=100)


def _sign_row(ax, row: int, s, kappa) -> None:
    """One wing's Eq. (8) kappa as a strip: red where it is negative, grey where positive,
    white where it is not finite (its magnitude swings over many decades: the sign is what
    tells the scheme apart from the shape method)."""
    k = np.asarray(kappa, float)
    code = np.where(~np.isfinite(k), np.nan, np.where(k < 0, 1.0, 0.0))
    edges = np.r_[s[0], 0.5 * (np.asarray(s[1:]) + np.asarray(s[:-1])), s[-1]]
    ax.pcolormesh(
        edges,
        [row - 0.4, row + 0.4],
        code[None, :],
        cmap=_SIGN_CMAP,
        vmin=0,
        vmax=1,
        shading="flat",
    )


_SIGN_CMAP = ListedColormap(["0.8", "tab:red"])


def plot(result, out):
    """Two PNGs: kappa(s) by group and method (``fig8_inference.png``, returned) and the margins
    over the images (``fig8_margins.png``)."""
    out = pt.out_dir(out)
    fig, axes = pt.subplots(2, 3, figsize=(12, 6.4))
    if not result["wings"]:
        for ax in axes.ravel():
            ax.axis("off")
        axes[0, 0].text(0, 0.5, result["skipped"] or "no wings", fontsize=9)
        return pt.save_figure(fig, out, NAME)
    titles = {"drosophila": "Drosophila", "mosquito": "mosquito", "other": "masks of other orders"}
    for j, group in enumerate(("drosophila", "mosquito", "other")):
        ws = [w for w in result["wings"] if w["group"] == group]
        ax, bx = axes[0, j], axes[1, j]
        for i, w in enumerate(ws):
            sh = w["estimates"]["shape"]
            k = w["kappa"]["shape"]
            med = np.nanmedian(k)
            c = colormaps["tab20"](i % 20)
            ax.plot(
                w["s"],
                k / med,
                color=c,
                lw=1.0 if sh.success else 0.6,
                ls="-" if sh.success else ":",
                label=short_name(w["name"]),
            )
            f = w["features"]
            if f["profile"]:
                ax.plot([f["s_ant"], f["s_post"]], [f["k_ant"], f["k_post"]], "v", color=c, ms=4)
                ax.plot(f["s_min"], f["k_min"], "o", color=c, ms=3)
            _sign_row(bx, i, w["s"], w["kappa"]["paper"])
        n_ok = sum(w["estimates"]["shape"].success for w in ws)
        n_prof = sum(w["features"]["profile"] for w in ws if w["estimates"]["shape"].success)
        n_cert = sum(
            w["certified"]["two_peaks_certified"] for w in ws if w["estimates"]["shape"].success
        )
        n_one = sum(
            w["certified"]["peaks_certified"] == 1 for w in ws if w["estimates"]["shape"].success
        )
        ax.set_yscale("log")
        ax.set_title(
            f"{titles[group]}: shape method, kappa / median\n2 interior peaks on the estimate: "
            f"{n_prof} of {n_ok}\ncertified by the envelope: 2 peaks on {n_cert}, 1 peak on {n_one}",
            fontsize=8,
        )
        if ws:  # a band above the curves for the legend (inside it covered some)
            rows = int(np.ceil(len(ws) / 2))
            band = min(0.45, 0.08 + 0.045 * rows)
            lo, hi = ax.get_ylim()
            ax.set_ylim(lo, lo * (hi / lo) ** (1.0 / (1.0 - band)))
            ax.legend(fontsize=6, ncol=2, frameon=False, loc="upper center")
        neg = [float(np.mean(w["kappa"]["paper"] < 0)) for w in ws]
        bx.set_yticks(range(len(ws)), [short_name(w["name"]) for w in ws], fontsize=6)
        bx.set_ylim(len(ws) - 0.5, -0.5)
        bx.set_xlim(0, 1)
        bx.set_title(
            f"{titles[group]}: paper's Eq. (8), kappa(0) = 1 px$^2$\n"
            f"red: kappa < 0 (on {np.median(neg) if neg else np.nan:.0%} of s, median)",
            fontsize=8,
        )
        bx.set_xlabel("s / L")
    axes[0, 0].set_ylabel("kappa / median kappa")
    axes[1, 0].set_ylabel("wing")
    fig.suptitle(
        "Fig. 8: inferred stiffness on a common s grid (markers: peaks and distal minimum of "
        "wings with the paper's profile); below: the sign of the paper's Eq. (8)",
        fontsize=9,
    )
    path = pt.save_figure(fig, out, NAME)
    _plot_margins(result, out)
    _plot_envelopes(result, out)
    return path


def _plot_envelopes(result, out):
    """``fig8_inference_envelopes.png``: each wing's envelope, its certified peaks and valleys."""
    wings = [w for w in result["wings"] if w["envelope"] is not None]
    ncol = 5
    nrow = max(1, int(np.ceil(len(wings) / ncol)))
    fig, axes = pt.subplots(
        nrow, ncol, figsize=(2.7 * ncol, 2.1 * nrow + 0.9), squeeze=False, sharex=True
    )
    for ax in axes.ravel()[len(wings) :]:
        ax.axis("off")
    for k, (ax, w) in enumerate(zip(axes.ravel(), wings)):
        env, sh = w["envelope"], w["estimates"]["shape"]
        draw_envelope(ax, env, label=k == 0)
        ax.plot(sh.s, sh.kappa, color="C0", lw=0.7, label="kappa (estimate)" if k == 0 else None)
        peaks, valleys = certified_peaks(env), certified_valleys(env)
        ax.plot(
            env.s[peaks],
            env.lower[peaks],
            "^",
            color="C3",
            ms=6,
            mec="k",
            mew=0.5,
            label="certified peak" if k == 0 else None,
        )
        ax.plot(
            env.s[valleys],
            env.upper[valleys],
            "v",
            color="C1",
            ms=6,
            mec="k",
            mew=0.5,
            label="certified valley" if k == 0 else None,
        )
        ax.set_yscale("log")
        ax.set_title(
            f"{short_name(w['name'])}: {len(peaks)} certified peak{'s' if len(peaks) != 1 else ''}\n"
            f"identified {np.mean(env.identified):.0%}"
            + ("" if sh.success else f", {sh.status.name}"),
            fontsize=7.5,
        )
        ax.tick_params(labelsize=7)
        if k % ncol == 0:
            ax.set_ylabel("kappa / (F L^2)", fontsize=7)
        if k >= len(wings) - ncol:
            ax.set_xlabel("s / L", fontsize=7)
    if wings:
        fig.legend(
            *axes.ravel()[0].get_legend_handles_labels(),
            loc="lower center",
            ncol=6,
            fontsize=7,
            frameon=False,
        )
    fig.suptitle(
        "Fig. 8: envelopes of kappa's harmonic mean over stretches of 0.1 L (every profile that fits). "
        "A peak is certified at stretch i when stretches on both sides have upper bounds below "
        "lower[i];\ntwo peaks count as two only with a certified valley between them (an upper bound "
        "below both peaks' lower bounds)",
        fontsize=8,
    )
    # save_figure lays out once more: the rect goes there (else the legend row sits on the s / L labels)
    return pt.save_figure(fig, out, f"{NAME}_envelopes", dpi=100, rect=(0, 0.035, 1, 1))


def _run(args):
    """run() with the command-line arguments."""
    return run()


def _report(result):
    """The summary lines main() prints."""
    if result["skipped"]:
        return [f"  skipped: {result['skipped']}"]
    lines = []
    for r in result["summary"]:
        lines.append(
            f"  {r['group']}: {r['with_profile']} of {r['wings']} rebuilt wings have the two-peak "
            f"profile; anterior peak s in [{r['s_ant_min']:.2f}, {r['s_ant_max']:.2f}], posterior "
            f"[{r['s_post_min']:.2f}, {r['s_post_max']:.2f}], distal depth "
            f"[{r['depth_min']:.2f}, {r['depth_max']:.2f}]; certified by the envelope: two peaks on "
            f"{r['two_peaks_certified']}, one on {r['one_peak_certified']}, none on "
            f"{r['no_peak_certified']} (median identified fraction {r['identified_fraction_median']:.0%})"
        )
    return lines


def main(argv=None) -> int:
    """Command line: run, write the CSVs and the figures, print a summary."""
    return pt.run_main(NAME, __doc__, SEGMENTS, argv, _run, save, plot, _report)


if __name__ == "__main__":
    raise SystemExit(main())
