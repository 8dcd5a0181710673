#!/usr/bin/env bash
# Creates a setup of a stored vehicle from PATH=VALUE pairs (SI units: N, m, N/m) and prints its
# id. PARENT is the setup it derives from, or - for none. The values are checked against the
# vehicle's adjustables (range, step, catalogue).
#   usage: 02-create-setup.sh VEHICLE_ID NAME PARENT PATH=VALUE...
#   e.g.   02-create-setup.sh 1 "T1 more support" 1 fork.spring.preload=435 shock.spring.preload=822
set -euo pipefail
source "$(dirname "$0")/lib.sh"
(($# >= 4)) || { echo "usage: $0 VEHICLE_ID NAME PARENT|- PATH=VALUE..." >&2; exit 1; }
vehicle=$1 name=$2 parent=$3
shift 3

# {"fork.spring.preload": 435, ...} from the pairs.
values=$(printf '%s\n' "$@" | jq -R '(capture("^(?<k>[^=]+)=(?<v>.+)$") // error("not PATH=VALUE: \(.)")) as $p
  | {($p.k): ($p.v | tonumber? // error("\($p.k)=\($p.v): the value must be a number in SI units"))}' | jq -s add)
body=$(jq -n --arg name "$name" --arg parent "$parent" --argjson values "$values" \
  '{name: $name, values: $values} + (if $parent == "-" then {} else {parent_id: ($parent | tonumber)} end)')
pl_json POST "/vehicles/$vehicle/setups" "$body" | jq -r .id
