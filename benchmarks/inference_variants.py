#!/usr/bin/env python
"""Robustness of ``wingopt infer`` to how a photograph is presented: turned, mirrored, halved, inverted.

Run ``python benchmarks/inference_variants.py`` (a few minutes).  Eight shared images
(``../shared/wings`` or ``$WINGOPT_WINGS``; without them the script says so and exits 0)
are turned by 90 and 180 degrees, mirrored, halved in size (anti-aliased) and inverted
(grey levels), written to a temporary folder (never into the repository), and run
through the CLI's calls (automatic mask and hinge, default method).  It prints one
markdown table and writes it to ``benchmarks/inference_variants_results.md``.

Every variant is the same wing, so each should succeed like its original; a miss must be
reported as one (``success=False`` with its reason), never as a success.
"""

from __future__ import annotations

import os
import sys
import tempfile
import time
import warnings
from pathlib import Path

import wingopt  # noqa: F401
from wingopt.threads import limited

ROOT = Path(__file__).resolve().parents[1]
if str(ROOT) not in sys.path:
    sys.path.insert(0, str(ROOT))

import numpy as np  # noqa: E402

from benchmarks._report import md_table, publish  # noqa: E402

HERE = Path(__file__).resolve().parent
IMAGES = (
    "drosophila_mlmorph_63001.jpg",
    "drosophila_mlmorph_63014.jpg",
    "drosophila_mlmorph_63036.jpg",
    "drosophila_mlmorph_63050.jpg",
    "drosophila_mlmorph_63064.jpg",
    "mosquito_balrog_ae_aegypti_01.png",
    "mask_salcedo_Hymenoptera_b1.png",
    "mask_salcedo_Mecoptera_Panorpa_fig314_1.png",
)


def _half(a):
    from skimage import transform

    b = transform.rescale(a, 0.5, channel_axis=-1 if a.ndim == 3 else None, anti_aliasing=True)
    return (b * 255).astype(np.uint8) if a.dtype == np.uint8 else b.astype(a.dtype)


def variants():
    from skimage import util

    return {
        "original": lambda a: a,
        "turned 90": np.rot90,
        "turned 180": lambda a: np.rot90(a, 2),
        "mirrored": lambda a: a[:, ::-1],
        "halved": _half,
        "inverted": util.invert,
    }


def run_variant(path: Path):
    from wingopt.imaging.margin import load_margin
    from wingopt.imaging.smoothing import IMAGE_MIN_WIDTH
    from wingopt.inverse import infer_stiffness

    c = time.perf_counter()
    try:
        pts, info = load_margin(path, None, mask_method="auto")
        est = infer_stiffness(pts, min_width=IMAGE_MIN_WIDTH if info["kind"] == "image" else 0.0)
        out = (
            bool(est.success),
            est.status.name,
            f"{100 * est.rebuild_error:.2f}",
            info["mask_method"],
        )
    except ValueError as exc:
        out = (False, "INVALID_INPUT", str(exc)[:60], "--")
    return out + (time.perf_counter() - c,)


@limited
def main(argv=None) -> int:
    from skimage import io

    from problems import wings_dir

    warnings.filterwarnings("ignore")
    folder = wings_dir()
    names = [n for n in IMAGES if (folder / n).exists()]
    if not names:
        print(f"benchmarks/inference_variants.py: no shared images at {folder}; skipped")
        return 0
    rows, counts = [], {}
    with tempfile.TemporaryDirectory(prefix="wingopt-variants-") as tmp:
        for name in names:
            a = io.imread(folder / name)
            for label, f in variants().items():
                p = Path(tmp) / f"{label.replace(' ', '_')}_{Path(name).stem}.png"
                io.imsave(p, np.ascontiguousarray(f(a)), check_contrast=False)
                ok, status, err, mask, t = run_variant(p)
                rows.append([name, label, ok, status, err, mask, f"{t:.1f}"])
                c = counts.setdefault(label, [0, 0])
                c[0] += ok
                c[1] += 1
                print(f"{name} {label}: {status} {err}", file=sys.stderr, flush=True)
    heads = ["image", "variant", "success", "status", "rebuild % L", "mask route", "s"]
    total = sum(c[0] for c in counts.values()), sum(c[1] for c in counts.values())
    md = [
        "# Presentation variants of the shared images (`wingopt infer` calls, default method)",
        "",
        f"One run; {total[0]} of {total[1]} succeed ("
        + ", ".join(f"{k}: {v[0]}/{v[1]}" for k, v in counts.items())
        + f"); 1-minute load "
        f"{os.getloadavg()[0]:.2f} at the end.",
        "",
    ] + md_table(heads, rows)
    publish(md, HERE / "inference_variants_results.md")
    return 0


if __name__ == "__main__":
    sys.exit(main())
