"""The API reference pages, written from the modules' ``__all__`` at build time.

Each public object is documented once, under its most public name: a name in
``wingopt.__all__`` is documented as ``wingopt.<name>``, a name first exported by a
subpackage under that subpackage, and so on down :data:`MODULES`.  A cross-reference to
another path of the same object (``wingopt.forward.solve.solve`` for ``wingopt.solve``)
resolves to that page (:func:`resolve_alias`); a reference to a name that exists in the code
but has no page renders as plain code; a reference to a name that does not exist stays a
nitpicky warning, so stale names fail the build.
"""

from __future__ import annotations

import builtins
import importlib
import inspect
import re
from pathlib import Path

#: The modules with a reference page, most public first (order decides where a re-exported
#: object is documented).
MODULES = [
    ("wingopt", "Top level: the names most scripts need"),
    ("wingopt.model", "Model: stiffness, scenes, veins, energy terms"),
    ("wingopt.model.profiles", "Named stiffness profiles"),
    ("wingopt.discretisation", "Discretisation: the midpoint-segment scheme"),
    ("wingopt.solvers", "Solvers: options and raw solutions"),
    ("wingopt.results", "Results: Shape and the status contract"),
    ("wingopt.forward", "Forward problem: solve, branches, series, diagrams"),
    ("wingopt.inverse", "Inverse problem: stiffness inference"),
    ("wingopt.inverse.estimators", "Inference methods"),
    ("wingopt.inverse.fit", "The shape-space fit"),
    ("wingopt.inverse.fit_problem", "The shape fit's NLP: variables, data term, bounds, start"),
    ("wingopt.inverse.regularisation", "The shape fit's smoothing weight"),
    ("wingopt.inverse.resolution", "A fitted kappa at another resolution"),
    ("wingopt.inverse.envelope", "Strict bounds on kappa: the envelope"),
    ("wingopt.inverse.envelope_linear", "The envelope's linearised model"),
    ("wingopt.inverse.qcqp", "The envelope's convex QCQP with the tube"),
    ("wingopt.inverse.veins", "Inference with veins"),
    ("wingopt.imaging", "The image stage: image, mask and contour to margin"),
    ("wingopt.imaging.margin", "Loading a margin"),
    ("wingopt.imaging.smoothing", "Margin smoothing and normalisation"),
    ("wingopt.imaging.image", "Reading images and contours"),
    ("wingopt.imaging.polyline", "Checks and measures on polylines"),
    ("wingopt.imaging.segmentation", "Wing segmentation"),
    ("wingopt.imaging.hinge", "The hinge cut"),
    ("wingopt.inverse.junctions", "Vein junctions on the margin"),
    (
        "wingopt.studies",
        "Studies over many wings: populations, the common profile, the morphospace",
    ),
    ("wingopt.studies.alignment", "Junction tests and calibration"),
    ("wingopt.studies.morphospace", "Morphospace of many wings"),
    ("wingopt.studies.permutation", "The interval-valued permutation test"),
    ("wingopt.batch", "Many wings at once"),
    ("wingopt.batch.qc", "Quality-control figures of a batch"),
    ("wingopt.io", "Input and output: scene files"),
    ("wingopt.io.scenes", "Scene files (TOML)"),
    ("wingopt.io.tps", "TPS landmark files"),
    ("wingopt.io.morphometrics", "Margin records for morphometrics"),
    ("wingopt.references", "Independent references and peers"),
    ("wingopt.vertex", "The hybrid cell vertex model"),
    ("wingopt.plotting.diagram", "Drawing bifurcation diagrams"),
    ("wingopt.caches", "The cache registry"),
    ("wingopt.threads", "Thread limits of the numeric libraries"),
    ("wingopt.design", "The interactive kappa designer"),
    ("wingopt.cli", "Command line"),
    ("wingopt.cli.args", "The command line's shared grammar"),
]

_canonical: dict[int, str] = {}  # id(object) -> documented full name


def _key(obj) -> int:
    return id(obj)


def _documentable(obj) -> bool:
    return (
        inspect.isclass(obj) or inspect.isfunction(obj) or inspect.isbuiltin(obj) or callable(obj)
    )


def write_pages(out: Path) -> None:
    """Write ``out/index.rst`` and one ``out/<module>.rst`` per entry of :data:`MODULES`."""
    out.mkdir(exist_ok=True)
    _canonical.clear()
    pages = {}
    documented_modules = {name for name, _ in MODULES}
    for modname, title in MODULES:
        mod = importlib.import_module(modname)
        own, elsewhere, submodules, data = [], [], [], []
        for name in getattr(mod, "__all__", []):
            obj = getattr(mod, name)
            if inspect.ismodule(obj):
                submodules.append(obj.__name__)
                continue
            if not _documentable(obj):
                data.append(name)
                continue
            full = f"{modname}.{name}"
            if _key(obj) in _canonical:
                elsewhere.append(_canonical[_key(obj)])
            else:
                _canonical[_key(obj)] = full
                own.append(name)
        lines = [
            f"``{modname}``: {title}",
            "=" * (len(modname) + len(title) + 6),
            "",
            f".. automodule:: {modname}",
            "   :no-members:",
            "",
            f".. currentmodule:: {modname}",
            "",
        ]
        if own:
            lines += [".. autosummary::", "   :toctree: generated", "   :nosignatures:", ""]
            lines += [f"   {n}" for n in own] + [""]
        if data:
            lines += [".. rubric:: Constants", ""]
            for n in data:
                lines += [f".. autodata:: {n}", "   :no-value:" if _long(mod, n) else "", ""]
        if elsewhere or submodules:
            lines += [".. rubric:: Also exported here", ""]
            lines += [f"- :py:obj:`{n}`" for n in elsewhere]
            lines += [
                f"- :py:mod:`{m}`" if m in documented_modules else f"- ``{m}``" for m in submodules
            ]
            lines.append("")
        pages[modname] = "\n".join(lines)
    index = [
        "API reference",
        "=============",
        "",
        "One page per module; every object is documented once, under its most public",
        "name (``wingopt.solve``, not ``wingopt.forward.solve.solve``).",
        "",
        ".. toctree::",
        "   :maxdepth: 1",
        "",
    ]
    index += [f"   {m}" for m, _ in MODULES]
    pages["index"] = "\n".join(index) + "\n"
    for name, text in pages.items():
        path = out / f"{name}.rst"
        if not path.exists() or path.read_text() != text:
            path.write_text(text)


def _long(mod, name) -> bool:
    return len(repr(getattr(mod, name))) > 80


def _lookup(target: str):
    """The object a dotted name names, or raise LookupError."""
    if "." not in target and hasattr(builtins, target):
        return getattr(builtins, target)
    parts = target.split(".")
    for cut in range(len(parts), 0, -1):
        try:
            obj = importlib.import_module(".".join(parts[:cut]))
        except ImportError:
            continue
        for attr in parts[cut:]:
            try:
                obj = getattr(obj, attr)
            except AttributeError as exc:
                # a dataclass or NamedTuple field without a class-level default
                fields = {
                    *getattr(obj, "__dataclass_fields__", ()),
                    *getattr(obj, "__annotations__", ()),
                }
                if inspect.isclass(obj) and attr in fields and attr == parts[-1]:
                    return (obj, attr)
                raise LookupError(target) from exc
        return obj
    raise LookupError(target)


def resolve_alias(app, env, node, contnode):
    """``missing-reference``: another path of a documented object, or an existing name."""
    if node.get("refdomain") != "py":
        return None
    target = node["reftarget"].lstrip("~.")
    candidates = [target]
    for ctx in (node.get("py:class"), node.get("py:module"), *_source_contexts(node)):
        if ctx:
            candidates.append(f"{ctx}.{target}")
    for cand in candidates:
        try:
            obj = _lookup(cand)
        except LookupError:
            continue
        full = _canonical.get(_key(obj))
        if full and full != cand:
            py = env.get_domain("py")
            ref = py.resolve_xref(env, node["refdoc"], app.builder, "obj", full, node, contnode)
            if ref is not None:
                return ref
        return contnode  # exists, has no page of its own: plain code, no link
    return None


def _source_contexts(node) -> list[str]:
    """The enclosing names of the docstring a reference sits in, innermost first.

    ``wingopt.infer_stiffness`` is documented at the top level, but its docstring was written
    in ``wingopt.inverse.infer``: a relative name in it (``ShapeSpace``) is looked up there.
    """
    source = ""
    while node is not None and not source:
        source = node.source or ""
        node = node.parent
    _, sep, name = source.rpartition("docstring of ")
    if not sep:
        return []
    parts = name.strip().split(".")
    return [".".join(parts[:i]) for i in range(len(parts), 0, -1)]


def escape_bars(app, what, name, obj, options, lines) -> None:
    """``autodoc-process-docstring``: a ``|`` in a docstring is an absolute value, not a
    reST substitution (the docstrings are plain text first); table rows are left alone."""
    literal = None  # indentation of the line that opened a literal block (::)
    for i, line in enumerate(lines):
        indent = len(line) - len(line.lstrip())
        if literal is not None and line.strip() and indent <= literal:
            literal = None
        if literal is None and line.rstrip().endswith("::"):
            literal = indent
            continue
        if literal is not None or line.lstrip().startswith((">>>", "...")):
            continue
        if "|" in line and not line.lstrip().startswith(("|", "+")):
            parts = _CODE.split(line)
            lines[i] = "".join(p if j % 2 else p.replace("|", "\\|") for j, p in enumerate(parts))


_CODE = re.compile(r"(``.*?``|`[^`]*`)")


def escape_bars_text(text: str) -> str:
    """:func:`escape_bars` for a whole docstring (the staged problem scripts)."""
    lines = text.split("\n")
    escape_bars(None, None, None, None, None, lines)
    return "\n".join(lines)
