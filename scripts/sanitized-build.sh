#!/usr/bin/env bash
# Sourced by sanitize.sh and fuzz.sh: configures the one sanitized build both use, with clang 14,
# ASan and UBSan (-fno-sanitize-recover=undefined) and libFuzzer's coverage instrumentation in every
# target (fuzz/flags.cmake), the tests and the fuzz targets in it. One build instead of two: the
# libraries, the heaviest part, are compiled once for the suite under the sanitizers and the fuzzers.
#   SANITIZE_BUILD   build folder (default build-sanitize)
#   SANITIZE_CXX     the compiler (default clang++-14: libFuzzer's)
#   SANITIZE_JOBS    build parallelism (default: the number of cores)
ROOT="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
SANITIZE_BUILD="${SANITIZE_BUILD:-$ROOT/build-sanitize}"
SANITIZE_CXX="${SANITIZE_CXX:-clang++-14}"
SANITIZE_JOBS="${SANITIZE_JOBS:-$(nproc)}"
command -v "$SANITIZE_CXX" >/dev/null || { echo "pitlane: $SANITIZE_CXX not found (Debian: clang-14 libfuzzer-14-dev libclang-rt-14-dev)" >&2; exit 1; }
cmake -S "$ROOT" -B "$SANITIZE_BUILD" -DCMAKE_CXX_COMPILER="$SANITIZE_CXX" -DCMAKE_BUILD_TYPE=RelWithDebInfo \
  -DPITLANE_FUZZ=ON -DPITLANE_TESTS=ON -DPITLANE_BENCH=OFF >/dev/null
