#!/usr/bin/env bash
# Property-based API testing: schemathesis generates requests from the served OpenAPI document
# and checks that no response is a 5xx and every response conforms to the document. Starts its
# own server on a temporary database; needs the binary built (BIN, default target/release/beamopt).
#   bash scripts/schemathesis.sh            # at least MIN_REQUESTS requests (default 1000)
set -euo pipefail
cd "$(dirname "$0")/.."
BIN=${BIN:-target/release/beamopt}
MIN_REQUESTS=${MIN_REQUESTS:-1000}
VENV=${VENV:-.venv-schemathesis}
[ -x "$BIN" ] || cargo build --release --bin beamopt
if [ ! -x "$VENV/bin/schemathesis" ]; then
  python3 -m venv "$VENV"
  "$VENV/bin/pip" install --quiet "schemathesis>=4.32,<5"
fi
work=$(mktemp -d)
trap 'kill "$server" 2>/dev/null || true; wait "$server" 2>/dev/null || true; rm -rf "$work"' EXIT
RUST_LOG=warn "$BIN" serve --bind 127.0.0.1:0 --database-url "sqlite://$work/db.sqlite" \
  --simulation-time-limit-ms 2000 >"$work/out" 2>"$work/err" &
server=$!
for _ in $(seq 100); do grep -q "listening on" "$work/out" 2>/dev/null && break; sleep 0.1; done
base=$(sed -n 's/^listening on //p' "$work/out")
[ -n "$base" ] || { cat "$work/err"; echo "the server did not start"; exit 1; }
echo "schemathesis against $base"
# One worker: with two, CPython 3.11's ast module (which hypothesis calls to describe its
# strategies) races between threads and fails the run with "AST constructor recursion depth
# mismatch" (python/cpython#106905), an error in the tool, not in the API.
# positive_data_acceptance is left out on purpose: the schema of a document body is "an object",
# and most generated objects are not valid beam documents, which the API rightly answers with 422.
set +e
"$VENV/bin/schemathesis" run "$base/openapi.json" \
  --checks all --exclude-checks positive_data_acceptance \
  --max-examples "${MAX_EXAMPLES:-60}" --seed 1 --no-shrink --workers 1 \
  --request-timeout 20 --suppress-health-check all \
  --report ndjson --report-ndjson-path "$work/events.ndjson" --no-color
status=$?
set -e
requests=$(grep -o '"request"' "$work/events.ndjson" | wc -l || true)
server_errors=$(grep -c ' 500 \| 50[0-9] ' "$work/err" || true)
echo "schemathesis: $requests requests recorded (at least $MIN_REQUESTS required), exit $status"
if grep -q "panicked" "$work/err"; then
  echo "the server panicked:"; grep -A3 panicked "$work/err"; exit 1
fi
[ "$status" -eq 0 ] || exit "$status"
[ "$requests" -ge "$MIN_REQUESTS" ] || { echo "too few requests"; exit 1; }
