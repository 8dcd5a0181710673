#!/usr/bin/env bash
# Trims a stored setup at every condition of a stored track and prints one line per condition
# (tab-separated, engineering units): condition, status, front and rear shock travel [mm],
# caster [deg], normal trail [mm], front load [N]. The server records the trims as a run.
#   usage: 03-trim-track.sh SETUP_ID TRACK_ID
set -euo pipefail
source "$(dirname "$0")/lib.sh"
(($# == 2)) || { echo "usage: $0 SETUP_ID TRACK_ID" >&2; exit 1; }

# A condition without an equilibrium (a wheelie, say) is refused as a whole (422, which names it).
pl_json POST /trim "{\"setup_id\": $1, \"track_id\": $2}" | jq -r '
  ["condition", "status", "front_travel_mm", "rear_shock_travel_mm", "caster_deg", "normal_trail_mm", "front_load_N"],
  (.trims[] | [.condition.name, .status] + [.quantities
    | (.front_travel * 1000), (.rear_shock_travel * 1000), (.caster * 180 / 3.141592653589793), (.normal_trail * 1000),
      .front_load | . * 100 | round / 100]) | @tsv'
