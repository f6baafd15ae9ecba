"""``wingopt batch INPUT... [--out DIR]``: stiffness inference for many wings (:mod:`wingopt.batch`).

Writes into ``DIR`` (default ``out/batch``): ``wings.csv`` (one row per input, always), ``kappa.csv`` (long form on
a common s grid), ``rebuilt.tps`` (rebuilt margins as TPS curves, for geomorph and
MorphoJ), ``junctions.csv`` (with ``--tps`` and ``--junctions``: file, landmark, s, distance, s_kappa),
``qc/<wing>.png`` (overlay per wing; ``FAILED: ...`` titles), ``overview.png``
(the whole batch on one page) and the resume store (``batch.json``, ``records/``).

Exit codes: 0 every wing succeeded, 1 some failed (the count and the table are printed),
2 bad usage or input (including a resumed ``DIR`` run with other parameters).
"""

from __future__ import annotations

import argparse
import os
import sys

from wingopt.batch import BatchParams, infer_many
from wingopt.studies import label_batch_tables, read_groups

from .args import (
    BAND_LIMIT,
    add_landmark_options,
    add_out_option,
    band_request,
    command_logging,
    command_parser,
    error,
    positive_int,
    resolve_landmark_options,
    say,
    show_progress,
)

__all__ = ["batch_main", "build_parser", "first_failure", "DEFAULT_OUT"]

#: The output folder when ``--out`` is not given.
DEFAULT_OUT = os.path.join("out", "batch")


def build_parser() -> argparse.ArgumentParser:
    p = command_parser(
        "batch",
        "Infer kappa(s) for many wings: folders, globs, images, contour CSVs or TPS "
        "files.  One row per input in DIR/wings.csv, whatever happens to it.",
    )
    p.add_argument(
        "inputs",
        nargs="+",
        metavar="INPUT",
        help="folder (its images and CSVs), glob, image, CSV, or TPS file",
    )
    add_out_option(p, DEFAULT_OUT, "output folder, resumed if it exists")
    p.add_argument(
        "--workers",
        type=positive_int,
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
    p.add_argument(
        "--scale",
        type=float,
        help="length units per pixel where no SCALE= is given (default: none, pixels)",
    )
    p.add_argument("--pressure", type=float, default=0.0, help="blade pressure p L / F (default 0)")
    p.add_argument(
        "--method",
        choices=("shape", "output", "lsq", "paper", "closed"),
        default="shape",
        help="inference method, as for wingopt infer (default: shape, the shape-space fit)",
    )
    p.add_argument(
        "--smoothing",
        default="gcv",
        help="'gcv', 'noise' or a window in margin lengths (default gcv)",
    )
    p.add_argument(
        "--max-rebuild-error",
        type=float,
        default=0.02,
        help="rebuild distance (fraction of L) above which a wing fails (default 0.02)",
    )
    p.add_argument(
        "--mask",
        default="auto",
        choices=("auto", "binary", "texture", "mask", "dark", "bright"),
        help="segmentation method for images (default auto)",
    )
    p.add_argument(
        "--band",
        type=band_request,
        default="auto",
        help="a kappa band in kappa.csv (band_lo, band_hi, identified): 'auto' (default: "
        "the envelope with method shape, none with the others), 'envelope' (bounds on "
        "kappa's harmonic mean over stretches of 0.1 L over every profile that fits), "
        "'none' (or 0), or N bootstrap replicates of the method itself (2 .. 10000; "
        "'bootstrap' for the default count)",
    )
    p.add_argument(
        "--grid", type=positive_int, default=101, help="points of the common s grid (default 101)"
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
    p.epilog = BAND_LIMIT
    return p


def batch_main(argv=None) -> int:
    args = build_parser().parse_args(argv)
    with command_logging(args):
        return _batch(args)


def _batch(args) -> int:
    out = args.out or DEFAULT_OUT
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
            out=out,
            workers=args.workers,
            scheduler=args.scheduler,
            params=params,
            restart=args.restart,
            progress=show_progress(args),
        )
    except (ValueError, TypeError, OSError) as exc:
        return error("batch", exc)
    table = os.path.join(out, "wings.csv")
    if groups is not None:
        labelled = label_batch_tables(out, groups)
        say(f"wingopt batch: group labels for {labelled} wings from {args.groups}")
    n = len(result.wings)
    note = f" ({result.skipped} from the earlier run)" if result.skipped else ""
    if not result.success:
        say(
            f"wingopt batch: {result.failed} of {n} wings FAILED{note}; first: "
            f"{first_failure(result.wings)}; table: {table}"
        )
        return 1
    if not args.quiet:
        say(f"wingopt batch: all {n} wings succeeded{note}; table: {table}")
    return 0


def first_failure(wings) -> str:
    """``FILE: STATUS: MESSAGE`` of the first failed row of a ``wings`` table (one line).

    Examples
    --------
    >>> import pandas as pd
    >>> wings = pd.DataFrame({"file": ["a.png", "b.png"], "success": [True, False],
    ...                       "status": ["SUCCESS", "INVALID_INPUT"],
    ...                       "message": ["ok", "no such file: b.png"]})
    >>> first_failure(wings)
    'b.png: INVALID_INPUT: no such file: b.png'
    """
    bad = wings[~wings["success"].astype(bool)]
    if bad.empty:
        return "none"
    row = bad.iloc[0]
    name = os.path.basename(str(row.get("file", "?")))
    message = " ".join(str(row.get("message", "")).split())
    return f"{name}: {row.get('status', '?')}: {message}"


if __name__ == "__main__":  # pragma: no cover
    sys.exit(batch_main())
