#!/usr/bin/env bash
# Reproduce the paper's figures on the embedded default scenes (bootstraps the environment).
set -euo pipefail
cd "$(dirname "$0")/.."
bash tools/env.sh
export MPLBACKEND=Agg
exec .venv/bin/wingopt reproduce --out "${1:-out/figures}"
