#!/usr/bin/env bash
# The test suite again, built with GCC's AddressSanitizer and UndefinedBehaviorSanitizer in its own
# folder (build-asan): any sanitizer report fails the test that triggered it, and so this script.
#   SANITIZE_BUILD    build folder (default build-asan)
#   SANITIZE_JOBS     build and ctest parallelism (default: the number of cores)
#   SANITIZE_TARGETS  what to build (default: everything but the benchmarks, so every test of ctest)
set -euo pipefail

ROOT="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
BUILD="${SANITIZE_BUILD:-$ROOT/build-asan}"
JOBS="${SANITIZE_JOBS:-$(nproc)}"
TARGETS=(${SANITIZE_TARGETS:-all})

# -fno-sanitize-recover: UBSan aborts (a failing test) instead of printing and going on.
# -O1 keeps the suite fast enough while the reports keep usable stacks.
FLAGS="-O1 -g -fno-omit-frame-pointer -fsanitize=address,undefined -fno-sanitize-recover=undefined"
cmake -S "$ROOT" -B "$BUILD" -DCMAKE_BUILD_TYPE=None -DPITLANE_BENCH=OFF \
  -DCMAKE_CXX_FLAGS="$FLAGS" -DCMAKE_EXE_LINKER_FLAGS="-fsanitize=address,undefined" >/dev/null
cmake --build "$BUILD" -j"$JOBS" --target "${TARGETS[@]}"

export ASAN_OPTIONS="${ASAN_OPTIONS:-detect_leaks=1:abort_on_error=1:strict_string_checks=1:detect_stack_use_after_return=1}"
export UBSAN_OPTIONS="${UBSAN_OPTIONS:-print_stacktrace=1:halt_on_error=1}"

# Only the tests of what was built: gtest_discover_tests leaves a *_NOT_BUILT placeholder for a test
# executable that SANITIZE_TARGETS leaves out.
cd "$BUILD"
ctest --output-on-failure -j"$JOBS" --timeout 900 -E '_NOT_BUILT'
