#!/usr/bin/env bash
# Build the native core and its unit tests with AddressSanitizer and UndefinedBehaviorSanitizer
# (no Python module) in build/asan, and run them under ctest. Needs scripts/setup.sh --tests first
# (system packages, and cmake/ninja in .venv).
set -euo pipefail
cd "$(dirname "$0")/.."
CMAKE=cmake; [ -x .venv/bin/cmake ] && CMAKE=.venv/bin/cmake
CTEST=ctest; [ -x .venv/bin/ctest ] && CTEST=.venv/bin/ctest
GEN=(); [ -x .venv/bin/ninja ] && GEN=(-G Ninja -DCMAKE_MAKE_PROGRAM="$PWD/.venv/bin/ninja")
"$CMAKE" -S . -B build/asan "${GEN[@]}" -DCMAKE_BUILD_TYPE=RelWithDebInfo -DCLUMPCORE_BUILD_PYTHON=OFF \
  -DCLUMPCORE_BUILD_TESTS=ON -DCLUMPCORE_SANITIZE=address,undefined >/dev/null
"$CMAKE" --build build/asan -j "${JOBS:-2}"
# leaks are checked too; OpenMP's thread pool is left alive at exit by design, not a leak
export ASAN_OPTIONS=detect_leaks=1:abort_on_error=1:strict_string_checks=1
export LSAN_OPTIONS=suppressions=$PWD/scripts/lsan.supp
export UBSAN_OPTIONS=print_stacktrace=1:halt_on_error=1
export OMP_NUM_THREADS=2
"$CTEST" --test-dir build/asan --output-on-failure -j 2
