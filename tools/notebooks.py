"""Rebuild the notebooks: notebooks/*.py (jupytext py:percent, the source) -> executed notebooks/*.ipynb.

    .venv/bin/python tools/notebooks.py                 # every notebook, full size
    .venv/bin/python tools/notebooks.py 02_inference_recovery   # one (name without suffix)
    .venv/bin/python tools/notebooks.py --check         # is every .ipynb in step with its .py?

Each .py is converted by jupytext, executed by nbclient in notebooks/ (the full-size run,
WINGOPT_SMALL unset, figures inline) and written as the paired .ipynb with its outputs, so the
documentation site and a reader opening the folder see results. The saved notebook is kept
clean: no widget state, no per-cell execution timestamps. CI executes the saved .ipynb again
(``pytest --nbmake``, small size) and tests/test_notebooks.py checks that it matches its .py.
"""

from __future__ import annotations

import argparse
import os
import sys
import time
from pathlib import Path

import jupytext
import nbformat
from nbclient import NotebookClient

ROOT = Path(__file__).resolve().parents[1]
NOTEBOOKS = ROOT / "notebooks"
KERNEL = {"display_name": "Python 3 (ipykernel)", "language": "python", "name": "python3"}


def sources() -> list[Path]:
    """The notebook sources, in reading order."""
    return sorted(
        p for p in NOTEBOOKS.glob("*.py") if not p.name.startswith("_") and p.name != "conftest.py"
    )


def cells_of(nb) -> list[tuple[str, str]]:
    """What a notebook says: (cell type, source) per cell."""
    return [(c.cell_type, c.source.strip()) for c in nb.cells]


def clean(nb):
    """Drop what should not be committed: widget state, execution timestamps, kernel noise."""
    nb.metadata.pop("widgets", None)
    nb.metadata.pop("jupytext", None)
    nb.metadata["kernelspec"] = dict(KERNEL)
    for cell in nb.cells:
        cell.metadata.pop("execution", None)
        cell.metadata.pop("widgets", None)
        for out in cell.get("outputs", []):
            out.get("metadata", {}).pop("application/vnd.jupyter.widget-view+json", None)
            if "data" in out:
                out["data"].pop("application/vnd.jupyter.widget-view+json", None)
    return nb


def build(src: Path, timeout: int = 600) -> float:
    """Execute ``src`` and write its .ipynb; returns the run time in seconds."""
    nb = jupytext.read(src)
    nb.metadata["kernelspec"] = dict(KERNEL)
    env = dict(os.environ)
    env.pop("MPLBACKEND", None)  # inline figures in the saved notebook
    env.pop("WINGOPT_SMALL", None)  # the full-size run
    env["PYTHONPATH"] = os.pathsep.join(
        [str(ROOT)] + [p for p in env.get("PYTHONPATH", "").split(os.pathsep) if p]
    )
    t0 = time.perf_counter()
    client = NotebookClient(
        nb, timeout=timeout, kernel_name="python3", resources={"metadata": {"path": str(NOTEBOOKS)}}
    )
    old = dict(os.environ)
    try:
        os.environ.clear()
        os.environ.update(env)  # the kernel inherits this environment
        client.execute()
    except Exception:
        nbformat.write(clean(nb), src.with_suffix(".ipynb"))  # to read where it failed
        raise
    finally:
        os.environ.clear()
        os.environ.update(old)
    seconds = time.perf_counter() - t0
    nbformat.write(clean(nb), src.with_suffix(".ipynb"))
    return seconds


def check() -> list[str]:
    """Notebooks whose .ipynb is missing or says something other than its .py."""
    bad = []
    for src in sources():
        ipynb = src.with_suffix(".ipynb")
        if not ipynb.exists():
            bad.append(f"{ipynb.name}: missing")
        elif cells_of(jupytext.read(src)) != cells_of(nbformat.read(ipynb, as_version=4)):
            bad.append(f"{ipynb.name}: differs from {src.name}")
    return bad


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("names", nargs="*", help="notebooks to rebuild (default all)")
    p.add_argument(
        "--check", action="store_true", help="only check that every .ipynb matches its .py"
    )
    args = p.parse_args(argv)
    if args.check:
        bad = check()
        for line in bad:
            print(line)
        return 1 if bad else 0
    todo = [s for s in sources() if not args.names or s.stem in args.names]
    if args.names and len(todo) != len(args.names):
        print(
            f"unknown notebook in {args.names}; have {[s.stem for s in sources()]}", file=sys.stderr
        )
        return 2
    for src in todo:
        seconds = build(src)
        print(
            f"{src.stem}: executed in {seconds:.1f} s -> {src.with_suffix('.ipynb').relative_to(ROOT)}"
        )
    return 0


if __name__ == "__main__":
    sys.exit(main())
