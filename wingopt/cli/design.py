"""``wingopt design [IMAGE|CSV|SCENE.toml] [--port P] [--open]``: serve the kappa designer.

The input is optional: a scene file starts the designer on that scene; a
kappa CSV (a header naming ``kappa``, as the page exports) starts it on those
control points; an image or an outline CSV is shown under the margin, aligned
by its hinges, and can be fitted.  Exit codes: 0 after the server stops, 2 for
bad input or a missing ``design`` extra.
"""

from __future__ import annotations

import argparse
import logging
import sys

from wingopt.design import load_input, require_extra

from .args import command_logging, command_parser, error, point, say

__all__ = ["design_main", "build_parser"]


def build_parser() -> argparse.ArgumentParser:
    p = command_parser(
        "design",
        "Serve the interactive kappa designer on 127.0.0.1 and print its URL (also with "
        "--quiet; the page's exports go through the browser, so there is no --out). "
        "Needs the optional extra: pip install 'wingopt[design]'.",
    )
    p.add_argument(
        "input",
        nargs="?",
        metavar="IMAGE|CSV|SCENE.toml",
        help="scene file, kappa CSV (s,kappa), or a wing image / outline CSV to show and fit",
    )
    p.add_argument("--port", type=int, default=0, help="port (default: a free one)")
    p.add_argument("--open", action="store_true", help="open the page in the default browser")
    p.add_argument(
        "--hinge",
        nargs=2,
        metavar="X,Y",
        help="hinge points of an image/outline (anterior first), as for wingopt infer "
        "(default: the narrowest section near the base)",
    )
    return p


def _fail(msg: str, code: int = 2) -> int:
    return error("design", msg, code)


def design_main(argv=None) -> int:
    """Entry point of ``wingopt design`` (returns an exit code)."""
    args = build_parser().parse_args(argv)
    with command_logging(args):
        return _design(args)


def _design(args) -> int:
    try:
        require_extra()
    except ImportError as exc:
        return _fail(str(exc))
    if args.port < 0 or args.port > 65535:
        return _fail(f"--port must be in 0..65535, got {args.port}")
    try:
        hinge = None if not args.hinge else [point(h) for h in args.hinge]
    except argparse.ArgumentTypeError as exc:
        return _fail(f"--hinge needs X,Y X,Y: {exc}")
    try:
        start, overlay = load_input(args.input, hinge)
    except (ValueError, TypeError) as exc:
        return _fail(str(exc))
    from wingopt.design.page import serve  # Panel and Bokeh (optional): checked above

    handler = logging.StreamHandler(sys.stderr)  # the page's one-line reports (refused entries)
    handler.setFormatter(logging.Formatter("%(message)s"))
    page_log = logging.getLogger("wingopt.design")
    page_log.addHandler(handler)
    page_log.setLevel(logging.ERROR if args.quiet else logging.INFO)
    page_log.propagate = False  # one line per report, not twice through the wingopt handler

    def ready(url):
        say(f"wingopt design: serving at {url}  (Ctrl-C stops)")

    try:
        return serve(start, overlay=overlay, port=args.port, show=args.open, on_ready=ready)
    except OSError as exc:  # port in use, cannot bind
        return _fail(f"cannot serve on port {args.port}: {exc}")
