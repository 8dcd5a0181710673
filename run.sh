#!/usr/bin/env bash
# The main job: set up and build (see scripts/setup.sh), then trim the reference bike from the CLI.
# Extra arguments go to `pitlane trim`; without any, a 60 m/s braking condition of the seed paper.
set -euo pipefail
source "$(dirname "$0")/scripts/setup.sh"
if (($#)); then
  exec "$PITLANE_BUILD/clients/cli/pitlane" trim "$@"
fi
"$PITLANE_BUILD/clients/cli/pitlane" trim --speed 0 --ax 0 --ay 0
echo
exec "$PITLANE_BUILD/clients/cli/pitlane" trim --speed 216km/h --ax -8 --ay 0 --front-brake-share 1
