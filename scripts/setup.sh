#!/usr/bin/env bash
# Idempotent set-up: a virtual environment at .venv with torch (CPU wheel) first, then the package with its
# dev and cluster extras. Re-running it only reinstalls when pyproject.toml changed.
set -euo pipefail
cd "$(dirname "$0")/.."
PYTHON=${PYTHON:-python3}
if [ ! -x .venv/bin/python ]; then
    "$PYTHON" -m venv .venv
    .venv/bin/python -m pip install --quiet --upgrade pip
fi
# torch first and pinned: an unpinned torch pulls a multi-GB CUDA build; 2.13.0 has a CPU wheel here.
if ! .venv/bin/python -c "import torch" >/dev/null 2>&1; then
    .venv/bin/python -m pip install --quiet "torch==2.13.0"
fi
stamp=.venv/.grasp-affordance-installed
if [ ! -f "$stamp" ] || [ pyproject.toml -nt "$stamp" ]; then
    .venv/bin/python -m pip install --quiet -e ".[dev,cluster]"
    touch "$stamp"
fi
