"""The layers of the library: a lower layer never imports a higher one.

The order is the architecture guide's (``docs/guides/architecture.md``): each subpackage
may import only the shared base modules and subpackages of a lower rank.  The top-level
``wingopt/__init__.py`` is the facade over all of them and is not ranked.
"""

import ast
import dataclasses
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1] / "wingopt"

#: subpackage -> rank (lower ranks are imported by higher ones, never the reverse); the
#: private top-level modules (``_checks``, ``_json``, ``caches``, ``threads``) are the base
RANK = {
    "results": 1,
    "model": 2,
    "discretisation": 3,
    "io": 3,
    "imaging": 3,
    "plotting": 3,
    "solvers": 4,
    "references": 5,
    "forward": 5,
    "vertex": 5,
    "inverse": 6,
    "batch": 7,
    "studies": 8,
    "design": 8,
    "cli": 9,
}
BASE = {"_checks", "_json", "caches", "threads", "__init__", "__main__"}


def _package(module: str) -> str:
    parts = module.split(".")
    return parts[1] if len(parts) > 1 else ""


def _imports(path: Path):
    rel = path.relative_to(ROOT.parent).with_suffix("")
    parts = list(rel.parts)
    is_package = parts[-1] == "__init__"
    if is_package:
        parts = parts[:-1]
    tree = ast.parse(path.read_text())
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            for alias in node.names:
                if alias.name.startswith("wingopt."):
                    yield alias.name, node.lineno
        elif isinstance(node, ast.ImportFrom):
            if node.level:
                base = parts if is_package else parts[:-1]
                base = base[: len(base) - (node.level - 1)]
                name = ".".join([*base, *([node.module] if node.module else [])])
            else:
                name = node.module or ""
            if name.startswith("wingopt."):
                yield name, node.lineno


MODULES = sorted(p for p in ROOT.rglob("*.py") if p.parent != ROOT)


def test_every_subpackage_has_a_rank():
    packages = {p.relative_to(ROOT).parts[0] for p in MODULES}
    assert packages <= set(RANK), f"subpackages without a rank: {sorted(packages - set(RANK))}"


@pytest.mark.parametrize("path", MODULES, ids=lambda p: str(p.relative_to(ROOT.parent)))
def test_no_import_reaches_up(path):
    here = path.relative_to(ROOT).parts[0]
    bad = []
    for name, line in _imports(path):
        there = _package(name)
        if there == here or there in BASE or there not in RANK:
            continue
        if RANK[there] >= RANK[here]:
            bad.append(f"{name} (line {line}, rank {RANK[there]} >= {RANK[here]})")
    assert not bad, (
        f"{path.relative_to(ROOT.parent)} ({here}, rank {RANK[here]}) imports upward: {bad}"
    )


def test_the_inverse_layer_holds_margin_to_kappa_only():
    inverse = [p for p in (ROOT / "inverse").glob("*.py") if p.name != "__init__.py"]
    assert len(inverse) <= 20, f"wingopt/inverse has {len(inverse)} modules: split it by stage"
    assert not (ROOT / "inverse" / "segmentation.py").exists()


@pytest.mark.parametrize("old", ["wingopt.inverse.segmentation", "wingopt.inverse.morphospace"])
def test_a_moved_module_imports_from_its_old_path_with_a_warning(old):
    import importlib
    import sys

    import wingopt.inverse

    new = wingopt.inverse.MOVED[old]
    sys.modules.pop(old, None)
    with pytest.warns(DeprecationWarning, match="moved to"):
        module = importlib.import_module(old)
    assert module is importlib.import_module(new)


def test_every_status_has_one_domain_a_description_and_a_success_entry():
    from wingopt.results.status import DESCRIPTIONS, DOMAINS, SUCCEEDS, Status

    for status in Status:
        assert sum(status in members for members in DOMAINS.values()) == 1, status
        assert DESCRIPTIONS[status] and status.description == DESCRIPTIONS[status]
        assert SUCCEEDS[status] == (status in (Status.SUCCESS, Status.UNSTABLE_FIT))


def test_solver_and_relax_sub_statuses_are_enums_with_their_own_tables():
    from wingopt.results.status import (
        EXACT_ROOTS,
        SOLVER_CONVERGED,
        RelaxStop,
        SolverStatus,
        Status,
    )

    assert SolverStatus.parse("Solve_Succeeded") is SolverStatus.SOLVE_SUCCEEDED
    assert SolverStatus.parse("not a status") is SolverStatus.UNKNOWN
    with pytest.raises(TypeError, match="text"):
        SolverStatus.parse(3)
    assert (
        f"{SolverStatus.NEWTON_DIVERGED}" == "Newton_Diverged"
    )  # messages print the solver's name
    assert set(EXACT_ROOTS) <= SOLVER_CONVERGED
    assert all(st.converged == (st in SOLVER_CONVERGED) for st in SolverStatus)
    assert not SolverStatus.MAXIMUM_ITERATIONS_EXCEEDED.converged
    for stop in RelaxStop:
        assert stop.description
        assert stop.status is (
            Status.SUCCESS if stop is RelaxStop.CONVERGED else Status.NOT_CONVERGED
        )


def test_raw_solution_reads_a_solver_text_and_keeps_it_as_its_message():
    import numpy as np

    from wingopt.results.status import SolverStatus
    from wingopt.solvers import RawSolution

    z = np.zeros(3)
    raw = RawSolution(z, z, z, 0.0, 0.0, 0.0, "Restoration_Failed", False, 0, 0.0)
    assert (
        raw.status is SolverStatus.RESTORATION_FAILED and raw.solver_message == "Restoration_Failed"
    )
    odd = RawSolution(z, z, z, 0.0, 0.0, 0.0, "Some_New_Ipopt_Text", False, 0, 0.0)
    assert odd.status is SolverStatus.UNKNOWN and odd.solver_message == "Some_New_Ipopt_Text"
    again = dataclasses.replace(raw, status=SolverStatus.NEWTON_DIVERGED)
    assert again.solver_message == "Newton_Diverged"
