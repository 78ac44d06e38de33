#!/usr/bin/env bash
# Idempotent set-up on a fresh Debian machine with Python 3.11 and pip: a virtual environment at .venv with
# torch (CPU wheel) first, then the package and its extras. Re-running only reinstalls when pyproject.toml
# changed. EXTRAS picks the extras (default: everything, so the tests cover point clouds, Ray and hrl).
set -euo pipefail
cd "$(dirname "$0")/.."
PYTHON=${PYTHON:-python3}
EXTRAS=${EXTRAS:-dev,cluster,pointcloud,hrl}
# open3d (the pointcloud extra) imports only with Debian's libusb; install it when we can.
if [[ ",$EXTRAS," == *",pointcloud,"* ]] && ! ldconfig -p 2>/dev/null | grep -q libusb-1.0; then
    if [ "$(id -u)" = 0 ] && command -v apt-get >/dev/null; then
        apt-get update -qq && apt-get install -y -qq libusb-1.0-0 >/dev/null
    else
        echo "setup: point-cloud input needs Debian's libusb-1.0-0 (apt-get install libusb-1.0-0)" >&2
    fi
fi
# Rendering without a display (env.render(), task frames) uses MuJoCo's OSMesa backend: Debian's libosmesa6.
if ! ldconfig -p 2>/dev/null | grep -q libOSMesa; then
    if [ "$(id -u)" = 0 ] && command -v apt-get >/dev/null; then
        apt-get update -qq && apt-get install -y -qq libosmesa6 >/dev/null
    else
        echo "setup: rendering without a display needs Debian's libosmesa6 (apt-get install libosmesa6)" >&2
    fi
fi
if [ ! -x .venv/bin/python ]; then
    "$PYTHON" -m venv .venv
    .venv/bin/python -m pip install --quiet --upgrade pip
fi
# torch first and pinned: an unpinned torch pulls a multi-GB CUDA build; 2.13.0 has a CPU wheel here.
if ! .venv/bin/python -c "import torch" >/dev/null 2>&1; then
    .venv/bin/python -m pip install --quiet "torch==2.13.0"
fi
stamp=.venv/.grasp-affordance-installed
if [ ! -f "$stamp" ] || [ pyproject.toml -nt "$stamp" ] || [ "$(cat "$stamp")" != "$EXTRAS" ]; then
    .venv/bin/python -m pip install --quiet -e ".[$EXTRAS]"
    echo "$EXTRAS" > "$stamp"
fi
