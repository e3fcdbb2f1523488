#!/usr/bin/env bash
# Set up (with native tests) and run every test: ctest for C++, pytest for Python.
#   bash scripts/test.sh           everything
#   bash scripts/test.sh --fast    the native tests and the fast Python subset (no test marked slow;
#                                  under two minutes on 2 cores)
# Further arguments go to pytest.
set -euo pipefail
cd "$(dirname "$0")/.."
bash scripts/setup.sh --tests
CTEST=ctest; [ -x .venv/bin/ctest ] && CTEST=.venv/bin/ctest
"$CTEST" --test-dir build/py --output-on-failure -j 2
args=()
if [ "${1:-}" = "--fast" ]; then
  shift
  args=(-m "not slow")
fi
# run from tests/ against the installed package (not the source tree)
.venv/bin/python -m pytest -q -p no:cacheprovider tests "${args[@]}" "$@"
