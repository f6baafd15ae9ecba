"""The notebooks as committed: each .ipynb in step with its jupytext source, executed, and clean.

The notebooks themselves run in the same pytest session through nbmake (``--nbmake`` and the
``notebooks`` test path in pyproject.toml; WINGOPT_SMALL=1 in tools/test.sh): a failed
assertion cell fails the suite. This file checks what the run cannot see: that the saved
notebook a reader opens (and the documentation site renders) says what its .py source says,
carries the outputs of a successful run, and holds no widget state or oversized output.
"""

import json
import re
from pathlib import Path

import pytest

jupytext = pytest.importorskip("jupytext")

NB = Path(__file__).resolve().parents[1] / "notebooks"
SOURCES = sorted(
    p for p in NB.glob("*.py") if not p.name.startswith("_") and p.name != "conftest.py"
)
MAX_BYTES = 1_500_000  # a whole notebook, outputs included
MAX_OUTPUT = 400_000  # one output (a PNG, base64)


def _cells(nb):
    return [(c["cell_type"], "".join(c["source"]).strip()) for c in nb["cells"]]


def test_the_four_studies_are_there():
    stems = {p.stem for p in SOURCES}
    assert {
        "01_forward_design",
        "02_inference_recovery",
        "03_tension_real_wings",
        "04_morphospace_real_wings",
    } <= stems, stems
    assert set(p.stem for p in NB.glob("*.ipynb")) == stems


@pytest.mark.parametrize("src", SOURCES, ids=[p.stem for p in SOURCES])
def test_notebook_matches_its_source(src):
    ipynb = src.with_suffix(".ipynb")
    assert ipynb.exists(), (
        f"{ipynb.name} missing: run .venv/bin/python tools/notebooks.py {src.stem}"
    )
    saved = json.loads(ipynb.read_text())
    assert _cells(saved) == _cells(jupytext.read(src)), (
        f"{ipynb.name} differs from {src.name}: rebuild it with tools/notebooks.py {src.stem}"
    )


@pytest.mark.parametrize("src", SOURCES, ids=[p.stem for p in SOURCES])
def test_notebook_is_executed_and_clean(src):
    ipynb = src.with_suffix(".ipynb")
    raw = ipynb.read_bytes()
    assert len(raw) <= MAX_BYTES, f"{ipynb.name}: {len(raw)} bytes"
    nb = json.loads(raw)
    assert "widgets" not in nb["metadata"]
    assert nb["metadata"]["kernelspec"]["name"] == "python3"
    code = [c for c in nb["cells"] if c["cell_type"] == "code"]
    counts = [c["execution_count"] for c in code]
    assert counts == list(range(1, len(code) + 1)), f"{ipynb.name}: not one clean run ({counts})"
    pngs = 0
    for c in code:
        assert "widgets" not in c["metadata"] and "execution" not in c["metadata"]
        for out in c.get("outputs", []):
            assert out["output_type"] != "error", (
                f"{ipynb.name}: saved with an error ({out.get('ename')})"
            )
            assert len(json.dumps(out)) <= MAX_OUTPUT, (
                f"{ipynb.name}: an output of {len(json.dumps(out))} bytes"
            )
            assert "application/vnd.jupyter.widget-view+json" not in out.get("data", {})
            assert out.get("name") != "stderr", (
                f"{ipynb.name}: saved with warnings: {''.join(out['text'])[:300]}"
            )
            text = json.dumps(out.get("text", "")) + json.dumps(
                out.get("data", {}).get("text/plain", "")
            )
            assert not re.search(r"/(work|home|tmp|root)/", text), (
                f"{ipynb.name}: a machine path in an output"
            )
            pngs += "image/png" in out.get("data", {})
    assert pngs >= 2, f"{ipynb.name}: {pngs} figures"


@pytest.mark.parametrize("src", SOURCES, ids=[p.stem for p in SOURCES])
def test_notebook_reads_as_a_study(src):
    """A title, a narrative, and at least one cell of assertions on results."""
    nb = jupytext.read(src)
    md = [c.source for c in nb.cells if c.cell_type == "markdown"]
    code = [c.source for c in nb.cells if c.cell_type == "code"]
    assert md and md[0].startswith("# "), "the first cell is the title"
    assert sum(len(m.split()) for m in md) >= 300, "the narrative is too thin for a reader"
    assert sum(len(re.findall(r"^\s*assert ", c, re.M)) for c in code) >= 3
    # heading levels go down one at a time (the documentation build rejects jumps)
    levels = [len(h) for m in md for h in re.findall(r"^(#+) ", m, re.M)]
    assert levels.count(1) == 1 and all(b <= a + 1 for a, b in zip(levels, levels[1:])), levels
