#!/usr/bin/env bash
# Stores a vehicle from a JSON file (the format of data/vehicles/reference-sport.json) and prints
# its new id. The server checks the whole vehicle and refuses it with every problem's pointer.
#   usage: 01-store-vehicle.sh VEHICLE.json
set -euo pipefail
source "$(dirname "$0")/lib.sh"
(($# == 1)) || { echo "usage: $0 VEHICLE.json" >&2; exit 1; }

pl_json POST /vehicles "$(cat "$1")" | jq -r .id
