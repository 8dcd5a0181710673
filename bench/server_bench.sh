#!/usr/bin/env bash
# Loopback benchmark of pitlane-server: POST /trim of one condition, its p50 latency on one
# connection and its throughput on 32 concurrent keep-alive connections. Starts the server on a free
# 127.0.0.1 port with a temporary database, runs bench/pitlane_load against it, stops it.
# With BARE_SERVER (bench/bare_server.cpp, built from the same cpp-httplib), it also starts that
# bare server answering a canned reply of the size of pitlane's trim reply, loads it the same way
# in the same run, and prints pitlane against it (issue 13's goals: p50 within 3x, throughput at
# least 50 %).
#
# usage: server_bench.sh PITLANE_SERVER PITLANE_LOAD [THREADS] [BARE_SERVER]
set -euo pipefail
server=$1
load=$2
threads=${3:-64}
bare=${4:-}
dir=$(mktemp -d)
pid=
bare_pid=
cleanup() {
  for p in "$pid" "$bare_pid"; do
    if [[ -n "$p" ]]; then kill "$p" 2>/dev/null || true; wait "$p" 2>/dev/null || true; fi
  done
  rm -rf "$dir"
}
trap cleanup EXIT

# Waits for "listening on http://127.0.0.1:PORT/" in a log; prints PORT.
port_of() {
  local log=$1 port=
  for _ in $(seq 200); do
    port=$(sed -n 's|.*listening on http://127\.0\.0\.1:\([0-9]*\)/.*|\1|p' "$log")
    [[ -n "$port" ]] && { echo "$port"; return 0; }
    sleep 0.05
  done
  cat "$log" >&2
  return 1
}

# The server's CPU time (user + system, in clock ticks) from /proc/PID/stat.
cpu_ticks() { awk '{print $14 + $15}' "/proc/$1/stat"; }
# Runs the two loads against PORT (the server PID); the figures go to stdout and into
# $dir/NAME.{single,multi}. With each, the server's CPU time per request: unlike the rates, the
# load of the machine hardly changes it.
measure() {
  local name=$1 port=$2 spid=$3 a z
  echo "== $name latency: one connection, 5000 trims"
  a=$(cpu_ticks "$spid")
  "$load" --port "$port" --connections 1 --requests 5000 --seconds 30 --warmup 500 | tee "$dir/$name.single"
  z=$(cpu_ticks "$spid")
  per_request "$a" "$z" "$dir/$name.single" 500 | tee -a "$dir/$name.single"
  echo "== $name throughput: 32 connections, up to 100000 trims or 10 s"
  a=$(cpu_ticks "$spid")
  "$load" --port "$port" --connections 32 --requests 100000 --seconds 10 --warmup 1000 | tee "$dir/$name.multi"
  z=$(cpu_ticks "$spid")
  per_request "$a" "$z" "$dir/$name.multi" 1000 | tee -a "$dir/$name.multi"
  echo
}
# "server CPU N us/request": the ticks between A and Z over the answers of OUT and the WARMUP
# requests sent before them.
per_request() {
  local answers
  answers=$(sed -n 's/.* \([0-9]*\) answers in.*/\1/p' "$3")
  awk -v a="$1" -v z="$2" -v n="${answers:-0}" -v w="$4" -v hz="$(getconf CLK_TCK)" \
    'BEGIN { if (n + w > 0) printf "  server CPU %.0f us/request\n", (z - a) / hz / (n + w) * 1e6 }'
}
cpu() { sed -n 's/.*server CPU \([0-9]*\) us.*/\1/p' "$1"; }
p50() { sed -n 's/.*latency p50 \([0-9]*\) us.*/\1/p' "$1"; }
rate() { sed -n 's/.*throughput \([0-9]*\) requests.*/\1/p' "$1"; }

: > "$dir/server.log"  # before the server starts: the loop reads it at once
"$server" --db "$dir/bench.db" --bind 127.0.0.1 --port 0 --threads "$threads" 2> "$dir/server.log" &
pid=$!
port=$(port_of "$dir/server.log")

echo "machine: $(nproc) cores, $(lscpu | sed -n 's/^Model name: *//p'), $(uname -sr), load $(cut -d' ' -f1-3 /proc/loadavg)"
echo "server: $threads threads, database on $(df --output=source "$dir" | tail -1), run log written in group commits"
echo
measure pitlane "$port" "$pid"

if [[ -n "$bare" ]]; then
  body='{"vehicle_id":1,"conditions":[{"speed":60,"ax":-8,"ay":0,"front_brake_share":1}]}'
  bytes=$(curl -s -X POST -H 'Content-Type: application/json' -d "$body" "http://127.0.0.1:$port/api/v1/trim" | wc -c)
  : > "$dir/bare.log"
  "$bare" --port 0 --threads "$threads" --reply-bytes "$bytes" 2> "$dir/bare.log" &
  bare_pid=$!
  bare_port=$(port_of "$dir/bare.log")
  echo "bare cpp-httplib server: $threads threads, a canned $bytes-byte reply (pitlane's trim reply)"
  measure bare "$bare_port" "$bare_pid"
  kill -TERM "$bare_pid"; wait "$bare_pid" 2>/dev/null || true; bare_pid=
  lp=$(p50 "$dir/pitlane.single") lb=$(p50 "$dir/bare.single")
  tp=$(rate "$dir/pitlane.multi") tb=$(rate "$dir/bare.multi")
  cp=$(cpu "$dir/pitlane.multi") cb=$(cpu "$dir/bare.multi")
  awk -v lp="$lp" -v lb="$lb" -v tp="$tp" -v tb="$tb" -v cp="${cp:-0}" -v cb="${cb:-0}" 'BEGIN {
    r = lp / (lb > 0 ? lb : 1); t = tp / (tb > 0 ? tb : 1);
    printf "pitlane against the bare server: p50 %d us vs %d us = %.1fx (goal <= 3x: %s), ", lp, lb, r, (r <= 3 ? "met" : "NOT met");
    printf "32 connections %d/s vs %d/s = %.0f %% (goal >= 50 %%: %s)\n", tp, tb, 100 * t, (t >= 0.5 ? "met" : "NOT met");
    if (cp > 0) printf "server CPU per trim on 32 connections %d us vs %d us: the CPU-bound ratio is %.0f %%\n", cp, cb, 100 * cb / cp }'
fi
kill -TERM "$pid"
wait "$pid" || true
pid=
tail -1 "$dir/server.log"
