#!/usr/bin/env bash
# Does the live view keep real time with a client connected? Runs the
# execute stage of JOB (forced, the rest from the cache) with `--live` at
# SPEED× real time and a Foxglove WebSocket client (live_client.py, the
# `websockets` library in a throwaway venv) subscribed to every channel.
# Prints the client's figure and the server's own ("kept N× real time").
#
#   bash benches/peers/live_pace.sh [JOB] [SPEED]   (default jobs/rabbit.toml 1)
set -euo pipefail
root="$(cd "$(dirname "$0")/../.." && pwd)"
job="${1:-$root/jobs/rabbit.toml}"
speed="${2:-1}"
. "$root/benches/peers/venv.sh"
venv="$(peer_venv "${LIVE_VENV:-/tmp/robodraw-live-venv}" websockets websockets)"
port="${LIVE_PORT:-8799}"
cd "$root"
cargo build --release --quiet
err="$(mktemp)"
trap 'rm -f "$err"' EXIT
target/release/robodraw run "$job" --force execute --live --live-port "$port" \
  --live-speed "$speed" 2>"$err" >/dev/null &
server=$!
sleep 1
"$venv/bin/python" "$root/benches/peers/live_client.py" "ws://127.0.0.1:$port"
wait "$server"
grep -E "^live view: (kept|fell)|^  execute" "$err"
