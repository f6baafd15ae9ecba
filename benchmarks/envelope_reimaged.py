"""Does the envelope hold when a photograph is imaged again?  The estimate of a re-imaged wing
against the original's envelope, by both envelope methods.

    python benchmarks/envelope_reimaged.py [--images 20] [--write]

For every shared image (``/work/shared/wings``; skipped when absent) the original is inferred
with the envelope by its default method (``infer_stiffness(points)``: the linearised model, with
the tube where it binds, IPOPT near the identified threshold) and, on the same fit, by
``method="ipopt"`` (IPOPT on every stretch).  The image is then imaged again four ways --
half and twice the pixel size (bilinear), turned by 30 degrees, re-encoded as a JPEG of
quality 75 -- and each variant is inferred without a band.  Its estimate's K_l on the
original's stretches (:func:`wingopt.inverse.envelope.harmonic_mean`) is checked against the
original's envelope on the stretches the envelope identifies inside [0.1, 0.9].  The table
gives, per method, the share of those stretches that hold the variant's estimate, and the
stretches identified.  ``--write`` writes ``benchmarks/envelope_reimaged_results.md``.
"""

from __future__ import annotations

import argparse
import os
import platform
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE))
sys.path.insert(0, str(HERE.parent))
from _report import md_table, publish  # noqa: E402

import wingopt  # noqa: E402,F401  first: its import caps the BLAS thread pools
from benchmarks.inference_scales import resized, turned  # noqa: E402
from wingopt.inverse.envelope import harmonic_mean, stiffness_envelope  # noqa: E402

WINGS = Path(os.environ.get("WINGOPT_WINGS", "/work/shared/wings"))


def estimate(path):
    from wingopt.imaging.margin import load_margin
    from wingopt.imaging.smoothing import IMAGE_MIN_WIDTH
    from wingopt.inverse import infer_stiffness

    pts, _ = load_margin(path, None, mask_method="auto")
    return pts, infer_stiffness(pts, min_width=IMAGE_MIN_WIDTH, band="none")


def variants(path: Path, tmp: Path):
    from skimage import io

    a = io.imread(path)
    if a.ndim == 3 and a.shape[2] == 4:
        a = a[..., :3]
    out = {}
    for name, b in (
        ("0.5x", resized(a, 0.5)),
        ("2x", resized(a, 2.0)),
        ("turned 30", turned(a, 30)),
    ):
        p = tmp / f"{path.stem}_{name.replace(' ', '')}.png"
        io.imsave(p, b, check_contrast=False)
        out[name] = p
    p = tmp / f"{path.stem}_q75.jpg"
    from PIL import Image

    rgb = a if a.ndim == 3 else np.repeat(a[..., None], 3, axis=2)
    Image.fromarray(np.asarray(rgb, np.uint8)).save(p, quality=75)
    out["JPEG q75"] = p
    return out


def held(env, est) -> np.ndarray:
    """On the envelope's identified inner stretches: whether the estimate's K_l is inside."""
    K = harmonic_mean(est.s, est.kappa, env.s, env.length)
    inner = env.identified & (env.s > 0.1) & (env.s < 0.9)
    inside = (K >= env.lower * (1 - 1e-9)) & (K <= env.upper * (1 + 1e-9))
    return inside[inner]


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--images", type=int, default=20)
    ap.add_argument("--write", action="store_true")
    args = ap.parse_args(argv)
    imgs = sorted(p for p in WINGS.glob("*") if p.suffix.lower() in (".jpg", ".png"))[: args.images]
    if not imgs:
        print(f"no images under {WINGS}: nothing to measure")
        return 0

    t0 = time.perf_counter()
    rows, tot = [], {"default": [0, 0], "ipopt": [0, 0]}
    per_variant = {}
    with tempfile.TemporaryDirectory() as td:
        tmp = Path(td)
        for path in imgs:
            _, est = estimate(path)
            if not est.success or est.shape_fit is None:
                rows.append([path.stem, est.status.name, "--", "--", "--", "--"])
                continue
            envs = {
                "default": stiffness_envelope(est.shape_fit),
                "ipopt": stiffness_envelope(est.shape_fit, method="ipopt"),
            }
            if est.reversed_fit:
                envs = {k: e.reversed() for k, e in envs.items()}
            cells = {k: [0, 0] for k in envs}
            for vname, vp in variants(path, tmp).items():
                try:
                    _, ev = estimate(vp)
                except ValueError:
                    continue
                if not ev.success:
                    continue
                for k, env in envs.items():
                    h = held(env, ev)
                    cells[k][0] += int(h.sum())
                    cells[k][1] += int(h.size)
                    tot[k][0] += int(h.sum())
                    tot[k][1] += int(h.size)
                    pv = per_variant.setdefault((vname, k), [0, 0])
                    pv[0] += int(h.sum())
                    pv[1] += int(h.size)
            ident = {
                k: int((e.identified & (e.s > 0.1) & (e.s < 0.9)).sum()) for k, e in envs.items()
            }
            rows.append(
                [
                    path.stem,
                    est.status.name,
                    f"{cells['default'][0]}/{cells['default'][1]}",
                    f"{cells['ipopt'][0]}/{cells['ipopt'][1]}",
                    ident["default"],
                    ident["ipopt"],
                ]
            )
            print(rows[-1], flush=True)
    load = os.getloadavg()

    def share(v):
        return f"{100 * v[0] / max(v[1], 1):.1f}% of {v[1]}"

    lines = [
        "# The envelope when a photograph is imaged again (`python benchmarks/envelope_reimaged.py --write`)",
        "",
        f"Machine: {platform.node() or 'vm'}, {os.cpu_count()} cores; load average (1, 5, 15 min) at "
        f"the end {load[0]:.1f}, {load[1]:.1f}, {load[2]:.1f}; {time.perf_counter() - t0:.0f} s.",
        "",
        "Each image's envelope from the original (both methods, on the same fit); each variant's "
        "estimate (no band) checked on the envelope's identified stretches inside [0.1, 0.9] "
        "(see the module docstring).  Cells: stretches holding the variant's estimate / "
        "identified stretches, summed over the four variants.",
        "",
        *md_table(
            [
                "image",
                "status",
                "held, default",
                "held, IPOPT everywhere",
                "identified (inner), default",
                "identified (inner), IPOPT",
            ],
            rows,
        ),
        "",
        *md_table(
            ["variant", "held, default", "held, IPOPT everywhere"],
            [
                [
                    v,
                    share(per_variant.get((v, "default"), [0, 0])),
                    share(per_variant.get((v, "ipopt"), [0, 0])),
                ]
                for v in ("0.5x", "2x", "turned 30", "JPEG q75")
            ],
        ),
        "",
        f"**Held in all**: default {share(tot['default'])}, IPOPT everywhere {share(tot['ipopt'])}.",
    ]
    out = HERE / "envelope_reimaged_results.md"
    if args.write:
        publish(lines, out)
    else:
        print("\n".join(lines))
    return 0


if __name__ == "__main__":
    sys.exit(main())
