#!/usr/bin/env bash
# Run every example in order into OUT (default out/examples); CI runs this.
set -euo pipefail
cd "$(dirname "$0")/.."
OUT=${1:-out/examples}
PY=${PYTHON:-.venv/bin/python}
for f in examples/[0-9]*.py; do
  echo "== $f"
  "$PY" "$f" "$OUT"
done
echo "examples: all ran"
