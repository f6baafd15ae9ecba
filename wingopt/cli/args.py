"""Argument types and the report line shared by the wingopt commands (``infer``, ``batch``,
``design``)."""

from __future__ import annotations

import argparse
import sys

from wingopt.inverse.infer import parse_band

__all__ = [
    "say",
    "point",
    "index_pair",
    "band_request",
    "add_landmark_options",
    "resolve_landmark_options",
]


def say(line: str, stream=None) -> None:
    """Write one report line of a command to ``stream`` (default stdout): the command line is
    the layer that prints; the library logs.

    Examples
    --------
    >>> import io
    >>> buf = io.StringIO()
    >>> say("wingopt infer: ok", buf)
    >>> buf.getvalue()
    'wingopt infer: ok\\n'
    """
    (stream or sys.stdout).write(f"{line}\n")
    if stream is None or stream is sys.stdout:
        sys.stdout.flush()


def point(text) -> tuple[float, float]:
    """``"X,Y"`` -> (x, y); a pair of numbers passes through."""
    try:
        x, y = (float(v) for v in (text.split(",") if isinstance(text, str) else text))
    except (TypeError, ValueError):
        raise argparse.ArgumentTypeError(f"expected X,Y (two numbers), got {text!r}") from None
    return (x, y)


def index_pair(text) -> tuple[int, int]:
    """``"I,J"`` -> (i, j); a pair of integers passes through."""
    try:
        i, j = (int(v) for v in (text.split(",") if isinstance(text, str) else text))
    except (TypeError, ValueError):
        raise argparse.ArgumentTypeError(f"expected I,J (two integers), got {text!r}") from None
    return (i, j)


def add_landmark_options(p: argparse.ArgumentParser) -> None:
    """The TPS options ``infer`` and ``batch`` share, with one meaning in both:
    ``--tps FILE`` (the landmarks file; the hinge cut from its record), ``--hinge-landmarks I,J``
    (the cut's two landmarks) and ``--junctions LIST`` (landmarks projected onto the margin).
    ``--landmarks`` and ``--landmark-numbers`` are the old spellings, kept with a deprecation
    message (see :func:`resolve_landmark_options`)."""
    p.add_argument(
        "--tps",
        metavar="FILE",
        help="TPS landmarks file: the hinge cut of the input is taken from the record "
        "whose IMAGE= matches it (the line through --hinge-landmarks)",
    )
    p.add_argument(
        "--hinge-landmarks",
        type=index_pair,
        default=None,
        metavar="I,J",
        help="1-based TPS landmark numbers of the hinge cut (default 6,12: ml-morph's "
        "last costal and last vein landmark before the base)",
    )
    p.add_argument(
        "--junctions",
        metavar="LIST",
        help="1-based TPS landmark numbers to project onto the margin (e.g. 1,2,3,4: "
        "the ml-morph vein ends L5, L4, L3, L2); writes junctions.csv (needs --tps)",
    )
    p.add_argument("--landmarks", metavar="FILE|I,J", help=argparse.SUPPRESS)
    p.add_argument("--landmark-numbers", metavar="I,J", help=argparse.SUPPRESS)


def resolve_landmark_options(args, prog: str, stream) -> None:
    """Map the deprecated spellings onto ``args.tps`` and ``args.hinge_landmarks`` in place,
    writing one deprecation line per old flag to ``stream``.

    ``--landmarks I,J`` (two integers: the old ``batch`` spelling) is ``--hinge-landmarks I,J``;
    ``--landmarks FILE`` (the old ``infer`` spelling) is ``--tps FILE``;
    ``--landmark-numbers I,J`` is ``--hinge-landmarks I,J``.  Raises ValueError on a clash.
    """
    old = getattr(args, "landmarks", None)
    if old is not None:
        try:
            pair = index_pair(old)
        except argparse.ArgumentTypeError:
            pair = None
        if pair is not None:
            stream.write(f"{prog}: --landmarks I,J is deprecated; use --hinge-landmarks {old}\n")
            if args.hinge_landmarks is not None and tuple(args.hinge_landmarks) != pair:
                raise ValueError(
                    f"--landmarks {old} and --hinge-landmarks "
                    f"{','.join(map(str, args.hinge_landmarks))} disagree"
                )
            args.hinge_landmarks = pair
        else:
            stream.write(f"{prog}: --landmarks FILE is deprecated; use --tps {old}\n")
            if args.tps is not None and args.tps != old:
                raise ValueError(f"--landmarks {old!r} and --tps {args.tps!r} name different files")
            args.tps = old
    nums = getattr(args, "landmark_numbers", None)
    if nums is not None:
        try:
            pair = index_pair(nums)
        except argparse.ArgumentTypeError as exc:
            raise ValueError(f"--landmark-numbers: {exc}") from None
        stream.write(f"{prog}: --landmark-numbers is deprecated; use --hinge-landmarks {nums}\n")
        if args.hinge_landmarks is not None and tuple(args.hinge_landmarks) != pair:
            raise ValueError(f"--landmark-numbers {nums} and --hinge-landmarks disagree")
        args.hinge_landmarks = pair
    if args.hinge_landmarks is None:
        args.hinge_landmarks = (6, 12)


def band_request(text):
    """``--band``: a count of bootstrap replicates (``"20"`` -> 20) or a band kind (``"auto"``,
    ``"envelope"``, ``"none"``, ``"bootstrap"``); an absurd count is refused."""
    text = str(text).strip()
    value = int(text) if text.lstrip("-").isdigit() else text
    try:
        parse_band(value)
    except (TypeError, ValueError) as exc:
        raise argparse.ArgumentTypeError(str(exc)) from None
    return value
