#!/usr/bin/env bash
# Lint, then run the whole test suite in the project's own environment (bootstrapped on first use).
set -euo pipefail
cd "$(dirname "$0")/.."
bash tools/env.sh
export MPLBACKEND=Agg
# one thread per numeric library: two pytest workers share two cores
export OPENBLAS_NUM_THREADS=1 OMP_NUM_THREADS=1 MKL_NUM_THREADS=1
# the notebooks (notebooks/*.ipynb, run by nbmake in the same session) at their small size;
# the kernels import this checkout
export WINGOPT_SMALL=1 PYTHONPATH="$PWD${PYTHONPATH:+:$PYTHONPATH}"
.venv/bin/ruff check .                 # the project's own lint configuration (pyproject.toml)
.venv/bin/ruff format --check .        # the code stays as ruff format writes it
# the Examples sections of the library's docstrings, run as doctests (about 30 s)
.venv/bin/python -m pytest -q -p no:cacheprovider --doctest-modules wingopt
exec .venv/bin/python -m pytest -n 2 -q "$@"
