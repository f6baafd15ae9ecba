"""``wingopt batch INPUT... --out DIR``: stiffness inference for many wings (:mod:`wingopt.batch`).

Writes into ``DIR``: ``wings.csv`` (one row per input, always), ``kappa.csv`` (long form on
a common s grid), ``rebuilt.tps`` (rebuilt margins as TPS curves, for geomorph and
MorphoJ), ``junctions.csv`` (with ``--tps`` and ``--junctions``: file, landmark, s, distance, s_kappa),
``qc/<wing>.png`` (overlay per wing; ``FAILED: ...`` titles), ``overview.png``
(the whole batch on one page) and the resume store (``batch.json``, ``records/``).

Exit codes: 0 every wing succeeded, 1 some failed (the count and the table are printed),
2 bad usage or input (including a resumed ``DIR`` run with other parameters).
"""

from __future__ import annotations

import argparse
import logging
import os
import sys

from wingopt.batch import BatchParams, infer_many
from wingopt.studies import label_batch_tables, read_groups

from .args import add_landmark_options, band_request, resolve_landmark_options

__all__ = ["batch_main", "build_parser"]


def build_parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(
        prog="wingopt batch",
        description="Infer kappa(s) for many wings: folders, globs, images, contour CSVs or TPS "
        "files.  One row per input in DIR/wings.csv, whatever happens to it.",
    )
    p.add_argument(
        "inputs",
        nargs="+",
        metavar="INPUT",
        help="folder (its images and CSVs), glob, image, CSV, or TPS file",
    )
    p.add_argument(
        "--out", required=True, metavar="DIR", help="output folder (resumed if it exists)"
    )
    p.add_argument(
        "--workers",
        type=int,
        default=1,
        help="dask LocalCluster process workers (one thread each); 1 runs in this "
        "process (default 1)",
    )
    p.add_argument(
        "--scheduler",
        metavar="ADDRESS",
        help="join an existing dask cluster (e.g. tcp://host:8786) instead",
    )
    add_landmark_options(p)
    p.add_argument(
        "--mirror",
        choices=("auto", "none", "x"),
        default="auto",
        help="orientation of rebuilt.tps: auto mirrors left wings to right ones "
        "(default), x mirrors all, none keeps them",
    )
    p.add_argument("--scale", type=float, help="length units per pixel where no SCALE= is given")
    p.add_argument("--pressure", type=float, default=0.0, help="blade pressure p L / F")
    p.add_argument(
        "--method", choices=("shape", "output", "lsq", "paper", "closed"), default="shape"
    )
    p.add_argument(
        "--smoothing", default="gcv", help="'gcv', 'noise' or a window in margin lengths"
    )
    p.add_argument(
        "--max-rebuild-error",
        type=float,
        default=0.02,
        help="rebuild distance (fraction of L) above which a wing fails (default 0.02)",
    )
    p.add_argument(
        "--mask", default="auto", choices=("auto", "binary", "texture", "mask", "dark", "bright")
    )
    p.add_argument(
        "--band",
        type=band_request,
        default=0,
        help="a kappa band in kappa.csv (band_lo, band_hi, identified): N bootstrap "
        "replicates of the method itself, 'bootstrap' for the default count, or "
        "'envelope' (method shape: bounds on kappa's harmonic mean over stretches of "
        "0.1 L over every profile that fits, ~5-10 s per wing; default 0: none)",
    )
    p.add_argument(
        "--grid", type=int, default=101, help="points of the common s grid (default 101)"
    )
    p.add_argument("--no-qc", action="store_true", help="no per-wing QC figures")
    p.add_argument(
        "--groups",
        metavar="GROUPS.csv",
        help="wing -> group table (a file/id column and a 'group' column): adds a group column "
        "to wings.csv and kappa.csv (for `wingopt compare`)",
    )
    p.add_argument(
        "--restart",
        action="store_true",
        help="discard an earlier run in DIR instead of resuming it",
    )
    p.add_argument("--quiet", action="store_true", help="no progress bar")
    p.add_argument("-v", "--verbose", action="store_true", help="log progress")
    return p


def batch_main(argv=None) -> int:
    args = build_parser().parse_args(argv)
    if args.verbose:
        logging.basicConfig(level=logging.INFO, format="%(name)s: %(message)s")
    try:
        resolve_landmark_options(args, "wingopt batch", sys.stderr)
        groups = None if args.groups is None else read_groups(args.groups)
        params = BatchParams(
            pressure=args.pressure,
            method=args.method,
            smoothing=args.smoothing,
            max_rebuild_error=args.max_rebuild_error,
            mask=args.mask,
            landmarks=args.hinge_landmarks,
            tps=args.tps,
            junctions=args.junctions,
            mirror=args.mirror,
            grid=args.grid,
            band=args.band,
            scale=args.scale,
            qc=not args.no_qc,
        )
        result = infer_many(
            args.inputs,
            out=args.out,
            workers=args.workers,
            scheduler=args.scheduler,
            params=params,
            restart=args.restart,
            progress=False if args.quiet else True,
        )
    except (ValueError, TypeError, OSError) as exc:
        sys.stderr.write(f"wingopt batch: error: {exc}\n")
        return 2
    table = os.path.join(args.out, "wings.csv")
    if groups is not None:
        labelled = label_batch_tables(args.out, groups)
        sys.stdout.write(f"wingopt batch: group labels for {labelled} wings from {args.groups}\n")
    n = len(result.wings)
    note = f" ({result.skipped} from the earlier run)" if result.skipped else ""
    if not result.success:
        sys.stdout.write(
            f"wingopt batch: {result.failed} of {n} wings FAILED{note}; table: {table}\n"
        )
        return 1
    sys.stdout.write(f"wingopt batch: all {n} wings succeeded{note}; table: {table}\n")
    return 0


if __name__ == "__main__":  # pragma: no cover
    sys.exit(batch_main())
