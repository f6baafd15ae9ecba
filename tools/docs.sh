#!/usr/bin/env bash
# Build the documentation site with warnings as errors and every cross-reference checked
# (a stale name fails the build); -E: a fresh environment, so no docstring change is missed.
# Executes nothing by default: the gallery shows the committed figures in docs/figures and the
# notebooks their saved outputs. `bash tools/docs.sh --reproduce` first runs every problem
# script (`wingopt reproduce --out out/figures`, a few minutes) and copies their PNGs into
# docs/figures, so the gallery shows fresh figures. Other arguments go to sphinx-build.
# Output: docs/_build/html/index.html.
set -euo pipefail
cd "$(dirname "$0")/.."
bash tools/env.sh                     # the project's .venv with the docs extra (idempotent)
export MPLBACKEND=Agg OPENBLAS_NUM_THREADS=1 OMP_NUM_THREADS=1 MKL_NUM_THREADS=1
if [ "${1:-}" = "--reproduce" ]; then
  shift
  .venv/bin/python -m wingopt reproduce --out out/figures    # figures without images: skipped
  for dir in out/figures/*/; do
    name=$(basename "$dir")
    compgen -G "$dir*.png" >/dev/null || continue
    mkdir -p "docs/figures/$name" && cp "$dir"*.png "docs/figures/$name/"
  done
fi
start=$(date +%s)
.venv/bin/python -m sphinx -E -W --keep-going -n -q -b html docs docs/_build/html "$@"
echo "docs: built docs/_build/html in $(( $(date +%s) - start )) s"
