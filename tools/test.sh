#!/usr/bin/env bash
# Run the whole test suite in the project's own environment (bootstrapped on first use).
set -euo pipefail
cd "$(dirname "$0")/.."
bash tools/env.sh
export MPLBACKEND=Agg
exec .venv/bin/python -m pytest -n 2 -q "$@"
