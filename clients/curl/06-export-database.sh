#!/usr/bin/env bash
# Exports the whole team database (vehicles, setups with their history, tracks, runs) as one
# pitlane-database document, the backup POST /import restores, all or nothing.
#   usage: 06-export-database.sh BACKUP.json
set -euo pipefail
source "$(dirname "$0")/lib.sh"
(($# == 1)) || { echo "usage: $0 BACKUP.json" >&2; exit 1; }

pl_curl "$api/export" > "$1.part"
jq -e '.format == "pitlane-database"' "$1.part" > /dev/null || { echo "$0: the export is not a pitlane-database document" >&2; exit 1; }
mv "$1.part" "$1"
jq -r --arg file "$1" \
  '"exported \(.vehicles | length) vehicles, \(.setups | length) setups, \(.tracks | length) tracks, \(.runs | length) runs to \($file)"' "$1"
