#!/usr/bin/env bash
# Sweeps a stored setup over a grid of longitudinal and lateral accelerations at one speed and
# writes the server's CSV to stdout: a header, then one row per condition (SI units; a point
# without an equilibrium is a row with its status and message).
#   usage: 04-sweep-csv.sh SETUP_ID SPEED AX_FROM:AX_TO:AX_STEP AY_FROM:AY_TO:AY_STEP > sweep.csv
#   e.g.   04-sweep-csv.sh 1 40 -8:5:0.5 0:6:2 > sweep.csv      (m/s, m/s^2)
set -euo pipefail
source "$(dirname "$0")/lib.sh"
(($# == 4)) || { echo "usage: $0 SETUP_ID SPEED AX_FROM:TO:STEP AY_FROM:TO:STEP" >&2; exit 1; }

axis() {  # FROM:TO:STEP -> {"from": .., "to": .., "step": ..}
  IFS=: read -r from to step <<< "$1"
  echo "{\"from\": $from, \"to\": $to, \"step\": $step}"
}
body="{\"setup_id\": $1, \"speed\": $2, \"ax\": $(axis "$3"), \"ay\": $(axis "$4")}"
pl_curl -X POST "$api/sweep" -H 'Content-Type: application/json' -H 'Accept: text/csv' --data-binary "$body"
