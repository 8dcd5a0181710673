#!/usr/bin/env bash
# Every test: set up and build (see scripts/setup.sh), run the whole suite with ctest, then the
# reliability checks: the suite again under ASan+UBSan (scripts/sanitize.sh) and each libFuzzer
# target for FUZZ_SECONDS (default 60 s; scripts/fuzz.sh).
set -euo pipefail
source "$(dirname "$0")/scripts/setup.sh"
cd "$PITLANE_BUILD"
ctest --output-on-failure -j"$(nproc)" --timeout 600
"$PITLANE_ROOT/scripts/sanitize.sh"
"$PITLANE_ROOT/scripts/fuzz.sh"
