#!/usr/bin/env bash
# Bootstrap the project's virtual environment (idempotent): .venv with wingopt and its test, design, batch and docs extras.
set -euo pipefail
cd "$(dirname "$0")/.."
PY=${PYTHON:-python3}
if [ ! -x .venv/bin/python ]; then
  "$PY" -m venv .venv
fi
stamp=.venv/.wingopt-installed
want=$(cat pyproject.toml | sha1sum | cut -d' ' -f1)
if [ ! -f "$stamp" ] || [ "$(cat "$stamp")" != "$want" ]; then
  .venv/bin/python -m pip install -q --upgrade pip >/dev/null 2>&1 || true
  .venv/bin/python -m pip install -q -e ".[test,design,batch,docs]"
  echo "$want" > "$stamp"
fi
# the package's bytecode, as a regular (non-editable) install writes it: every `wingopt` run reads
# it even where PYTHONDONTWRITEBYTECODE is set (quick when nothing changed)
.venv/bin/python -m compileall -q wingopt >/dev/null
