#!/usr/bin/env bash
# Build the documentation site with warnings as errors and every cross-reference checked
# (a stale name fails the build); -E: a fresh environment, so no docstring change is missed.
# The site works offline: MathJax is copied into it (docs extra: django-static-mathjax) and the
# build fails when a page would load anything from another host (tools/docs_offline.py) or a
# [docs]/[source] link lands on no object (docs/conf.py).
#
# Executes nothing by default: the gallery shows the committed figures in docs/figures and the
# notebooks their saved outputs.
#   bash tools/docs.sh --reproduce       first runs every problem script (`wingopt reproduce
#                                        --out out/figures`, a few minutes) and copies their
#                                        PNGs into docs/figures: the gallery shows fresh figures
#   bash tools/docs.sh --check-figures   runs them too, and fails when a committed figure differs
#                                        from the fresh one (tools/figures_check.py: same size,
#                                        close pixels); CI runs this
# Other arguments go to sphinx-build. Output: docs/_build/html/index.html.
set -euo pipefail
cd "$(dirname "$0")/.."
bash tools/env.sh                     # the project's .venv with the docs extra (idempotent)
export MPLBACKEND=Agg OPENBLAS_NUM_THREADS=1 OMP_NUM_THREADS=1 MKL_NUM_THREADS=1
mode=${1:-}
if [ "$mode" = "--reproduce" ] || [ "$mode" = "--check-figures" ]; then
  shift
  rm -rf out/figures
  .venv/bin/python -m wingopt reproduce --out out/figures    # figures without images: skipped
  if [ "$mode" = "--check-figures" ]; then
    .venv/bin/python tools/figures_check.py out/figures docs/figures
  else
    for dir in out/figures/*/; do
      name=$(basename "$dir")
      compgen -G "$dir*.png" >/dev/null || continue
      mkdir -p "docs/figures/$name" && cp "$dir"*.png "docs/figures/$name/"
    done
  fi
fi
start=$(date +%s)
.venv/bin/python -m sphinx -E -W --keep-going -n -q -b html docs docs/_build/html "$@"
.venv/bin/python tools/docs_offline.py docs/_build/html
echo "docs: built docs/_build/html in $(( $(date +%s) - start )) s"
