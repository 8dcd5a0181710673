#!/usr/bin/env bash
# Every test: set up and build (see scripts/setup.sh), then run the whole suite with ctest.
set -euo pipefail
source "$(dirname "$0")/scripts/setup.sh"
cd "$PITLANE_BUILD"
ctest --output-on-failure -j"$(nproc)" --timeout 600
