#!/usr/bin/env bash
# Set up (with native tests) and run every test: ctest for C++, pytest for Python.
set -euo pipefail
cd "$(dirname "$0")/.."
bash scripts/setup.sh --tests
CTEST=ctest; [ -x .venv/bin/ctest ] && CTEST=.venv/bin/ctest
"$CTEST" --test-dir build/py --output-on-failure -j 2
# run from tests/ against the installed package (not the source tree)
.venv/bin/python -m pytest -q -p no:cacheprovider tests
