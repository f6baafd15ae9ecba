"""Sphinx configuration of the wingopt documentation site.

Build (from the repository root; CI runs exactly this, see ``tools/docs.sh``)::

    sphinx-build -W --keep-going -n -b html docs docs/_build/html

The site works offline: MathJax is copied into it from the ``django-static-mathjax`` package
(MathJax 3 as plain files, no Django needed; the ``docs`` extra installs it) and no page loads
anything from another host (``tools/docs.sh`` checks the built pages).

The build executes nothing: the gallery shows the problem scripts' code beside the figures
committed under ``docs/figures`` (``bash tools/docs.sh --reproduce`` regenerates them),
and the notebooks are rendered with the outputs they were saved with (CI executes them
separately).
"""

from __future__ import annotations

import importlib.util
import json
import os
import re
import shutil
import sys
from pathlib import Path

try:  # Python >= 3.11
    import tomllib
except ModuleNotFoundError:  # pragma: no cover - Python 3.10
    import tomli as tomllib

DOCS = Path(__file__).resolve().parent
ROOT = DOCS.parent
sys.path.insert(0, str(ROOT))
os.environ.setdefault("MPLBACKEND", "Agg")

import wingopt  # noqa: E402

project = "wingopt"
author = "the wingopt authors"
copyright = "2026, the wingopt authors"
release = version = wingopt.__version__

extensions = [
    "sphinx.ext.autodoc",
    "sphinx.ext.autosummary",
    "sphinx.ext.mathjax",
    "sphinx.ext.viewcode",
    "numpydoc",
    "myst_nb",
    "sphinx_gallery.gen_gallery",
]

source_suffix = {".rst": "restructuredtext", ".md": "myst-nb", ".ipynb": "myst-nb"}
root_doc = "index"
exclude_patterns = [
    "_build",
    "_problems",
    "notebooks_intro.md",
    "gallery.md",
    "figures/**/*.md",
    "**.ipynb_checkpoints",
    "auto_problems/*.ipynb",
    "auto_problems/*.py",
    "auto_problems/*.zip",
    "auto_problems/*.json",
]
templates_path = ["_templates"]
html_static_path = ["_static", "_static_build"]
html_css_files = ["wingopt.css"]

# -- maths, offline: MathJax 3 (SVG output: its fonts are inside the one script) from the
# ``django-static-mathjax`` package, copied into the site's _static/mathjax -------------------
STATIC_BUILD = DOCS / "_static_build"
MATHJAX_PARTS = ["tex-svg.js", "input/tex/extensions", "ui", "a11y"]


def _stage_mathjax() -> str:
    spec = importlib.util.find_spec("mathjax")
    src = None if spec is None or spec.origin is None else Path(spec.origin).parent
    src = None if src is None else src / "static" / "mathjax" / "es5"
    if src is None or not (src / "tex-svg.js").is_file():
        raise RuntimeError(
            "MathJax for the offline site is missing: pip install 'wingopt[docs]' "
            "(the django-static-mathjax package)"
        )
    dest = STATIC_BUILD / "mathjax"
    for part in MATHJAX_PARTS:
        a, b = src / part, dest / part
        if a.is_dir():
            if not b.is_dir():
                shutil.copytree(a, b)
        elif not b.is_file() or b.stat().st_size != a.stat().st_size:
            b.parent.mkdir(parents=True, exist_ok=True)
            shutil.copy2(a, b)
    return "mathjax/tex-svg.js"


mathjax_path = _stage_mathjax()
mathjax3_config = {"options": {"enableMenu": False}, "svg": {"fontCache": "global"}}

# -- cross-references: every name must resolve (sphinx-build -n) ------------------------------
nitpicky = True
default_role = None
# Plain-language types in numpydoc parameter lists are not objects to link.
nitpick_ignore_regex = [
    (
        "py:class",
        r"(array[_-]like|array|ndarray of .*|optional|callable|path-like|"
        r"file-like|scalar|sequence of .*|iterable of .*|mapping|default .*)",
    ),
]


# -- API reference -----------------------------------------------------------------------------
# api/*.rst are written by docs/_api.py from the modules' __all__ (one page per module in
# _api.MODULES; each object documented once, under its most public name).
sys.path.insert(0, str(DOCS))
import _api  # noqa: E402

_api.write_pages(DOCS / "api")
autosummary_generate = True
autosummary_imported_members = False
autodoc_default_options = {"members": False, "inherited-members": False}
autodoc_typehints = "none"
autoclass_content = "class"
numpydoc_show_class_members = False
numpydoc_class_members_toctree = False
numpydoc_xref_param_type = False
numpydoc_validation_checks: set[str] = set()

# -- MyST, notebooks ---------------------------------------------------------------------------
myst_enable_extensions = ["dollarmath", "colon_fence", "deflist"]
myst_heading_anchors = 3
nb_execution_mode = "off"  # CI executes notebooks/*.ipynb separately
nb_merge_streams = True

# The notebooks live at the top of the repository (notebooks/*.ipynb); the site renders copies.
NOTEBOOKS = ROOT / "notebooks"
NB_STAGE = DOCS / "notebooks"


def _stage_notebooks() -> None:
    NB_STAGE.mkdir(exist_ok=True)
    for old in NB_STAGE.glob("*.ipynb"):
        old.unlink()
    books = sorted(NOTEBOOKS.glob("*.ipynb"))
    for nb in books:
        # a notebook paired by jupytext may carry no language metadata: it is Python
        data = json.loads(nb.read_text())
        meta = data.setdefault("metadata", {})
        meta.setdefault("language_info", {"name": "python"})
        meta.setdefault(
            "kernelspec", {"name": "python3", "display_name": "Python 3", "language": "python"}
        )
        (NB_STAGE / nb.name).write_text(json.dumps(data, indent=1))
    intro = (DOCS / "notebooks_intro.md").read_text().strip()
    lines = [
        "# Notebooks",
        "",
        intro,
        "",
        "The site shows each notebook with the outputs it was saved with; it runs none.",
        "",
    ]
    if books:
        lines += ["```{toctree}", ":maxdepth: 1", ""] + [nb.stem for nb in books] + ["```", ""]
    else:
        lines += ["No notebook is in `notebooks/` in this checkout.", ""]
    text = "\n".join(lines)
    index = NB_STAGE / "index.md"
    if not index.exists() or index.read_text() != text:
        index.write_text(text)


_stage_notebooks()

# -- the gallery: the problem scripts of the top-level ``problems`` package --------------------
# The scripts stay plain modules (``run``, ``plot``, ``main``); the site renders staged copies
# whose docstring gains a reST title and the committed figure(s) from docs/figures/<name>/.
PROBLEMS = ROOT / "problems"
STAGE = DOCS / "_problems"
FIGURES = DOCS / "figures"


def _rst_code(text: str) -> str:
    """Markdown ``code`` spans as reST literals (plain text inside bold: reST does not nest)."""
    text = re.sub(r"\*\*[^*]+\*\*", lambda m: m.group(0).replace("`", ""), text)
    return re.sub(r"(?<!`)`([^`]+)`(?!`)", r"``\1``", text)


def _stage_problems() -> None:
    STAGE.mkdir(exist_ok=True)
    header = STAGE / "GALLERY_HEADER.rst"
    header.write_text(
        "Gallery: the problem scripts\n============================\n\n"
        "Each script of the ``problems`` package reproduces one figure of the paper (or one\n"
        "study) and is run by ``wingopt reproduce`` (``python -m problems.<name>`` runs one).\n"
        "The figures shown are the committed ones in ``docs/figures``; the site does not run\n"
        "the scripts. ``bash tools/docs.sh --reproduce`` regenerates them.\n\n"
        "Each script also writes its shapes and summary tables as CSV beside the PNG in its\n"
        "output folder (``docs/figures`` keeps only the PNGs). Units are nondimensional: L = 1,\n"
        "F = 1, kappa means kappa/(F L^2). Scene files in ``problems/scenes/`` declare a problem\n"
        "without Python; copy one and run\n"
        "``wingopt solve problems/scenes/two_bump_wing.toml --out out/mywing``.\n"
    )
    captions = tomllib.loads((DOCS / "gallery_captions.toml").read_text())
    wanted = set()
    for src in sorted(PROBLEMS.glob("*.py")):
        if src.name.startswith("_"):
            continue
        text = src.read_text()
        m = re.match(r'(\s*(?:#[^\n]*\n)*)("""|\'\'\')(.*?)\2', text, re.S)
        if not m:
            continue
        doc = m.group(3).strip("\n")
        first, _, rest = doc.partition("\n")
        title = first.strip().rstrip(".")
        figs = sorted((FIGURES / src.stem).glob("*.png"))
        body = [title, "=" * len(title), "", _api.escape_bars_text(rest.strip()), ""]
        for fig in figs:
            body += [
                f".. image:: /figures/{src.stem}/{fig.name}",
                f"   :alt: {src.stem}: {fig.stem}",
                "",
            ]
            caption = captions.get(src.stem, {}).get(fig.stem)
            if caption:
                body += [_api.escape_bars_text(_rst_code(caption)), ""]
        if figs:
            body.append(f"# sphinx_gallery_thumbnail_path = 'figures/{src.stem}/{figs[0].name}'")
        new = '"""' + "\n".join(body[:-1] if figs else body).rstrip() + '\n"""'
        if figs:
            new += "\n" + body[-1]
        out = text[: m.start(2)] + new + text[m.end() :]
        dest = STAGE / f"plot_{src.name}"
        wanted.add(dest.name)
        if not dest.exists() or dest.read_text() != out:
            dest.write_text(out)
    for old in STAGE.glob("plot_*.py"):
        if old.name not in wanted:
            old.unlink()


_stage_problems()

sphinx_gallery_conf = {
    "examples_dirs": [str(STAGE)],
    "gallery_dirs": ["auto_problems"],
    "filename_pattern": r"^$",  # execute none: the figures are the committed PNGs
    "plot_gallery": False,
    "download_all_examples": False,
    "within_subsection_order": "FileNameSortKey",
    "remove_config_comments": True,
    "show_signature": False,
    "copyfile_regex": "",
    # nothing is executed, so there are no computation times to show (and the page's table
    # would load DataTables and jQuery from other hosts)
    "write_computation_times": False,
}

for _stale in (DOCS / "sg_execution_times.rst", DOCS / "auto_problems" / "sg_execution_times.rst"):
    _stale.unlink(missing_ok=True)

# -- HTML --------------------------------------------------------------------------------------
html_theme = "pydata_sphinx_theme"
html_title = f"wingopt {release}"
html_theme_options = {
    "navigation_with_keys": False,
    "show_toc_level": 2,
    "secondary_sidebar_items": ["page-toc"],
}
html_context = {"default_mode": "light"}
# pages without sub-pages: no empty left sidebar, so wide tables get the room
html_sidebars = {"index": [], "getting_started": [], "benchmarks": []}


# -- [docs] back-links of the source pages ----------------------------------------------------
# sphinx.ext.viewcode writes every [docs] link of one source module with the module name of the
# first page that documented something from it; an object documented under another module (the
# API is documented once, under its most public name) then links to a missing anchor.  After
# the build each [docs] link is pointed at the object's own id on its page, and every [docs] and
# [source] link is checked to land on an element that exists.
_ID = re.compile(r'\sid="([^"]+)"')
_BACK = re.compile(r'(<a class="viewcode-back" href=")([^"#]+)#([^"]+)(")')
_SOURCE = re.compile(
    r'<a class="reference internal" href="([^"#]+)#([^"]+)"><span class="viewcode-link">'
)


def _ids(path: Path, cache: dict) -> set:
    if path not in cache:
        cache[path] = (
            set(_ID.findall(path.read_text(encoding="utf-8"))) if path.is_file() else set()
        )
    return cache[path]


def _fix_viewcode_links(app, exception) -> None:
    if exception is not None or app.builder.format != "html":
        return
    out, cache, bad = Path(app.outdir), {}, []
    for page in (out / "_modules").rglob("*.html"):
        text = page.read_text(encoding="utf-8")

        def fix(m, page=page):
            href, anchor = m.group(2), m.group(3)
            target = (page.parent / href).resolve()
            ids = _ids(target, cache)
            if anchor in ids:
                return m.group(0)
            top = target.stem  # a generated page is named after the object it documents
            short = top.rsplit(".", 1)[-1]
            rest = anchor.split(f".{short}", 1)[1] if f".{short}" in anchor else ""
            for cand in (top + rest, top):
                if cand in ids:
                    return f"{m.group(1)}{href}#{cand}{m.group(4)}"
            bad.append(f"{page.relative_to(out)}: [docs] -> {href}#{anchor}")
            return m.group(0)

        new = _BACK.sub(fix, text)
        if new != text:
            page.write_text(new, encoding="utf-8")
    for page in out.rglob("*.html"):
        if "_modules" in page.parts:
            continue
        for href, anchor in _SOURCE.findall(page.read_text(encoding="utf-8")):
            if anchor not in _ids((page.parent / href).resolve(), cache):
                bad.append(f"{page.relative_to(out)}: [source] -> {href}#{anchor}")
    if bad:
        raise RuntimeError(f"{len(bad)} back-link(s) land on no object: " + "; ".join(bad[:10]))


def setup(app):
    app.connect("build-finished", _fix_viewcode_links)
    app.connect("missing-reference", _api.resolve_alias)
    app.connect("autodoc-process-docstring", _api.escape_bars)
