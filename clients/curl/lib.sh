# Sourced by the scripts here: where the server is, and curl with the token.
#   PITLANE_URL    the server (default http://127.0.0.1:8080); the API is under /api/v1
#   PITLANE_TOKEN  a bearer token, for a server started with --tokens
PITLANE_URL=${PITLANE_URL:-http://127.0.0.1:8080}
api=${PITLANE_URL%/}/api/v1

# pl_curl ARGS...: curl -sS with the token; the reply on stdout. A refused request (HTTP 4xx/5xx)
# prints the server's problem document (title, detail, the pointer of each bad field) on stderr and
# fails with curl's exit code (22), as curl -f would, but without losing the server's reasons.
pl_curl() {
  local out rc=0
  out=$(mktemp)
  curl -sS --fail-with-body ${PITLANE_TOKEN:+-H "Authorization: Bearer $PITLANE_TOKEN"} -o "$out" "$@" || rc=$?
  if ((rc == 0)); then cat "$out"; else cat "$out" >&2; echo >&2; fi
  rm -f "$out"
  return "$rc"
}

# pl_json METHOD PATH [BODY]: a JSON request under the API.
pl_json() {
  if (($# > 2)); then pl_curl -X "$1" "$api$2" -H 'Content-Type: application/json' --data-binary "$3"
  else pl_curl -X "$1" "$api$2"; fi
}
