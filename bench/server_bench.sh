#!/usr/bin/env bash
# Loopback benchmark of pitlane-server: POST /trim of one condition, its p50 latency on one
# connection and its throughput on 32 concurrent keep-alive connections. Starts the server on a free
# 127.0.0.1 port with a temporary database, runs bench/pitlane_load against it, stops it.
#
# usage: server_bench.sh PITLANE_SERVER PITLANE_LOAD [THREADS]
set -euo pipefail
server=$1
load=$2
threads=${3:-64}
dir=$(mktemp -d)
pid=
trap 'if [[ -n "$pid" ]]; then kill "$pid" 2>/dev/null || true; wait "$pid" 2>/dev/null || true; fi; rm -rf "$dir"' EXIT
: > "$dir/server.log"  # before the server starts: the loop below reads it at once

"$server" --db "$dir/bench.db" --bind 127.0.0.1 --port 0 --threads "$threads" 2> "$dir/server.log" &
pid=$!
port=
for _ in $(seq 200); do
  port=$(sed -n 's|.*listening on http://127\.0\.0\.1:\([0-9]*\)/.*|\1|p' "$dir/server.log")
  [[ -n "$port" ]] && break
  sleep 0.05
done
[[ -n "$port" ]] || { cat "$dir/server.log" >&2; exit 1; }

echo "machine: $(nproc) cores, $(lscpu | sed -n 's/^Model name: *//p'), $(uname -sr)"
echo "server: $threads threads, database on $(df --output=source "$dir" | tail -1), run log written in group commits"
echo
echo "== latency: one connection, 5000 trims"
"$load" --port "$port" --connections 1 --requests 5000 --seconds 30 --warmup 500
echo
echo "== throughput: 32 connections, up to 100000 trims or 10 s"
"$load" --port "$port" --connections 32 --requests 100000 --seconds 10 --warmup 1000
echo
kill -TERM "$pid"
wait "$pid" || true
tail -1 "$dir/server.log"
