#!/usr/bin/env bash
# Build the documentation site with warnings as errors and every cross-reference checked
# (a stale name fails the build); -E: a fresh environment, so no docstring change is missed.
# Executes nothing: the gallery shows the committed figures in docs/figures (regenerate them
# with `wingopt reproduce --out docs/figures`), the notebooks their saved outputs.
# Output: docs/_build/html/index.html.
set -euo pipefail
cd "$(dirname "$0")/.."
bash tools/env.sh                     # the project's .venv with the docs extra (idempotent)
export MPLBACKEND=Agg OPENBLAS_NUM_THREADS=1 OMP_NUM_THREADS=1 MKL_NUM_THREADS=1
start=$(date +%s)
.venv/bin/python -m sphinx -E -W --keep-going -n -q -b html docs docs/_build/html "$@"
echo "docs: built docs/_build/html in $(( $(date +%s) - start )) s"
