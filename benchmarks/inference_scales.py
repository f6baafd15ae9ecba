#!/usr/bin/env python
"""The same wing at any pixel size and orientation, and cut by the frame: ``wingopt infer``'s calls.

Run ``python benchmarks/inference_scales.py`` (about ten minutes; ``--quick``: three
photographs, printed only).  Every shared image (``../shared/wings`` or ``$WINGOPT_WINGS``; without them
the script says so and exits 0) is

- resized by 0.5 (anti-aliased), 2 and 4 (bilinear), turned by 15, 30, 60, 135 and 250
  degrees (bilinear, on a canvas of the image's border median: its own background) and by
  90 and 180, and mirrored; each variant should succeed like the original;
- cut in halves -- left, right, top, bottom: through the blade, its tip or base half and
  its anterior or posterior half -- each of which must not come back SUCCESS;
- and three photographs are run at 8x (19 MP) through the CLI itself, in a child process,
  against the original, for the wall time and the peak memory (resident set size).

Variants are written to a temporary folder, never into the repository.  The pipeline is the
CLI's: automatic mask and hinge, the default method, the frame check.  It writes
``benchmarks/inference_scales_results.md``.
"""

from __future__ import annotations

import argparse
import os
import subprocess
import sys
import tempfile
import time
import warnings
from pathlib import Path

import wingopt  # noqa: F401  first: its import caps the BLAS thread pools (wingopt._threads)

ROOT = Path(__file__).resolve().parents[1]
if str(ROOT) not in sys.path:
    sys.path.insert(0, str(ROOT))

import numpy as np  # noqa: E402

from benchmarks._report import md_table, publish  # noqa: E402

HERE = Path(__file__).resolve().parent
LARGE = (
    "drosophila_mlmorph_63001.jpg",
    "drosophila_mlmorph_63014.jpg",
    "drosophila_mlmorph_63036.jpg",
)
QUICK = LARGE


def background(a):
    """The median of the image's border pixels (per channel): its own background level."""
    g = a.astype(float)
    border = np.concatenate([g[0], g[-1], g[:, 0], g[:, -1]], axis=0)
    return np.median(border, axis=0)


def turned(a, degrees):
    """``a`` turned anticlockwise by ``degrees``: exact for multiples of 90, else bilinear on a
    canvas (the whole turned frame) filled with the image's own background level."""
    from skimage import transform

    if degrees % 90 == 0:
        return np.ascontiguousarray(np.rot90(a, degrees // 90))
    r = transform.rotate(
        a.astype(float),
        degrees,
        resize=True,
        order=1,
        mode="constant",
        cval=np.nan,
        preserve_range=True,
    )
    nan = np.isnan(r)
    r[nan] = np.broadcast_to(background(a), r.shape)[nan]
    return np.clip(np.round(r), 0, 255).astype(a.dtype)


def resized(a, factor):
    """``a`` resized by ``factor`` (bilinear; anti-aliased when shrinking)."""
    from skimage import transform

    b = transform.rescale(
        a.astype(float),
        factor,
        order=1,
        anti_aliasing=factor < 1,
        channel_axis=-1 if a.ndim == 3 else None,
        preserve_range=True,
    )
    return np.clip(np.round(b), 0, 255).astype(a.dtype)


def halves(a):
    H, W = a.shape[:2]
    return {
        "left half": a[:, : W // 2],
        "right half": a[:, W // 2 :],
        "top half": a[: H // 2],
        "bottom half": a[H // 2 :],
    }


def run(path: Path):
    """The CLI's calls on one image: (success, status, rebuild % or message, route, scale, s)."""
    from wingopt.imaging.frame import with_frame_check
    from wingopt.imaging.margin import load_margin
    from wingopt.imaging.smoothing import IMAGE_MIN_WIDTH
    from wingopt.inverse import infer_stiffness

    t0 = time.perf_counter()
    try:
        pts, info = load_margin(path, None, mask_method="auto")
        est = with_frame_check(infer_stiffness(pts, min_width=IMAGE_MIN_WIDTH), info)
        out = (
            bool(est.success),
            est.status.name,
            f"{100 * est.rebuild_error:.2f}",
            info["mask_method"],
            f"{info['mask_scale']:.2f} / {info['mask_factor']}",
        )
    except ValueError as exc:
        out = (False, "INVALID_INPUT", str(exc)[:60], "--", "--")
    return out + (f"{time.perf_counter() - t0:.1f}",)


def cli_run(path: Path, out: Path):
    """``wingopt infer`` in a child process: (exit code, wall s, peak RSS MB (the child's
    VmHWM), what it said)."""
    cmd = [
        sys.executable,
        "-c",
        "import sys; from wingopt.cli.infer import infer_main; rc = infer_main(sys.argv[1:]); "
        "hwm = [x for x in open('/proc/self/status') if x.startswith('VmHWM')]; "
        "print('MAXRSS', hwm[0].split()[1] if hwm else 0); sys.exit(rc)",
        str(path),
        "--out",
        str(out),
    ]
    env = dict(os.environ, PYTHONPATH=str(ROOT), MPLBACKEND="Agg")
    t0 = time.perf_counter()
    r = subprocess.run(cmd, capture_output=True, text=True, env=env)
    wall = time.perf_counter() - t0
    lines = r.stdout.strip().splitlines()
    rss = next((int(x.split()[1]) for x in lines if x.startswith("MAXRSS")), 0) / 1024
    said = next((x for x in lines if not x.startswith("MAXRSS")), r.stderr.strip()[-120:])
    return r.returncode, wall, rss, said


def main(argv=None) -> int:
    from skimage import io

    from problems import wings_dir

    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true", help="three photographs only")
    args = ap.parse_args(argv)
    warnings.filterwarnings("ignore")
    import logging

    logging.disable(logging.WARNING)
    folder = wings_dir()
    names = sorted(
        p.name for p in folder.glob("*") if p.suffix.lower() in (".png", ".jpg", ".jpeg")
    )
    if args.quick:
        names = [n for n in names if n in QUICK]
    if not names:
        print(f"benchmarks/inference_scales.py: no shared images at {folder}; skipped")
        return 0
    variants = {
        "original": lambda a: a,
        "0.5x": lambda a: resized(a, 0.5),
        "2x": lambda a: resized(a, 2),
        "4x": lambda a: resized(a, 4),
        "turned 15": lambda a: turned(a, 15),
        "turned 30": lambda a: turned(a, 30),
        "turned 60": lambda a: turned(a, 60),
        "turned 135": lambda a: turned(a, 135),
        "turned 250": lambda a: turned(a, 250),
        "turned 90": lambda a: turned(a, 90),
        "turned 180": lambda a: turned(a, 180),
        "mirrored": lambda a: np.ascontiguousarray(a[:, ::-1]),
    }
    rows, counts, crop_rows, crop_counts, big_rows = [], {}, [], [0, 0, 0], []
    with tempfile.TemporaryDirectory(prefix="wingopt-scales-") as tmp:
        tmp = Path(tmp)
        for name in names:
            a = io.imread(folder / name)
            for label, f in variants.items():
                p = tmp / f"{label.replace(' ', '_')}_{Path(name).stem}.png"
                b = f(a)
                io.imsave(p, np.ascontiguousarray(b), check_contrast=False)
                r = run(p)
                rows.append([name, label, f"{b.shape[1]}x{b.shape[0]}", *r])
                c = counts.setdefault(label, [0, 0])
                c[0] += r[0]
                c[1] += 1
                print(f"{name} {label}: {r[1]} {r[2]}", file=sys.stderr, flush=True)
            for label, b in halves(a).items():
                p = tmp / f"{label.replace(' ', '_')}_{Path(name).stem}.png"
                io.imsave(p, np.ascontiguousarray(b), check_contrast=False)
                r = run(p)
                crop_rows.append([name, label, *r])
                crop_counts[0] += 1
                crop_counts[1] += r[1] == "TRUNCATED"
                crop_counts[2] += r[0]
                print(f"{name} {label}: {r[1]} {r[2]}", file=sys.stderr, flush=True)
        for name in [n for n in LARGE if n in names]:
            a = io.imread(folder / name)
            p8 = tmp / f"x8_{Path(name).stem}.png"
            io.imsave(p8, resized(a, 8), check_contrast=False)
            res = {}
            for label, p in (("original", folder / name), ("8x", p8)):
                rc, wall, rss, said = cli_run(p, tmp / f"out_{label}")
                res[label] = (rc, wall, rss, said)
                print(
                    f"{name} {label}: exit {rc} {wall:.1f} s {rss:.0f} MB",
                    file=sys.stderr,
                    flush=True,
                )
            (rc0, w0, m0, _), (rc8, w8, m8, s8) = res["original"], res["8x"]
            big_rows.append(
                [
                    name,
                    rc0,
                    f"{w0:.1f}",
                    f"{m0:.0f}",
                    rc8,
                    f"{w8:.1f}",
                    f"{m8:.0f}",
                    f"{w8 / w0:.2f}",
                    s8.split(": ", 1)[-1].split(", kappa")[0][:70],
                ]
            )
    total = sum(c[0] for c in counts.values()), sum(c[1] for c in counts.values())
    md = [
        "# The same wing at any pixel size and orientation, and cut by the frame (`wingopt infer` calls)",
        "",
        f"One run on {len(names)} images; {total[0]} of {total[1]} variants succeed ("
        + ", ".join(f"{k}: {v[0]}/{v[1]}" for k, v in counts.items())
        + f"); 1-minute load "
        f"{os.getloadavg()[0]:.2f} at the end.  `mask scale / factor`: the wing's size over the "
        "reference (350 px, square root of its area) and the block factor the photograph routes "
        "ran at (`wingopt.imaging.segmentation.wing_mask`).",
        "",
        "## Resized and turned",
        "",
    ]
    md += md_table(
        [
            "image",
            "variant",
            "pixels",
            "success",
            "status",
            "rebuild % L",
            "mask route",
            "mask scale / factor",
            "s",
        ],
        rows,
    )
    md += [
        "",
        "## Halves: cut by the frame through the blade",
        "",
        f"{crop_counts[0]} halves: {crop_counts[1]} TRUNCATED, {crop_counts[2]} SUCCESS (each a "
        "miss: a crop through the blade must not succeed).",
        "",
    ]
    md += md_table(
        [
            "image",
            "half",
            "success",
            "status",
            "rebuild % L / message",
            "mask route",
            "mask scale / factor",
            "s",
        ],
        crop_rows,
    )
    if big_rows:
        md += [
            "",
            "## 8x (19 MP): the CLI in a child process against the original",
            "",
            "Wall seconds include the child's start-up and imports; memory is the child's peak "
            "resident set.",
            "",
        ]
        md += md_table(
            [
                "image",
                "exit (1x)",
                "wall s (1x)",
                "MB (1x)",
                "exit (8x)",
                "wall s (8x)",
                "MB (8x)",
                "time ratio 8x / 1x",
                "8x says",
            ],
            big_rows,
        )
    if args.quick:
        print("\n".join(md))
    else:
        publish(md, HERE / "inference_scales_results.md")
    return 0


if __name__ == "__main__":
    sys.exit(main())
