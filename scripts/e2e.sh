#!/usr/bin/env bash
# The dashboard's end-to-end test: builds the release binary, starts `beamopt serve` on a free
# port with a fresh SQLite database, drives the dashboard in headless Chromium
# (tests/e2e/dashboard.test.mjs, playwright-core from npm), and stops the server. The dashboard's
# pure modules are unit-tested first (tests/e2e/dashboard-units.test.mjs, no browser).
# Screenshots go to target/e2e-screenshots/, the server's log to target/e2e-screenshots/server.log.
#
# On a fresh machine it installs what it needs: Debian's chromium (apt-get) when /usr/bin/chromium
# is missing, and the pinned node packages (npm ci). It never downloads a browser of its own.
#
#   scripts/e2e.sh                 # build, serve, test
#   BEAMOPT_BIN=path scripts/e2e.sh  # test this binary instead of building one
#   BASE_URL=http://127.0.0.1:8080 scripts/e2e.sh   # test a service that is already running
set -euo pipefail
root="$(cd "$(dirname "$0")/.." && pwd)"
cd "$root"
shots="$root/target/e2e-screenshots"
rm -rf "$shots"
mkdir -p "$shots"

if [ ! -x "${CHROMIUM:-/usr/bin/chromium}" ]; then
  echo "e2e: installing chromium" >&2
  sudo_cmd=""
  if [ "$(id -u)" != 0 ] && command -v sudo >/dev/null; then sudo_cmd=sudo; fi
  $sudo_cmd apt-get update -q
  DEBIAN_FRONTEND=noninteractive $sudo_cmd apt-get install -y -q chromium
fi
if ! command -v node >/dev/null || ! command -v npm >/dev/null; then
  echo "e2e: node and npm are needed (apt-get install nodejs npm)" >&2
  exit 1
fi
(cd tests/e2e && npm ci --no-audit --no-fund --loglevel=error)

server_pid=""
token_pid=""
work=""
stop() {
  local pid="$1"
  if [ -n "$pid" ] && kill -0 "$pid" 2>/dev/null; then
    kill -TERM "$pid" 2>/dev/null || true
    for _ in $(seq 1 50); do kill -0 "$pid" 2>/dev/null || break; sleep 0.1; done
    kill -KILL "$pid" 2>/dev/null || true
  fi
}
cleanup() {
  stop "$server_pid"
  stop "$token_pid"
  if [ -n "$work" ]; then rm -rf "$work"; fi
}
trap cleanup EXIT

free_port() {
  node -e 'const s=require("net").createServer().listen(0,"127.0.0.1",()=>{console.log(s.address().port);s.close()})'
}

# Waits for $1/readyz while process $2 lives.
wait_ready() {
  for i in $(seq 1 100); do
    if curl -fsS "$1/readyz" >/dev/null 2>&1; then return 0; fi
    if ! kill -0 "$2" 2>/dev/null; then
      echo "e2e: the server at $1 exited; its log:" >&2
      cat "$3" >&2
      return 1
    fi
    sleep 0.2
  done
  echo "e2e: $1/readyz not ready after 20 s" >&2
  return 1
}

if [ -z "${BASE_URL:-}" ]; then
  bin="${BEAMOPT_BIN:-}"
  if [ -z "$bin" ]; then
    cargo build --release --locked
    bin="$root/target/release/beamopt"
  fi
  work="$(mktemp -d)"
  port="$(free_port)"
  "$bin" serve --bind "127.0.0.1:$port" --database-url "sqlite://$work/db.sqlite" >"$shots/server.log" 2>&1 &
  server_pid=$!
  export BASE_URL="http://127.0.0.1:$port"
  wait_ready "$BASE_URL" "$server_pid" "$shots/server.log"
  # A second service that asks for tokens, for the token test.
  export TOKEN="e2e-$(od -An -N8 -tx1 /dev/urandom | tr -d ' \n')"
  printf '# tenant token\ne2e %s\n' "$TOKEN" >"$work/tokens"
  token_port="$(free_port)"
  "$bin" serve --bind "127.0.0.1:$token_port" --database-url "sqlite://$work/tokens.sqlite" --tokens "$work/tokens" --workers 0 \
    >"$shots/server-tokens.log" 2>&1 &
  token_pid=$!
  export TOKEN_BASE_URL="http://127.0.0.1:$token_port"
  wait_ready "$TOKEN_BASE_URL" "$token_pid" "$shots/server-tokens.log"
fi

echo "e2e: testing $BASE_URL" >&2
export SCREENSHOT_DIR="$shots"
status=0
(cd tests/e2e && node --test --test-reporter=spec dashboard-units.test.mjs dashboard.test.mjs) || status=$?
echo "e2e: screenshots in $shots" >&2
exit "$status"
