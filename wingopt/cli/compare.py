"""``wingopt compare BATCH_DIR --groups GROUPS.csv [--out DIR]``: where do groups of wings differ?

Reads a batch folder made with ``wingopt batch ... --band envelope`` (its ``wings.csv``,
``kappa.csv`` and ``batch.json``), takes each wing's group from ``GROUPS.csv`` (a key column
``file``/``id``/``image``/``name`` matched to the batch's files by name, base name or stem; the
label column ``--column``, default ``group``), and runs :func:`wingopt.compare_groups`.

Writes into ``DIR``: ``compare.csv`` (one row per comparison and stretch), ``compare.json``
(strict JSON: the settings, messages and per-stretch values; NaN as null) and ``compare.png``
(the difference and its simultaneous interval per stretch, significant ones marked, and each
group's K_l with the wings' envelopes).

Exit codes: 0 the comparison ran, 1 it could not test any stretch, 2 bad usage or input
(including a batch folder without envelopes: the message says how to rerun).
"""

from __future__ import annotations

import argparse
import csv
import os
import sys

from wingopt import _json
from wingopt.studies import compare_groups, read_groups

from .args import add_out_option, command_logging, command_parser, error, positive_int, say

__all__ = ["compare_main", "build_parser", "DEFAULT_OUT"]

#: The output folder when ``--out`` is not given.
DEFAULT_OUT = os.path.join("out", "compare")


def build_parser() -> argparse.ArgumentParser:
    """The parser of ``wingopt compare``."""
    p = command_parser(
        "compare",
        "Compare groups of wings along the margin: per stretch of the envelope, the "
        "difference of log10 K_l between groups with a family-wise permutation test, each "
        "wing's envelope carried through.",
    )
    p.add_argument("batch", metavar="BATCH_DIR", help="a `wingopt batch --band envelope` folder")
    p.add_argument("--groups", required=True, metavar="GROUPS.csv", help="wing -> group table")
    p.add_argument("--column", help="label column of GROUPS.csv (default 'group', else the second)")
    p.add_argument("--reference", help="the group the others are compared with")
    p.add_argument(
        "--profile",
        action=argparse.BooleanOptionalAction,
        default=True,
        help="compare profile shapes (each wing's own level of log K_l removed, which removes "
        "its unknown F; default), or levels of kappa/(F L^2) with --no-profile",
    )
    p.add_argument("--alpha", type=float, default=0.05, help="family-wise error (default 0.05)")
    p.add_argument(
        "--rule",
        choices=("interval", "strict"),
        default="interval",
        help="interval: the envelopes as the data (default); strict: a p-value at least that "
        "of every choice of values inside the envelopes",
    )
    p.add_argument(
        "--permutations",
        type=positive_int,
        default=4999,
        help="random relabellings (default 4999; all splits when there are fewer)",
    )
    p.add_argument("--seed", type=int, default=0, help="seed of the relabellings (default 0)")
    add_out_option(p, DEFAULT_OUT)
    return p


def _write_csv(path, rows):
    cols = list(rows[0].keys()) if rows else ["s"]
    with open(path, "w", newline="", encoding="utf-8") as fh:
        w = csv.DictWriter(fh, fieldnames=cols)
        w.writeheader()
        w.writerows(rows)


def compare_main(argv=None) -> int:
    """Entry point of ``wingopt compare`` (module docstring).

    Examples
    --------
    >>> import tempfile
    >>> from wingopt.cli.compare import compare_main
    >>> compare_main([tempfile.mkdtemp(), "--groups", "no.csv", "--out", tempfile.mkdtemp()])
    2
    """
    args = build_parser().parse_args(argv)
    with command_logging(args):
        return _compare(args)


def _compare(args) -> int:
    out = args.out or DEFAULT_OUT
    try:
        groups = read_groups(args.groups, column=args.column)
        res = compare_groups(
            args.batch,
            groups,
            alpha=args.alpha,
            profile=args.profile,
            reference=args.reference,
            rule=args.rule,
            permutations=args.permutations,
            seed=args.seed,
        )
    except (ValueError, TypeError, OSError) as exc:
        return error("compare", exc)
    os.makedirs(out, exist_ok=True)
    comps = list(res.comparisons.values()) if hasattr(res, "comparisons") else [res]
    rows = [r for c in comps for r in c.rows()]
    _write_csv(os.path.join(out, "compare.csv"), rows)
    doc = {
        "batch": os.path.abspath(args.batch),
        "groups": os.path.abspath(args.groups),
        "success": bool(res.success),
        "status": res.status.name,
        "message": res.message,
        "settings": {
            "alpha": args.alpha,
            "profile": args.profile,
            "rule": args.rule,
            "permutations": args.permutations,
            "seed": args.seed,
            "reference": comps[0].labels[0],
        },
        "comparisons": [
            {
                "group_a": c.labels[0],
                "group_b": c.labels[1],
                "success": c.success,
                "status": c.status.name,
                "message": c.message,
                "length": c.length,
                "permutations": c.permutations,
                "exact": c.exact,
                "critical": c.critical,
                "stretches": c.rows(),
            }
            for c in comps
        ],
    }
    _json.write(os.path.join(out, "compare.json"), doc)
    res.plot(os.path.join(out, "compare.png"))
    if not args.quiet:
        for c in comps:
            say(f"wingopt compare: {c.message}")
        say(f"wingopt compare: wrote compare.csv, compare.json, compare.png to {out}")
    return 0 if res.success else 1


if __name__ == "__main__":  # pragma: no cover
    sys.exit(compare_main())
