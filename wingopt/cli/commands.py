"""The ``wingopt`` command.

Subcommands
-----------
``wingopt solve SCENE.toml [--out DIR] [--segments N]``
    Solve a scene file (or its ``[series]``): shape CSV, JSON metadata and a PNG.
``wingopt reproduce [FIG ...] [--out DIR]`` (default ``out/figures``)
    Run the paper's problem scripts in ``problems/`` (all when no FIG is given);
    FIG is a script name or its prefix (``fig2b``, ``fig5``, ``fig10``, ``sec23``).
    A script whose inputs are missing (Figs. 8, 9, the morphospace and the veins figure
    without the wing images) exits with code 3 and is reported as skipped, with the reason; skips are not
    failures.
``wingopt diagram SCENE.toml --parameter force --range A B [--out DIR]``
    Bifurcation diagram (:func:`wingopt.diagram`): CSV, special points JSON and a PNG.
``wingopt infer ...``
    Stiffness inference, delegated to :func:`wingopt.cli.infer.infer_main`.
``wingopt batch INPUT... [--out DIR] [--workers N | --scheduler ADDRESS]``
    Inference for many wings, delegated to :func:`wingopt.cli.batch.batch_main`.
``wingopt compare BATCH_DIR --groups GROUPS.csv [--out DIR]``
    Where groups of wings differ, delegated to :func:`wingopt.cli.compare.compare_main`.
``wingopt design [IMAGE|CSV|SCENE.toml] [--port P] [--open]``
    The interactive kappa designer (extra ``wingopt[design]``), :func:`wingopt.cli.design.design_main`.

Every subcommand takes ``-q/--quiet`` and ``-v/--verbose``, and ``--out DIR`` where it writes
files (:mod:`wingopt.cli.args`).  Exit codes: 0 success, 1 a run failed, 2 bad usage or input.
Failures print one line, ``wingopt COMMAND: error: MESSAGE``, to stderr.
"""

from __future__ import annotations

import argparse
import contextlib
import gc
import importlib
import importlib.util
import io
import logging
import os
import re
import sys
import time
from pathlib import Path

import numpy as np
from matplotlib import colormaps
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure
from tqdm.std import tqdm

import wingopt
from wingopt import _gc, _json
from wingopt.forward.continuation import series as run_series
from wingopt.forward.diagram import MEASURES, SEGMENTS_ADVICE, diagram
from wingopt.forward.solve import solve
from wingopt.io.scenes import load_scene
from wingopt.threads import limited

from .args import (
    Parser,
    add_out_option,
    command_logging,
    command_parser,
    error,
    positive_int,
    say,
    show_progress,
)

__all__ = [
    "main",
    "problems_dir",
    "find_problems",
    "CLIError",
    "PROBLEMS_ENV",
    "SKIPPED",
    "SUBCOMMANDS",
    "REPRODUCE_OUT",
]

#: The environment variable naming another folder of problem scripts.
PROBLEMS_ENV = "WINGOPT_PROBLEMS"


class CLIError(Exception):
    """A failure reported as one line on stderr with exit code ``code``.

    Examples
    --------
    >>> from wingopt.cli import CLIError, find_problems
    >>> try:
    ...     find_problems(["fig99"])
    ... except CLIError as exc:
    ...     print(exc.code, exc)
    2 no problem script matches 'fig99' (known: ...)
    """

    def __init__(self, message: str, code: int = 1):
        super().__init__(message)
        self.code = code


# ---------------------------------------------------------------------------- problems
def problems_dir() -> Path:
    """The folder of the problem scripts (``$WINGOPT_PROBLEMS`` overrides).

    The scripts are the top-level package :mod:`problems`, installed beside :mod:`wingopt`
    (a wheel ships both). In a source checkout whose installed package does not carry it,
    the ``problems/`` folder next to ``wingopt/`` is used and made importable.

    Examples
    --------
    >>> from wingopt.cli import problems_dir
    >>> (problems_dir() / "scenes" / "two_bump_wing.toml").is_file()
    True
    """
    env = os.environ.get(PROBLEMS_ENV)
    if env:
        return Path(env)
    return _problems_package_dir()


def _problems_package_dir() -> Path:
    """Where ``import problems`` resolves (the checkout's folder when nothing is installed)."""
    spec = importlib.util.find_spec("problems")
    if spec is None or spec.origin is None:
        checkout = Path(wingopt.__file__).resolve().parents[1]
        if not (checkout / "problems" / "__init__.py").is_file():
            return checkout / "problems"  # find_problems reports it missing
        sys.path.insert(0, str(checkout))
        importlib.invalidate_caches()
        spec = importlib.util.find_spec("problems")
    return Path(spec.origin).resolve().parent


def find_problems(names=None, folder: Path | None = None) -> list[Path]:
    """Problem scripts matching ``names`` (all when empty), in a stable order.

    A name matches a script ``fig5_case_study.py`` if it is the full stem
    (``fig5_case_study``), the part before the first underscore (``fig5``), or a
    prefix of that part followed by a letter (``fig2`` matches ``fig2b`` and
    ``fig2c`` but ``fig1`` does not match ``fig10``).

    Examples
    --------
    >>> from wingopt.cli import find_problems
    >>> [p.stem for p in find_problems(["fig2", "sec23"])]
    ['fig2b_elastica', 'fig2c_nonuniform', 'sec23_fixed_area']
    """
    folder = problems_dir() if folder is None else Path(folder)
    if not folder.is_dir():
        raise CLIError(
            f"problems folder not found: {folder} (run from a source checkout "
            f"or set {PROBLEMS_ENV})",
            2,
        )
    scripts = sorted(
        (p for p in folder.glob("*.py") if not p.name.startswith("_")),
        key=lambda p: _sort_key(p.stem),
    )
    if not names:
        return scripts
    chosen = []
    for name in names:
        name = name[:-3] if name.endswith(".py") else name
        hits = [p for p in scripts if _matches(p.stem, name)]
        if not hits:
            known = ", ".join(p.stem.split("_")[0] for p in scripts)
            raise CLIError(f"no problem script matches {name!r} (known: {known})", 2)
        chosen += [h for h in hits if h not in chosen]
    return chosen


def _sort_key(stem: str):
    m = re.match(r"([a-z]+)(\d+)([a-z]*)", stem)
    if not m:
        return (2, stem)
    return (0 if m.group(1) == "fig" else 1, int(m.group(2)), m.group(3), stem)


def _matches(stem: str, name: str) -> bool:
    head = stem.split("_")[0]
    if name in (stem, head):
        return True
    return head.startswith(name) and head[len(name) :].isalpha()


def load_problem(path: Path):
    """Import a problem script: ``problems.<stem>`` when it is one, else by file path."""
    path = Path(path)
    if path.resolve().parent == _problems_package_dir():
        module = importlib.import_module(f"problems.{path.stem}")
    else:
        spec = importlib.util.spec_from_file_location(f"wingopt_problem_{path.stem}", path)
        module = importlib.util.module_from_spec(spec)
        sys.modules[spec.name] = module
        spec.loader.exec_module(module)
    if not hasattr(module, "main"):
        raise CLIError(f"{path}: a problem script must define main(argv)", 2)
    return module


# ---------------------------------------------------------------------------- subcommands
#: A problem script's exit code when its inputs are missing (the figure is skipped).
SKIPPED = 3


def _reproduce(args) -> int:
    scripts = find_problems(args.figures)
    out = Path(args.out or REPRODUCE_OUT)
    failures, skipped = [], {}
    t_all = time.perf_counter()
    bar = tqdm(
        scripts, desc="reproduce", unit="fig", disable=not show_progress(args) or len(scripts) < 2
    )
    for path in bar:
        if hasattr(bar, "set_postfix_str"):
            bar.set_postfix_str(path.stem)
        t0 = time.perf_counter()
        reason = None
        root = logging.getLogger()
        handlers, level = list(root.handlers), root.level  # a script's basicConfig stays its own
        try:
            module = load_problem(path)
            argv = ["--out", str(out / path.stem)]
            if args.quiet:  # the scripts report their files on stdout; --quiet drops that
                with contextlib.redirect_stdout(io.StringIO()):
                    rc = module.main(argv)
            else:
                rc = module.main(argv)
            rc = 0 if rc is None else int(rc)
        except SystemExit as exc:
            rc = exc.code if isinstance(exc.code, int) else 1
            reason = getattr(exc, "reason", None)
        except CLIError:
            raise
        except Exception as exc:  # a failing figure must not stop the others
            rc = 1
            say(f"wingopt reproduce: {path.stem} failed: {type(exc).__name__}: {exc}", sys.stderr)
        finally:
            for h in [h for h in root.handlers if h not in handlers]:
                root.removeHandler(h)
            root.setLevel(level)
        dt = time.perf_counter() - t0
        if rc == SKIPPED:
            skipped[path.stem] = reason or "inputs missing"
            if not args.quiet:
                say(f"[skipped] {path.stem}: {skipped[path.stem]}")
            continue
        if rc:
            failures.append(path.stem)
        if not args.quiet:
            say(f"[{'ok' if not rc else 'FAILED'}] {path.stem} ({dt:.1f} s) -> {out / path.stem}")
    done = len(scripts) - len(failures) - len(skipped)
    line = f"{done} reproduced"
    if failures:
        line += f", {len(failures)} failed"
    if skipped:
        reasons = sorted(set(skipped.values()))
        line += f", {len(skipped)} skipped: {'; '.join(reasons)} ({', '.join(skipped)})"
    if not args.quiet or skipped:
        say(f"{line}; {time.perf_counter() - t_all:.1f} s under {out}")
    if failures:
        raise CLIError(f"{len(failures)} figure(s) failed: {', '.join(failures)}", 1)
    return 0


def _scene(path):
    """``load_scene(path)``, its failures as one usage-error line naming the file."""
    path = Path(path)
    if path.is_dir():
        raise CLIError(f"{path} is a folder; expected a TOML scene file (see problems/scenes/)", 2)
    try:
        return load_scene(path)
    except UnicodeDecodeError:
        raise CLIError(
            f"{path} is not a TOML scene file (not UTF-8 text); expected a .toml scene such "
            f"as problems/scenes/two_bump_wing.toml (for a wing image: wingopt infer {path})",
            2,
        ) from None
    except (ValueError, TypeError) as exc:
        raise CLIError(str(exc), 2) from None
    except OSError as exc:
        raise CLIError(f"cannot read {path}: {exc.strerror or exc}", 2) from None


def _solve(args) -> int:
    scene, settings = _scene(args.scene)
    segments = args.segments or settings["segments"]
    name = Path(args.scene).stem
    out = Path(args.out or settings.get("output_dir") or Path("out") / name)
    out.mkdir(parents=True, exist_ok=True)
    t0 = time.perf_counter()
    ser = settings["series"]
    if ser:
        result = run_series(
            scene,
            ser["parameter"],
            np.asarray(ser["values"], float),
            segments=segments,
            progress=show_progress(args),
        )
        shapes, values, events = list(result.shapes), list(result.values), list(result.events)
    else:
        shapes, values, events = [solve(scene, segments=segments)], [None], []
    elapsed = time.perf_counter() - t0
    written = []
    for i, sh in enumerate(shapes):
        stem = name if len(shapes) == 1 else f"{name}_{i:02d}"
        written.append(sh.save(out / f"{stem}.csv", metadata=False))
    meta = {
        "scene_file": str(args.scene),
        "settings": settings,
        "scene": scene.describe(),
        "segments": segments,
        "elapsed_s": elapsed,
        "events": events,
        "shapes": [
            dict(
                sh.metadata(), file=path.name, **({} if v is None else {ser["parameter"]: float(v)})
            )
            for sh, v, path in zip(shapes, values, written)
        ],
    }
    written.append(_json.write(out / f"{name}.json", meta))
    written.append(_plot_solution(shapes, values, settings, scene, out / f"{name}.png"))
    if not args.quiet:
        for sh, v in zip(shapes, values):
            tag = "" if v is None else f"{ser['parameter']} = {v:g}: "
            say(f"{tag}{sh!r}")
        say(f"wrote {len(written)} files to {out} ({elapsed:.2f} s)")
    bad = [i for i, sh in enumerate(shapes) if not sh.success]
    if bad:
        first = shapes[bad[0]]
        raise CLIError(
            f"{len(bad)} of {len(shapes)} solve(s) failed (first: {first.status.name}: "
            f"{first.message}); results written to {out}",
            1,
        )
    return 0


def _plot_solution(shapes, values, settings, scene, path: Path) -> Path:
    fig = Figure(figsize=(9, 3.8))  # the object API: no pyplot state, no backend switch
    FigureCanvasAgg(fig)
    ax, kx = fig.subplots(1, 2, gridspec_kw={"width_ratios": [1.4, 1]})
    cmap = colormaps["viridis"]
    par = settings["series"]["parameter"] if settings["series"] else None
    for i, (sh, v) in enumerate(zip(shapes, values)):
        col = cmap(i / max(1, len(shapes) - 1)) if len(shapes) > 1 else "k"
        failed = "" if sh.success else f" ({sh.status.name})"  # a failed solve: dashed, named
        ax.plot(
            sh.x,
            sh.y,
            color=col,
            lw=1.8,
            ls="-" if sh.success else "--",
            label=(None if v is None else f"{par} = {v:g}")
            if not failed
            else (f"{par} = {v:g}" if v is not None else "solve") + failed,
        )
        ax.plot([sh.x[-1]], [sh.y[-1]], "^", color=col, mec="k", mew=0.6, ms=7)  # posterior hinge
        for vein in scene.veins:  # each vein: its junction on the margin to its anchor
            jx, jy = np.interp(vein.s, sh.s, sh.x), np.interp(vein.s, sh.s, sh.y)
            ax.plot([jx, vein.anchor[0]], [jy, vein.anchor[1]], color="tab:red", lw=0.9)
            ax.plot([vein.anchor[0]], [vein.anchor[1]], "o", color="tab:red", ms=3)
    ax.plot([0], [0], "k^", ms=7)  # the anterior hinge; the posterior ones in the loop above
    ax.set_aspect("equal")
    length = float(scene.length)
    unit = "" if length == 1.0 else f" (L = {length:g})"
    ax.set_xlabel("x / L" if not unit else "x" + unit)
    ax.set_ylabel("y / L" if not unit else "y")
    ax.set_title(settings["name"], fontsize=10)
    if ax.get_legend_handles_labels()[1]:  # beside the margins: inside, it would cover them
        ax.legend(
            fontsize=7,
            frameon=False,
            loc="upper left",
            bbox_to_anchor=(1.02, 1.0),
            borderaxespad=0.0,
        )
    s = np.linspace(0, scene.length, 400)
    kx.plot(s, scene.stiffness(s), "k-")
    for vein in scene.veins:
        kx.axvline(vein.s, color="tab:red", lw=0.8, ls=":")
    kx.set_ylim(0, None)
    kx.set_xlabel("s / L" if not unit else "s" + unit)
    kx.set_ylabel("$\\kappa(s)$")
    kx.set_title("stiffness", fontsize=10)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    return path


def _diagram(args) -> int:
    scene, settings = _scene(args.scene)
    name = Path(args.scene).stem
    out = Path(args.out or settings.get("output_dir") or Path("out") / f"{name}_diagram")
    out.mkdir(parents=True, exist_ok=True)
    segments = args.segments or settings["segments"]
    if segments > SEGMENTS_ADVICE:
        say(
            f"wingopt diagram: warning: --segments {segments} is far above what a diagram needs "
            f"(the midpoint error falls as 1/N^2; 100-400 resolve the curves) and every step costs "
            f"O(N): expect a long run",
            sys.stderr,
        )
    if args.range[0] > args.range[1] and not args.quiet:
        say(
            f"range {args.range[0]:g} -> {args.range[1]:g}: traced over [{args.range[1]:g}, "
            f"{args.range[0]:g}], plotted from {args.range[0]:g} to {args.range[1]:g}"
        )
    try:
        d = diagram(
            scene, args.parameter, tuple(args.range), segments, progress=show_progress(args)
        )
    except ValueError as exc:
        raise CLIError(str(exc), 2) from None
    written = [d.to_csv(out / f"{name}_diagram.csv")]
    pts = [
        {
            "kind": p.kind,
            "value": p.value,
            "branch": p.branch,
            "unstable_directions": list(p.unstable_directions),
            "chord": p.shape.chord,
            "phi0_deg": float(p.shape.phi[0] * 180 / 3.141592653589793),
        }
        for p in d.points
    ]
    written.append(
        _json.write(
            out / f"{name}_diagram.json",
            {
                "scene_file": str(args.scene),
                "parameter": args.parameter,
                "range": args.range,
                "message": d.message,
                "status": d.status.name,
                "points": pts,
                "branches": [
                    {"origin": b.origin, "end": b.end, "label": b.label, "points": len(b)}
                    for b in d.branches
                ],
            },
        )
    )
    d.plot(
        args.measure,
        path=out / f"{name}_diagram.png",
        title=f"{settings.get('name') or name}: {len(d.branches)} branches over {args.parameter} "
        f"from {args.range[0]:g} to {args.range[1]:g} (N = {segments})"
        + ("" if d.success else f"\n{d.status.name}: some branches stopped early"),
    )
    written.append(out / f"{name}_diagram.png")
    if not args.quiet:
        say(d.message)
        for p in d.points:
            say(
                f"  {p.kind} at {args.parameter} = {p.value:.6g} (branch {p.branch}, unstable directions "
                f"{p.unstable_directions[0]} -> {p.unstable_directions[1]})"
            )
        say(f"wrote {len(written)} files to {out}")
    if not d.success:
        raise CLIError(d.message, 1)
    return 0


# ---------------------------------------------------------------------------- parsers
#: ``wingopt reproduce``'s output folder when ``--out`` is not given (as the README and
#: tools/reproduce.sh use).
REPRODUCE_OUT = os.path.join("out", "figures")


def solve_parser() -> argparse.ArgumentParser:
    """The parser of ``wingopt solve``."""
    p = command_parser(
        "solve",
        "Solve a TOML scene file (see problems/scenes/) and write the shape CSV, JSON "
        "metadata and a PNG.  A [series] table solves a sweep.",
    )
    p.add_argument("scene", metavar="SCENE.toml", help="scene file (.toml)")
    add_out_option(p, "the scene's [output] dir, else out/<scene>")
    p.add_argument(
        "--segments",
        type=positive_int,
        help="rod segments (default: the scene's [solve] segments)",
    )
    return p


def reproduce_parser() -> argparse.ArgumentParser:
    """The parser of ``wingopt reproduce``."""
    p = command_parser(
        "reproduce",
        "Run the problem scripts in problems/ (all when no FIG is given) and write their PNG "
        "and CSV files under OUT/<script>/.  A script whose inputs are missing (the wing "
        "images of Figs. 8, 9, the morphospace and the veins figure) is reported as skipped, "
        "with the reason.",
    )
    p.add_argument(
        "figures",
        nargs="*",
        metavar="FIG",
        help="script names or prefixes, e.g. fig2b fig5 fig10 sec23 (default: all)",
    )
    add_out_option(p, REPRODUCE_OUT)
    p.add_argument("--list", action="store_true", help="list the matching scripts and exit")
    return p


def diagram_parser() -> argparse.ArgumentParser:
    """The parser of ``wingopt diagram``."""
    p = command_parser(
        "diagram",
        "Trace every branch reachable over a parameter range and write a CSV, the special "
        "points as JSON and a PNG.",
    )
    p.add_argument("scene", metavar="SCENE.toml", help="scene file (.toml)")
    p.add_argument(
        "--parameter",
        required=True,
        choices=["force", "chord", "pressure", "stiffness_factor"],
        help="the parameter varied along the branches (required)",
    )
    p.add_argument(
        "--range",
        required=True,
        nargs=2,
        type=float,
        metavar=("START", "STOP"),
        help="parameter interval, in either order: a reversed range (START > STOP) is a "
        "direction, the plot's x axis runs from START to STOP (required)",
    )
    p.add_argument(
        "--measure",
        default="phi0",
        choices=MEASURES,
        help=f"plotted measure, one of {', '.join(MEASURES)} (default phi0)",
    )
    p.add_argument(
        "--segments",
        type=positive_int,
        help=f"rod segments (default: the scene's [solve] segments; above {SEGMENTS_ADVICE} "
        "a warning: far more than the curves need, and slow)",
    )
    add_out_option(p, "the scene's [output] dir, else out/<scene>_diagram")
    return p


def _run(name: str, parser: argparse.ArgumentParser, work, argv) -> int:
    """Parse ``argv`` with ``parser``, set up logging, run ``work(args)``; a CLIError is one
    ``wingopt NAME: error: ...`` line and its code."""
    args = parser.parse_args(argv)
    with command_logging(args):
        try:
            return work(args)
        except CLIError as exc:
            return error(name, exc, exc.code)


def solve_main(argv=None) -> int:
    """Entry point of ``wingopt solve`` (returns an exit code)."""
    return _run("solve", solve_parser(), _solve, argv)


def reproduce_main(argv=None) -> int:
    """Entry point of ``wingopt reproduce`` (returns an exit code)."""

    def work(args):
        if args.list:
            for p in find_problems(args.figures):
                say(p)
            return 0
        return _reproduce(args)

    return _run("reproduce", reproduce_parser(), work, argv)


def diagram_main(argv=None) -> int:
    """Entry point of ``wingopt diagram`` (returns an exit code)."""
    return _run("diagram", diagram_parser(), _diagram, argv)


def _delegate(module: str, name: str):
    """The entry point ``wingopt.cli.<module>.<name>``, imported on its first call: a command
    loads only its own layer (``wingopt infer`` neither the batch nor the studies modules)."""

    def entry(argv=None) -> int:
        with _gc.loading():  # the command's imports (wingopt._gc)
            command = getattr(importlib.import_module(f"{__package__}.{module}"), name)
        return command(argv)

    entry.__name__ = entry.__qualname__ = name
    entry.__doc__ = f"Entry point of ``wingopt {module}``: :func:`wingopt.cli.{module}.{name}`."
    return entry


infer_main = _delegate("infer", "infer_main")
batch_main = _delegate("batch", "batch_main")
compare_main = _delegate("compare", "compare_main")
design_main = _delegate("design", "design_main")


#: The subcommands in the order ``wingopt --help`` lists them: name -> (one-line help, entry
#: point).  An entry point takes the argument list after the name and returns the exit code;
#: its parser comes from :func:`wingopt.cli.args.command_parser` (``-q``, ``-v``, ``--out``).
SUBCOMMANDS = {
    "solve": ("solve a TOML scene file", solve_main),
    "reproduce": ("reproduce the paper's figures (problems/)", reproduce_main),
    "diagram": ("bifurcation diagram of a TOML scene file", diagram_main),
    "infer": ("infer kappa(s) from one wing image or outline", infer_main),
    "batch": ("infer kappa(s) for many wings", batch_main),
    "compare": ("where groups of wings of a batch differ in kappa", compare_main),
    "design": ("interactive kappa designer in the browser (extra wingopt[design])", design_main),
}


def build_parser() -> argparse.ArgumentParser:
    """The top-level parser (its help lists :data:`SUBCOMMANDS`)."""
    p = Parser(
        prog="wingopt",
        description="Mechanics of insect wing margins: solve scene files, reproduce the "
        "paper's figures, infer stiffness.  'wingopt COMMAND --help' shows a command's "
        "options; every command takes -q/--quiet, -v/--verbose and (where it writes files) "
        "--out DIR.",
        epilog="Exit codes: 0 success, 1 the work failed, 2 bad usage or input.",
    )
    p.add_argument("--version", action="version", version=f"wingopt {wingopt.__version__}")
    sub = p.add_subparsers(dest="command", metavar="COMMAND")
    for name, (text, _entry) in SUBCOMMANDS.items():
        sub.add_parser(name, help=text, add_help=False)
    return p


def _call(entry, argv) -> int:
    try:
        rc = entry(list(argv))  # each entry point logs its warnings (command_logging)
    except SystemExit as exc:  # argparse --help (0) or a usage error (2)
        return exc.code if isinstance(exc.code, int) else (0 if exc.code is None else 2)
    return 0 if rc is None else int(rc)


@limited
def main(argv=None) -> int:
    """Entry point of the ``wingopt`` console script.

    Parameters
    ----------
    argv : list of str, optional
        Arguments (default ``sys.argv[1:]``).

    Returns
    -------
    int
        Exit code: 0 success, 1 a run failed, 2 bad usage or input.

    Notes
    -----
    Called without ``argv`` in the ``wingopt`` command's process (the console script,
    ``python -m wingopt``), main is the work of that process, which ends when it returns: the
    modules' objects were frozen as they loaded (:mod:`wingopt._gc`), and before returning
    main freezes the run's (:func:`gc.freeze`), so that the interpreter's shutdown, which
    would otherwise trace the whole heap several times, frees it by reference counts alone.
    Called with ``argv``, or from another program, it leaves the collector alone.

    Examples
    --------
    >>> import os, tempfile
    >>> from pathlib import Path
    >>> import problems
    >>> from wingopt.cli import main
    >>> scene = Path(problems.__file__).parent / "scenes" / "two_bump_wing.toml"
    >>> out = tempfile.mkdtemp()
    >>> main(["solve", str(scene), "--out", out])
    Shape(wing, stable, N=300, ...)
    wrote 3 files to ...
    0
    >>> sorted(os.listdir(out))
    ['two_bump_wing.csv', 'two_bump_wing.json', 'two_bump_wing.png']
    """
    process = argv is None and _gc.COMMAND  # the wingopt command: its process ends after main
    argv = list(sys.argv[1:] if argv is None else argv)
    name = argv[0] if argv else None
    try:
        if name in SUBCOMMANDS:
            return _call(SUBCOMMANDS[name][1], argv[1:])
        parser = build_parser()
        try:
            parser.parse_args(argv)
        except SystemExit as exc:  # --help, --version (0) or a usage error (2)
            return exc.code if isinstance(exc.code, int) else 2
        parser.print_help(sys.stderr)
        return 2
    except KeyboardInterrupt:
        say(f"wingopt{'' if name is None else ' ' + name}: interrupted", sys.stderr)
        return 130
    except Exception as exc:  # last resort: one line, not a traceback
        return error(name or "", f"{type(exc).__name__}: {exc}", 1)
    finally:
        if process:  # the interpreter's shutdown need not trace every object of the run
            gc.freeze()


if __name__ == "__main__":  # pragma: no cover
    raise SystemExit(main())
