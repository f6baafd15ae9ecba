"""The grammar every ``wingopt`` subcommand shares, its argument types and its report line.

One grammar (:func:`command_parser` builds it; a new subcommand uses the same helpers):

- ``-q/--quiet`` prints nothing but errors and the one-line verdict of a failure;
- ``-v/--verbose`` also logs each step to stderr (``wingopt.*`` loggers at INFO);
- ``--out DIR`` is optional everywhere, and its help states its default
  (:func:`add_out_option`);
- a failure prints one line, ``wingopt SUBCOMMAND: error: MESSAGE``, to stderr
  (:func:`error`; argparse's own usage errors have the same form) and exits 2 for bad usage
  or input, 1 when the work itself failed;
- progress bars only on a terminal and never with ``--quiet`` (:func:`show_progress`).
"""

from __future__ import annotations

import argparse
import contextlib
import logging
import os
import sys
import warnings

from wingopt.inverse.infer import MAX_REPLICATES, parse_band

__all__ = [
    "Parser",
    "command_parser",
    "add_out_option",
    "add_verbosity_options",
    "setup_logging",
    "command_logging",
    "warnings_to_log",
    "show_progress",
    "error",
    "positive_int",
    "MAX_REPLICATES",
    "BAND_LIMIT",
    "say",
    "point",
    "index_pair",
    "band_request",
    "add_landmark_options",
    "resolve_landmark_options",
]


#: The limit as the help of ``infer`` and ``batch`` states it.
BAND_LIMIT = (
    f"--band N takes at most {MAX_REPLICATES} bootstrap replicates (each is a full re-fit); "
    "a larger N is refused at once."
)


class Parser(argparse.ArgumentParser):
    """An ArgumentParser whose usage errors are one line, ``PROG: error: MESSAGE (see PROG
    --help)``, and exit 2 (argparse would print the whole usage first).

    Examples
    --------
    >>> import contextlib, io
    >>> p = Parser(prog="wingopt x")
    >>> _ = p.add_argument("--n", type=int)
    >>> buf = io.StringIO()
    >>> with contextlib.redirect_stderr(buf):
    ...     try:
    ...         p.parse_args(["--n", "many"])
    ...     except SystemExit as exc:
    ...         print(exc.code)
    2
    >>> buf.getvalue()
    "wingopt x: error: argument --n: invalid int value: 'many' (see wingopt x --help)\\n"
    """

    def error(self, message):
        line = " ".join(str(message).split())
        self.exit(2, f"{self.prog}: error: {line} (see {self.prog} --help)\n")


def command_parser(name: str, description: str, **kwargs) -> argparse.ArgumentParser:
    """The parser of ``wingopt NAME``: its prog is ``wingopt NAME`` (so argparse's usage errors
    read ``wingopt NAME: error: ...``, as :func:`error` does) and it has ``-q``/``-v``.

    Examples
    --------
    >>> p = command_parser("solve", "Solve a scene.")
    >>> p.prog, p.parse_args(["-q"]).quiet, p.parse_args([]).verbose
    ('wingopt solve', True, False)
    """
    p = Parser(prog=f"wingopt {name}", description=description, **kwargs)
    add_verbosity_options(p)
    return p


def add_verbosity_options(p: argparse.ArgumentParser) -> None:
    """``-q/--quiet`` and ``-v/--verbose`` (mutually exclusive), as every subcommand has them
    (:func:`command_parser` adds them).

    Examples
    --------
    >>> import argparse
    >>> p = argparse.ArgumentParser()
    >>> add_verbosity_options(p)
    >>> vars(p.parse_args(["--verbose"]))
    {'quiet': False, 'verbose': True}
    """
    g = p.add_mutually_exclusive_group()
    g.add_argument(
        "-q",
        "--quiet",
        action="store_true",
        help="print nothing but errors and the one-line verdict of a failure",
    )
    g.add_argument("-v", "--verbose", action="store_true", help="also log each step to stderr")


def add_out_option(p: argparse.ArgumentParser, default: str, what: str = "output folder"):
    """``--out DIR``: optional, ``default`` None in the namespace (the command resolves it, as
    the help says) and the default stated in the help.

    Examples
    --------
    >>> p = command_parser("x", "")
    >>> add_out_option(p, "out/x")
    >>> p.parse_args([]).out is None, "default: out/x" in p.format_help()
    (True, True)
    """
    p.add_argument("--out", metavar="DIR", default=None, help=f"{what} (default: {default})")


def setup_logging(args) -> None:
    """The ``wingopt`` loggers on stderr: INFO with ``--verbose``, ERROR with ``--quiet``,
    WARNING otherwise.

    Examples
    --------
    >>> import argparse, logging
    >>> setup_logging(argparse.Namespace(verbose=True, quiet=False))
    >>> logging.getLogger("wingopt").level == logging.INFO
    True
    >>> setup_logging(argparse.Namespace(verbose=False, quiet=False))
    """
    level = (
        logging.INFO
        if getattr(args, "verbose", False)
        else logging.ERROR
        if getattr(args, "quiet", False)
        else logging.WARNING
    )
    root = logging.getLogger("wingopt")
    if not any(getattr(h, "_wingopt_cli", False) for h in root.handlers):
        handler = logging.StreamHandler(sys.stderr)
        handler.setFormatter(logging.Formatter("%(name)s: %(message)s"))
        handler._wingopt_cli = True
        # a root handler set up by someone else (a problem script's basicConfig) prints the
        # record already: not twice
        handler.addFilter(lambda record: not logging.getLogger().handlers)
        root.addHandler(handler)
    root.setLevel(level)


@contextlib.contextmanager
def command_logging(args):
    """:func:`setup_logging` for the duration of one command, then the ``wingopt`` logger as it
    was (a command run inside a longer Python session leaves its logging alone); the Python
    warnings raised meanwhile go to the log (:func:`warnings_to_log`).

    Examples
    --------
    >>> import argparse, logging
    >>> before = logging.getLogger("wingopt").level
    >>> with command_logging(argparse.Namespace(verbose=True, quiet=False)):
    ...     logging.getLogger("wingopt").level == logging.INFO
    True
    >>> logging.getLogger("wingopt").level == before
    True
    """
    log = logging.getLogger("wingopt")
    level, handlers = log.level, list(log.handlers)
    setup_logging(args)
    try:
        with warnings_to_log():  # inside: a warning is logged at this command's level
            yield
    finally:
        for h in [h for h in log.handlers if h not in handlers]:
            log.removeHandler(h)
        log.setLevel(level)


@contextlib.contextmanager
def warnings_to_log(name: str = "wingopt.cli"):
    """Collect the Python warnings raised inside the block and log each distinct one once, at
    INFO on logger ``name`` (so shown with ``--verbose``, as one line without its source line).

    A command reports its outcome itself (success, status, message); a numeric library's
    ``RuntimeWarning`` on the way (an overflow at an absurd pressure, say) is a detail of that,
    not a second verdict on the terminal.

    Examples
    --------
    >>> import warnings
    >>> with warnings_to_log():
    ...     warnings.warn("overflow in exp", RuntimeWarning)
    ...     warnings.warn("overflow in exp", RuntimeWarning)
    ...     print("no warning printed")
    no warning printed
    """
    log = logging.getLogger(name)
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        try:
            yield caught
        finally:
            seen = set()
            for w in caught:
                key = (w.category, str(w.message))
                if key in seen:
                    continue
                seen.add(key)
                log.info(
                    "%s: %s (%s:%s)",
                    w.category.__name__,
                    " ".join(str(w.message).split()),
                    os.path.basename(w.filename),
                    w.lineno,
                )


def show_progress(args, stream=None) -> bool:
    """Whether a progress bar is drawn: only on a terminal (``stream``, default stderr), never
    with ``--quiet``.

    Examples
    --------
    >>> import argparse, io
    >>> show_progress(argparse.Namespace(quiet=False), io.StringIO())
    False
    """
    if getattr(args, "quiet", False):
        return False
    stream = sys.stderr if stream is None else stream
    try:
        return bool(stream.isatty())
    except (AttributeError, ValueError):
        return False


def error(command: str, message: str, code: int = 2) -> int:
    """Write ``wingopt COMMAND: error: MESSAGE`` (one line) to stderr; returns ``code``.

    Examples
    --------
    >>> import contextlib, io
    >>> buf = io.StringIO()
    >>> with contextlib.redirect_stderr(buf):
    ...     error("infer", "no such file: a.png")
    2
    >>> buf.getvalue()
    'wingopt infer: error: no such file: a.png\\n'
    """
    line = " ".join(str(message).split())  # one line, whatever the message held
    say(f"wingopt{' ' + command if command else ''}: error: {line}", sys.stderr)
    return code


def positive_int(text) -> int:
    """An integer >= 1 (``--workers``, ``--grid``); anything else is a usage error.

    Examples
    --------
    >>> positive_int("4")
    4
    >>> positive_int("0")
    Traceback (most recent call last):
    ...
    argparse.ArgumentTypeError: expected an integer >= 1, got 0
    """
    try:
        v = int(text)
    except (TypeError, ValueError):
        raise argparse.ArgumentTypeError(f"expected an integer >= 1, got {text!r}") from None
    if v < 1:
        raise argparse.ArgumentTypeError(f"expected an integer >= 1, got {v}")
    return v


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
    """``"X,Y"`` -> (x, y); a pair of numbers passes through.

    Examples
    --------
    >>> point("10,20.5"), point((1, 2))
    ((10.0, 20.5), (1.0, 2.0))
    """
    try:
        x, y = (float(v) for v in (text.split(",") if isinstance(text, str) else text))
    except (TypeError, ValueError):
        raise argparse.ArgumentTypeError(f"expected X,Y (two numbers), got {text!r}") from None
    return (x, y)


def index_pair(text) -> tuple[int, int]:
    """``"I,J"`` -> (i, j); a pair of integers passes through.

    Examples
    --------
    >>> index_pair("6,12")
    (6, 12)
    """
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
    message (see :func:`resolve_landmark_options`).

    Examples
    --------
    >>> p = command_parser("x", "")
    >>> add_landmark_options(p)
    >>> p.parse_args(["--tps", "w.tps", "--hinge-landmarks", "6,12"]).hinge_landmarks
    (6, 12)
    """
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

    Examples
    --------
    >>> import argparse, io
    >>> args = argparse.Namespace(landmarks="5,11", tps=None, hinge_landmarks=None,
    ...                           landmark_numbers=None)
    >>> buf = io.StringIO()
    >>> resolve_landmark_options(args, "wingopt batch", buf)
    >>> args.hinge_landmarks, buf.getvalue().strip()
    ((5, 11), 'wingopt batch: --landmarks I,J is deprecated; use --hinge-landmarks 5,11')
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
    """``--band``: a count of bootstrap replicates (``"20"`` -> 20, at most
    :data:`MAX_REPLICATES`) or a band kind (``"auto"``, ``"envelope"``, ``"none"``,
    ``"bootstrap"``); the rule is :func:`wingopt.inverse.infer.parse_band`'s.

    Examples
    --------
    >>> band_request("20"), band_request("envelope"), band_request("none")
    (20, 'envelope', 'none')
    >>> band_request("999999")  # doctest: +ELLIPSIS
    Traceback (most recent call last):
    ...
    argparse.ArgumentTypeError: band: at most 1000 bootstrap replicates (each is a whole estimate), got 999999
    """
    text = str(text).strip()
    value = int(text) if text.lstrip("-").isdigit() else text
    try:
        parse_band(value)
    except (TypeError, ValueError) as exc:
        raise argparse.ArgumentTypeError(str(exc)) from None
    return value
