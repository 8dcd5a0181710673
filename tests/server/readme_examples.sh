#!/usr/bin/env bash
# Runs the ```sh examples of server/README.md, as printed, against a pitlane-server on a free
# 127.0.0.1 port with a temporary database (the examples' port 8080 is replaced by that port).
#
# usage: readme_examples.sh PITLANE_SERVER README
set -euo pipefail
server=$1
readme=$2
command -v curl >/dev/null || { echo "readme_examples: curl is not installed" >&2; exit 1; }
dir=$(mktemp -d)
pid=
trap 'if [[ -n "$pid" ]]; then kill "$pid" 2>/dev/null || true; wait "$pid" 2>/dev/null || true; fi; rm -rf "$dir"' EXIT
: > "$dir/server.log"  # before the server starts: the loop below reads it at once

"$server" --db "$dir/pit.db" --port 0 2> "$dir/server.log" &
pid=$!
port=
for _ in $(seq 200); do
  port=$(sed -n 's|.*listening on http://127\.0\.0\.1:\([0-9]*\)/.*|\1|p' "$dir/server.log")
  [[ -n "$port" ]] && break
  sleep 0.05
done
[[ -n "$port" ]] || { cat "$dir/server.log" >&2; exit 1; }

awk '/^```sh$/ {on = 1; next} /^```/ {on = 0} on' "$readme" | sed "s/127\.0\.0\.1:8080/127.0.0.1:$port/g" > "$dir/examples.sh"
[[ $(grep -c '^curl' "$dir/examples.sh") -ge 10 ]] || { echo "readme_examples: too few examples found" >&2; exit 1; }
(cd "$dir" && bash -euo pipefail -x examples.sh > out.txt) || { cat "$dir/out.txt" "$dir/server.log" >&2; exit 1; }
# The CSV and the backup were written; the import restored as many rows as the export had.
[[ $(wc -l < "$dir/sweep.csv") -eq $((1 + 27 * 4)) ]] || { echo "sweep.csv has $(wc -l < "$dir/sweep.csv") lines" >&2; exit 1; }
grep -q '"imported":{"runs":' "$dir/out.txt" || { echo "no import result" >&2; exit 1; }
echo "readme_examples: $(grep -c '^curl' "$dir/examples.sh") curl examples ran"
