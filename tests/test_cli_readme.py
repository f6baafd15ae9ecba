"""The README a new user reads first: it opens with the two commands, stays short, its
inference snippet runs as written, and the site's getting-started page says the same about
installing and timing."""

import re
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
README = (ROOT / "README.md").read_text()
GETTING_STARTED = (ROOT / "docs" / "getting_started.md").read_text()


def _python_blocks(text):
    return re.findall(r"```python\n(.*?)```", text, re.S)


def test_readme_opens_with_the_two_commands_and_is_short():
    lines = README.splitlines()
    assert len(lines) < 300
    head = "\n".join(lines[:6])
    assert "bash tools/reproduce.sh" in head and "bash tools/test.sh" in head


def test_getting_started_agrees_with_the_readme_on_install_and_times():
    def paragraph(text):
        i = text.index("Both commands bootstrap")
        return " ".join(text[i : text.index("\n\n", i)].split())

    assert paragraph(GETTING_STARTED) == paragraph(README)
    assert "docs extras" in paragraph(README)  # the extras tools/env.sh installs
    env = (ROOT / "tools" / "env.sh").read_text()
    assert ".[test,design,batch,docs]" in env


def test_readme_inference_snippet_runs_as_written(monkeypatch):
    pytest.importorskip("skimage")
    block = next(b for b in _python_blocks(README) if "infer_stiffness" in b)
    monkeypatch.chdir(ROOT)  # the snippet names a shipped wing by its path in the checkout
    scope = {}
    exec(compile(block, "README.md", "exec"), scope)
    est = scope["est"]
    assert est.success and est.band_kind == "envelope"
    assert scope["wing"].shape[1] == 2 and len(scope["wing"]) > 100
