#!/usr/bin/env bash
# The main job: set up and build (see scripts/setup.sh), then start pitlane-server on its defaults
# (127.0.0.1:8080, ./pitlane.db created and seeded with the reference bike on first start).
# With arguments, runs the command-line client instead: ./run.sh trim --speed 60 --ax -8 --ay 0
set -euo pipefail
# The set-up and build report goes to stderr: the client's output (--json, --csv) stays pipeable.
source "$(dirname "$0")/scripts/setup.sh" >&2
if (($#)); then
  exec "$PITLANE_BUILD/clients/cli/pitlane" "$@"
fi
cat <<'HELP'
pitlane: starting the server. The pit-lane page: http://127.0.0.1:8080/
Try, from another terminal:
  curl -s http://127.0.0.1:8080/api/v1/health
  curl -s http://127.0.0.1:8080/api/v1/vehicles
  curl -s -X POST http://127.0.0.1:8080/api/v1/trim -H 'Content-Type: application/json' \
       -d '{"setup_id": 1, "conditions": [{"speed": 60, "ax": -8, "ay": 0, "front_brake_share": 1}]}'
The API is described at http://127.0.0.1:8080/api/v1/openapi.json (server/README.md: routes,
tokens, curl examples). Stop with Ctrl-C.
HELP
exec "$PITLANE_BUILD/server/pitlane-server"
