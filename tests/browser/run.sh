#!/usr/bin/env bash
# The browser test of `gridmap serve`: starts the server on a free port, runs
# tests/browser/serve.test.mjs against it in Debian's chromium (playwright-core, installed by
# `npm ci` here), and stops the server, also when the test fails.
#   GRIDMAP_BIN  the binary (default target/debug/gridmap, what `cargo test` builds)
#   SCREENSHOT   where the test saves its screenshot (default: none)
set -euo pipefail
here="$(cd "$(dirname "$0")" && pwd)"
root="$(cd "$here/../.." && pwd)"
bin="${GRIDMAP_BIN:-$root/target/debug/gridmap}"
[ -x "$bin" ] || { echo "run.sh: no binary at $bin (cargo build first)" >&2; exit 2; }
[ -d "$here/node_modules/playwright-core" ] || { echo "run.sh: run 'npm ci' in $here first" >&2; exit 2; }

log="$(mktemp -d)"
"$bin" serve --port 0 >"$log/out" 2>"$log/err" &
pid=$!
cleanup() {
  kill "$pid" 2>/dev/null || true
  wait "$pid" 2>/dev/null || true
  rm -rf "$log"
}
trap cleanup EXIT

url=""
for _ in $(seq 100); do
  url="$(sed -n 's/^gridmap serve: listening on //p' "$log/out")"
  [ -n "$url" ] && break
  kill -0 "$pid" 2>/dev/null || break
  sleep 0.1
done
if [ -z "$url" ]; then
  echo "run.sh: the server did not start:" >&2
  cat "$log/err" >&2
  exit 1
fi
echo "run.sh: gridmap serve at $url"
GRIDMAP_URL="$url" GRIDMAP_BIN="$bin" node "$here/serve.test.mjs"
