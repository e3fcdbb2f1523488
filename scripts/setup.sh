#!/usr/bin/env bash
# Set up clumpcore in ./.venv on Debian: system packages (as root), Python packages, and the
# package itself built by scikit-build-core. With --tests the native unit tests are built too.
set -euo pipefail
cd "$(dirname "$0")/.."
want_tests=0
[ "${1:-}" = "--tests" ] && want_tests=1

pkgs="libcgal-dev libeigen3-dev libgmp-dev libmpfr-dev"
[ $want_tests = 1 ] && pkgs="$pkgs doctest-dev"
missing=""
for p in $pkgs; do dpkg -s "$p" >/dev/null 2>&1 || missing="$missing $p"; done
if [ -n "$missing" ]; then
  if [ "$(id -u)" = 0 ]; then
    echo "installing system packages:$missing"
    apt-get update -qq
    DEBIAN_FRONTEND=noninteractive apt-get install -y -qq $missing >/dev/null
  else
    echo "missing system packages:$missing" >&2
    echo "run as root: apt-get install$missing" >&2
    exit 1
  fi
fi

PY=${PYTHON:-python3}
[ -x .venv/bin/python ] || "$PY" -m venv .venv
.venv/bin/python -m pip install -q --upgrade pip
.venv/bin/python -m pip install -q "scikit-build-core>=0.8" "pybind11>=2.11" cmake ninja \
  numpy opencv-python-headless h5py tqdm matplotlib
[ $want_tests = 1 ] && .venv/bin/python -m pip install -q pytest hypothesis scipy meshio "dask[distributed]" "pybind11-stubgen==3.0.0"
# build once into build/py (kept between runs, so rebuilds are incremental)
.venv/bin/python -m pip install -q --no-build-isolation --no-deps \
  -Cbuild-dir=build/py -Ccmake.define.CLUMPCORE_BUILD_TESTS=$([ $want_tests = 1 ] && echo ON || echo OFF) .
echo "clumpcore installed in .venv"
