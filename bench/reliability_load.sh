#!/usr/bin/env bash
# Reliability load run of pitlane-server on loopback: a mix of reads, trims, sweeps and
# optimizations on 64 keep-alive connections for S seconds, repeated R times against one server;
# zero errors required, throughput and p50/p99 reported, and the server's RSS after each run must not
# keep growing. Starts the server on a free 127.0.0.1 port with a temporary database, stops it.
#
# usage: reliability_load.sh PITLANE_SERVER PITLANE_LOAD [SECONDS=60] [RUNS=3] [CONNECTIONS=64]
set -euo pipefail
server=$1
load=$2
seconds=${3:-60}
runs=${4:-3}
connections=${5:-64}
dir=$(mktemp -d)
pid=
trap 'if [[ -n "$pid" ]]; then kill "$pid" 2>/dev/null || true; wait "$pid" 2>/dev/null || true; fi; rm -rf "$dir"' EXIT
: > "$dir/server.log"

# One thread per connection (a kept-alive connection holds a thread), and a few to spare.
"$server" --db "$dir/load.db" --bind 127.0.0.1 --port 0 --threads $((connections + 8)) 2> "$dir/server.log" &
pid=$!
port=
for _ in $(seq 200); do
  port=$(sed -n 's|.*listening on http://127\.0\.0\.1:\([0-9]*\)/.*|\1|p' "$dir/server.log")
  [[ -n "$port" ]] && break
  sleep 0.05
done
[[ -n "$port" ]] || { cat "$dir/server.log" >&2; exit 1; }

rss_kib() { sed -n 's/^VmRSS:[[:space:]]*\([0-9]*\) kB/\1/p' "/proc/$pid/status"; }

trim='{"setup_id":1,"conditions":[{"speed":60,"ax":-8,"ay":0,"front_brake_share":1}]}'
track='{"setup_id":1,"track_id":1}'
sweep='{"vehicle_id":1,"speed":40,"ax":{"from":-8,"to":4,"step":2},"ay":{"from":0,"to":6,"step":3}}'
optimize='{"setup_id":1,"conditions":[{"name":"static","speed":0,"ax":0,"ay":0}],"targets":[{"condition":"static","quantity":"caster","value":0.42},{"condition":"static","quantity":"normal_trail","value":0.080}],"independents":[{"path":"fork.offset_z","min":0.44,"max":0.56},{"path":"fork.offset_x","min":0.020,"max":0.050}]}'
# Per cycle of 12 requests: 5 reads, 5 trims (one over the track's 4 conditions), a sweep, an optimization.
mix=(--get /api/v1/setups/1 --post /api/v1/trim "$trim" --get /api/v1/vehicles/1
     --post /api/v1/trim "$trim" --get '/api/v1/runs?limit=5' --post /api/v1/trim "$track"
     --get /api/v1/setups/1/history --post /api/v1/sweep "$sweep" --post /api/v1/trim "$trim"
     --get /api/v1/tracks/1 --post /api/v1/trim "$trim" --post /api/v1/optimize "$optimize")

echo "machine: $(nproc) cores, $(lscpu | sed -n 's/^Model name: *//p'), $(uname -sr)"
echo "server: $((connections + 8)) threads, database on $(df --output=source "$dir" | tail -1)"
echo "load: $connections connections, $runs run(s) of $seconds s, mix of 12 requests (5 reads, 5 trims, 1 sweep, 1 optimization)"
echo "RSS after start: $(rss_kib) KiB"
declare -a rss
status=0
for r in $(seq "$runs"); do
  echo
  echo "== run $r"
  "$load" --port "$port" --connections "$connections" --requests 10000000 --seconds "$seconds" --warmup 0 "${mix[@]}" || status=1
  rss[$r]=$(rss_kib)
  echo "  server RSS after run $r: ${rss[$r]} KiB"
done
kill -TERM "$pid"
wait "$pid" || status=1
pid=
tail -1 "$dir/server.log"
# The first run brings the caches, pools and threads up to their working size; after it, RSS must
# stay flat: the last run may end at most 10% + 8 MiB above the first.
if (( runs >= 2 )); then
  limit=$(( rss[1] + rss[1] / 10 + 8192 ))
  if (( rss[runs] > limit )); then
    echo "RSS grew: ${rss[1]} KiB after run 1, ${rss[runs]} KiB after run $runs (limit $limit)" >&2
    status=1
  else
    echo "RSS flat: ${rss[1]} KiB after run 1, ${rss[runs]} KiB after run $runs (limit $limit)"
  fi
fi
exit $status
